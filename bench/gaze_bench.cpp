// Model-based gaze costs (docs/gaze.md; the aim is ≤ 1 ms a frame after pupil and glint detection,
// one core): the bundled right eye's exact labels (pupil ellipse, 25 glints) at a few gazes, with
// the eye 1.4 mm from where the headset file puts it; each frame alone, and in a recording (the
// centre held at the window's median: a glint fit and a pupil fit a frame).
#include <benchmark/benchmark.h>

#include <vector>

#include "hmd/calib/gaze_eval.hpp"
#include "hmd/calib/gaze_lut_build.hpp"
#include "hmd/calib/model_gaze.hpp"
#include "hmd/calib/pupil_eye_model.hpp"
#include "hmd/calib/user_calibration.hpp"
#include "hmd/sim/labels.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/sim/user_eye.hpp"

namespace {

const hmd::sim::Scene& headset() {
  static const hmd::sim::Scene s =
      hmd::calib::without_eyelids(hmd::sim::load_scene_file(HMDSIM_SOURCE_DIR "/scenes/stengel2015.json"));
  return s;
}

hmd::calib::GazeObservation observation_of(const hmd::sim::Scene& truth) {
  const hmd::sim::Labels labels = hmd::sim::compute_labels(truth);
  hmd::calib::GazeObservation o{labels.pupil_ellipse.value(), {}};
  for (const hmd::sim::GlintLabel& g : labels.glints)
    if (g.position_px && !g.occluded) o.glints_px.push_back(*g.position_px);
  return o;
}

std::vector<hmd::calib::GazeObservation> observations() {
  std::vector<hmd::calib::GazeObservation> out;
  for (const hmd::calib::Rotation r : {hmd::calib::Rotation{0, 0}, {12, -8}, {-15, 10}, {5, 15}}) {
    hmd::sim::Scene truth = hmd::calib::posed(headset(), r);
    truth.eye.center_in_hmd += Eigen::Vector3d(0.5, -0.8, 1.0);
    out.push_back(observation_of(truth));
  }
  return out;
}

void BM_ModelGaze(benchmark::State& state) {
  const hmd::calib::ModelGazeSolver solver(headset());
  const std::vector<hmd::calib::GazeObservation> frames = observations();
  const bool recording = state.range(0) != 0;
  hmd::calib::ModelGazeSequence sequence(solver);
  std::size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(recording ? sequence.track(frames[k]) : solver.solve(frames[k]));
    k = (k + 1) % frames.size();
  }
  state.SetLabel(recording ? "a recording's frame (25 glints)" : "a frame alone (25 glints)");
}

/// The pupil-only eye model (calib/pupil_eye_model.hpp): a frame of a recording whose centre is
/// refitted from the last `window` frames' pupils every 5th frame (glints ignored; the cost is the
/// mean over frames), twelve gazes over ±20° in turn, the window full.
void BM_PupilEyeModel(benchmark::State& state) {
  const hmd::calib::ModelGazeSolver solver(headset());
  std::vector<hmd::calib::GazeObservation> frames;
  for (const hmd::calib::Rotation r : {hmd::calib::Rotation{0, 0}, {15, 5}, {-12, -8}, {8, -15}, {-18, 10}, {5, 18},
                                       {20, -5}, {-6, 14}, {12, 12}, {-15, -15}, {2, -20}, {-20, 2}}) {
    hmd::sim::Scene truth = hmd::calib::posed(headset(), r);
    truth.eye.center_in_hmd += Eigen::Vector3d(0.5, -0.8, 1.0);
    frames.push_back(observation_of(truth));
  }
  hmd::calib::PupilEyeModelOptions options;
  options.window = static_cast<int>(state.range(0));
  hmd::calib::PupilEyeModel model(solver, options);
  std::size_t k = 0;
  for (int i = 0; i < options.window; ++i, k = (k + 1) % frames.size()) model.track(frames[k]);
  for (auto _ : state) {
    benchmark::DoNotOptimize(model.track(frames[k]));
    k = (k + 1) % frames.size();
  }
  state.SetLabel("a recording's frame, the centre refitted over the window's pupils");
}

/// The user calibration's fit (the aim: ≤ 60 s for `calibrate gaze`): 9 fixations of a user with
/// another kappa, cornea and apex distance, seated 1.2 mm away, from exact labels.
void BM_UserCalibration(benchmark::State& state) {
  hmd::sim::UserEye user = hmd::sim::user_of(headset().eye);
  user.kappa_horizontal_deg = 3.0;
  user.cornea_radius_mm = 7.5;
  user.apex_distance_mm = 14.0;
  user.eye_center_in_hmd += Eigen::Vector3d(0.7, -0.4, 0.9);
  const hmd::sim::Scene truth = hmd::sim::with_user(headset(), user);
  std::vector<hmd::calib::Fixation> fixations;
  for (const Eigen::Vector2d& t : hmd::calib::fixation_targets(headset(), 9)) {
    const hmd::sim::Scene posed = hmd::calib::posed(truth, hmd::calib::rotation_for_target(truth, t, {}).value());
    fixations.push_back({observation_of(posed), t});
  }
  for (auto _ : state) benchmark::DoNotOptimize(hmd::calib::calibrate_user(headset(), fixations));
  state.SetLabel("9 fixations (25 glints each)");
}

}  // namespace

BENCHMARK(BM_ModelGaze)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PupilEyeModel)->Arg(15)->Arg(30)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_UserCalibration)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
