// Rendered label documents (labels.json beside mask.png) as `hmdsim eval pupil --labels` reads them,
// with tracker output (results.jsonl) naming the frame. Input: labels.json, "----", results.jsonl
// (a one-frame result when the second part is empty).
#include <filesystem>
#include <vector>

#include "fuzz_support.hpp"
#include "hmd/calib/pupil_eval.hpp"
#include "hmd/core/image_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool mask_written = [] {
    std::filesystem::create_directories(hmd::fuzz::work_dir() + "/in/labels/frame_0000");
    // A 64 × 48 mask, iris class (2) everywhere but a pupil-class (1) disc at (32, 24), radius 6.
    std::vector<std::uint8_t> mask(64 * 48, 2);
    for (int y = 0; y < 48; ++y)
      for (int x = 0; x < 64; ++x)
        if ((x - 32) * (x - 32) + (y - 24) * (y - 24) <= 36) mask[y * 64 + x] = 1;
    hmd::core::write_png8(hmd::fuzz::work_dir() + "/in/labels/frame_0000/mask.png", 64, 48, mask);
    return true;
  }();
  (void)mask_written;
  const auto [labels, results] = hmd::fuzz::split_input(hmd::fuzz::bytes(data, size));
  hmd::fuzz::write_input("in/labels/frame_0000/labels.json", labels);
  const std::string results_file = hmd::fuzz::write_input(
      "in/results.jsonl",
      results.empty() ? std::string_view(R"({"image":"x/frame_0000/image.png","method":"hybrid","state":"no_pupil",)"
                                         R"("ellipse":null,"confidence":0,"time_ms":1})"
                                         "\n")
                      : results);
  return hmd::fuzz::run([&] {
    hmd::calib::evaluate_pupil_results(results_file, hmd::fuzz::work_dir() + "/in/labels");
  });
}
