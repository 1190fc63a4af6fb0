// User files (hmdsim.user/1, docs/gaze.md "User calibration"), read and put into the bundled headset.
#include "fuzz_support.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/sim/user_eye.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const hmd::sim::Scene headset =
      hmd::sim::load_scene_file(hmd::fuzz::work_dir() + "/scenes/stengel2015.json");
  return hmd::fuzz::run([&] {
    hmd::sim::with_user_file(headset, hmd::fuzz::write_input("in/user.json", hmd::fuzz::bytes(data, size)));
  });
}
