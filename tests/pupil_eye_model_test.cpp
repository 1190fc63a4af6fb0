// The 3D eye model from pupil contours alone (calib/pupil_eye_model.hpp) on exact labels: a
// slipped eye's centre found again from a recording's pupils, with no glints, through the
// headset's optics; what a fixation leaves it; how weakly the pupils place the centre's depth.
#include "hmd/calib/pupil_eye_model.hpp"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "hmd/calib/gaze_eval.hpp"
#include "hmd/calib/gaze_lut_build.hpp"
#include "hmd/sim/scene_file.hpp"
#include "gaze_test_support.hpp"
#include "test_support.hpp"

namespace hmd::calib {
namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;

/// Twelve rotations over ±20°, as a recording's gaze wanders over the display.
const Rotation kGazes[] = {{0, 0},   {15, 5},  {-12, -8}, {8, -15},    {-18, 10}, {5, 18},
                           {20, -5}, {-6, 14}, {12, 12},  {-15, -15}, {2, -20},  {-20, 2}};
const optics::Vec3 kSlip(0.6, -0.9, 1.1);  ///< the eye's offset from where the headset file has it

sim::Scene headset_of(const char* scene) {
  return without_eyelids(sim::load_scene_file(test::source_path(scene)));
}

/// The slipped eye at a gaze, seen through the headset: its exact labels, `minor_bias_px` added to
/// the ellipse's minor semi-axis (a tracker's bias).
GazeObservation frame(const sim::Scene& headset, const Rotation& r, sim::Scene& truth, double minor_bias_px = 0.0) {
  truth = posed(headset, r);
  truth.eye.center_in_hmd += kSlip;
  GazeObservation o = test::observe(truth);
  o.pupil.semi_minor += minor_bias_px;
  return o;
}

double angle_deg(const optics::Vec3& a, const optics::Vec3& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * kDeg;
}

TEST(PupilEyeModel, FindsASlippedCentreFromThePupilsAloneOnBothEyes) {
  for (const char* scene : {"scenes/stengel2015.json", "scenes/stengel2015-left.json"}) {
    const sim::Scene headset = headset_of(scene);
    const ModelGazeSolver solver(headset);
    PupilEyeModel model(solver);
    for (int i = 0; i < 12; ++i) {
      sim::Scene truth;
      const GazeObservation o = frame(headset, kGazes[i], truth);
      const ModelGaze g = model.track(o);
      SCOPED_TRACE(testing::Message() << scene << ", frame " << i);
      ASSERT_TRUE(g.solved) << g.why;
      EXPECT_FALSE(g.center_from_glints);
      EXPECT_TRUE(g.glint_led.empty() || g.glints_used == 0);  // the glints were not looked at
      const double centre = (g.eye_center_in_hmd - truth.eye.center_in_hmd).norm();
      const double gaze = angle_deg(g.visual_axis, truth.eye.visual_axis_in_hmd());
      if (i < 5) {  // before min_frames: the headset file's centre, off by the slip (degrees of gaze)
        EXPECT_EQ(g.window_frames, 0);
        EXPECT_NEAR((g.eye_center_in_hmd - headset.eye.center_in_hmd).norm(), 0.0, 1e-12);
        EXPECT_GT(gaze, 3.0);
      } else {
        // The labels' ellipse is fitted to an imaged contour that is not quite an ellipse through
        // cornea and lens (up to 0.011 mm rms in the pupil plane), and the pupils place the depth
        // weakly (below): measured up to 0.12 mm, 0.076° and 0.0063 mm of diameter; the bounds leave 1.5×.
        EXPECT_GT(g.window_frames, 0);  // the frames the last refit used, outliers left out
        EXPECT_LE(g.window_frames, i + 1);
        EXPECT_LT(centre, 0.185);
        EXPECT_LT(gaze, 0.115);
        EXPECT_NEAR(g.pupil_diameter_mm, 2.0 * truth.eye.pupil_radius, 0.0095);
      }
    }
    EXPECT_TRUE(model.refitted());
  }
}

// A fixation's pupils (all at one gaze) do not place the centre: it stays where it started.
TEST(PupilEyeModel, AFixationLeavesTheCentreAtItsStart) {
  const sim::Scene headset = headset_of("scenes/stengel2015.json");
  const ModelGazeSolver solver(headset);
  const optics::Vec3 start = headset.eye.center_in_hmd + optics::Vec3(0.2, 0.0, 0.0);
  PupilEyeModel model(solver, {}, start);
  sim::Scene truth;
  const GazeObservation o = frame(headset, {4.0, -3.0}, truth);
  for (int i = 0; i < 10; ++i) {
    const ModelGaze g = model.track(o);
    ASSERT_TRUE(g.solved) << g.why;
    EXPECT_EQ(g.window_frames, 0);
  }
  EXPECT_FALSE(model.refitted());
  EXPECT_NEAR((model.center_in_hmd() - start).norm(), 0.0, 1e-12);
}

// The physics of pupils alone: the rotation's angle comes from the ellipse's foreshortening, so a
// bias of its minor axis by 0.2 px (under 1 % of it) moves the refitted centre by about a
// millimetre, nearly all along the depth (HMD z); measured 1.31 mm (z −1.29) right, 1.14 mm
// (z −1.13) left. Checked: more than 0.5 mm, and its depth part more than 3× the rest.
TEST(PupilEyeModel, AMinorAxisBiasMovesTheCentreAlongTheDepth) {
  for (const char* scene : {"scenes/stengel2015.json", "scenes/stengel2015-left.json"}) {
    const sim::Scene headset = headset_of(scene);
    const ModelGazeSolver solver(headset);
    PupilEyeModelOptions options;
    options.refit_every = 1;
    PupilEyeModel model(solver, options);
    sim::Scene truth;
    for (const Rotation& r : kGazes) model.track(frame(headset, r, truth, 0.2));
    const optics::Vec3 e = model.center_in_hmd() - truth.eye.center_in_hmd;
    SCOPED_TRACE(testing::Message() << scene << ": " << e.transpose());
    // And what a centre held 1 mm off costs a frame's gaze (at 10°, 5°): measured 5.2–5.6° across
    // the depth (HMD x, y), 1.4–1.7° along it (z); checked: along it under half of across it.
    double cost[3];
    for (int axis = 0; axis < 3; ++axis) {
      sim::Scene at;
      const GazeObservation o = frame(headset, {10.0, 5.0}, at);
      optics::Vec3 held = at.eye.center_in_hmd;
      held[axis] += 1.0;
      const ModelGaze h = solver.solve(o, held, true);
      ASSERT_TRUE(h.solved) << h.why;
      cost[axis] = angle_deg(h.visual_axis, at.eye.visual_axis_in_hmd());
    }
    EXPECT_LT(cost[2], 0.5 * std::min(cost[0], cost[1]));
    EXPECT_GT(e.norm(), 0.5);
    EXPECT_GT(std::abs(e.z()), 3.0 * e.head<2>().norm());
  }
}

// A frame whose ellipse the tracker got wrong (a lid or a glint bent it: here 1.5 px too wide and
// 2 px off) is left out of the refit, and the centre stays where the good frames put it: measured
// 0.119 mm with it left out (and one more frame), 1.02 mm with every frame kept.
TEST(PupilEyeModel, AFrameWithAWrongEllipseIsLeftOut) {
  const sim::Scene headset = headset_of("scenes/stengel2015.json");
  const ModelGazeSolver solver(headset);
  const auto run = [&](double outlier_ratio, int* outliers) {
    PupilEyeModelOptions options;
    options.refit_every = 1;
    options.outlier_ratio = outlier_ratio;
    PupilEyeModel model(solver, options);
    sim::Scene truth;
    for (int i = 0; i < 12; ++i) {
      GazeObservation o = frame(headset, kGazes[i], truth);
      if (i == 3) {
        o.pupil.semi_major += 1.5;
        o.pupil.center.x() += 2.0;
      }
      model.track(o);
    }
    *outliers = model.outliers();
    return (model.center_in_hmd() - truth.eye.center_in_hmd).norm();
  };
  int left_out = 0, kept_all = 0;
  const double trimmed = run(3.0, &left_out), untrimmed = run(1e9, &kept_all);
  EXPECT_GE(left_out, 1);
  EXPECT_EQ(kept_all, 0);
  EXPECT_LT(trimmed, 0.185);  // the bound of the clean recording above
  EXPECT_GT(untrimmed, 2.0 * trimmed);
}

TEST(PupilEyeModel, OptionsNameTheRuleTheyBreak) {
  const auto why = [](auto change) {
    PupilEyeModelOptions o;
    change(o);
    return o.validate();
  };
  EXPECT_EQ(PupilEyeModelOptions{}.validate(), "");
  EXPECT_NE(why([](auto& o) { o.window = 2; }).find("window"), std::string::npos);
  EXPECT_NE(why([](auto& o) { o.min_frames = 31; }).find("min_frames"), std::string::npos);
  EXPECT_NE(why([](auto& o) { o.refit_every = 0; }).find("refit_every"), std::string::npos);
  EXPECT_NE(why([](auto& o) { o.min_spread_deg = -1.0; }).find("min_spread_deg"), std::string::npos);
  EXPECT_NE(why([](auto& o) { o.prior_sigma_mm = std::nan(""); }).find("prior_sigma_mm"), std::string::npos);
  EXPECT_NE(why([](auto& o) { o.huber_sigma = 0.0; }).find("huber_sigma"), std::string::npos);
  EXPECT_NE(why([](auto& o) { o.outlier_ratio = 1.0; }).find("outlier_ratio"), std::string::npos);
  const ModelGazeSolver solver(headset_of("scenes/stengel2015.json"));
  PupilEyeModelOptions bad;
  bad.window = 1;
  EXPECT_THROW(PupilEyeModel(solver, bad), InputError);
}

// A pinhole eye model's frame (the camera through the hot mirror, the lens left out): a point on
// a pixel's ray traced back through the mirror alone projects to that pixel again.
TEST(PupilEyeModel, TheCameraThroughTheMirrorIsTheFrameOfAPinholeEyeModel) {
  const sim::Scene headset = headset_of("scenes/stengel2015.json");
  ModelGazeOptions no_lens;
  no_lens.through_lens = false;
  const ModelGazeSolver mirror_only(headset, no_lens);
  const Eigen::Matrix4d m = camera_from_hmd_through_mirror(headset);
  EXPECT_NEAR((m.topLeftCorner<3, 3>().determinant()), -1.0, 1e-12);  // a reflection
  for (const optics::Vec2& px : {optics::Vec2(320, 240), optics::Vec2(100, 60), optics::Vec2(560, 400)}) {
    const std::optional<optics::Ray> ray = mirror_only.eye_side_ray(px);
    ASSERT_TRUE(ray);
    const Eigen::Vector4d p = m * ray->at(40.0).homogeneous();
    const std::optional<optics::Vec2> back = headset.camera.intrinsics.project(p.head<3>());
    ASSERT_TRUE(back);
    EXPECT_LT((*back - px).norm(), 1e-6) << px.transpose();
  }
}

}  // namespace
}  // namespace hmd::calib
