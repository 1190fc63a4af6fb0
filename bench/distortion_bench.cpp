// Display-correction costs (docs/distortion.md). Build (the aim is ≤ 10 s an eye): the bundled right
// eye's 65 × 65 mesh in three colours with 25 gaze meshes, on every core. Query (what a runtime pays
// a vertex or pixel): the static mesh, and the gaze meshes blended for a gaze between nodes.
#include <benchmark/benchmark.h>

#include <vector>

#include "hmd/calib/display_distortion.hpp"
#include "hmd/core/random.hpp"
#include "hmd/sim/scene_file.hpp"

namespace {

hmd::calib::DistortionOptions with_gaze() {
  hmd::calib::DistortionOptions o;
  o.gaze_samples = 25;
  return o;
}

const hmd::gaze_lut::DisplayCorrection& correction() {
  static const hmd::gaze_lut::DisplayCorrection c = hmd::calib::build_display_correction(
      hmd::sim::load_scene_file(HMDSIM_SOURCE_DIR "/scenes/stengel2015.json"), 0, with_gaze());
  return c;
}

void BM_DistortionBuild(benchmark::State& state) {
  const hmd::sim::Scene scene = hmd::sim::load_scene_file(HMDSIM_SOURCE_DIR "/scenes/stengel2015.json");
  for (auto _ : state) benchmark::DoNotOptimize(hmd::calib::build_display_correction(scene, 0, with_gaze()));
  state.SetLabel("one eye: 65x65 x 3 colours, 1 + 25 meshes");
}

void BM_DistortionQuery(benchmark::State& state) {
  const hmd::gaze_lut::DisplayCorrectionQuery q(correction());
  const bool gaze = state.range(0) != 0;
  std::vector<Eigen::Vector2d> points;
  hmd::core::Rng rng(3, 0);
  for (int k = 0; k < 4096; ++k) points.emplace_back(rng.uniform(), rng.uniform());
  size_t k = 0;
  for (auto _ : state) {
    if (gaze)
      benchmark::DoNotOptimize(q.uv(points[k], 7.3, -11.9));
    else
      benchmark::DoNotOptimize(q.uv(points[k]));
    k = (k + 1) % points.size();
  }
  state.SetLabel(gaze ? "gaze meshes blended (3 colours)" : "static mesh (3 colours)");
}

}  // namespace

BENCHMARK(BM_DistortionBuild)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
BENCHMARK(BM_DistortionQuery)->Arg(0)->Arg(1)->Unit(benchmark::kNanosecond);
BENCHMARK_MAIN();
