#include "hmd/workflow/capture.hpp"

#include <filesystem>

#include "hmd/core/json_reader.hpp"
#include "hmd/core/progress.hpp"
#include "hmd/sim/capture_set.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/workflow/eye_step.hpp"

namespace hmd::workflow {
namespace {

namespace fs = std::filesystem;

sim::Scene load(const CaptureScene& s) { return sim::load_scene_file(s.headset, s.overrides); }

CaptureScene at(const CaptureScene& s, const fs::path& output) {
  CaptureScene c = s;
  c.output = output.string();
  return c;
}

void stage(const Log& log, const std::string& name) {
  if (log) log("== " + name);
}

/// A capture set's summary document: its step, manifest and images.
nlohmann::json set_document(const sim::CaptureManifest& m) {
  return {{"format", "hmdsim.capture-summary/1"}, {"step", m.step}, {"manifest", m.file}, {"images", m.images.size()}};
}

}  // namespace

StepReport capture_camera_step(const CaptureScene& s, const sim::PlanarTarget& target, int views, bool quiet) {
  const sim::Scene scene = load(s);
  core::Progress progress("capture camera", "views", quiet);
  const sim::CaptureManifest m = sim::write_camera_captures(
      scene, target, views, s.seed, s.output, [&](int done, int total) { progress.update(done, total); });
  StepReport r;
  r.document = set_document(m);
  r.document["target"] = target.describe();
  r.add("wrote %zu views of a %s (%.3g mm pitch) and %s", m.images.size(), target.describe().c_str(), target.pitch,
        m.file.c_str());
  return r;
}

StepReport capture_placed_step(const CaptureScene& s, const sim::PlanarTarget& target, const std::string& step,
                               int frames) {
  const sim::Scene scene = load(s);
  const sim::CaptureManifest m = sim::write_placed_target_captures(scene, target, step, frames, s.seed, s.output);
  StepReport r;
  r.document = set_document(m);
  r.document["target"] = m.target.describe();
  r.add("wrote %zu frames of a %s (%.3g mm pitch) on the %s and %s", m.images.size(), m.target.describe().c_str(),
        m.target.pitch, step == "mirror" ? "mirror" : "display", m.file.c_str());
  return r;
}

StepReport capture_lens_scan_step(const CaptureScene& s, const sim::LensScanOptions& options) {
  const sim::Scene scene = load(s);
  const std::vector<optics::Vec3> points = sim::scan_lens(scene.lens, options);
  sim::write_point_cloud(s.output, points);
  StepReport r;
  r.document = {{"format", "hmdsim.capture-summary/1"}, {"step", "lens-scan"}, {"cloud", s.output},
                {"points", points.size()}, {"noise_um", options.noise_um}, {"holes", options.holes}};
  r.add("wrote %s: %zu points on both lens surfaces (HMD frame, mm), noise %.3g um, %d holes", s.output.c_str(),
        points.size(), options.noise_um, options.holes);
  return r;
}

StepReport capture_ior_step(const CaptureScene& s, double wavelength_nm, const std::vector<double>& distances_mm,
                            double camera_distance_mm) {
  const sim::Scene scene = load(s);
  const sim::CaptureManifest m =
      sim::write_ior_captures(scene, wavelength_nm, distances_mm, camera_distance_mm, s.seed, s.output);
  StepReport r;
  r.document = set_document(m);
  r.document["wavelength_nm"] = wavelength_nm;
  r.add("wrote %zu views of the 50 mm ring pattern through the lens at %.4g nm and %s", m.images.size(),
        wavelength_nm, m.file.c_str());
  return r;
}

StepReport capture_lens_holder_step(const CaptureScene& s, int frames, int spp, bool quiet) {
  const sim::Scene scene = load(s);
  core::Progress progress("capture lens-holder", "rows", quiet);
  const sim::CaptureManifest m = sim::write_lens_holder_captures(
      scene, frames, spp, s.seed, s.output, [&](int done, int total) { progress.update(done, total); });
  StepReport r;
  r.document = set_document(m);
  r.add("wrote %zu frames of the lens holder's reflective ring (ring lights only) and %s", m.images.size(),
        m.file.c_str());
  return r;
}

StepReport capture_all(const CaptureAllOptions& o, const Log& log) {
  const CaptureScene& s = o.scene;
  const fs::path dir = s.output;
  const sim::Scene scene = load(s);  // checks the scene once, first
  constexpr int kSets = 8;  // camera, camera pose, mirror, lens scan, two IORs, lens holder, eye
  core::Progress progress("capture all", "sets", o.quiet);
  int sets = 0;
  StepReport all;
  all.document = {{"format", "hmdsim.capture-summary/1"}, {"step", "all"}, {"output", s.output}, {"sets", nlohmann::json::array()}};
  const auto set_done = [&](const StepReport& r) {
    forward(r, log);
    all.document["sets"].push_back(r.document);
    progress.update(++sets, kSets);
  };
  sim::PlanarTarget camera_target;   // the camera step's default: an 11×8 circle grid at 3.5 mm
  camera_target.kind = sim::PlanarTarget::Kind::circles;
  camera_target.columns = 11;
  camera_target.rows = 8;
  camera_target.pitch = 3.5;
  camera_target.circle_radius = 1.0;
  stage(log, "camera intrinsics");
  set_done(capture_camera_step(at(s, dir / "camera"), camera_target, 30, true));
  sim::PlanarTarget placed = camera_target;  // pitch 0: fitted to the view, radius 0.28 pitch
  placed.pitch = 0.0;
  placed.circle_radius = 0.0;
  for (const std::string step : {"camera-pose", "mirror"}) {
    stage(log, step);
    set_done(capture_placed_step(at(s, dir / step), placed, step, 3));
  }
  stage(log, "lens scan");
  sim::LensScanOptions scan;
  scan.seed = s.seed;
  set_done(capture_lens_scan_step(at(s, dir / "lens-scan.ply"), scan));
  for (const double wl : {scene.wavelength_nm, o.visible_nm}) {
    stage(log, "lens IOR at " + core::format_number(wl) + " nm");
    set_done(capture_ior_step(at(s, dir / ("ior-" + core::format_number(wl))), wl, {20.0, 35.0, 50.0}, 60.0));
  }
  stage(log, "lens holder");
  set_done(capture_lens_holder_step(at(s, dir / "lens-holder"), 1, 16, true));
  stage(log, "eye registration");
  EyeCaptureOptions eye;
  eye.headset = s.headset;
  eye.output = (dir / "eye").string();
  eye.overrides = s.overrides;
  eye.seed = s.seed;
  eye.quiet = true;  // this job's own progress line counts the sets
  const EyeCaptureReport registered = capture_eye_step(eye);
  set_done(registered);
  require_converged(registered);
  all.add("wrote %d capture sets into %s", sets, s.output.c_str());
  return all;
}

}  // namespace hmd::workflow
