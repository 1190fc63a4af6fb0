// hmdsim: the command-line front end. Subcommands are thin wrappers over the libraries.
#include <algorithm>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>

#include "calibrate_commands.hpp"
#include "capture_commands.hpp"
#include "dataset_commands.hpp"
#include "hmd/core/error.hpp"
#include "lut_commands.hpp"
#include "optics_commands.hpp"
#include "pipeline_commands.hpp"
#include "render_commands.hpp"
#include "scene_commands.hpp"
#include "track_commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{"hmdsim: physically based simulation and calibration of eye-tracking VR headset optics"};
  app.set_version_flag("--version", "hmdsim " HMDSIM_VERSION);
  app.require_subcommand(1);
  hmd::app::add_optics_commands(app);
  hmd::app::add_scene_commands(app);
  hmd::app::add_render_commands(app);
  hmd::app::add_track_commands(app);
  hmd::app::add_lut_commands(app);
  hmd::app::add_capture_commands(app);
  hmd::app::add_calibrate_commands(app);
  hmd::app::add_pipeline_commands(app);
  hmd::app::add_dataset_commands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    std::cerr << "hmdsim: error: " << e.what() << " (see hmdsim --help)\n";
    return 2;  // every kind of bad input exits 2
  } catch (const hmd::ParameterError& e) {
    // The libraries name parameters (`distances_mm`); the user typed the flag (`--distances-mm`).
    std::string flag = "--" + e.parameter();
    std::replace(flag.begin(), flag.end(), '_', '-');
    std::cerr << "hmdsim: error: " << flag << ": " << e.reason() << "\n";
    return 2;
  } catch (const hmd::InputError& e) {
    std::cerr << "hmdsim: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    // Not bad input: a bug or an exhausted resource. Still one line and a clean exit.
    std::cerr << "hmdsim: internal error: " << e.what() << "\n";
    return 3;
  }
  return 0;
}
