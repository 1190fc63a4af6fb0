// Dataset specs (docs/dataset.md), with the headset scene they name, and their shard argument.
#include "fuzz_support.hpp"
#include "hmd/sim/dataset.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view spec = hmd::fuzz::split_input(hmd::fuzz::bytes(data, size)).first;
  const std::string_view shard = hmd::fuzz::split_input(hmd::fuzz::bytes(data, size)).second;
  hmd::fuzz::run([&] { hmd::sim::parse_shard(std::string(shard)); });
  return hmd::fuzz::run([&] {
    hmd::sim::load_dataset_spec(hmd::fuzz::write_input("scenes/fuzz-datasets/spec.json", spec));
  });
}
