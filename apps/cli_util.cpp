#include "cli_util.hpp"

#include <cmath>
#include <iostream>
#include <vector>

#include "hmd/optics/error.hpp"
#include "hmd/sim/json_reader.hpp"

namespace hmd::app {

Eigen::Vector3d parse_vec3(const std::string& text, const std::string& flag) {
  const auto bad = [&] {
    return InputError(flag + ": expected three finite comma-separated numbers x,y,z, got " +
                      sim::quoted(text));
  };
  std::vector<std::string> parts(1);
  for (char c : text) {
    if (c == ',')
      parts.emplace_back();
    else
      parts.back() += c;
  }
  if (parts.size() != 3) throw bad();
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    size_t used = 0;
    try {
      v[i] = std::stod(parts[i], &used);
    } catch (const std::exception&) {
      throw bad();
    }
    if (used != parts[i].size() || !std::isfinite(v[i])) throw bad();
  }
  return v;
}

nlohmann::json to_json(const Eigen::Vector3d& v) {
  return nlohmann::json::array({v.x(), v.y(), v.z()});
}

void print_json(const nlohmann::json& doc) {
  std::cout << doc.dump(2) << "\n";
}

}  // namespace hmd::app
