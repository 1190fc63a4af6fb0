// `--set KEY=VALUE` overrides of the bundled scene: each line of the input is one override.
#include <string>
#include <vector>

#include "fuzz_support.hpp"
#include "hmd/sim/scene_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::string> overrides;
  std::string_view rest = hmd::fuzz::bytes(data, size);
  while (!rest.empty()) {
    const std::size_t end = rest.find('\n');
    overrides.emplace_back(rest.substr(0, end));
    rest = end == std::string_view::npos ? std::string_view() : rest.substr(end + 1);
  }
  return hmd::fuzz::run([&] {
    hmd::sim::load_scene_file(std::string(HMDSIM_SOURCE_DIR) + "/scenes/stengel2015.json", overrides);
  });
}
