// Pupil-tracker cost per frame on one core. The default (hybrid) detector from a cold start and in
// --sequence on realistic frames (a perturbed render's eye region) of 384×288 and 640×480 (aims:
// ≤ 1.5 and ≤ 3 ms cold, ≤ 0.5 ms in a sequence). Then, for the four methods, on frames the renderer
// makes from the default headset: an open eye, a half-closed one and a closed one. Reported as
// milliseconds a frame (the paper's whole pupil estimation took about 9 ms; the aim here is ≤ 3 ms
// for its tracker). The paper's tracker also with the headset's pupil shape prior, and the prior's
// build (once per headset).
#include <memory>

#include <benchmark/benchmark.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "hmd/tracking/eye_image.hpp"
#include "hmd/calib/frame_perturbation.hpp"
#include "hmd/calib/gaze_eval.hpp"
#include "hmd/tracking/pupil.hpp"
#include "hmd/calib/pupil_shape_trace.hpp"
#include "hmd/sim/lens_mask.hpp"
#include "hmd/sim/renderer.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/sim/sensor.hpp"

namespace {

const char* const kScene = HMDSIM_SOURCE_DIR "/scenes/stengel2015.json";

cv::Mat frame_of(const std::vector<std::string>& overrides) {
  const hmd::sim::Scene s = hmd::sim::load_scene_file(kScene, overrides);
  hmd::sim::RenderOptions o;
  o.spp = 1;
  const hmd::sim::RenderResult r = hmd::sim::render(s, o);
  return hmd::calib::frame_from_sensor(hmd::sim::expose(s, r.radiance, 1));
}

const cv::Mat& mask() {
  static const cv::Mat m = [] {
    const hmd::sim::Scene s = hmd::sim::load_scene_file(kScene);
    std::vector<std::uint8_t> bytes = hmd::sim::compute_lens_mask(s);
    return cv::Mat(s.camera.intrinsics.height, s.camera.intrinsics.width, CV_8UC1, bytes.data()).clone();
  }();
  return m;
}

const cv::Mat& frame(int which) {
  static const std::vector<cv::Mat> frames{frame_of({"eye.yaw_deg=8", "eye.pitch_deg=-5"}),
                                           frame_of({"eye.eyelid_openness=0.4"}),
                                           frame_of({"eye.eyelid_openness=0"})};
  return frames[which];
}

const char* frame_name(int which) {
  return which == 0 ? "open" : which == 1 ? "half-closed" : "closed";
}

void BM_Track(benchmark::State& state) {
  hmd::tracking::TrackerOptions o;
  o.method = static_cast<hmd::tracking::TrackMethod>(state.range(0));
  const cv::Mat& f = frame(static_cast<int>(state.range(1)));
  const cv::Mat& m = mask();
  o.eye_center_px = hmd::tracking::lens_mask_centroid(m);  // once per mask, as `hmdsim track` does
  cv::setNumThreads(1);                                 // one core, as the aim says
  for (auto _ : state) benchmark::DoNotOptimize(hmd::tracking::track_pupil(f, m, o));
  state.SetLabel(std::string(hmd::tracking::to_string(o.method)) + " " +
                 frame_name(static_cast<int>(state.range(1))));
}

void BM_TrackWithShapePrior(benchmark::State& state) {
  static const auto prior = std::make_shared<const hmd::tracking::PupilShapePrior>(
      hmd::calib::build_pupil_shape_prior(hmd::sim::load_scene_file(kScene)));
  hmd::tracking::TrackerOptions o;
  o.method = hmd::tracking::TrackMethod::kStengel;
  o.shape_prior = prior;
  const cv::Mat& f = frame(static_cast<int>(state.range(0)));
  const cv::Mat& m = mask();
  o.eye_center_px = hmd::tracking::lens_mask_centroid(m);
  cv::setNumThreads(1);
  for (auto _ : state) benchmark::DoNotOptimize(hmd::tracking::track_pupil(f, m, o));
  state.SetLabel(std::string("stengel + shape prior ") + frame_name(static_cast<int>(state.range(0))));
}

/// The open frame as a real headset camera shows it (a grey pupil behind veiling light, lid margins
/// lit, noise: hmdsim eval perturb's model), without the lens's dark surround, at `size`.
cv::Mat realistic(cv::Size size, int shift_tenths = 0, std::uint64_t noise_seed = 1) {
  const hmd::sim::Scene s = hmd::sim::load_scene_file(kScene, {"eye.yaw_deg=8", "eye.pitch_deg=-5"});
  static const std::vector<std::uint8_t> classes = [&] {
    hmd::sim::RenderOptions o;
    o.spp = 1;
    return hmd::sim::render(s, o).mask;
  }();
  static const cv::Mat open = frame(0);
  hmd::calib::FramePerturbation p;
  p.veil = 0.35;
  p.margin_fill = 0.5;
  p.sclera_gain = 0.7;
  p.noise_sigma = 0.01;
  p.noise_seed = noise_seed;
  const cv::Mat c(open.size(), CV_8UC1, const_cast<std::uint8_t*>(classes.data()));
  const cv::Mat lit = hmd::calib::perturb_frame(open, c, p);
  // The eye region (the lens's view), moved by shift_tenths / 10 px to the right, at `size`.
  const cv::Rect eye(170, 100, 300, 225);
  cv::Mat moved;
  const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, -eye.x + 0.1 * shift_tenths, 0, 1, -eye.y);
  cv::warpAffine(lit, moved, shift, eye.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  cv::Mat out;
  cv::resize(moved, out, size, 0, 0, cv::INTER_AREA);
  return out;
}

/// The default (hybrid) detector from a cold start on realistic frames of 384×288 and 640×480.
void BM_HybridCold(benchmark::State& state) {
  const cv::Size size(static_cast<int>(state.range(0)), static_cast<int>(state.range(0)) * 3 / 4);
  const cv::Mat f = realistic(size);
  const cv::Mat all(size, CV_8UC1, cv::Scalar(255));
  cv::setNumThreads(1);
  for (auto _ : state) benchmark::DoNotOptimize(hmd::tracking::track_pupil(f, all, {}));
  state.SetLabel("hybrid, cold, " + std::to_string(size.width) + "x" + std::to_string(size.height));
}

/// `hmdsim track --sequence`: 60 frames of a fixation drifting by 0.3 px a frame, each with its own
/// noise, tracked in order; the time is per frame.
void BM_HybridSequence(benchmark::State& state) {
  const cv::Size size(static_cast<int>(state.range(0)), static_cast<int>(state.range(0)) * 3 / 4);
  std::vector<cv::Mat> frames;
  for (int k = 0; k < 60; ++k) frames.push_back(realistic(size, 3 * k, static_cast<std::uint64_t>(k + 1)));
  const cv::Mat all(size, CV_8UC1, cv::Scalar(255));
  cv::setNumThreads(1);
  for (auto _ : state) {
    hmd::tracking::PupilSequence sequence{hmd::tracking::TrackerOptions{}};
    for (const cv::Mat& f : frames) benchmark::DoNotOptimize(sequence.track(f, all));
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(frames.size()));
  state.SetLabel("hybrid, --sequence, " + std::to_string(size.width) + "x" + std::to_string(size.height) +
                 " (see items_per_second)");
}

/// The prior's build on both cores (TBB), as `hmdsim track --headset` does it once.
void BM_BuildShapePrior(benchmark::State& state) {
  const hmd::sim::Scene s = hmd::sim::load_scene_file(kScene);
  for (auto _ : state) benchmark::DoNotOptimize(hmd::calib::build_pupil_shape_prior(s));
}

}  // namespace

BENCHMARK(BM_Track)->ArgsProduct({{0, 1, 2, 3}, {0, 1, 2}})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_HybridCold)->Arg(384)->Arg(640)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_HybridSequence)->Arg(384)->Arg(640)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_TrackWithShapePrior)->DenseRange(0, 2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_BuildShapePrior)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
BENCHMARK_MAIN();
