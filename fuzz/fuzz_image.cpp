// Eye-camera frames and masks: PNG, or OpenEXR when the input starts with EXR's magic number. Read
// as a tracker frame, as a grey image (colour refused and accepted) and as a lens mask.
#include "fuzz_support.hpp"
#include "hmd/core/image_io.hpp"
#include "hmd/tracking/eye_image.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view in = hmd::fuzz::bytes(data, size);
  const std::string path = hmd::fuzz::write_input(in.starts_with("\x76\x2f\x31\x01") ? "in/frame.exr" : "in/frame.png", in);
  hmd::fuzz::run([&] { hmd::tracking::load_eye_image(path); });
  hmd::fuzz::run([&] { hmd::core::read_grey_image(path); });
  hmd::fuzz::run([&] { hmd::core::read_grey_image(path, hmd::core::ColourInput::kToLuma); });
  return hmd::fuzz::run([&] { hmd::tracking::load_lens_mask(path, cv::Size(16, 12)); });
}
