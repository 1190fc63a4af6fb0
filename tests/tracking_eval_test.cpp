// The trackers' evaluation on rendered and real sets, the shape prior traced through the headset,
// rendered frames tracked against their labels (hmd::calib with hmd::tracking).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numbers>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "hmd/calib/frame_perturbation.hpp"
#include "hmd/calib/gaze_lut_build.hpp"
#include "hmd/calib/pupil_eval.hpp"
#include "hmd/calib/pupil_shape_trace.hpp"
#include "hmd/core/error.hpp"
#include "hmd/core/image_io.hpp"
#include "hmd/core/output.hpp"
#include "hmd/sim/labels.hpp"
#include "hmd/sim/lens_mask.hpp"
#include "hmd/sim/render_job.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/tracking/eye_image.hpp"
#include "hmd/tracking/pupil.hpp"
#include "hmd/tracking/pupil_shape.hpp"
#include "test_ellipse.hpp"
#include "test_support.hpp"

namespace hmd::calib {
namespace {

using namespace hmd::tracking;
using test::error_of;

constexpr double kPi = std::numbers::pi;
const auto make = test::ellipse;

const std::string kScene = test::source_path("scenes/stengel2015.json");

// The evaluation set and its metrics.

TEST(PupilEval, PlanIsDeterministicAndCoversTheRanges) {
  const std::vector<EvalFramePlan> a = plan_pupil_eval_set(300, 1), b = plan_pupil_eval_set(300, 1);
  ASSERT_EQ(a.size(), 300u);
  int closed = 0, partial = 0;
  double max_ecc = 0.0, min_pupil = 9.0, max_pupil = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].overrides, b[i].overrides);
    EXPECT_EQ(a[i].seed, b[i].seed);
    double yaw = 0, pitch = 0, pupil = 0, open = 0;
    std::sscanf(a[i].overrides[0].c_str(), "eye.yaw_deg=%lf", &yaw);
    std::sscanf(a[i].overrides[1].c_str(), "eye.pitch_deg=%lf", &pitch);
    std::sscanf(a[i].overrides[2].c_str(), "eye.pupil_diameter_mm=%lf", &pupil);
    std::sscanf(a[i].overrides[3].c_str(), "eye.eyelid_openness=%lf", &open);
    max_ecc = std::max(max_ecc, std::hypot(yaw, pitch));
    min_pupil = std::min(min_pupil, pupil);
    max_pupil = std::max(max_pupil, pupil);
    closed += open <= 0.08;
    partial += open >= 0.25 && open <= 0.6;
  }
  EXPECT_LE(max_ecc, 36.0 + 1e-3);
  EXPECT_GT(max_ecc, 33.0);
  EXPECT_LT(min_pupil, 2.1);
  EXPECT_GT(max_pupil, 7.9);
  EXPECT_NEAR(closed / 300.0, 0.15, 0.05);
  EXPECT_NEAR(partial / 300.0, 0.25, 0.06);
  EXPECT_NE(plan_pupil_eval_set(1, 2)[0].overrides, a[0].overrides);
}

/// A rendered frame's label (ellipse 20 × 18 px: area 1131 px²) and a 64 × 64 mask with `pupil`
/// pupil pixels and `iris` iris pixels.
void write_label(const std::filesystem::path& dir, double x, double y, int pupil, int iris, int hidden = 0) {
  std::filesystem::create_directories(dir);
  nlohmann::json j = {
      {"pupil",
       {{"ellipse", {{"center_px", {x, y}}, {"semi_axes_px", {20.0, 18.0}}, {"angle_deg", 0.0}}},
        {"edge_hidden", hidden}}}};
  std::ofstream(dir / "labels.json") << j.dump();
  std::vector<std::uint8_t> mask(64 * 64, 4);
  for (int i = 0; i < pupil; ++i) mask[i] = 1;
  for (int i = pupil; i < pupil + iris; ++i) mask[i] = 2;
  core::write_png8((dir / "mask.png").string(), 64, 64, mask);
}

std::string result_line(const std::string& id, const std::string& state, std::optional<Vec2> c, double ms) {
  nlohmann::json e =
      c ? nlohmann::json{{"center_px", {c->x(), c->y()}}, {"semi_axes_px", {21.0, 18.5}}, {"angle_deg", 0.0}}
        : nlohmann::json();
  return nlohmann::json{{"image", "set/" + id + "/image.png"},
                        {"method", "stengel"},
                        {"state", state},
                        {"ellipse", e},
                        {"time_ms", ms}}
      .dump();
}

TEST(PupilEval, MetricsAgainstHandComputedValues) {
  const std::filesystem::path dir = test::private_temp_dir() + "evalset";
  write_label(dir / "a", 100, 100, 1200, 500);   // visible: all 1131 px² seen
  write_label(dir / "b", 100, 100, 1100, 500);   // visible: 97 %
  write_label(dir / "c", 50, 50, 1100, 500, 3);  // partially occluded: three edge points hidden
  write_label(dir / "d", 50, 50, 0, 100);        // closed: no pupil and little eye
  write_label(dir / "e", 50, 50, 50, 0);         // closed: 4 % of the pupil
  write_label(dir / "f", 50, 50, 0, 2000);       // pupil hidden under a lid of an open eye
  write_label(dir / "g", 50, 50, 0, 100);        // closed, answered no_pupil
  const std::string results =
      test::write_temp("results.jsonl", result_line("a", "visible", Vec2(101, 100), 2.0) + "\n" +
                                            result_line("b", "visible", Vec2(103, 104), 4.0) + "\n" +
                                            result_line("c", "visible", std::nullopt, 3.0) + "\n" +
                                            result_line("d", "closed", std::nullopt, 1.0) + "\n" +
                                            result_line("e", "visible", Vec2(50, 58), 5.0) + "\n" +
                                            result_line("f", "no_pupil", std::nullopt, 3.0) + "\n" +
                                            result_line("g", "no_pupil", std::nullopt, 3.0) + "\n");
  const PupilEvaluation e = evaluate_pupil_results(results, dir.string());
  EXPECT_EQ(e.visible.frames, 2);
  EXPECT_DOUBLE_EQ(e.visible.mean_position_px, 3.0);  // (1 + 5) / 2
  EXPECT_DOUBLE_EQ(e.visible.mean_size_px, 1.5);      // |21 − 20| + |18.5 − 18|
  EXPECT_DOUBLE_EQ(e.visible.detected_2px, 0.5);
  EXPECT_DOUBLE_EQ(e.visible.detected_5px, 1.0);
  EXPECT_EQ(e.occluded.frames, 1);
  EXPECT_EQ(e.occluded.with_ellipse, 0);
  EXPECT_DOUBLE_EQ(e.open.detected_5px, 2.0 / 3.0);
  EXPECT_EQ(e.closed_frames, 3);
  EXPECT_EQ(e.closed_detected, 1);         // d: called closed
  EXPECT_EQ(e.closed_without_ellipse, 2);  // d and g: no invented ellipse
  EXPECT_EQ(e.occluded_by_visibility[0].frames, 0);
  EXPECT_EQ(e.occluded_by_visibility[2].frames, 1);  // 97 % visible: the 0.7–1.0 bin
  EXPECT_DOUBLE_EQ(visibility_bin_edge(1), 0.4);
  EXPECT_EQ(e.hidden_frames, 1);
  EXPECT_EQ(e.hidden_without_ellipse, 1);
  EXPECT_DOUBLE_EQ(e.mean_time_ms, 3.0);  // (2 + 4 + 3 + 1 + 5 + 3 + 3) / 7
  EXPECT_DOUBLE_EQ(e.max_time_ms, 5.0);

  const std::string bad =
      test::write_temp("bad.jsonl", result_line("a", "visible", Vec2(1, 1), 1) + "\n{\"image\": 3}\n");
  EXPECT_NE(
      error_of([&] { evaluate_pupil_results(bad, dir.string()); }).find("bad.jsonl:2: not a tracker result"),
      std::string::npos);
  const std::string orphan =
      test::write_temp("orphan.jsonl", result_line("zz", "visible", Vec2(1, 1), 1) + "\n");
  EXPECT_NE(
      error_of([&] { evaluate_pupil_results(orphan, dir.string()); }).find("zz/labels.json: cannot read"),
      std::string::npos);
  EXPECT_NE(error_of([&] {
              evaluate_pupil_results(dir.string() + "/nope.jsonl", dir.string());
            }).find("nope.jsonl: cannot read the results file"),
            std::string::npos);
}

TEST(PupilShape, PriorPredictsHeldOutPupilsOfEverySize) {
  const sim::Scene scene = sim::load_scene_file(kScene);
  const PupilShapePrior prior = build_pupil_shape_prior(scene);
  // Held-out rotations (the spiral turned by 1 rad) and pupils of 2, 3.5, 6.5 and 8 mm (two sizes
  // the prior traced, two between them), traced exactly; the prior is queried at each traced
  // ellipse's centre and the pupil's radius.
  sim::Scene eye = without_eyelids(scene);
  sim::LabelOptions lo;
  lo.glints = false;
  std::vector<double> ratio_err, angle_err, size_err;
  for (double diameter : {2.0, 3.5, 6.5, 8.0}) {
    eye.eye.pupil_radius = 0.5 * diameter;
    for (int i = 0; i < 60; ++i) {
      const sim::Labels l = sim::compute_labels(posed(eye, lut_rotation(i, 60, 36.0, 1.0)), lo);
      if (!l.pupil_ellipse) continue;
      const PupilShape truth = shape_of(*l.pupil_ellipse, eye.eye.pupil_radius);
      const PupilShape guess = prior.at(l.pupil_ellipse->center, eye.eye.pupil_radius);
      const auto [rt, at] = test::ratio_and_angle(truth.metric);
      const auto [rg, ag] = test::ratio_and_angle(guess.metric);
      ratio_err.push_back(std::abs(rg - rt));
      if (rt < 0.95) angle_err.push_back(std::abs(std::remainder(ag - at, kPi)) * 180.0 / kPi);
      size_err.push_back(std::abs(guess.px_per_mm / truth.px_per_mm - 1.0));
    }
  }
  ASSERT_GT(ratio_err.size(), 160u);
  const auto max_of = [](const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); };
  std::printf(
      "pupil shape prior on %zu held-out pupils: axis ratio error max %.4f, angle error max %.2f deg "
      "(%zu with ratio < 0.95), size error max %.2f %%\n",
      ratio_err.size(), max_of(ratio_err), max_of(angle_err), angle_err.size(), 100.0 * max_of(size_err));
  EXPECT_LT(max_of(ratio_err), 0.012);
  EXPECT_LT(max_of(angle_err), 2.0);
  EXPECT_LT(max_of(size_err), 0.01);
}

TEST(RoundTrip, RenderedFramesTrackWithinOnePixelOfTheLabel) {
  const sim::Scene base = sim::load_scene_file(kScene);
  const std::vector<std::uint8_t> bytes = sim::compute_lens_mask(base);
  const cv::Mat mask = cv::Mat(base.camera.intrinsics.height, base.camera.intrinsics.width, CV_8UC1,
                               const_cast<std::uint8_t*>(bytes.data()))
                           .clone();
  const std::string dir = test::private_temp_dir();
  const auto prior = std::make_shared<const PupilShapePrior>(build_pupil_shape_prior(base));
  const std::vector<std::vector<std::string>> cases{{},
                                                    {"eye.yaw_deg=15", "eye.pitch_deg=-8"},
                                                    {"eye.pupil_diameter_mm=2.5", "eye.yaw_deg=-12"},
                                                    {"eye.pupil_diameter_mm=6", "eye.pitch_deg=5"}};
  for (const auto& overrides : cases) {
    sim::RenderJob job;
    job.output_dir = dir;
    job.options.spp = 1;
    job.write_exr = false;
    const sim::RenderOutputs out = sim::run_render_job(sim::load_scene_file(kScene, overrides), job);
    ASSERT_TRUE(out.labels.pupil_ellipse);
    const cv::Mat frame = load_eye_image(dir + "/image.png");
    // The hybrid and the paper's tracker on every case, the latter also with the headset's shape
    // prior; the Starburst baseline on the default frame (the evaluation set measures where it fails).
    for (TrackMethod m : {TrackMethod::kHybrid, TrackMethod::kStengel, TrackMethod::kStarburst}) {
      if (m == TrackMethod::kStarburst && !overrides.empty()) continue;
      for (const bool with_prior : {false, true}) {
        if (with_prior && m != TrackMethod::kStengel) continue;
        TrackerOptions o;
        o.method = m;
        if (with_prior) o.shape_prior = prior;
        const PupilResult r = track_pupil(frame, mask, o);
        ASSERT_TRUE(r.ellipse) << to_string(m) << " " << ::testing::PrintToString(overrides) << ": "
                               << r.note;
        EXPECT_LT((r.ellipse->center - out.labels.pupil_ellipse->center).norm(), 1.0)
            << to_string(m) << (with_prior ? " with the shape prior " : " ")
            << ::testing::PrintToString(overrides);
      }
    }
  }
}

// The evaluation against a ground-truth table.

std::string result(const std::string& image, const std::optional<Vec2>& c, double confidence) {
  const nlohmann::json e =
      c ? nlohmann::json{{"center_px", {c->x(), c->y()}}, {"semi_axes_px", {10.5, 9.0}}, {"angle_deg", 0.0}}
        : nlohmann::json();
  return nlohmann::json{{"image", image},      {"method", "hybrid"}, {"state", c ? "visible" : "no_pupil"},
                        {"ellipse", e},        {"confidence", confidence}, {"time_ms", 1.0}}
             .dump() +
         "\n";
}

TEST(PupilEval, TableMetricsAgainstHandComputedValues) {
  const std::filesystem::path dir = test::private_temp_dir() + "table";
  std::filesystem::create_directories(dir);
  core::write_file_atomically((dir / "gt.csv").string(),
                             "image_path,cx,cy,major,minor,angle_deg,state\n"
                             "a.png,100,100,20,18,0,visible\n"
                             "b.png,50,60,,,,visible\n"
                             "c.png,70,80,24,20,10,partially_occluded\n"
                             "d.png,,,,,,closed\n"
                             "e.png,10,10,20,18,0,visible\n");
  const std::string d = dir.string() + "/";
  core::write_file_atomically(d + "r.jsonl", result(d + "a.png", Vec2(103, 104), 0.9) +      // 5 px off
                                                result(d + "b.png", Vec2(50.6, 60.8), 0.9) +  // 1 px
                                                result(d + "c.png", Vec2(70, 92), 0.3) +      // 12 px
                                                result(d + "d.png", std::nullopt, 0.1));
  const PupilEvaluation e = evaluate_pupil_results_against_table(d + "r.jsonl", d + "gt.csv");
  EXPECT_EQ(e.truth, "table");
  EXPECT_EQ(e.visible.frames, 2);
  EXPECT_DOUBLE_EQ(e.visible.mean_position_px, 3.0);     // (5 + 1) / 2
  EXPECT_DOUBLE_EQ(e.visible.detected_5px, 1.0);         // 5 px counts as within
  EXPECT_DOUBLE_EQ(e.visible.detected_2px, 0.5);
  EXPECT_DOUBLE_EQ(e.visible.mean_position_5px, 3.0);
  EXPECT_NEAR(e.visible.mean_offset_px.x(), 1.8, 1e-12);  // (3 + 0.6) / 2
  EXPECT_NEAR(e.visible.mean_offset_px.y(), 2.4, 1e-12);  // (4 + 0.8) / 2
  EXPECT_EQ(e.visible.sized, 1);                           // b has a centre only
  EXPECT_DOUBLE_EQ(e.visible.mean_size_px, 0.5 + 0.0);     // |10.5 − 10| + |9 − 9|
  EXPECT_EQ(e.occluded.frames, 1);
  EXPECT_DOUBLE_EQ(e.occluded.detected_10px, 0.0);
  EXPECT_EQ(e.open.frames, 3);
  EXPECT_EQ(e.closed_frames, 1);
  EXPECT_EQ(e.closed_detected, 1);
  EXPECT_EQ(e.untracked, 1);  // e.png has no result
  // Reliability: two ellipses at 0.9, both right; one at 0.3, wrong.
  EXPECT_EQ(e.reliability[4].ellipses, 2);
  EXPECT_DOUBLE_EQ(e.reliability[4].within_5px, 1.0);
  EXPECT_EQ(e.reliability[1].ellipses, 1);
  EXPECT_NEAR(e.calibration_error, (2 * 0.1 + 1 * 0.3) / 3, 1e-12);
}

TEST(PupilEval, TableErrorsNameTheFileAndTheLine) {
  const std::string d = test::private_temp_dir() + "badtable/";
  std::filesystem::create_directories(d);
  core::write_file_atomically(d + "r.jsonl", result(d + "a.png", Vec2(1, 1), 0.9));
  const auto error = [&](const std::string& table) {
    core::write_file_atomically(d + "gt.csv", table);
    return test::error_of([&] { evaluate_pupil_results_against_table(d + "r.jsonl", d + "gt.csv"); });
  };
  const std::string header = "image_path,cx,cy,major,minor,angle_deg\n";
  EXPECT_NE(error("x,y\n").find("gt.csv:1: expected the header"), std::string::npos);
  EXPECT_NE(error(header + "a.png,1,2\n").find("gt.csv:2: expected 6 columns, found 3"), std::string::npos);
  EXPECT_NE(error(header + "a.png,1,nan,3,2,0\n").find("gt.csv:2: column cy: expected a finite number"),
            std::string::npos);
  EXPECT_NE(error(header + "a.png,1,2,3,4,0\n").find("major ≥ minor"), std::string::npos);
  EXPECT_NE(error(header + "a.png,1,2,4,3,0\na.png,1,2,4,3,0\n").find("gt.csv:3: image \"a.png\" is listed twice"),
            std::string::npos);
  EXPECT_NE(error(header + "b.png,1,2,4,3,0\n").find("r.jsonl:1: the image \"" + d + "a.png\" is not in"),
            std::string::npos);
  EXPECT_NE(error("image_path,cx,cy,major,minor,angle_deg,state\na.png,1,2,4,3,0,closed\n")
                .find("\"closed\" goes with an empty cx"),
            std::string::npos);
  EXPECT_NE(error(header).find("no rows below the header"), std::string::npos);
}

// The frame perturbations.

TEST(Perturbation, ReproducibleAndTheMaskClassesLevelsMove) {
  const FramePerturbation p = draw_perturbation(3, 17, {384, 288}), q = draw_perturbation(3, 17, {384, 288});
  EXPECT_EQ(to_json(p), to_json(q));
  EXPECT_NE(to_json(p), to_json(draw_perturbation(3, 18, {384, 288})));
  // A frame of three classes: pupil (1) 0.02, sclera (3) 0.7, skin (4) 0.5 with a black margin row.
  cv::Mat f(40, 60, CV_32FC1, cv::Scalar(0.5)), classes(40, 60, CV_8UC1, cv::Scalar(4));
  f(cv::Rect(10, 10, 10, 10)).setTo(0.02);
  classes(cv::Rect(10, 10, 10, 10)).setTo(1);
  f(cv::Rect(40, 10, 10, 10)).setTo(0.7);
  classes(cv::Rect(40, 10, 10, 10)).setTo(3);
  f.row(30).setTo(0.0);
  FramePerturbation only;
  only.veil = 0.4;
  only.sclera_gain = 0.5;
  only.margin_fill = 0.6;
  const cv::Mat out = perturb_frame(f, classes, only);
  EXPECT_NEAR(out.at<float>(15, 15), 0.6 * 0.02 + 0.4 * 0.5, 1e-6);    // the pupil turns grey
  EXPECT_NEAR(out.at<float>(15, 45), 0.6 * 0.35 + 0.4 * 0.5, 1e-6);    // the sclera below the skin
  EXPECT_NEAR(out.at<float>(30, 5), 0.6 * (0.6 * 0.5) + 0.4 * 0.5, 1e-6);  // the margin lifted
  EXPECT_EQ(cv::norm(perturb_frame(f, classes, p), perturb_frame(f, classes, p), cv::NORM_INF), 0.0);
  FramePerturbation row;
  row.black_first_row = true;
  EXPECT_EQ(cv::countNonZero(perturb_frame(f, classes, row).row(0)), 0);
  EXPECT_THROW(perturb_frame(f, classes(cv::Rect(0, 0, 10, 10)), p), InputError);
}

TEST(Perturbation, ASetKeepsItsLabelsAndRefusesToOverwriteItself) {
  const std::string src = test::private_temp_dir() + "set/", dst = test::private_temp_dir() + "set_p/";
  std::filesystem::create_directories(src + "frame_0000");
  core::write_png8(src + "frame_0000/image.png", 8, 6, std::vector<std::uint8_t>(48, 100));
  core::write_png8(src + "frame_0000/mask.png", 8, 6, std::vector<std::uint8_t>(48, 4));
  core::write_file_atomically(src + "frame_0000/labels.json", "{\"pupil\": {}}\n");
  perturb_eval_set(src, dst, 5);
  EXPECT_EQ(core::read_file(dst + "frame_0000/labels.json"), core::read_file(src + "frame_0000/labels.json"));
  EXPECT_EQ(core::read_file(dst + "frame_0000/mask.png"), core::read_file(src + "frame_0000/mask.png"));
  const std::string first = core::read_file(dst + "frame_0000/image.png");
  perturb_eval_set(src, dst, 5);
  EXPECT_EQ(core::read_file(dst + "frame_0000/image.png"), first);  // the same seed, the same bytes
  EXPECT_NE(nlohmann::json::parse(core::read_file(dst + "perturbation.json"))["frames"][0]["gain"], nullptr);
  EXPECT_NE(test::error_of([&] { perturb_eval_set(src, src, 5); }).find("must not overwrite its source"),
            std::string::npos);
  EXPECT_NE(test::error_of([&] { perturb_eval_set(dst + "frame_0000", dst + "x", 5); }).find("no rendered frames"),
            std::string::npos);
}

}  // namespace
}  // namespace hmd::calib
