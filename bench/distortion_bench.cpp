// Display-correction costs (docs/distortion.md). Build (the aim is ≤ 10 s an eye): the bundled right
// eye's 65 × 65 mesh in three colours with 25 gaze meshes, on every core. Query (what a runtime pays
// a vertex or pixel): the static mesh, and the gaze meshes blended for a gaze between nodes, each
// read linearly (the GPU's triangles) and cubically.
#include <benchmark/benchmark.h>

#include <string>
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
  const bool gaze = state.range(0) != 0, cubic = state.range(1) != 0;
  const hmd::gaze_lut::DisplayCorrectionQuery q(
      correction(), cubic ? hmd::gaze_lut::MeshInterpolation::kCubic : hmd::gaze_lut::MeshInterpolation::kLinear);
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
  state.SetLabel(std::string(gaze ? "gaze meshes blended" : "static mesh") + (cubic ? ", cubic" : ", linear") +
                 " (3 colours)");
}

}  // namespace

BENCHMARK(BM_DistortionBuild)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
BENCHMARK(BM_DistortionQuery)->Args({0, 0})->Args({1, 0})->Args({0, 1})->Args({1, 1})->Unit(benchmark::kNanosecond);
BENCHMARK_MAIN();
