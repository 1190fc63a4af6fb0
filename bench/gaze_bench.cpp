// Model-based gaze costs (docs/gaze.md; the aim is ≤ 1 ms a frame after pupil and glint detection,
// one core): the bundled right eye's exact labels (pupil ellipse, 25 glints) at a few gazes, with
// the eye 1.4 mm from where the headset file puts it; each frame alone, and in a recording (the
// centre held at the window's median: a glint fit and a pupil fit a frame).
#include <benchmark/benchmark.h>

#include <vector>

#include "hmd/calib/gaze_lut_build.hpp"
#include "hmd/calib/model_gaze.hpp"
#include "hmd/sim/labels.hpp"
#include "hmd/sim/scene_file.hpp"

namespace {

const hmd::sim::Scene& headset() {
  static const hmd::sim::Scene s =
      hmd::calib::without_eyelids(hmd::sim::load_scene_file(HMDSIM_SOURCE_DIR "/scenes/stengel2015.json"));
  return s;
}

std::vector<hmd::calib::GazeObservation> observations() {
  std::vector<hmd::calib::GazeObservation> out;
  for (const hmd::calib::Rotation r : {hmd::calib::Rotation{0, 0}, {12, -8}, {-15, 10}, {5, 15}}) {
    hmd::sim::Scene truth = hmd::calib::posed(headset(), r);
    truth.eye.center_in_hmd += Eigen::Vector3d(0.5, -0.8, 1.0);
    const hmd::sim::Labels labels = hmd::sim::compute_labels(truth);
    hmd::calib::GazeObservation o{labels.pupil_ellipse.value(), {}};
    for (const hmd::sim::GlintLabel& g : labels.glints)
      if (g.position_px && !g.occluded) o.glints_px.push_back(*g.position_px);
    out.push_back(o);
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

}  // namespace

BENCHMARK(BM_ModelGaze)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
