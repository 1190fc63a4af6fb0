// Glint LUT files of calibration step 6 (hmdsim.glint-lut/1, docs/calibration.md).
#include "fuzz_support.hpp"
#include "hmd/calib/glint_lut.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return hmd::fuzz::run([&] { hmd::calib::read_glint_lut(hmd::fuzz::write_input("in/glint.lut.json", hmd::fuzz::bytes(data, size))); });
}
