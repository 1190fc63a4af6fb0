#include "pipeline_commands.hpp"

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "cli_util.hpp"
#include "hmd/core/error.hpp"
#include "hmd/workflow/pipeline.hpp"

namespace hmd::app {
namespace {

namespace fs = std::filesystem;

/// The bundled default headset: both eyes of the reference headset.
std::vector<std::string> default_headsets() {
  const fs::path scenes = HMDSIM_SCENES_DIR;
  const std::vector<std::string> files = {(scenes / "stengel2015.json").string(),
                                          (scenes / "stengel2015-left.json").string()};
  for (const std::string& file : files)
    if (!fs::is_regular_file(file))
      throw InputError(file + ": the bundled default headset is missing (give HEADSET files)");
  return files;
}

}  // namespace

void add_pipeline_commands(CLI::App& app) {
  auto w = std::make_shared<WithJson<workflow::PipelineOptions>>();
  workflow::PipelineOptions* flags = &w->job;
  CLI::App* p = app.add_subcommand("pipeline",
                                   "The main job end to end: a simulated built headset, its captures, "
                                   "calibrate all, both eyes' LUTs, eval "
                                   "gaze and report.html (docs/pipeline.md)");
  p->add_option(
      "HEADSET", flags->headsets,
      "Nominal headset scene of each eye, one or two files (default: the bundled stengel2015.json and "
      "stengel2015-left.json)");
  p->add_option("-o,--output", flags->output, "Directory to fill (created)")->required();
  p->add_option("--seed", flags->seed, "Seed of the built headset's deviations, the captures and the renders")
      ->capture_default_str();
  p->add_option("--tolerances", flags->tolerances,
                "Tolerance file (hmdsim.tolerances/1, docs/pipeline.md); default: the documented defaults");
  p->add_option("--targets", flags->targets, "Display targets of eval gaze")->capture_default_str();
  p->add_flag("-q,--quiet", flags->quiet, "No progress lines on stderr (the stages still print)");
  p->add_flag("--resume", flags->resume,
              "Continue an interrupted run in --output from the first stage it did not finish (same inputs)");
  add_json_flag(p, w->json, "pipeline.json (the stages' lines go to stderr)");
  p->callback([w] {
    workflow::PipelineOptions o = w->job;
    if (o.headsets.empty()) o.headsets = default_headsets();
    const workflow::PipelineResult r = workflow::run_pipeline(o, stdout_log(w->json));
    if (w->json) print_json(r.document);
  });
}

}  // namespace hmd::app
