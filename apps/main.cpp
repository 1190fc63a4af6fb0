// hmdsim: the command-line front end. Subcommands are thin wrappers over the libraries.
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <filesystem>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "calibrate_commands.hpp"
#include "capture_commands.hpp"
#include "dataset_commands.hpp"
#include "distortion_commands.hpp"
#include "hmd/core/error.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/core/output.hpp"
#include "hmd/core/text.hpp"
#include "lut_commands.hpp"
#include "optics_commands.hpp"
#include "pipeline_commands.hpp"
#include "render_commands.hpp"
#include "scene_commands.hpp"
#include "track_commands.hpp"

namespace {

/// The subcommand the arguments reach ("hmdsim calibrate camera …" → calibrate camera) and the
/// first word after it that is neither a flag nor a subcommand's name.
struct Reached {
  CLI::App* app;
  std::string stray;
};

Reached reached(CLI::App& top, const std::vector<std::string>& args) {
  Reached r{&top, {}};
  for (const std::string& a : args) {
    if (a.empty() || a[0] == '-') continue;
    CLI::App* sub = nullptr;
    for (CLI::App* s : r.app->get_subcommands({})) {
      if (s->check_name(a)) sub = s;
    }
    if (sub == nullptr) {
      if (r.stray.empty()) r.stray = a;
      continue;
    }
    if (!r.stray.empty()) break;  // a word given as a value before it: not a subcommand
    r.app = sub;
  }
  return r;
}

/// "calibrate camera" (empty at the top).
std::string command_path(const CLI::App* app) {
  std::string name;
  for (const CLI::App* a = app; a->get_parent() != nullptr; a = a->get_parent())
    name = a->get_name() + (name.empty() ? "" : " " + name);
  return name;
}

/// "; see hmdsim calibrate camera --help".
std::string see_help(const CLI::App* app) {
  const std::string path = command_path(app);
  return "; see hmdsim " + (path.empty() ? "" : path + " ") + "--help";
}

/// What a value that did not convert should have been: "--spp: expected an integer, got abc",
/// "--spp: 1e12 is out of range" (empty when the message is not a conversion failure).
std::string conversion_problem(const CLI::App* app, const std::string& what) {
  const std::string marker = "Could not convert: ";
  const size_t at = what.find(marker), eq = what.find(" = ");
  if (at == std::string::npos || eq == std::string::npos || eq < at) return {};
  const std::string flag = what.substr(at + marker.size(), eq - at - marker.size());
  const std::string value = what.substr(eq + 3);
  std::string type;
  for (const CLI::Option* o : app->get_options({}))
    if (o->check_name(flag)) type = o->get_type_name();
  char* end = nullptr;
  const double number = std::strtod(value.c_str(), &end);
  const bool numeric = !value.empty() && *end == '\0';
  const bool integral = numeric && value.find_first_of(".eEinN") == std::string::npos;
  if (type == "INT" || type == "UINT") {
    if (integral || (numeric && number == std::floor(number)))
      return flag + ": " + value + " is out of range for an integer" + (type == "UINT" ? " of 0 or more" : "");
    return flag + ": expected an integer, got " + value;
  }
  if (type == "FLOAT") {
    if (numeric && std::isinf(number)) return flag + ": " + value + " is out of range (too large for a double)";
    return flag + ": expected a number, got " + value;
  }
  return flag + ": cannot read " + value + (type.empty() ? "" : " as " + type);
}

/// Every flag name of `app` ("--spp", "-o").
std::vector<std::string> flag_names(const CLI::App* app) {
  std::vector<std::string> names;
  for (const CLI::Option* o : app->get_options({})) {
    for (const std::string& l : o->get_lnames()) names.push_back("--" + l);
    for (const std::string& s : o->get_snames()) names.push_back("-" + s);
  }
  return names;
}

/// One line naming what was wrong, with the nearest name when it looks like a typo, and the help
/// of the subcommand it concerns.
std::string parse_error_line(CLI::App& top, const std::vector<std::string>& args, const CLI::ParseError& e) {
  const Reached r = reached(top, args);
  const std::string path = command_path(r.app);
  const std::string in = path.empty() ? "" : path + ": ";
  const std::string help = see_help(r.app);
  std::vector<std::string> subcommands;
  for (const CLI::App* s : r.app->get_subcommands({})) subcommands.push_back(s->get_name());
  // A word where a subcommand belongs (a command with positional arguments takes it as one).
  const std::vector<CLI::Option*> options = r.app->get_options({});
  const bool positionals = std::any_of(options.begin(), options.end(), [](const CLI::Option* o) { return o->get_positional(); });
  if (!subcommands.empty() && !positionals) {
    if (!r.stray.empty()) {
      const std::string near = hmd::nearest_name(r.stray, subcommands);
      return in + "unknown subcommand " + r.stray + (near.empty() ? "" : " (did you mean " + near + "?)") + help;
    }
    if (dynamic_cast<const CLI::RequiredError*>(&e))
      return in + "a subcommand is required: one of " + CLI::detail::join(subcommands, ", ") + help;
  }
  // A flag the subcommand does not have.
  if (dynamic_cast<const CLI::ExtrasError*>(&e)) {
    const std::vector<std::string> known = flag_names(r.app);
    for (const std::string& a : args) {
      if (a.size() < 2 || a[0] != '-') continue;
      const std::string flag = a.substr(0, a.find('='));
      if (std::find(known.begin(), known.end(), flag) != known.end()) continue;
      const std::string near = hmd::nearest_name(flag, known);
      return in + "unknown flag " + flag + (near.empty() ? "" : " (did you mean " + near + "?)") + help;
    }
  }
  if (const std::string problem = conversion_problem(r.app, e.what()); !problem.empty()) return problem + help;
  // A flag's own problem names the flag first, as the library's parameter errors do.
  const std::string what = hmd::one_line(e.what());
  return (what.rfind("-", 0) == 0 ? "" : in) + what + help;
}

/// Every number flag of `app` and its subcommands refuses, before any work, what no double holds
/// (1e400, inf, nan) as out of range, and a negative count (which would wrap to 2^64 − 1).
void check_number_flags(CLI::App* app) {
  for (CLI::Option* o : app->get_options({})) {
    if (o->get_type_name() == "UINT")
      o->check(CLI::Validator(
          [](std::string& value) -> std::string {
            if (value.find('-') != std::string::npos) return value + " is out of range: it must be 0 or more";
            errno = 0;
            std::strtoull(value.c_str(), nullptr, 0);
            return errno == ERANGE ? value + " is out of range (more than 2^64 - 1)" : std::string();
          },
          "", "non-negative"));
    if (o->get_type_name() == "FLOAT")
      o->check(CLI::Validator(
          [](std::string& value) -> std::string {
            const double v = std::strtod(value.c_str(), nullptr);
            if (std::isinf(v)) return value + " is out of range (too large for a double)";
            if (std::isnan(v)) return value + " is not a number";
            return {};
          },
          "", "finite"));
  }
  for (CLI::App* sub : app->get_subcommands({})) check_number_flags(sub);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hmdsim: physically based simulation and calibration of eye-tracking VR headset optics", "hmdsim"};
  app.set_version_flag("--version", "hmdsim " HMDSIM_VERSION);
  app.require_subcommand(1);
  app.add_flag_callback(
      "--allow-outside-refs", [] { hmd::core::allow_outside_references(true); },
      "Let glTF files and capture sets name files outside their own folder (anywhere on the line)");
  hmd::app::add_optics_commands(app);
  hmd::app::add_scene_commands(app);
  hmd::app::add_render_commands(app);
  hmd::app::add_track_commands(app);
  hmd::app::add_lut_commands(app);
  hmd::app::add_capture_commands(app);
  hmd::app::add_calibrate_commands(app);
  hmd::app::add_pipeline_commands(app);
  hmd::app::add_dataset_commands(app);
  hmd::app::add_distortion_commands(app);
  check_number_flags(&app);
  std::vector<std::string> args(argv + 1, argv + argc);
  // The one global flag may stand anywhere on the line, also after the subcommand.
  if (const auto global = std::find(args.begin(), args.end(), "--allow-outside-refs"); global != args.end()) {
    args.erase(global);
    args.insert(args.begin(), "--allow-outside-refs");
  }
  // `hmdsim help [SUBCOMMAND…]` is `hmdsim [SUBCOMMAND…] --help` (a word that is no subcommand is
  // reported as such instead).
  if (!args.empty() && args[0] == "help") {
    args.erase(args.begin());
    if (reached(app, args).stray.empty()) args.push_back("--help");
  }
  try {
    std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 takes them last first
    app.parse(reversed);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    std::cerr << "hmdsim: error: " << parse_error_line(app, args, e) << "\n";
    return 2;  // every kind of bad input exits 2
  } catch (const hmd::ParameterError& e) {
    // The libraries name parameters (`distances_mm`); the user typed the flag (`--distances-mm`).
    std::string flag = "--" + e.parameter();
    std::replace(flag.begin(), flag.end(), '_', '-');
    std::cerr << "hmdsim: error: " << flag << ": " << hmd::one_line(e.reason()) << see_help(reached(app, args).app)
              << "\n";
    return 2;
  } catch (const hmd::InputError& e) {
    std::cerr << "hmdsim: error: " << hmd::one_line(e.what()) << "\n";
    return 2;
  } catch (const std::filesystem::filesystem_error& e) {
    // The system refused a path the user gave (a name over 255 bytes, a link loop): bad input.
    std::cerr << "hmdsim: error: " << hmd::core::quoted(e.path1().string()) << ": "
              << hmd::one_line(e.code().message()) << "\n";
    return 2;
  } catch (const std::exception& e) {
    // Not bad input: a bug or an exhausted resource. Still one line and a clean exit.
    std::cerr << "hmdsim: internal error: " << hmd::one_line(e.what()) << "\n";
    return 3;
  }
  return 0;
}
