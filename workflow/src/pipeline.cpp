#include "hmd/workflow/pipeline.hpp"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "hmd/calib/gaze_eval.hpp"
#include "hmd/core/error.hpp"
#include "hmd/core/hash.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/core/output.hpp"
#include "hmd/gaze_lut/display_correction.hpp"
#include "hmd/gaze_lut/gaze_lut.hpp"
#include "hmd/sim/built_headset.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/workflow/calibrate_all.hpp"
#include "hmd/workflow/capture.hpp"
#include "hmd/workflow/distortion_jobs.hpp"
#include "hmd/workflow/headset_step.hpp"
#include "hmd/workflow/lut_jobs.hpp"
#include "hmd/workflow/render_step.hpp"
#include "hmd/workflow/user_step.hpp"
#include "pipeline_report.hpp"

namespace hmd::workflow {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
/// The calibrated display correction's meshes over eye rotations (5 × 5 over ±30°).
constexpr int kPipelineGazeMeshes = 25;

/// The slip of the robustness evaluation (docs/gaze.md): the headset moved 1.4 mm and turned 1°
/// on the head after calibration, the largest of normal use (issue 17: up to 1.5 mm and 1°).
calib::HeadsetSlip pipeline_slip() {
  calib::HeadsetSlip slip;
  slip.translation_mm = {0.5, -0.8, 1.0};
  slip.yaw_deg = 1.0;
  return slip;
}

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
  /// A stage an earlier, interrupted run finished: counted and logged, its duration kept.
  void skip(const std::string& name, double seconds) {
    end();
    char line[512];
    std::snprintf(line, sizeof line, "=== [%d/%d] %s: finished by the interrupted run, kept (--resume)", ++done_,
                  total_, name.c_str());
    if (log_) {
      log_("");
      log_(line);
    }
    timings_.push_back({{"stage", name}, {"seconds", seconds}, {"resumed", true}});
  }
  double seconds() const { return seconds_since(began_); }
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

constexpr const char* kJournalFormat = "hmdsim.pipeline-stages/1";

/// OUT/pipeline-stages.json: the inputs of the run and the stages it finished, rewritten
/// (atomically) as each one ends, so that `pipeline --resume` after a crash or a kill -9 goes on
/// from the first stage that did not finish.
class Journal {
 public:
  Journal(const fs::path& out, nlohmann::json inputs)
      : file_((out / "pipeline-stages.json").string()), inputs_(std::move(inputs)) {}
  static bool exists_in(const fs::path& out) { return fs::exists(out / "pipeline-stages.json"); }
  /// Reads the finished stages; an output made from other inputs is refused by the input that differs.
  void resume() {
    const core::JsonDocument doc = core::JsonDocument::from_file(file_);
    core::ObjectReader r(doc, "");
    if (r.string("format") != kJournalFormat) r.fail("format", std::string("expected \"") + kJournalFormat + "\"");
    const nlohmann::json& inputs = r.value("inputs");
    for (const auto& [key, value] : inputs_.items())
      if (!inputs.contains(key) || inputs[key] != value)
        r.fail("inputs", "this output was made with another " + key + " (" +
                             (inputs.contains(key) ? inputs[key].dump() : std::string("none")) + ", now " +
                             value.dump() + "); run without --resume to replace it");
    const nlohmann::json& stages = r.value("finished");
    if (!stages.is_object()) r.fail("finished", "expected an object of stage: seconds");
    for (const auto& [stage, seconds] : stages.items()) {
      if (!seconds.is_number()) r.fail("finished", "the seconds of " + core::quoted(stage) + " are not a number");
      finished_[stage] = seconds;
    }
  }
  std::optional<double> finished(const std::string& stage) const {
    if (!finished_.contains(stage)) return std::nullopt;
    return finished_.at(stage).get<double>();
  }
  void finish(const std::string& stage, double seconds) {
    finished_[stage] = seconds;
    core::write_file_atomically(
        file_, nlohmann::json({{"format", kJournalFormat}, {"inputs", inputs_}, {"finished", finished_}}).dump(2) + "\n");
  }

 private:
  std::string file_;
  nlohmann::json inputs_, finished_ = nlohmann::json::object();
};

/// Runs `work` as stage `key` unless the journal has it finished; then `restore` brings back what
/// the stage leaves in memory from its files.
template <class Work, class Restore>
void stage(Stages& stages, Journal& journal, const std::string& key, const std::string& title, Work&& work,
           Restore&& restore) {
  if (const std::optional<double> seconds = journal.finished(key)) {
    stages.skip(title, *seconds);
    restore();
    return;
  }
  stages.begin(title);
  work();
  journal.finish(key, stages.seconds());
}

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

/// The sample renders' labels.png files in `dir` and their captions.
std::vector<std::pair<std::string, std::string>> sample_images(const fs::path& dir) {
  std::vector<std::pair<std::string, std::string>> images;
  for (const SampleGaze& g : kSamples)
    images.emplace_back((dir / g.name / "labels.png").string(),
                        std::string(g.name) + ": yaw " + fixed(g.yaw_deg, 0) + "°, pitch " + fixed(g.pitch_deg, 0) +
                            "°, lids " + fixed(g.openness, 1) + " open");
  return images;
}

/// Renders the built headset's eye at each sample gaze into `dir`/<name>/ (hmdsim render's files
/// without the EXR) with labels.png: the frame with its exact labels drawn.
void render_samples(const std::string& truth, const fs::path& dir, std::uint64_t seed, const Log& log) {
  for (const SampleGaze& g : kSamples) {
    const sim::Scene scene =
        sim::load_scene_file(truth, {"eye.yaw_deg=" + core::format_number(g.yaw_deg),
                                     "eye.pitch_deg=" + core::format_number(g.pitch_deg),
                                     "eye.eyelid_openness=" + core::format_number(g.openness)});
    RenderStepOptions render;
    render.job.output_dir = (dir / g.name).string();
    render.job.options.seed = seed;
    render.job.write_exr = false;
    render_step(scene, render);
    StepReport line;
    line.add("rendered %s: yaw %+.0f, pitch %+.0f deg, lids %.1f open", render.job.output_dir.c_str(), g.yaw_deg, g.pitch_deg,
             g.openness);
    forward(line, log);
  }
}

void run_eye(EyeRun& eye, const PipelineOptions& f, const sim::HeadsetTolerances& tolerances, Stages& stages,
             Journal& journal, const Log& log) {
  const fs::path truth_dir = fs::path(f.output) / "truth" / eye.side;
  const std::string who = eye.side + " eye: ", key = eye.side + "/";
  eye.truth = (truth_dir / "headset.json").string();
  const std::string deviations_file = (truth_dir / "deviations.json").string();
  stage(
      stages, journal, key + "built",
      who + "the built headset (manufacturing and fitting deviations, seed " + std::to_string(f.seed) + ")",
      [&] {
        const sim::BuiltHeadset built = sim::HeadsetBuilder(eye.nominal, tolerances).build(f.seed);
        fs::create_directories(truth_dir);
        sim::write_scene_file(built.scene, eye.nominal, eye.truth);
        core::write_file_atomically(deviations_file,
                                    nlohmann::json({{"format", "hmdsim.built-headset/1"},
                                                    {"nominal", core::path_from_file(eye.nominal, deviations_file)},
                                                    {"seed", f.seed},
                                                    {"tolerances", sim::to_json(tolerances)},
                                                    {"deviations", built.deviations}})
                                            .dump(2) +
                                        "\n");
        if (log) log("wrote " + eye.truth + " (the truth, kept aside) and its deviations.json");
      },
      [] {});
  eye.deviations = core::JsonDocument::from_file(deviations_file).root().at("deviations");

  // A stage that writes a folder starts from an empty one: a killed run may have left part of it.
  stage(
      stages, journal, key + "samples", who + "sample renders with their labels",
      [&] {
        fs::remove_all(eye.dir / "samples");
        render_samples(eye.truth, eye.dir / "samples", f.seed, log);
      },
      [] {});
  eye.samples = sample_images(eye.dir / "samples");

  stage(
      stages, journal, key + "captures", who + "capture all (the calibration captures of the built headset)",
      [&] {
        fs::remove_all(eye.dir / "captures");
        CaptureAllOptions captures;
        captures.scene = {eye.truth, {}, (eye.dir / "captures").string(), f.seed};
        captures.quiet = f.quiet;
        capture_all(captures, log);
      },
      [] {});

  eye.calibrated = (eye.dir / "calibrated.json").string();
  stage(
      stages, journal, key + "calibrate", who + "calibrate all (from the captures and the nominal design)",
      [&] {
        CalibrateAllOptions calibrate;
        calibrate.captures = (eye.dir / "captures").string();
        calibrate.nominal = eye.nominal;
        calibrate.output = eye.calibrated;
        calibrate.quiet = f.quiet;
        calibrate.truth = eye.truth;  // scores the lens profile in its report; no step reads it
        calibrate_all(calibrate, log);
      },
      [] {});

  LutBuildJob lut;
  lut.headset = eye.calibrated;
  lut.output = (eye.dir / "gaze.lut").string();
  lut.eye = eye.side;
  LutBuildJob nominal_lut = lut;
  nominal_lut.headset = eye.nominal;
  nominal_lut.output = (eye.dir / "gaze_nominal.lut").string();
  stage(
      stages, journal, key + "luts", who + "gaze LUTs (calibrated and, for comparison, nominal)",
      [&] {
        forward(build_gaze_lut_job(lut), log);
        forward(build_gaze_lut_job(nominal_lut), log);
        LutInspectJob inspect;
        inspect.lut = lut.output;
        inspect.output = (eye.dir / "lut.png").string();
        inspect.headset = eye.calibrated;
        inspect.check = 400;
        forward(inspect_gaze_lut_job(inspect), log);
      },
      [] {});

  // The built headset's frames through the calibrated LUT and the model-based gaze: as it was
  // calibrated (with the nominal design's LUT on the same frames), and after it slipped on the head.
  GazeEvalJob gaze;
  gaze.headset = eye.truth;
  gaze.lut = lut.output;
  gaze.lut_headset = eye.calibrated;
  gaze.options.targets = f.targets;
  gaze.options.seed = f.seed;
  gaze.model_gaze = true;
  gaze.quiet = f.quiet;
  GazeEvalJob slipped = gaze;
  slipped.output = (eye.dir / "gaze_eval_slip").string();
  slipped.options.slip = pipeline_slip();
  gaze.output = (eye.dir / "gaze_eval").string();
  gaze.baseline_lut = nominal_lut.output;
  gaze.baseline_headset = eye.nominal;
  const auto evaluate = [&](const GazeEvalJob& job) {
    fs::remove_all(job.output);
    forward(evaluate_gaze_job(job), log);
  };
  stage(
      stages, journal, key + "eval", who + "eval gaze (the built headset's frames through the calibrated LUT)",
      [&] { evaluate(gaze); }, [] {});
  eye.gaze = core::JsonDocument::from_file((fs::path(gaze.output) / "gaze_eval.json").string()).root();
  stage(
      stages, journal, key + "slip", who + "eval gaze after a slip (the calibrated LUT and the model-based gaze)",
      [&] { evaluate(slipped); }, [] {});
  eye.gaze_slip = core::JsonDocument::from_file((fs::path(slipped.output) / "gaze_eval.json").string()).root();

  // A user drawn from the population (docs/calibration.md, "Users"; the seed's) fixates 9
  // targets; the user calibration through the calibrated headset gives the user's headset file
  // and LUT. Then the same targets after the slip: the user's LUT, the calibrated headset's (the
  // model eye's) on the same frames, and the model-based gaze with the user.
  const std::string user_file = (eye.dir / "user.json").string(),
                    user_headset = (eye.dir / "calibrated_user.json").string();
  LutBuildJob user_lut = lut;
  user_lut.headset = user_headset;
  user_lut.output = (eye.dir / "gaze_user.lut").string();
  GazeEvalJob user_eval = slipped;
  user_eval.output = (eye.dir / "gaze_eval_user").string();
  user_eval.draw_user = f.seed;
  user_eval.lut = user_lut.output;
  user_eval.lut_headset = user_headset;
  user_eval.baseline_lut = lut.output;
  user_eval.baseline_headset = eye.calibrated;
  stage(
      stages, journal, key + "user",
      who + "a drawn user: capture gaze, calibrate gaze, the user's LUT, eval gaze after the slip",
      [&] {
        GazeCaptureOptions capture;
        capture.headset = eye.truth;
        capture.output = (eye.dir / "gaze_capture").string();
        capture.draw_user = f.seed;
        capture.seed = f.seed;
        capture.quiet = f.quiet;
        fs::remove_all(capture.output);
        forward(capture_gaze_step(capture), log);
        GazeCalibrationOptions fit;
        fit.capture = capture.output;
        fit.headset = eye.calibrated;
        fit.output = user_file;
        // The tracker the gaze runs with (eval gaze's): its pupil edge is the user calibration's too.
        fit.method = tracking::to_string(calib::gaze_chain_tracker().method);
        forward(calibrate_gaze_step(fit), log);
        HeadsetStepOptions with_user;
        with_user.nominal = eye.calibrated;
        with_user.user = user_file;
        with_user.output = user_headset;
        forward(calibrate_headset_step(with_user), log);
        forward(build_gaze_lut_job(user_lut), log);
        evaluate(user_eval);
      },
      [] {});
  eye.user = core::JsonDocument::from_file(user_file).root();
  eye.gaze_user = core::JsonDocument::from_file((fs::path(user_eval.output) / "gaze_eval.json").string()).root();

  // The display correction of the calibrated headset beside its LUT (<eye>/distortion.json and the
  // UV maps), the nominal design's for comparison, both scored on the built headset's exact trace.
  const std::string correction = distortion_file(f.output, eye.side),
                    nominal_correction = (eye.dir / "distortion_nominal.json").string();
  DistortionEvalJob scored;
  scored.correction = correction;
  scored.headset = eye.truth;
  scored.output = (eye.dir / "distortion_eval").string();
  DistortionEvalJob scored_nominal = scored;
  scored_nominal.correction = nominal_correction;
  scored_nominal.output = (eye.dir / "distortion_eval_nominal").string();
  stage(
      stages, journal, key + "distortion",
      who + "display correction (calibrated and, for comparison, nominal; scored on the built headset)",
      [&] {
        DistortionJob build;
        build.headsets = {eye.calibrated};
        build.output = f.output;
        build.options.gaze_samples = kPipelineGazeMeshes;
        forward(build_distortion_job(build), log);
        const gaze_lut::DisplayCorrection nominal = calib::build_display_correction(
            sim::load_scene_file(eye.nominal), gaze_lut::headset_file_hash(eye.nominal), {});
        core::write_file_atomically(nominal_correction, gaze_lut::encode_display_correction(nominal));
        if (log) log("wrote " + nominal_correction + " (the nominal design's correction)");
        forward(evaluate_distortion_job(scored), log);
        forward(evaluate_distortion_job(scored_nominal), log);
      },
      [] {});
  eye.distortion = core::JsonDocument::from_file(scored.output + "/distortion_eval.json").root();
  eye.distortion_nominal = core::JsonDocument::from_file(scored_nominal.output + "/distortion_eval.json").root();
  for (nlohmann::json* d : {&eye.distortion, &eye.distortion_nominal}) {  // paths relative to the eval file
    d->erase("correction");
    d->erase("headset");
  }

  const sim::Scene truth = sim::load_scene_file(eye.truth);
  eye.compared = sim::compare_headsets(sim::load_scene_file(eye.nominal), truth,
                                       sim::load_scene_file(eye.calibrated), {truth.wavelength_nm, 560.0});
}

/// What makes one run's stages another's: the nominal scenes (paths and bytes), the tolerances, the
/// seed and the targets.
nlohmann::json run_inputs(const PipelineOptions& f) {
  nlohmann::json headsets = nlohmann::json::array();
  const auto file_hash = [](const std::string& file) {
    char hex[24];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(core::fnv1a(core::read_file(file))));
    return std::string(hex);
  };
  for (const std::string& h : f.headsets)
    headsets.push_back({{"file", fs::absolute(h).lexically_normal().string()}, {"fnv1a", file_hash(h)}});
  return {{"headsets", headsets},
          {"tolerances", f.tolerances.empty() ? std::string("the defaults") : file_hash(f.tolerances)},
          {"seed", f.seed},
          {"targets", f.targets}};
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
  // An earlier pipeline's output (finished or interrupted) is replaced, its eyes' folders and the
  // truth, or with --resume continued; any other non-empty folder is refused rather than mixed with.
  const fs::path out = f.output;
  Journal journal(out, run_inputs(f));
  const bool earlier = fs::exists(out / "pipeline.json") || Journal::exists_in(out);
  if (fs::exists(out) && !fs::is_empty(out) && !earlier)
    throw InputError(f.output + ": not empty and not an earlier pipeline's output (give a new folder)");
  if (f.resume && fs::exists(out) && !fs::is_empty(out)) {
    if (!Journal::exists_in(out))
      throw InputError(f.output + ": no pipeline-stages.json, nothing to resume (a pipeline from before --resume "
                                  "existed); run without --resume to replace it");
    journal.resume();
  } else if (earlier) {
    for (const EyeRun& e : eyes) fs::remove_all(e.dir);
    fs::remove_all(out / "truth");
    fs::remove(out / "pipeline-stages.json");
  }
  fs::create_directories(out);
  Stages stages(9 * static_cast<int>(eyes.size()) + 1, log);
  for (EyeRun& e : eyes) run_eye(e, f, tolerances, stages, journal, log);
  stages.begin("report");
  const nlohmann::json document = write_pipeline_report(eyes, f, stages.timings(), stages.total_seconds());
  stages.end();
  PipelineResult result;
  result.document = document;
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
