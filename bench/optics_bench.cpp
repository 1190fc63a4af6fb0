// Google Benchmark: ns per intersection for each surface kind; rays/s through the DK1 lens and the
// Navarro eye. Run: ./build/bench/optics_bench
#include <benchmark/benchmark.h>

#include <random>

#include "hmd/optics/chain.hpp"
#include "hmd/optics/specular_path.hpp"
#include "hmd/optics/system.hpp"
#include "hmd/sim/labels.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/sim/system_file.hpp"

namespace {

using namespace hmd::optics;

std::vector<Ray> random_rays(size_t count, double z0, double spread) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Ray> rays(count);
  for (Ray& r : rays) {
    r.origin = Vec3(spread * u(rng), spread * u(rng), z0);
    r.direction = (Vec3(spread * u(rng), spread * u(rng), 0.0) - r.origin).normalized();
  }
  return rays;
}

void intersect_bench(benchmark::State& state, Shape shape) {
  const Surface surface{shape, CircularAperture{6.0}};
  const std::vector<Ray> rays = random_rays(4096, -10.0, 4.0);
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(intersect(surface, rays[i++ & 4095]));
  }
  state.SetItemsProcessed(state.iterations());
}

EvenAsphere dk1_like_asphere() {
  EvenAsphere a;
  a.curvature = 1.0 / 28.0;
  a.conic = -1.0;
  a.coefficients[0] = -2e-6;
  a.coefficients[1] = 1e-9;
  return a;
}

BENCHMARK_CAPTURE(intersect_bench, plane, Shape{Plane{}});
BENCHMARK_CAPTURE(intersect_bench, sphere, Shape{Sphere{1.0 / 7.8}});
BENCHMARK_CAPTURE(intersect_bench, conic, Shape{Conic{1.0 / 7.72, -0.26}});
BENCHMARK_CAPTURE(intersect_bench, even_asphere, Shape{dk1_like_asphere()});

void prepared_asphere_bench(benchmark::State& state) {
  // As the chain tracer uses it: the asphere's search band computed once, not per call.
  const Surface surface{dk1_like_asphere(), CircularAperture{6.0}};
  const SagBand band = asphere_sag_band(dk1_like_asphere(), surface.aperture);
  const std::vector<Ray> rays = random_rays(4096, -10.0, 4.0);
  size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(intersect(surface, rays[i++ & 4095], 1e-9, &band));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(prepared_asphere_bench);

void system_bench(benchmark::State& state, const char* file, double wavelength_nm, double spread) {
  const System system = hmd::sim::load_system_file(std::string(HMDSIM_SOURCE_DIR) + "/" + file);
  const Chain chain = system.chain(wavelength_nm);
  const std::vector<Ray> rays = random_rays(4096, -10.0, spread);
  size_t i = 0, ok = 0;
  for (auto _ : state) {
    const ChainTrace t = trace_chain(chain, rays[i++ & 4095]);
    ok += t.status == TraceStatus::kOk;
    benchmark::DoNotOptimize(t);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["completed_fraction"] = double(ok) / double(state.iterations());
}

BENCHMARK_CAPTURE(system_bench, dk1_lens, "scenes/lenses/dk1.json", 850.0, 15.0);
BENCHMARK_CAPTURE(system_bench, navarro_eye, "scenes/eyes/navarro1985.json", 850.0, 1.8);

void pupil_edge_solve_bench(benchmark::State& state) {
  // One specular path camera → hot mirror → lens → cornea → pupil edge in the default headset.
  const hmd::sim::Scene scene =
      hmd::sim::load_scene_file(std::string(HMDSIM_SOURCE_DIR) + "/scenes/stengel2015.json");
  const Chain chain = hmd::sim::camera_to_eye_chain(scene, false);
  const Vec3 camera = scene.camera.hmd_from_camera.translation();
  const hmd::sim::Labels labels = hmd::sim::compute_labels(scene);
  const Vec3 target = labels.pupil_center_in_hmd;
  const auto ray = scene.camera.intrinsics.pixel_ray(*labels.pupil_center_px);
  const Vec3 guess = scene.camera.hmd_from_camera.linear() * ray->direction + Vec3(0.002, -0.001, 0.0);
  for (auto _ : state) benchmark::DoNotOptimize(solve_specular_path(chain, camera, target, guess));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(pupil_edge_solve_bench);

void labels_bench(benchmark::State& state) {
  // A whole label document: 64 pupil-edge paths, the pupil centre and 25 glints.
  const hmd::sim::Scene scene =
      hmd::sim::load_scene_file(std::string(HMDSIM_SOURCE_DIR) + "/scenes/stengel2015.json");
  for (auto _ : state) benchmark::DoNotOptimize(hmd::sim::compute_labels(scene));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(labels_bench)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
