#include "distortion_commands.hpp"

#include <memory>

#include "cli_util.hpp"
#include "hmd/core/error.hpp"
#include "hmd/workflow/distortion_jobs.hpp"

namespace hmd::app {
namespace {

/// "65x65" → (columns, rows); throws naming the flag.
void parse_grid(const std::string& text, const std::string& flag, int& columns, int& rows) {
  const size_t x = text.find('x');
  char* end = nullptr;
  const auto whole = [&](const std::string& part, int& out) {
    const long v = std::strtol(part.c_str(), &end, 10);
    if (part.empty() || *end != '\0' || v < 1 || v > 100000) return false;
    out = static_cast<int>(v);
    return true;
  };
  if (x == std::string::npos || !whole(text.substr(0, x), columns) || !whole(text.substr(x + 1), rows))
    throw ParameterError(flag, "expected COLUMNSxROWS (e.g. 65x65), got \"" + text + "\"");
}

struct DistortionFlags {
  workflow::DistortionJob job;
  std::string grid = "65x65", wavelengths = "610,540,465";
  bool json = false;
};

struct EvalFlags {
  workflow::DistortionEvalJob job;
  std::string points = "40x50";
  bool json = false;
};

}  // namespace

void add_distortion_commands(CLI::App& app) {
  auto f = std::make_shared<DistortionFlags>();
  CLI::App* d = app.add_subcommand(
      "distortion", "Each eye's display correction (mesh, EXR UV maps, Panotools fit, FOV) from a headset scene");
  d->add_option("HEADSET", f->job.headsets,
                "Headset scene of each eye (one, or two of different sides), e.g. calibrated headset files")
      ->required();
  d->add_option("-o,--output", f->job.output, "Directory: <eye>/distortion.json and <eye>/uv_{red,green,blue}.exr")
      ->required();
  d->add_option("--grid", f->grid, "Mesh vertices COLUMNSxROWS over the display")->capture_default_str();
  d->add_option("--wavelengths-nm", f->wavelengths, "The panel's red, green and blue wavelengths")
      ->capture_default_str();
  d->add_option("--gaze-samples", f->job.options.gaze_samples,
                "Also meshes for k x k eye rotations (pupil swim): 0 or a square (4, 9, 16, 25, …)")
      ->capture_default_str();
  d->add_option("--gaze-range-deg", f->job.options.gaze_range_deg, "The rotations' yaw and pitch range: ±this")
      ->capture_default_str();
  d->add_option("--set", f->job.overrides, "Override a scene field: key.path=value (repeatable)");
  d->add_option("--user", f->job.users,
                "A user's eye (calibrate gaze -o) for the headset of its side: the correction from the user's eye "
                "position (repeatable, one an eye)");
  add_json_flag(d, f->json, "the build report");
  d->callback([f] {
    parse_grid(f->grid, "--grid", f->job.options.columns, f->job.options.rows);
    const std::vector<double> w = parse_positive_list(f->wavelengths, "--wavelengths-nm");
    if (w.size() != 3) throw ParameterError("--wavelengths-nm", "expected three wavelengths: red, green, blue");
    f->job.options.wavelengths_nm = {w[0], w[1], w[2]};
    print_report(workflow::build_distortion_job(f->job), f->json);
  });

  CLI::App* eval = app.get_subcommand("eval");
  auto e = std::make_shared<EvalFlags>();
  CLI::App* ev = eval->add_subcommand(
      "distortion", "A display correction's residual against a headset's exact trace (mesh, Panotools, gaze)");
  ev->add_option("CORRECTION", e->job.correction, "A correction file (hmdsim distortion's <eye>/distortion.json)")
      ->required();
  ev->add_option("--headset", e->job.headset, "The headset it is used on, e.g. the built headset's scene")
      ->required();
  ev->add_option("-o,--output", e->job.output, "Directory for distortion_eval.json and the residual maps");
  ev->add_option("--points", e->points, "Held-out display points COLUMNSxROWS (cell centres)")->capture_default_str();
  ev->add_option("--gazes", e->job.options.gazes, "Held-out eye rotations (with gaze meshes)")->capture_default_str();
  ev->add_option("--gaze-range-deg", e->job.options.gaze_range_deg, "Their yaw and pitch range: ±this")
      ->capture_default_str();
  ev->add_option("--set", e->job.overrides, "Override a HEADSET field: key.path=value (repeatable)");
  ev->add_option("--user", e->job.user, "The user who wears it (calibrate gaze -o): the exact trace from that eye");
  add_json_flag(ev, e->json, "the residuals");
  ev->callback([e] {
    parse_grid(e->points, "--points", e->job.options.columns, e->job.options.rows);
    print_report(workflow::evaluate_distortion_job(e->job), e->json);
  });
}

}  // namespace hmd::app
