// Tolerance files of `hmdsim headset build` (docs/pipeline.md).
#include "fuzz_support.hpp"
#include "hmd/sim/built_headset.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return hmd::fuzz::run([&] {
    const hmd::sim::HeadsetTolerances t =
        hmd::sim::load_headset_tolerances(hmd::fuzz::write_input("in/tolerances.json", hmd::fuzz::bytes(data, size)));
    (void)t.validate();
  });
}
