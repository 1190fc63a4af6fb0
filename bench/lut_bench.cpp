// Gaze-LUT costs. Query (the aim is ≤ 1 µs): a 36 × 36 grid of samples (1296, about the 1300
// rotations a table holds) over a 240 × 240 px region, triangulated, queried at random points inside
// it and at points outside its hull. Build (the aim is ≤ 30 s): the default 1300 rotations on the
// bundled headset, on every core.
#include <benchmark/benchmark.h>

#include <vector>

#include "hmd/gaze_lut/gaze_lut.hpp"
#include "hmd/calib/gaze_lut_build.hpp"
#include "hmd/core/random.hpp"
#include "hmd/sim/scene_file.hpp"

namespace {

hmd::gaze_lut::GazeLut grid(int n) {
  hmd::gaze_lut::GazeLut lut;
  lut.wavelength_nm = 850.0;
  lut.camera_px = {640, 480};
  lut.screen_px = {1280, 1600};
  hmd::core::Rng rng(5, 0);
  const double step = 240.0 / (n - 1);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const Eigen::Vector2d p(200.0 + x * step + 2.0 * (rng.uniform() - 0.5), 120.0 + y * step);
      lut.samples.push_back({p, 5.0 * p, Eigen::Vector3d(p.x() - 320.0, p.y() - 240.0, 250.0).normalized()});
    }
  for (int y = 0; y + 1 < n; ++y)
    for (int x = 0; x + 1 < n; ++x) {
      const auto i = static_cast<std::uint32_t>(y * n + x), row = static_cast<std::uint32_t>(n);
      lut.triangles.push_back({i, i + 1, i + row});
      lut.triangles.push_back({i + 1, i + row + 1, i + row});
    }
  return lut;
}

void BM_LutQuery(benchmark::State& state) {
  const hmd::gaze_lut::GazeLutIndex index(grid(36));
  const bool outside = state.range(0) != 0;
  std::vector<Eigen::Vector2d> points;
  hmd::core::Rng rng(9, 0);
  for (int k = 0; k < 4096; ++k)
    points.emplace_back(outside ? 100.0 * rng.uniform() : 205.0 + 230.0 * rng.uniform(),
                        125.0 + 230.0 * rng.uniform());
  size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(index.query(points[k]));
    k = (k + 1) % points.size();
  }
  state.SetLabel(outside ? "outside the hull" : "inside");
}

void BM_LutBuild(benchmark::State& state) {
  const hmd::sim::Scene scene = hmd::sim::load_scene_file(HMDSIM_SOURCE_DIR "/scenes/stengel2015.json");
  for (auto _ : state) benchmark::DoNotOptimize(hmd::calib::build_gaze_lut(scene, 0, {}));
  state.SetLabel("1300 rotations");
}

}  // namespace

BENCHMARK(BM_LutQuery)->Arg(0)->Arg(1)->Unit(benchmark::kNanosecond);
BENCHMARK(BM_LutBuild)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
