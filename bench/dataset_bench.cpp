// The dataset machinery's cost (docs/dataset.md, "Measured"): images/s of hmdsim dataset against
// what hmdsim render does for one image (load the scene, render, expose, label, write the files), on
// the default headset at 1 sample per pixel, every core. The SPEC gives no distribution, so both
// render the same scene (each sample with its own iris texture seed, which costs nothing); the
// ratio of the two items/s is the machinery's overhead.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "hmd/sim/dataset.hpp"
#include "hmd/sim/render_job.hpp"
#include "hmd/sim/scene_file.hpp"

namespace {

namespace fs = std::filesystem;
constexpr int kSamples = 4;

const std::string& scratch() {
  static const std::string dir = (fs::temp_directory_path() / "hmdsim-dataset-bench").string();
  return dir;
}

void BM_RenderCommandPerImage(benchmark::State& state) {
  const std::string out = scratch() + "/render";
  for (auto _ : state) {
    fs::remove_all(out);
    fs::create_directories(out);
    const hmd::sim::Scene scene = hmd::sim::load_scene_file(HMDSIM_SOURCE_DIR "/scenes/stengel2015.json");
    hmd::sim::RenderJob job;
    job.output_dir = out;
    job.options.spp = 1;
    job.write_exr = false;
    hmd::sim::run_render_job(scene, job);
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_DatasetPerImage(benchmark::State& state) {
  const std::string spec = scratch() + "/spec.json", out = scratch() + "/dataset";
  fs::create_directories(scratch());
  std::ofstream(spec)
      << "{\"format\": \"hmdsim.dataset/1\", \"name\": \"bench\", \"headset\": \"" HMDSIM_SOURCE_DIR
         "/scenes/stengel2015.json\", \"samples\": "
      << kSamples << "}";
  const hmd::sim::DatasetSpec s = hmd::sim::load_dataset_spec(spec);
  for (auto _ : state) {
    fs::remove_all(out);
    hmd::sim::generate_dataset(s, out, {});
  }
  state.SetItemsProcessed(state.iterations() * kSamples);
}

BENCHMARK(BM_RenderCommandPerImage)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_DatasetPerImage)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
