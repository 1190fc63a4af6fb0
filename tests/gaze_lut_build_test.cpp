// Building gaze LUTs from a headset (calib/gaze_lut_build.hpp) and evaluating them end to end
// (calib/gaze_eval.hpp).
#include "hmd/calib/gaze_lut_build.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hmd/calib/gaze_eval.hpp"
#include "hmd/core/error.hpp"
#include "hmd/core/random.hpp"
#include "hmd/sim/labels.hpp"
#include "hmd/sim/scene_file.hpp"
#include "test_support.hpp"

namespace hmd::calib {
namespace {

const sim::Scene& bundled() {
  static const sim::Scene s = sim::load_scene_file(test::source_path("scenes/stengel2015.json"));
  return s;
}

TEST(GazeLutBuild, TheOnAxisEyeLooksAtTheDisplayCentre) {
  // Eye centre, lens axis and display centre all lie on x = 32, y = 0 mm: without kappa, the eye
  // looking straight ahead sees the display's central point, pixel (319.5, 399.5) of 640 × 800.
  sim::Scene s = bundled();
  s.eye.kappa_horizontal = s.eye.kappa_vertical = 0.0;
  std::string why;
  const std::optional<gaze_lut::GazeLutSample> g = trace_gaze_sample(s, {}, why);
  ASSERT_TRUE(g) << why;
  EXPECT_NEAR(g->screen_px.x(), 319.5, 1e-9);
  EXPECT_NEAR(g->screen_px.y(), 399.5, 1e-9);
  EXPECT_NEAR(g->view.dot(Eigen::Vector3d(0, 0, -1)), 1.0, 1e-12);
  // With kappa the visual axis turns, and the display point moves off the centre.
  const std::optional<gaze_lut::GazeLutSample> k = trace_gaze_sample(bundled(), {}, why);
  ASSERT_TRUE(k) << why;
  EXPECT_GT((k->screen_px - g->screen_px).norm(), 10.0);
}

TEST(GazeLutBuild, SpectaclesBendTheVisualAxisOnItsWayToTheDisplay) {
  // The eye set back 10 mm, looking 15° to the side: untilted spectacles of 0 D move its display
  // point by less than 3 px (a meniscus of 0 D still has some power off its centre and shifts the ray);
  // through −4 D it lands farther from the display's centre than without (a minus lens spreads the
  // rays: base-out prism off its centre), and through +4 D nearer.
  const auto point = [](const std::string& glasses) {
    std::vector<std::string> o = {"eye.center_mm=[32, 0, 88.5]", "eye.yaw_deg=15",
                                  "eye.kappa_horizontal_deg=0", "eye.kappa_vertical_deg=0"};
    if (!glasses.empty()) o.push_back("eye.spectacles=" + glasses);
    const sim::Scene s = sim::load_scene_file(test::source_path("scenes/stengel2015.json"), o);
    sim::LabelOptions lo;
    lo.glints = false;
    const sim::Labels l = sim::compute_labels(s, lo);
    std::string why;
    const std::optional<Eigen::Vector2d> p =
        display_point(s, l.cornea_center_in_hmd, l.visual_axis, LutBuildOptions{}.display_wavelength_nm, why);
    EXPECT_TRUE(p) << why;
    return p.value_or(Eigen::Vector2d(0, 0));
  };
  const Eigen::Vector2d centre(319.5, 399.5);
  const Eigen::Vector2d bare = point(""), plano = point(R"({"pantoscopic_tilt_deg": 0})"),
                        minus = point(R"({"sphere_d": -4, "pantoscopic_tilt_deg": 0})"),
                        plus = point(R"({"sphere_d": 4, "pantoscopic_tilt_deg": 0})");
  std::printf(
      "display point at 15 deg: bare %.1f px from the centre, plano %+.2f px, -4 D %+.1f px, +4 D %+.1f px\n",
      (bare - centre).norm(), (plano - centre).norm() - (bare - centre).norm(),
      (minus - centre).norm() - (bare - centre).norm(), (plus - centre).norm() - (bare - centre).norm());
  EXPECT_LT((plano - bare).norm(), 3.0);
  EXPECT_GT((minus - centre).norm(), (bare - centre).norm() + 5.0);
  EXPECT_LT((plus - centre).norm(), (bare - centre).norm() - 5.0);
}

TEST(GazeLutBuild, DelaunayTrianglesAreCounterClockwiseWithEmptyCircumcircles) {
  std::vector<Eigen::Vector2d> points;
  core::Rng rng(11, 0);
  for (int i = 0; i < 300; ++i) points.emplace_back(640.0 * rng.uniform(), 480.0 * rng.uniform());
  const auto triangles = delaunay_triangles(points);
  ASSERT_GT(triangles.size(), 500u);  // 2n − 2 − hull vertices for n points in general position
  for (const auto& t : triangles) {
    const Eigen::Vector2d a = points[t[0]], b = points[t[1]], c = points[t[2]];
    const Eigen::Vector2d ab = b - a, ac = c - a;
    ASSERT_GT(ab.x() * ac.y() - ab.y() * ac.x(), 0.0);
    // The circumcircle holds no other point (to float rounding: Subdiv2D works in float).
    const double d = 2.0 * (ab.x() * ac.y() - ab.y() * ac.x());
    const Eigen::Vector2d centre =
        a + Eigen::Vector2d(ac.y() * ab.squaredNorm() - ab.y() * ac.squaredNorm(),
                            ab.x() * ac.squaredNorm() - ac.x() * ab.squaredNorm()) /
                d;
    const double r = (a - centre).norm();
    for (const Eigen::Vector2d& p : points) EXPECT_GT((p - centre).norm(), r - 1e-3 * std::max(r, 1.0));
  }
}

TEST(GazeLutBuild, TheBundledHeadsetMeetsTheInterpolationGoals) {
  // 1300 rotations over the 40° disc; those whose visual axis misses the lens (the eye looks at
  // the holder) are left out. Then 400 held-out rotations, queried at their exact pupil centres:
  // the issue's goals, median ≤ 0.05° and maximum ≤ 0.2°, over those inside the table.
  LutBuildReport report;
  const gaze_lut::GazeLut lut = build_gaze_lut(bundled(), 7, {}, &report);
  EXPECT_EQ(report.requested, 1300);
  EXPECT_GT(report.kept, 600);
  EXPECT_EQ(static_cast<int>(report.dropped.size()), report.requested - report.kept);
  const gaze_lut::GazeLutIndex index(lut);
  // The round trip at the samples themselves is exact.
  for (const gaze_lut::GazeLutSample& s : lut.samples) {
    const gaze_lut::GazeLutIndex::Result r = index.query(s.pupil_px);
    ASSERT_TRUE(r.inside);
    ASSERT_LT((r.screen_px - s.screen_px).norm(), 1e-9);
  }
  const LutCheck check = check_gaze_lut(bundled(), index, {}, 400);
  EXPECT_GT(check.points.size(), 150u);
  EXPECT_LE(check.median_deg, 0.05);
  EXPECT_LE(check.max_deg, 0.2);
  EXPECT_GT(check.max_deg, 0.0);  // the held-out rotations are not samples
}

}  // namespace
}  // namespace hmd::calib

namespace hmd::calib {
namespace {

TEST(GazeEval, TheSolvedRotationLooksAtTheTarget) {
  const LutBuildOptions o;
  for (const Eigen::Vector2d& target : {Eigen::Vector2d(319.5, 399.5), Eigen::Vector2d(250.0, 300.0)}) {
    const std::optional<Rotation> r = rotation_for_target(bundled(), target, o);
    ASSERT_TRUE(r) << target.transpose();
    std::string why;
    const std::optional<gaze_lut::GazeLutSample> s = trace_gaze_sample(posed(bundled(), *r), o, why);
    ASSERT_TRUE(s) << why;
    EXPECT_LT((s->screen_px - target).norm(), 1e-3);
  }
  // A point of the panel the eye cannot see through the lens (its corner) is not reached.
  EXPECT_FALSE(rotation_for_target(bundled(), {0.0, 0.0}, o));
}

TEST(GazeEval, RenderedTargetsTrackThroughTheTableToTheScreen) {
  // A few targets end to end (1 spp renders with sensor noise): each frame's pupil is found, and the
  // issue's median goal (≤ 0.3°) holds on these central ones.
  LutBuildOptions lo;
  lo.samples = 400;
  const gaze_lut::GazeLutIndex lut(build_gaze_lut(bundled(), 1, lo));
  GazeEvalOptions o;
  o.targets = 4;
  o.lut = lo;
  const GazeEvaluation e = evaluate_gaze(bundled(), lut, o);
  ASSERT_GE(e.targets.size(), 4u);
  EXPECT_EQ(e.lost, 0);
  EXPECT_LE(e.median_deg, 0.3);
  for (const GazeTarget& t : e.targets) {
    ASSERT_TRUE(t.screen_px);
    EXPECT_NEAR(t.screen_error_px, (*t.screen_px - t.target_px).norm(), 1e-12);
  }
  const cv::Mat heat = draw_gaze_errors(e, 640, 800);
  EXPECT_EQ(heat.size(), cv::Size(640, 800));
}

}  // namespace
}  // namespace hmd::calib

namespace hmd::calib {
namespace {

TEST(GazeLutBuild, TheLeftEyeSceneIsTheRightOneMirrored) {
  // scenes/stengel2015-left.json mirrors the headset in x = 0. An eye turned by (yaw, pitch) on the
  // right maps to (−yaw, pitch) on the left, kappa (nasal) included: the camera image and the display
  // point mirror about the images' vertical centre lines, x → (W − 1) − x (pixel centres at integers).
  const sim::Scene left = sim::load_scene_file(test::source_path("scenes/stengel2015-left.json"));
  const LutBuildOptions o;
  for (const Rotation& r : {Rotation{0.0, 0.0}, Rotation{12.0, -7.0}, Rotation{-15.0, 10.0}}) {
    std::string why;
    const auto a = trace_gaze_sample(posed(bundled(), r), o, why);
    const auto b = trace_gaze_sample(posed(left, {-r.yaw_deg, r.pitch_deg}), o, why);
    ASSERT_TRUE(a && b) << why;
    EXPECT_NEAR(b->pupil_px.x(), 639.0 - a->pupil_px.x(), 1e-6);
    EXPECT_NEAR(b->pupil_px.y(), a->pupil_px.y(), 1e-6);
    EXPECT_NEAR(b->screen_px.x(), 639.0 - a->screen_px.x(), 1e-6);
    EXPECT_NEAR(b->screen_px.y(), a->screen_px.y(), 1e-6);
    EXPECT_NEAR(b->view.x(), -a->view.x(), 1e-12);
  }
  EXPECT_EQ(build_gaze_lut(left, 0, {}).eye, gaze_lut::LutEye::kLeft);
}

}  // namespace
}  // namespace hmd::calib
