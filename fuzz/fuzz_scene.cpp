// Scene files (docs/scene-format.md), with the eye and lens systems and the eyelid mesh they name.
#include "fuzz_support.hpp"
#include "hmd/sim/scene_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return hmd::fuzz::run([&] {
    hmd::sim::load_scene_file(hmd::fuzz::write_input("scenes/fuzz-scene.json", hmd::fuzz::bytes(data, size)));
  });
}
