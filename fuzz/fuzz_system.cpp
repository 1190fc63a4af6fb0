// Optical system files: the eye models and the headset lens (docs/scene-format.md, "Systems").
#include "fuzz_support.hpp"
#include "hmd/sim/system_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return hmd::fuzz::run([&] {
    hmd::sim::load_system_file(hmd::fuzz::write_input("in/system.json", hmd::fuzz::bytes(data, size)));
  });
}
