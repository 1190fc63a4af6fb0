// The user calibration (calib/user_calibration.hpp) on exact labels: a user whose kappa, cornea,
// eye size and seat in the headset differ from the headset's eye looks at the fixation targets; the
// fit through the headset's optics recovers them, and the model-based gaze with the fitted user
// then reaches held-out targets.
#include "hmd/calib/user_calibration.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "hmd/calib/gaze_eval.hpp"
#include "hmd/calib/gaze_lut_build.hpp"
#include "hmd/core/error.hpp"
#include "hmd/sim/labels.hpp"
#include "hmd/sim/scene_file.hpp"
#include "gaze_test_support.hpp"
#include "test_support.hpp"

namespace hmd::calib {
namespace {

using test::observe;

/// The user: kappa 3.0° / 0.5° (headset 5 / 1.5), cornea 7.45 mm (7.72), apex 14.1 mm (13.5),
/// seated (0.7, −0.4, 0.9) mm from the headset file's eye.
sim::UserEye drawn_user(const sim::Eye& eye) {
  sim::UserEye u = sim::user_of(eye);
  u.kappa_horizontal_deg = 3.0;
  u.kappa_vertical_deg = 0.5;
  u.cornea_radius_mm = 7.45;
  u.apex_distance_mm = 14.1;
  u.eye_center_in_hmd += optics::Vec3(0.7, -0.4, 0.9);
  return u;
}

std::vector<Fixation> look_at(const sim::Scene& truth, const std::vector<optics::Vec2>& targets) {
  std::vector<Fixation> out;
  for (const optics::Vec2& t : targets) {
    const std::optional<Rotation> r = rotation_for_target(truth, t, {});
    EXPECT_TRUE(r.has_value());
    if (r) out.push_back(Fixation{observe(posed(truth, *r)), t});
  }
  return out;
}

class UserCalibrationOnBothEyes : public testing::TestWithParam<const char*> {};

TEST_P(UserCalibrationOnBothEyes, RecoversKappaCorneaApexAndSeatFromNineExactFixations) {
  const sim::Scene headset = without_eyelids(sim::load_scene_file(test::source_path(GetParam())));
  const sim::UserEye want = drawn_user(headset.eye);
  const sim::Scene truth = sim::with_user(headset, want);
  const std::vector<optics::Vec2> targets = fixation_targets(headset, 9);
  ASSERT_EQ(targets.size(), 9u);
  const UserCalibration c = calibrate_user(headset, look_at(truth, targets));
  EXPECT_EQ(c.frames_used, 9);
  const sim::UserEye& got = c.user;
  // Exact labels: what remains is the ellipse fitted to a pupil contour that is not quite one
  // (model_gaze_test) and the population prior's pull (kappa 2° from its mean at σ 0.09° against
  // 1.5°: 0.007°). Measured: kappa 0.013° / 0.006°, cornea 0.002 mm, apex 0.002 mm, centre
  // 0.014 mm, fixations 0.008° rms; the bounds leave 3×.
  EXPECT_NEAR(got.kappa_horizontal_deg, want.kappa_horizontal_deg, 0.04);
  EXPECT_NEAR(got.kappa_vertical_deg, want.kappa_vertical_deg, 0.04);
  EXPECT_NEAR(got.cornea_radius_mm, want.cornea_radius_mm, 0.006);
  EXPECT_NEAR(got.apex_distance_mm, want.apex_distance_mm, 0.006);
  EXPECT_LT((got.eye_center_in_hmd - want.eye_center_in_hmd).norm(), 0.04);
  EXPECT_LT(c.fixation_rms_deg, 0.025);
  // Each 1σ is a fraction of the population's spread and covers the error found.
  EXPECT_LT(got.sigma.kappa_horizontal_deg, 0.3);
  EXPECT_LT(got.sigma.cornea_radius_mm, 0.05);
  EXPECT_LT(got.sigma.apex_distance_mm, 0.1);
  EXPECT_GT(got.sigma.kappa_horizontal_deg, std::abs(got.kappa_horizontal_deg - want.kappa_horizontal_deg));
  std::vector<double> before;
  for (const FixationFit& f : c.fixations) {
    EXPECT_TRUE(f.used) << f.why;
    EXPECT_GE(f.glints_used, 15);
    before.push_back(f.before_deg);
  }
  std::nth_element(before.begin(), before.begin() + 4, before.end());
  EXPECT_GT(before[4], 1.5);  // the headset's eye misses the targets by 2° (median)

  // Held-out targets (a 4 × 4 grid within ±12°): the model-based gaze with the fitted user.
  const ModelGazeSolver fitted(sim::with_user(headset, got)), nominal(headset);
  for (const Fixation& f : look_at(truth, fixation_targets(headset, 16, 12.0))) {
    const ModelGaze g = fitted.solve(f.observation), h = nominal.solve(f.observation);
    ASSERT_TRUE(g.solved && g.display_px && h.solved && h.display_px);
    EXPECT_LT((*g.display_px - f.target_px).norm(), 0.1 * (*h.display_px - f.target_px).norm());
  }
}

INSTANTIATE_TEST_SUITE_P(Scenes, UserCalibrationOnBothEyes,
                         testing::Values("scenes/stengel2015.json", "scenes/stengel2015-left.json"));

TEST(UserCalibration, RefusesTooFewFramesAndBadTargetCounts) {
  const sim::Scene headset = without_eyelids(sim::load_scene_file(test::source_path("scenes/stengel2015.json")));
  EXPECT_THROW(fixation_targets(headset, 7), ParameterError);
  EXPECT_THROW(fixation_targets(headset, 36), ParameterError);
  EXPECT_EQ(fixation_targets(headset, 5).size(), 5u);
  std::vector<Fixation> three = look_at(headset, fixation_targets(headset, 4));
  three.pop_back();
  EXPECT_THROW(calibrate_user(headset, three), InputError);
}

// The population of docs/calibration.md, "Users": 4000 draws have its means (within 4 standard
// errors) and spreads (within 5 %: the sd's standard error is 1.1 %, the ±3σ clamp takes 1.4 %),
// none beyond 3σ, and the apex distance moves with the eyeball.
TEST(UserPopulation, DrawsTheDocumentedDistributions) {
  const sim::Scene headset = sim::load_scene_file(test::source_path("scenes/stengel2015.json"));
  const sim::UserPopulation p;
  const int n = 4000;
  struct Stat {
    double mean, sd, sum = 0.0, sum2 = 0.0;
  };
  Stat stats[] = {{p.kappa_horizontal_deg, p.kappa_horizontal_sd}, {p.kappa_vertical_deg, p.kappa_vertical_sd},
                  {p.cornea_radius_mm, p.cornea_radius_sd}, {p.eyeball_radius_mm, p.eyeball_radius_sd}};
  for (int seed = 0; seed < n; ++seed) {
    const sim::UserEye u = sim::draw_user(headset.eye, static_cast<std::uint64_t>(seed));
    const double eyeball = u.apex_distance_mm - headset.eye.apex_distance + headset.eye.eyeball_radius;
    const double v[] = {u.kappa_horizontal_deg, u.kappa_vertical_deg, u.cornea_radius_mm, eyeball};
    for (int k = 0; k < 4; ++k) {
      EXPECT_LE(std::abs(v[k] - stats[k].mean), 3.0 * stats[k].sd + 1e-12);
      stats[k].sum += v[k];
      stats[k].sum2 += v[k] * v[k];
    }
    EXPECT_EQ(u.eye_center_in_hmd, headset.eye.center_in_hmd);
  }
  for (const Stat& st : stats) {
    const double mean = st.sum / n, sd = std::sqrt(st.sum2 / n - mean * mean);
    EXPECT_NEAR(mean, st.mean, 4.0 * st.sd / std::sqrt(n));
    EXPECT_NEAR(sd, st.sd, 0.05 * st.sd);
  }
  EXPECT_EQ(sim::draw_user(headset.eye, 7).kappa_horizontal_deg, sim::draw_user(headset.eye, 7).kappa_horizontal_deg);
}

}  // namespace
}  // namespace hmd::calib
