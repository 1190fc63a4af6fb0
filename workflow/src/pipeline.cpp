#include "hmd/workflow/pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "hmd/calib/gaze_eval.hpp"
#include "hmd/calib/label_overlay.hpp"
#include "hmd/core/error.hpp"
#include "hmd/core/html_page.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/core/output.hpp"
#include "hmd/sim/built_headset.hpp"
#include "hmd/sim/render_job.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/tracking/overlay.hpp"
#include "hmd/workflow/calibrate_all.hpp"
#include "hmd/workflow/capture.hpp"
#include "hmd/workflow/lut_jobs.hpp"

namespace hmd::workflow {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

/// Prints each stage as it starts, with its number and the time so far, and keeps the durations.
class Stages {
 public:
  Stages(int total, const Log& log) : total_(total), start_(Clock::now()), log_(log) {}
  void begin(const std::string& name) {
    end();
    const double t = seconds_since(start_);
    char line[512];
    std::snprintf(line, sizeof line, "=== [%d/%d] %s (at %d:%02d)", ++done_, total_, name.c_str(),
                  static_cast<int>(t) / 60, static_cast<int>(t) % 60);
    if (log_) {
      log_("");
      log_(line);
    }
    name_ = name;
    began_ = Clock::now();
  }
  void end() {
    if (name_.empty()) return;
    timings_.push_back({{"stage", name_}, {"seconds", seconds_since(began_)}});
    name_.clear();
  }
  const nlohmann::json& timings() const { return timings_; }
  double total_seconds() const { return seconds_since(start_); }

 private:
  static double seconds_since(Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
  }
  int total_, done_ = 0;
  Clock::time_point start_, began_;
  Log log_;
  std::string name_;
  nlohmann::json timings_ = nlohmann::json::array();
};

std::string fixed(double v, int digits) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", digits, v);
  return text;
}

/// The gazes of the sample renders: name, yaw, pitch (deg), eyelid openness.
struct SampleGaze {
  const char* name;
  double yaw_deg, pitch_deg, openness;
};
constexpr SampleGaze kSamples[] = {
    {"ahead", 0.0, 0.0, 1.0}, {"right-up", 15.0, 8.0, 1.0}, {"left-down", -15.0, -10.0, 0.6}};

/// Renders the built headset's eye at each sample gaze into `dir`/<name>/ (hmdsim render's files
/// without the EXR) with labels.png: the frame with its exact labels drawn.
std::vector<std::pair<std::string, std::string>> render_samples(const std::string& truth, const fs::path& dir,
                                                                std::uint64_t seed, const Log& log) {
  std::vector<std::pair<std::string, std::string>> images;
  for (const SampleGaze& g : kSamples) {
    const sim::Scene scene =
        sim::load_scene_file(truth, {"eye.yaw_deg=" + core::format_number(g.yaw_deg),
                                     "eye.pitch_deg=" + core::format_number(g.pitch_deg),
                                     "eye.eyelid_openness=" + core::format_number(g.openness)});
    sim::RenderJob job;
    job.output_dir = (dir / g.name).string();
    job.options.seed = seed;
    job.write_exr = false;
    fs::create_directories(job.output_dir);
    const sim::RenderOutputs r = sim::run_render_job(scene, job);
    const cv::Mat drawn = calib::draw_labels(calib::frame_from_sensor(r.sensor), r.labels);
    const std::string png = (dir / g.name / "labels.png").string();
    tracking::write_png(png, drawn);
    StepReport line;
    line.add("rendered %s: yaw %+.0f, pitch %+.0f deg, lids %.1f open", job.output_dir.c_str(), g.yaw_deg, g.pitch_deg,
             g.openness);
    forward(line, log);
    images.emplace_back(png, std::string(g.name) + ": yaw " + fixed(g.yaw_deg, 0) + "°, pitch " +
                                 fixed(g.pitch_deg, 0) + "°, lids " + fixed(g.openness, 1) + " open");
  }
  return images;
}

/// One eye's run: its files and results.
struct EyeRun {
  std::string side, nominal, truth, calibrated;
  fs::path dir;
  nlohmann::json deviations;
  std::vector<sim::ComparedValue> compared;
  std::vector<std::pair<std::string, std::string>> samples;
  nlohmann::json gaze;  ///< gaze_eval.json
};

void run_eye(EyeRun& eye, const PipelineOptions& f, const sim::HeadsetTolerances& tolerances, Stages& stages,
             const Log& log) {
  const fs::path truth_dir = fs::path(f.output) / "truth" / eye.side;
  const std::string who = eye.side + " eye: ";
  stages.begin(who + "the built headset (manufacturing and fitting deviations, seed " +
               std::to_string(f.seed) + ")");
  const sim::BuiltHeadset built = sim::HeadsetBuilder(eye.nominal, tolerances).build(f.seed);
  fs::create_directories(truth_dir);
  eye.truth = (truth_dir / "headset.json").string();
  sim::write_scene_file(built.scene, eye.nominal, eye.truth);
  eye.deviations = built.deviations;
  core::write_file_atomically((truth_dir / "deviations.json").string(),
                             nlohmann::json({{"format", "hmdsim.built-headset/1"},
                                             {"nominal", eye.nominal},
                                             {"seed", f.seed},
                                             {"tolerances", sim::to_json(tolerances)},
                                             {"deviations", built.deviations}})
                                     .dump(2) +
                                 "\n");
  if (log) log("wrote " + eye.truth + " (the truth, kept aside) and its deviations.json");

  stages.begin(who + "sample renders with their labels");
  eye.samples = render_samples(eye.truth, eye.dir / "samples", f.seed, log);

  stages.begin(who + "capture all (the calibration captures of the built headset)");
  CaptureAllOptions captures;
  captures.scene = {eye.truth, {}, (eye.dir / "captures").string(), f.seed};
  capture_all(captures, log);

  stages.begin(who + "calibrate all (from the captures and the nominal design)");
  eye.calibrated = (eye.dir / "calibrated.json").string();
  calibrate_all({(eye.dir / "captures").string(), eye.nominal, eye.calibrated}, log);

  stages.begin(who + "gaze LUTs (calibrated and, for comparison, nominal)");
  LutBuildJob lut;
  lut.headset = eye.calibrated;
  lut.output = (eye.dir / "gaze.lut").string();
  lut.eye = eye.side;
  forward(build_gaze_lut_job(lut), log);
  LutBuildJob nominal_lut = lut;
  nominal_lut.headset = eye.nominal;
  nominal_lut.output = (eye.dir / "gaze_nominal.lut").string();
  forward(build_gaze_lut_job(nominal_lut), log);
  LutInspectJob inspect;
  inspect.lut = lut.output;
  inspect.output = (eye.dir / "lut.png").string();
  inspect.headset = eye.calibrated;
  inspect.check = 400;
  forward(inspect_gaze_lut_job(inspect), log);

  stages.begin(who + "eval gaze (the built headset's frames through the calibrated LUT)");
  GazeEvalJob gaze;
  gaze.headset = eye.truth;
  gaze.lut = lut.output;
  gaze.lut_headset = eye.calibrated;
  gaze.baseline_lut = nominal_lut.output;
  gaze.baseline_headset = eye.nominal;
  gaze.output = (eye.dir / "gaze_eval").string();
  gaze.options.targets = f.targets;
  gaze.options.seed = f.seed;
  gaze.quiet = true;
  const GazeEvalReport evaluated = evaluate_gaze_job(gaze);
  forward(evaluated, log);
  eye.gaze = evaluated.document;

  const sim::Scene truth = sim::load_scene_file(eye.truth);
  eye.compared = sim::compare_headsets(sim::load_scene_file(eye.nominal), truth,
                                       sim::load_scene_file(eye.calibrated), {truth.wavelength_nm, 560.0});
}

/// Rounding residue (a yaw of −7e-15° from an exact 0) shown as the 0 it is.
double shown(double v) {
  return std::abs(v) < 1e-12 ? 0.0 : v;
}

std::string compared_csv(const std::vector<EyeRun>& eyes) {
  std::string csv = "eye,quantity,unit,nominal,truth,recovered,error,nominal_error\n";
  for (const EyeRun& e : eyes)
    for (const sim::ComparedValue& v : e.compared) {
      char row[320];
      std::snprintf(row, sizeof row, "%s,%s,%s,%.9g,%.9g,%.9g,%.6g,%.6g\n", e.side.c_str(), v.name.c_str(),
                    v.unit.c_str(), shown(v.nominal), shown(v.truth), shown(v.recovered), shown(v.error()),
                    shown(v.nominal_error()));
      csv += row;
    }
  return csv;
}

/// Digits shown for a quantity: IORs to 1e-5, pixels and millimetres to 1e-3, degrees to 1e-3.
int digits_of(const sim::ComparedValue& v) {
  return v.unit.empty() ? 5 : 3;
}

nlohmann::json gaze_line(const nlohmann::json& summary) {
  return {{"median_deg", summary["median_deg"]},
          {"p95_deg", summary["p95_deg"]},
          {"max_deg", summary["max_deg"]},
          {"lost", summary["lost"]},
          {"targets", summary["targets"]}};
}

void write_report(const std::vector<EyeRun>& eyes, const PipelineOptions& f, const Stages& stages) {
  const fs::path out = f.output;
  core::HtmlPage page("hmdsim pipeline: a simulated built headset, calibrated (seed " +
                     std::to_string(f.seed) + ")");
  page.paragraph(
      "Each eye's headset was built from its nominal design with manufacturing and fitting deviations "
      "drawn from the tolerances (docs/pipeline.md). Its calibration captures were rendered, every "
      "calibration step recovered the headset from them and the nominal design alone, and the gaze "
      "LUT of the calibrated headset was evaluated on frames rendered from the built (true) headset.");
  std::vector<std::vector<std::string>> gaze_rows;
  for (const EyeRun& e : eyes) {
    const nlohmann::json& s = e.gaze["summary"];
    const nlohmann::json& b = e.gaze["baseline"]["summary"];
    gaze_rows.push_back(
        {e.side, fixed(s["median_deg"].get<double>(), 3), fixed(s["p95_deg"].get<double>(), 3),
         fixed(s["max_deg"].get<double>(), 3), fixed(b["median_deg"].get<double>(), 3),
         fixed(b["p95_deg"].get<double>(), 3), fixed(b["max_deg"].get<double>(), 3),
         std::to_string(s["lost"].get<int>()) + " of " + std::to_string(s["targets"].get<int>())});
  }
  page.heading("Gaze error on the built headset");
  page.table({"eye", "calibrated: median °", "p95 °", "max °", "nominal design: median °", "p95 °", "max °",
              "frames without a pupil"},
             gaze_rows);
  for (const EyeRun& e : eyes) {
    page.heading(e.side + " eye", 2);
    page.heading("True versus recovered", 3);
    std::vector<std::vector<std::string>> rows;
    for (const sim::ComparedValue& v : e.compared) {
      const int d = digits_of(v);
      rows.push_back({v.name, v.unit, fixed(shown(v.nominal), d), fixed(shown(v.truth), d),
                      fixed(shown(v.recovered), d), fixed(shown(v.error()), d + 1),
                      fixed(shown(v.nominal_error()), d + 1)});
    }
    page.table(
        {"quantity", "unit", "nominal", "true (built)", "recovered", "recovered − true", "nominal − true"},
        rows);
    page.heading("Sample renders of the built headset, exact labels drawn", 3);
    page.paragraph(
        "Green: the apparent pupil ellipse and the image of the pupil centre; yellow: pupil edge "
        "points (red where a lid or the lens rim hides them); cyan: visible glints.");
    page.images(e.samples);
    page.heading("Calibration fits", 3);
    const fs::path d = e.dir;
    std::vector<std::pair<std::string, std::string>> fits = {
        {(d / "camera_overlay" / "view_01.png").string(),
         "1 camera intrinsics: found (green) and reprojected (red) features"},
        {(d / "pose_overlay" / "frame_00.png").string(), "2 camera pose: the display pattern"},
        {(d / "mirror_overlay" / "frame_00.png").string(), "2 mirror pose: the pattern on the mirror"},
        {(d / "ior-560_overlay" / "distance_00.png").string(),
         "4 lens IOR at 560 nm: measured (green) and synthesised (red) ring edges"},
        {(d / "ior-830_overlay" / "distance_00.png").string(), "4 lens IOR at 830 nm"},
        {(d / "lens_holder_overlay" / "frame_00.png").string(),
         "5 lens holder: edge points (green) and the fitted ring (red)"}};
    std::vector<fs::path> eye_frames;
    std::error_code ec;
    for (const fs::directory_entry& entry : fs::directory_iterator(d / "eye_overlay", ec))
      eye_frames.push_back(entry.path());
    std::sort(eye_frames.begin(), eye_frames.end());
    for (const fs::path& frame : eye_frames)
      fits.emplace_back(frame.string(), "6 eye: the registered frame, pupil and glints");
    page.images(fits);
    page.heading("Gaze LUT and gaze error", 3);
    page.images({{(d / "lut.png").string(), "The calibrated headset's pupil-to-screen LUT"},
                 {(d / "gaze_eval" / "gaze_error.png").string(),
                  "Gaze error over the display (green 0° … red ≥ 1°; blue: no pupil)"}},
                480);
  }
  page.heading("Stages");
  std::vector<std::vector<std::string>> rows;
  for (const nlohmann::json& t : stages.timings())
    rows.push_back({t["stage"].get<std::string>(), fixed(t["seconds"].get<double>(), 1)});
  rows.push_back({"total", fixed(stages.total_seconds(), 1)});
  page.table({"stage", "seconds"}, rows);

  core::write_file_atomically((out / "true_vs_recovered.csv").string(), compared_csv(eyes));
  nlohmann::json summary = {{"format", "hmdsim.pipeline/1"},
                            {"seed", f.seed},
                            {"stages", stages.timings()},
                            {"seconds", stages.total_seconds()}};
  for (const EyeRun& e : eyes) {
    nlohmann::json compared = nlohmann::json::array();
    for (const sim::ComparedValue& v : e.compared)
      compared.push_back({{"quantity", v.name},
                          {"unit", v.unit},
                          {"nominal", v.nominal},
                          {"truth", v.truth},
                          {"recovered", v.recovered},
                          {"error", v.error()}});
    summary["eyes"][e.side] = {{"nominal", e.nominal},
                               {"truth", e.truth},
                               {"calibrated", e.calibrated},
                               {"lut", (e.dir / "gaze.lut").string()},
                               {"deviations", e.deviations},
                               {"gaze", gaze_line(e.gaze["summary"])},
                               {"gaze_nominal_lut", gaze_line(e.gaze["baseline"]["summary"])},
                               {"true_vs_recovered", compared}};
  }
  core::write_file_atomically((out / "pipeline.json").string(), summary.dump(2) + "\n");
  core::write_file_atomically((out / "report.html").string(), page.html());
}

}  // namespace

PipelineResult run_pipeline(const PipelineOptions& f, const Log& log) {
  const std::vector<std::string>& headsets = f.headsets;
  if (headsets.empty()) throw ParameterError("headsets", "give one headset scene per eye (one or two files)");
  if (headsets.size() > 2)
    throw InputError("pipeline: give one headset scene per eye (one or two files), got " +
                     std::to_string(headsets.size()));
  const sim::HeadsetTolerances tolerances =
      f.tolerances.empty() ? sim::HeadsetTolerances{} : sim::load_headset_tolerances(f.tolerances);
  calib::GazeEvalOptions gaze;
  gaze.targets = f.targets;
  if (const std::string why = gaze.validate(); !why.empty()) throw ParameterError("targets", why);
  // Every input is checked before the long work: each scene loads, the eyes differ, the outputs can be made.
  std::vector<EyeRun> eyes;
  for (const std::string& file : headsets) {
    const sim::Scene scene = sim::load_scene_file(file);
    for (const EyeRun& e : eyes)
      if (e.side == scene.eye.side)
        throw InputError(file + ": /eye/side: " + e.nominal + " is the " + e.side +
                         " eye already (give one headset scene per eye)");
    EyeRun e;
    e.side = scene.eye.side;
    e.nominal = file;
    e.dir = fs::path(f.output) / e.side;
    eyes.push_back(e);
  }
  // An earlier pipeline's output is replaced (its eyes' folders and the truth); any other
  // non-empty folder is refused rather than mixed with.
  const fs::path out = f.output;
  if (fs::exists(out) && !fs::is_empty(out)) {
    if (!fs::exists(out / "pipeline.json"))
      throw InputError(f.output + ": not empty and not an earlier pipeline's output (give a new folder)");
    for (const EyeRun& e : eyes) fs::remove_all(e.dir);
    fs::remove_all(out / "truth");
  }
  fs::create_directories(out);
  Stages stages(6 * static_cast<int>(eyes.size()) + 1, log);
  for (EyeRun& e : eyes) run_eye(e, f, tolerances, stages, log);
  stages.begin("report");
  write_report(eyes, f, stages);
  stages.end();
  PipelineResult result;
  result.seconds = stages.total_seconds();
  StepReport summary;
  summary.lines.emplace_back();
  for (const EyeRun& e : eyes) {
    const nlohmann::json& s = e.gaze["summary"];
    const nlohmann::json& b = e.gaze["baseline"]["summary"];
    result.eyes.push_back({e.side, e.calibrated, (e.dir / "gaze.lut").string(), s["median_deg"].get<double>(),
                           s["p95_deg"].get<double>(), s["max_deg"].get<double>(), b["median_deg"].get<double>(),
                           b["max_deg"].get<double>()});
    const PipelineEye& r = result.eyes.back();
    summary.add("%s eye: gaze error median %.3f, p95 %.3f, max %.3f deg (with the nominal design's LUT: median "
                "%.3f, max %.3f deg); calibrated headset %s, LUT %s",
                r.side.c_str(), r.median_deg, r.p95_deg, r.max_deg, r.nominal_median_deg, r.nominal_max_deg,
                r.calibrated.c_str(), r.lut.c_str());
  }
  summary.add("wrote %s/report.html, true_vs_recovered.csv and pipeline.json in %.0f s", f.output.c_str(),
              result.seconds);
  forward(summary, log);
  return result;
}

}  // namespace hmd::workflow
