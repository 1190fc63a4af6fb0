// Lens point clouds (calibration step 3): PLY when the input starts with "ply", else XYZ text.
#include "fuzz_support.hpp"
#include "hmd/sim/point_cloud.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view in = hmd::fuzz::bytes(data, size);
  const char* name = in.starts_with("ply") ? "in/cloud.ply" : "in/cloud.xyz";
  return hmd::fuzz::run([&] { hmd::sim::read_point_cloud(hmd::fuzz::write_input(name, in)); });
}
