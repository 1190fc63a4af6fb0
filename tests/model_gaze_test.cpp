// Model-based gaze (calib/model_gaze.hpp) on exact labels: the eye's pose, the pupil and the gaze
// recovered through the headset's optics, also for an eye that moved after calibration.
#include "hmd/calib/model_gaze.hpp"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "hmd/calib/gaze_eval.hpp"
#include "hmd/calib/gaze_lut_build.hpp"
#include "hmd/sim/labels.hpp"
#include "hmd/sim/scene_file.hpp"
#include "gaze_test_support.hpp"
#include "test_support.hpp"

namespace hmd::calib {
namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;

using test::observe;

struct Case {
  Rotation rotation;
  optics::Vec3 slip_mm;  ///< the eye's offset from where the headset file has it
};

TEST(ModelGaze, RecoversTheEyesPoseFromExactLabelsAlsoAfterASlip) {
  const sim::Scene headset =
      without_eyelids(sim::load_scene_file(test::source_path("scenes/stengel2015.json")));
  const ModelGazeSolver solver(headset);
  for (const Case& c : {Case{{0.0, 0.0}, {0.0, 0.0, 0.0}}, Case{{12.0, -8.0}, {0.0, 0.0, 0.0}},
                        Case{{-15.0, 10.0}, {0.5, -0.8, 1.0}}, Case{{5.0, 15.0}, {-1.0, 0.6, -0.8}}}) {
    sim::Scene truth = posed(headset, c.rotation);
    truth.eye.center_in_hmd += c.slip_mm;
    const GazeObservation o = observe(truth);
    const ModelGaze g = solver.solve(o);
    SCOPED_TRACE(testing::Message() << "yaw " << c.rotation.yaw_deg << ", pitch " << c.rotation.pitch_deg
                                    << ", slip " << c.slip_mm.transpose());
    ASSERT_TRUE(g.solved) << g.why;
    EXPECT_TRUE(g.center_from_glints);
    EXPECT_GE(g.glints_used, 10);
    const double angle = std::acos(std::min(1.0, g.visual_axis.dot(truth.eye.visual_axis_in_hmd()))) * kDeg;
    // The labels' ellipse is fitted to the imaged contour, which is not quite an ellipse through
    // cornea and lens: measured up to 0.0008 mm, 0.0006 deg and 0.0002 mm; the bounds leave 6×.
    EXPECT_LT((g.eye_center_in_hmd - truth.eye.center_in_hmd).norm(), 0.005);
    EXPECT_LT(angle, 0.005);
    EXPECT_NEAR(g.pupil_diameter_mm, 2.0 * truth.eye.pupil_radius, 0.002);
  }
}

// A recording: the centre held at the window's median gives the same pose from the pupil alone,
// and a frame without glints still gets the slipped centre (not the headset file's).
TEST(ModelGaze, ASequenceHoldsTheSlippedCentreThroughFramesWithoutGlints) {
  const sim::Scene headset = without_eyelids(sim::load_scene_file(test::source_path("scenes/stengel2015.json")));
  const ModelGazeSolver solver(headset);
  ModelGazeSequence sequence(solver, 5);
  const optics::Vec3 slip(0.6, -0.9, 1.1);
  const Rotation rotations[] = {{0, 0}, {10, 5}, {-8, -6}, {15, -10}, {-12, 12}, {5, 20}};
  for (int i = 0; i < 6; ++i) {
    sim::Scene truth = posed(headset, rotations[i]);
    truth.eye.center_in_hmd += slip;
    GazeObservation o = observe(truth);
    if (i == 5) o.glints_px.clear();  // a frame whose glints are lost (lashes, a lid)
    const ModelGaze g = sequence.track(o);
    SCOPED_TRACE(testing::Message() << "frame " << i);
    ASSERT_TRUE(g.solved) << g.why;
    EXPECT_EQ(g.window_frames, i < 3 ? 0 : std::min(i, 5));  // the earlier frames' centres
    EXPECT_EQ(g.frame_center_in_hmd.has_value(), i >= 3 && i < 5);
    // Exact labels: the window's centres agree to 1e-3 mm, so does their median (bounds as above).
    EXPECT_LT((g.eye_center_in_hmd - truth.eye.center_in_hmd).norm(), 0.005);
    EXPECT_LT(std::acos(std::min(1.0, g.visual_axis.dot(truth.eye.visual_axis_in_hmd()))) * kDeg, 0.005);
  }
  // Without the sequence, the glint-less frame falls back to the headset file's centre.
  sim::Scene truth = posed(headset, rotations[5]);
  truth.eye.center_in_hmd += slip;
  GazeObservation o = observe(truth);
  o.glints_px.clear();
  const ModelGaze alone = solver.solve(o);
  ASSERT_TRUE(alone.solved);
  EXPECT_FALSE(alone.center_from_glints);
  EXPECT_NEAR((alone.eye_center_in_hmd - headset.eye.center_in_hmd).norm(), 0.0, 1e-12);
}

// The ablations must fail (issue 17): a model without the headset lens, or without the cornea's
// refraction of the pupil, misplaces the eye by degrees on the same exact labels.
TEST(ModelGaze, LeavingOutTheLensOrTheCorneasRefractionCostsDegrees) {
  const sim::Scene headset = without_eyelids(sim::load_scene_file(test::source_path("scenes/stengel2015.json")));
  for (int ablation = 0; ablation < 2; ++ablation) {
    ModelGazeOptions o;
    (ablation == 0 ? o.through_lens : o.corneal_refraction) = false;
    const ModelGazeSolver solver(headset, o);
    double sum = 0.0;
    int n = 0;
    for (const Rotation r : {Rotation{0, 0}, Rotation{12, -8}, Rotation{-15, 10}}) {
      const sim::Scene truth = posed(headset, r);
      const ModelGaze g = solver.solve(observe(truth));
      if (!g.solved) continue;  // a model this wrong may find no pose at all: that fails too
      const double angle = std::acos(std::min(1.0, g.visual_axis.dot(truth.eye.visual_axis_in_hmd()))) * kDeg;
      sum += angle;
      ++n;
    }
    // Measured: 6.0–22.9° without the lens (where the glints match none, the centre stays at the
    // prior), 1.2–3.2° without the cornea's refraction; the full model 0.0006° (above).
    SCOPED_TRACE(ablation == 0 ? "without the lens" : "without the cornea's refraction");
    EXPECT_GT(n == 0 ? 99.0 : sum / n, 1.0);
  }
}

// A slip moves the eye by the inverse of the headset's motion (HMD frame), analytically.
TEST(ModelGaze, ASlipMovesTheEyeByTheInverseMotion) {
  const sim::Scene headset = sim::load_scene_file(test::source_path("scenes/stengel2015.json"));
  HeadsetSlip slip;
  slip.translation_mm = {0.5, -0.8, 1.0};
  EXPECT_LT((slipped(headset, slip).eye.center_in_hmd - (headset.eye.center_in_hmd - slip.translation_mm)).norm(),
            1e-12);
  slip = {};
  slip.yaw_deg = 90.0;  // the headset turned to the right: the eye at +x now lies at +z, and so on
  const optics::Vec3 c = headset.eye.center_in_hmd;
  EXPECT_LT((slipped(headset, slip).eye.center_in_hmd - optics::Vec3(-c.z(), c.y(), c.x())).norm(), 1e-9);
}

}  // namespace
}  // namespace hmd::calib
