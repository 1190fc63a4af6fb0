#include "hmd/workflow/calibrate_all.hpp"

#include <algorithm>
#include <filesystem>

#include "hmd/core/error.hpp"
#include "hmd/core/output.hpp"
#include "hmd/core/progress.hpp"
#include "hmd/gaze_lut/gaze_lut.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/workflow/camera_step.hpp"
#include "hmd/workflow/eye_step.hpp"
#include "hmd/workflow/headset_step.hpp"
#include "hmd/workflow/lens_holder_step.hpp"
#include "hmd/workflow/lens_ior_step.hpp"
#include "hmd/workflow/lens_profile_step.hpp"
#include "hmd/workflow/pose_steps.hpp"

namespace hmd::workflow {
namespace {

namespace fs = std::filesystem;

struct Run {
  const CalibrateAllOptions& options;
  const Log& log;
  fs::path in, out;
  HeadsetStepOptions headset;
  nlohmann::json report = nlohmann::json::object();  ///< each step's document, as it finishes
  core::Progress progress{"calibrate all", "stages", options.quiet};
  int stages_begun = 0, stages_planned = 0;

  /// `r`'s lines to the log and its document into the report under `key` (an array for "ior").
  void done(const std::string& key, const StepReport& r) {
    forward(r, log);
    if (key == "ior")
      report[key].push_back(r.document);
    else
      report[key] = r.document;
  }

  std::string at(const std::string& name) const { return (out / name).string(); }
  bool has(const std::string& set) const { return fs::exists(in / set / "capture.json"); }
  void stage(const std::string& name) {
    if (stages_begun > 0) progress.update(stages_begun, stages_planned);
    ++stages_begun;
    if (log) log("== " + name);
  }

  std::vector<fs::path> ior_sets() const {
    std::vector<fs::path> sets;
    for (const fs::directory_entry& e : fs::directory_iterator(in))
      if (e.is_directory() && e.path().filename().string().rfind("ior-", 0) == 0 && fs::exists(e.path() / "capture.json"))
        sets.push_back(e.path());
    std::sort(sets.begin(), sets.end());
    return sets;
  }

  /// The stages the sets present will run, for the progress line's count.
  int planned() const {
    const bool scan = fs::exists(in / "lens-scan.ply") || fs::exists(in / "lens-scan.xyz");
    return 2 + has("camera-pose") + (has("camera-pose") && has("mirror")) + scan + static_cast<int>(ior_sets().size()) +
           has("lens-holder") + 3 * has("eye");
  }

  void poses() {
    if (!has("camera-pose")) return;
    stage("2 camera pose");
    done("camera_pose", calibrate_camera_pose_step({(in / "camera-pose").string(), headset.camera, "",
                                                    headset.camera_pose = at("pose.json"), at("pose_overlay")}));
    if (!has("mirror")) return;
    stage("2 mirror");
    done("mirror", calibrate_mirror_step({(in / "mirror").string(), headset.camera, headset.camera_pose,
                                          headset.mirror = at("mirror.json"), at("mirror_overlay")}));
  }

  /// Step 3; the lens system file it writes (empty without a scan).
  std::string lens_profile() {
    for (const char* cloud : {"lens-scan.ply", "lens-scan.xyz"}) {
      if (!fs::exists(in / cloud)) continue;
      stage("3 lens profile");
      LensProfileStepOptions profile;
      profile.cloud = (in / cloud).string();
      profile.output = at("lens.json");
      profile.report = headset.lens_profile = at("lens_report.json");
      profile.truth = options.truth;
      done("lens_profile", calibrate_lens_profile_step(profile));
      return profile.output;
    }
    return {};
  }

  void lens_ior(const std::string& lens) {
    const std::vector<fs::path> sets = ior_sets();
    if (!sets.empty() && lens.empty())
      throw InputError(options.captures + ": the IOR sets need the lens scan (lens-scan.ply) for the lens geometry");
    for (const fs::path& set : sets) {
      stage("4 lens IOR (" + set.filename().string() + ")");
      LensIorStepOptions ior;
      ior.capture = set.string();
      ior.camera = headset.camera;
      ior.lens = lens;
      ior.output = at(set.filename().string() + ".json");
      ior.overlay = at(set.filename().string() + "_overlay");
      done("ior", calibrate_lens_ior_step(ior));
      headset.ior.push_back(ior.output);
    }
  }

  void lens_holder() {
    if (!has("lens-holder")) return;
    if (headset.mirror.empty())
      throw InputError(options.captures + ": the lens-holder set needs the camera-pose and mirror sets (camera-pose/, mirror/)");
    stage("5 lens holder");
    LensHolderStepOptions holder;
    holder.capture = (in / "lens-holder").string();
    holder.nominal = options.nominal;
    holder.camera = headset.camera;
    holder.camera_pose = headset.camera_pose;
    holder.mirror = headset.mirror;
    holder.output = headset.lens_holder = at("lens_holder.json");
    holder.overlay = at("lens_holder_overlay");
    done("lens_holder", calibrate_lens_holder_step(holder));
  }

  /// Step 6 needs the calibrated optics: the headset of steps 1–5 first (optics.json), its glint
  /// LUT, then the eye; the calibrated headset then has all six.
  void eye() {
    if (!has("eye")) return;
    stage("calibrated optics (steps 1-5)");
    HeadsetStepOptions optics = headset;
    optics.output = at("optics.json");
    forward(calibrate_headset_step(optics), log);
    stage("6 glint LUT");
    const sim::Scene calibrated = sim::load_scene_file(optics.output);
    calib::GlintLutOptions grid;
    grid.render_spp = options.glint_render_spp;
    core::Progress lut_progress("calibrate all: glint LUT", "eye positions", options.quiet);
    const calib::GlintLut lut = calib::build_glint_lut(calibrated, gaze_lut::headset_file_hash(optics.output), grid,
                                                       [&](int done, int total) { lut_progress.update(done, total); });
    core::write_file_atomically(at("glint_lut.json"), calib::encode_glint_lut(lut));
    if (log) log("wrote " + at("glint_lut.json") + ": " + std::to_string(lut.nodes.size()) + " eye positions");
    stage("6 eye");
    EyeStepOptions eye;
    eye.capture = (in / "eye").string();
    eye.headset = optics.output;
    eye.glint_lut = at("glint_lut.json");
    eye.output = headset.eye = at("eye.json");
    eye.overlay = at("eye_overlay");
    done("eye", calibrate_eye_step(eye));
  }
};

}  // namespace

CalibrationReport calibrate_all(const CalibrateAllOptions& options, const Log& log) {
  Run run{options, log, options.captures, fs::path(options.output).parent_path(), {}, nlohmann::json::object()};
  if (!fs::is_directory(run.in)) throw InputError(options.captures + ": not a directory of capture sets");
  if (!run.has("camera"))
    throw InputError(options.captures + ": no camera/capture.json (the camera intrinsics set comes first)");
  if (!run.out.empty()) fs::create_directories(run.out);
  run.headset.nominal = options.nominal;
  run.headset.output = options.output;
  run.stages_planned = run.planned();

  run.stage("1 camera intrinsics");
  CameraStepOptions camera;
  camera.inputs = {(run.in / "camera").string()};
  camera.output = run.headset.camera = run.at("camera.json");
  camera.overlay = run.at("camera_overlay");
  run.done("camera", calibrate_camera_step(camera));
  run.poses();
  run.lens_ior(run.lens_profile());
  run.lens_holder();
  run.eye();
  run.stage("calibrated headset");
  forward(calibrate_headset_step(run.headset), log);
  run.progress.update(run.stages_planned, run.stages_planned);

  CalibrationReport report;
  const HeadsetStepOptions& h = run.headset;
  report.files = {h.camera, h.camera_pose, h.mirror, h.lens_profile, h.lens_holder, h.eye, h.ior};
  report.document = run.report;
  report.document["format"] = "hmdsim.calibration-report/1";
  report.report_file = run.at("report.json");
  report.document["captures"] = core::path_from_file(options.captures, report.report_file);
  report.document["calibrated_headset"] = core::path_from_file(options.output, report.report_file);
  core::write_file_atomically(report.report_file, report.document.dump(2) + "\n");
  if (log) log("wrote " + report.report_file);
  return report;
}

}  // namespace hmd::workflow
