// Renderer throughput on the default headset (640×480): images/s and rays/s at 1 and 4 samples per
// pixel on 1 and 2 threads, and the render noise those counts leave on the iris (relative standard
// deviation of the difference of two seeds' renders over flat iris pixels, divided by √2); with
// appearance 1, every appearance feature on (skin texture and relief, the skin's bounce with 32 rays,
// procedural lashes with mascara 0.5 and its gloss, the iris's three stroma families, sclera
// vessels, tear menisci, the caruncle and plica, dust and haze with smears on the lens and mirror), to be
// read as a ratio to appearance 0 in the same run; appearance 2 is that with −4 D spectacles (the eye set
// back 10 mm to make room for them), appearance 3 the plain scene with the eye set back, appearance 4 the
// same with the spectacles (their own cost: 4 over 3).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "hmd/sim/renderer.hpp"
#include "hmd/sim/scene_file.hpp"

namespace {

const hmd::sim::Scene& scene(int appearance) {
  // The iris texture off, so that the noise figure is measured on a flat iris (it costs nothing).
  const std::vector<std::string> plain = {"eye.iris_texture_contrast=0"};
  std::vector<std::string> featured = {"eye.iris_texture_contrast=0",
                                       "eye.skin_texture_contrast=1",
                                       "eye.skin_relief=1",
                                       "eye.skin_bounce_rays=32",
                                       R"(eye.lashes={"mascara": 0.5})",
                                       "eye.iris_crypts=1",
                                       "eye.iris_furrows=1",
                                       "eye.iris_spots=1",
                                       "eye.sclera_vessels=1",
                                       "eye.tear_meniscus_mm=0.3",
                                       "eye.caruncle={}",
                                       R"(headset.dust={"lens": 1, "hot_mirror": 1})",
                                       R"(headset.haze={"lens": 0.005, "hot_mirror": 0.001, "smears": 0.5})"};
  const std::vector<std::string> set_back = {"eye.center_mm=[32, 0, 88.5]"},
                                 glasses = {R"(eye.spectacles={"sphere_d": -4})"};
  const auto join = [](std::vector<std::string> a, const std::vector<std::string>& b) {
    a.insert(a.end(), b.begin(), b.end());
    return a;
  };
  static const std::vector<hmd::sim::Scene> scenes = [&] {
    std::vector<hmd::sim::Scene> out;
    for (const std::vector<std::string>& o : {plain, featured, join(join(featured, set_back), glasses),
                                              join(plain, set_back), join(join(plain, set_back), glasses)})
      out.push_back(hmd::sim::load_scene_file(HMDSIM_SOURCE_DIR "/scenes/stengel2015.json", o));
    return out;
  }();
  return scenes[static_cast<size_t>(appearance)];
}

void BM_RenderFrame(benchmark::State& state) {
  hmd::sim::RenderOptions o;
  o.spp = static_cast<int>(state.range(0));
  o.threads = static_cast<int>(state.range(1));
  const hmd::sim::Scene& s = scene(static_cast<int>(state.range(2)));
  std::uint64_t rays = 0;
  double noise = 0.0;
  for (auto _ : state) {
    const hmd::sim::RenderResult a = hmd::sim::render(s, o);
    rays += a.stats.rays + a.stats.shadow_rays;
    state.PauseTiming();
    hmd::sim::RenderOptions other = o;
    other.seed = o.seed + 1;
    const hmd::sim::RenderResult b = hmd::sim::render(s, other);
    // Flat iris: pixels whose 5×5 neighbourhood is all iris (no pupil or limbus edge) and not a glint
    // (radiance below twice the median iris radiance).
    const int w = a.width;
    std::vector<size_t> flat;
    std::vector<float> values;
    for (int y = 2; y < a.height - 2; ++y)
      for (int x = 2; x < w - 2; ++x) {
        bool inside = true;
        for (int dy = -2; dy <= 2 && inside; ++dy)
          for (int dx = -2; dx <= 2 && inside; ++dx)
            inside = a.mask[(y + dy) * w + x + dx] == static_cast<std::uint8_t>(hmd::sim::MaskClass::kIris);
        if (inside) {
          flat.push_back(static_cast<size_t>(y) * w + x);
          values.push_back(a.radiance[flat.back()]);
        }
      }
    std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
    const double median = values[values.size() / 2];
    double sum = 0, diff2 = 0;
    int n = 0;
    for (size_t i : flat) {
      if (a.radiance[i] > 2 * median || b.radiance[i] > 2 * median) continue;
      sum += a.radiance[i];
      diff2 += std::pow(a.radiance[i] - b.radiance[i], 2);
      ++n;
    }
    noise = std::sqrt(diff2 / n / 2.0) / (sum / n);
    state.ResumeTiming();
  }
  state.counters["images_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["Mrays_per_s"] =
      benchmark::Counter(1e-6 * static_cast<double>(rays), benchmark::Counter::kIsRate);
  state.counters["iris_noise_rel"] = noise;
}
BENCHMARK(BM_RenderFrame)
    ->ArgNames({"spp", "threads", "appearance"})
    ->Args({1, 1, 0})
    ->Args({1, 2, 0})
    ->Args({1, 2, 1})
    ->Args({1, 2, 2})
    ->Args({1, 2, 3})
    ->Args({1, 2, 4})
    ->Args({4, 1, 0})
    ->Args({4, 2, 0})
    ->Iterations(2)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
