// Display correction files (docs/distortion.md): a decoded file is queried, read linearly and
// cubically, with and without a gaze, inside and outside its grid, and encoded again.
#include <string>

#include "fuzz_support.hpp"
#include "hmd/gaze_lut/display_correction.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(hmd::fuzz::bytes(data, size));
  return hmd::fuzz::run([&] {
    hmd::gaze_lut::DisplayCorrection c = hmd::gaze_lut::decode_display_correction(text, "fuzz.json");
    (void)hmd::gaze_lut::encode_display_correction(c);
    const bool gaze = !c.gaze_meshes.empty();
    const hmd::gaze_lut::DisplayCorrectionQuery linear(c), cubic(std::move(c), hmd::gaze_lut::MeshInterpolation::kCubic);
    for (const hmd::gaze_lut::DisplayCorrectionQuery* q : {&linear, &cubic})
      for (const Eigen::Vector2d& d : {Eigen::Vector2d(0.5, 0.5), Eigen::Vector2d(-3.0, 7.0), Eigen::Vector2d(1.0, 0.0)}) {
        (void)q->uv(d);
        if (gaze) (void)q->uv(d, 12.5, -100.0);
      }
  });
}
