#include "cli_util.hpp"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <vector>

#include "hmd/core/error.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/core/output.hpp"

namespace hmd::app {

namespace {

/// `count` (any number when negative) finite comma-separated numbers; `expected` words the message.
Eigen::VectorXd parse_numbers(const std::string& text, const std::string& flag, int count,
                              const std::string& expected) {
  const auto bad = [&] {
    return InputError(flag + ": expected " + expected + ", got " + core::quoted(text));
  };
  std::vector<std::string> parts(1);
  for (char c : text) {
    if (c == ',')
      parts.emplace_back();
    else
      parts.back() += c;
  }
  if (count < 0) count = static_cast<int>(parts.size());
  if (parts.size() != static_cast<size_t>(count)) throw bad();
  Eigen::VectorXd v(count);
  for (int i = 0; i < count; ++i) {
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

}  // namespace

Eigen::Vector3d parse_vec3(const std::string& text, const std::string& flag) {
  return parse_numbers(text, flag, 3, "three finite comma-separated numbers x,y,z");
}

std::vector<double> parse_positive_list(const std::string& text, const std::string& flag) {
  const std::string expected = "positive comma-separated numbers";
  const Eigen::VectorXd v = parse_numbers(text, flag, -1, expected);
  if ((v.array() <= 0.0).any())
    throw InputError(flag + ": expected " + expected + ", got " + core::quoted(text));
  return std::vector<double>(v.data(), v.data() + v.size());
}

std::function<void()> add_draw_user(CLI::App* c, std::optional<std::uint64_t>& target) {
  auto seed = std::make_shared<std::uint64_t>(0);
  CLI::Option* o = c->add_option("--draw-user", *seed,
                                 "The frames' user drawn from the population (kappa, cornea, eyeball size; "
                                 "docs/calibration.md) for this seed; default: the headset's own eye");
  return [o, seed, &target] {
    if (o->count() > 0) target = *seed;
  };
}

calib::HeadsetSlip parse_slip(const std::string& text, const std::string& flag) {
  const std::string expected =
      "dx,dy,dz in mm or dx,dy,dz,yaw,pitch with degrees (finite comma-separated numbers)";
  const Eigen::VectorXd v = parse_numbers(text, flag, -1, expected);
  if (v.size() != 3 && v.size() != 5)
    throw InputError(flag + ": expected " + expected + ", got " + core::quoted(text));
  calib::HeadsetSlip slip;
  slip.translation_mm = v.head<3>();
  if (v.size() == 5) {
    slip.yaw_deg = v[3];
    slip.pitch_deg = v[4];
  }
  return slip;
}

Eigen::Vector2d parse_vec2(const std::string& text, const std::string& flag) {
  return parse_numbers(text, flag, 2, "x,y (two finite comma-separated numbers)");
}

void print_json(const nlohmann::json& doc) {
  std::cout << doc.dump(2) << "\n";
}

bool emit_document(nlohmann::json doc, const std::string& output, bool json) {
  if (output == "-") {  // stdout: the document, as printed with --json, and nothing else
    print_json(doc);
    return true;
  }
  if (!output.empty()) {
    core::record_paths_from_file(doc, output);
    core::write_file_atomically(output, doc.dump(2) + "\n");
  }
  if (json) print_json(doc);
  return json;
}

void print_report(const workflow::StepReport& report, bool json) {
  if (json) {
    print_json(report.document);
    return;
  }
  for (const std::string& line : report.lines) std::printf("%s\n", line.c_str());
}

workflow::Log stdout_log(bool json) {
  std::FILE* out = json ? stderr : stdout;
  return [out](const std::string& line) {
    std::fprintf(out, "%s\n", line.c_str());
    std::fflush(out);
  };
}

void add_json_flag(CLI::App* command, bool& json, const std::string& what) {
  command->add_flag("--json", json, "Print " + what + " as one JSON document on stdout");
}

}  // namespace hmd::app
