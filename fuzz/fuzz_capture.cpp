// Capture-set manifests (capture.json, docs/calibration.md) with the folder they sit in.
#include "fuzz_support.hpp"
#include "hmd/sim/capture_set.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return hmd::fuzz::run([&] {
    hmd::sim::read_capture_manifest(hmd::fuzz::write_input("in/capture/capture.json", hmd::fuzz::bytes(data, size)));
  });
}
