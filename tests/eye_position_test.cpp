// Calibration step 6 (docs/calibration.md, "Step 6: eye"): glint features, the characteristic gaze,
// the registration loop, the glint LUT and its file, and the eye located from rendered frames.
#include <cmath>
#include <filesystem>
#include <numbers>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "hmd/tracking/eye_image.hpp"
#include "hmd/calib/eye_registration.hpp"
#include "hmd/calib/glint_features.hpp"
#include "hmd/calib/glint_lut.hpp"
#include "hmd/calib/gaze_eval.hpp"
#include "hmd/gaze_lut/gaze_lut.hpp"
#include "hmd/sim/scene_file.hpp"
#include "test_support.hpp"

namespace hmd {
namespace {

using calib::Vec2;
using optics::Vec3;

sim::Scene headset(const std::vector<std::string>& overrides = {}) {
  return sim::load_scene_file(test::source_path("scenes/stengel2015.json"), overrides);
}

TEST(EyePosition, GlintRingOfASyntheticFrame) {
  // 25 saturated 2 px spots on an ellipse (centre (300.3, 221.7), semi-axes 40 and 36 px), and
  // specks beyond 2.5 pupil radii that must not count. The spots are symmetric, so their centroids
  // are the ellipse's points and the ring is exact up to the spots' pixel sampling (0.05 px).
  cv::Mat frame(480, 640, CV_32FC1, cv::Scalar(0.3));
  const Vec2 centre(300.3, 221.7);
  for (int k = 0; k < 25; ++k) {
    const double t = 2.0 * std::numbers::pi * k / 25;
    const Vec2 p = centre + Vec2(40.0 * std::cos(t), 36.0 * std::sin(t));
    for (int y = -4; y <= 4; ++y)
      for (int x = -4; x <= 4; ++x) {
        const int px = static_cast<int>(std::floor(p.x())) + x, py = static_cast<int>(std::floor(p.y())) + y;
        const double d2 = (Vec2(px, py) - p).squaredNorm();
        frame.at<float>(py, px) = static_cast<float>(std::min(1.0, 0.3 + 1.2 * std::exp(-d2 / 2.0)));
      }
  }
  for (const cv::Point speck : {cv::Point(150, 100), cv::Point(420, 380), cv::Point(200, 400)})
    frame.at<float>(speck) = 1.0f;
  calib::Ellipse pupil;
  pupil.center = centre + Vec2(0.4, -0.2);
  pupil.semi_major = pupil.semi_minor = 30.0;
  const std::optional<calib::GlintFeatures> f = calib::frame_glint_features(frame, pupil);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->glints, 25);
  EXPECT_LT((f->glint_center_px - centre).norm(), 0.05);
  EXPECT_NEAR(f->glint_diameter_px, 76.0, 0.05);
  EXPECT_EQ(f->pupil_center_px, pupil.center);
  EXPECT_FALSE(calib::frame_glint_features(cv::Mat(480, 640, CV_32FC1, cv::Scalar(0.3)), pupil));
}

TEST(EyePosition, TheCharacteristicGazeRingsThePupil) {
  const sim::Scene scene = headset();
  const std::optional<calib::CharacteristicGaze> g = calib::characteristic_gaze(scene);
  ASSERT_TRUE(g);
  EXPECT_LT((g->features.glint_center_px - g->features.pupil_center_px).norm(), 1e-3);
  EXPECT_EQ(g->features.glints, 25);
  // Moving the eye 1 mm to the right (+x) turns the gaze that rings the pupil to the left: the
  // camera axis's mirror image meets the eye from the headset's outer side.
  sim::Scene moved = scene;
  moved.eye.center_in_hmd.x() += 1.0;
  const std::optional<calib::CharacteristicGaze> m = calib::characteristic_gaze(moved);
  ASSERT_TRUE(m);
  EXPECT_LT(m->rotation.yaw_deg, g->rotation.yaw_deg - 0.3);
}

TEST(EyePosition, RegistrationLoopConvergesOnALinearEye) {
  // A model eye: the pupil follows the marker through A, the glint ring by 40 % of that, so
  // c_g − c_p = −0.6·A·(m − m*). With D = A⁻¹ and α = 0.8 the miss shrinks by 1 − 0.48 a step.
  Eigen::Matrix2d a;
  a << -0.9, 0.1, 0.05, 0.7;
  const Vec2 target(330.0, 380.0);
  const auto look = [&](const Vec2& m, int) -> std::optional<calib::GlintFeatures> {
    calib::GlintFeatures f;
    f.pupil_center_px = Vec2(320, 240) + a * (m - target);
    f.glint_center_px = Vec2(320, 240) + 0.4 * a * (m - target);
    return f;
  };
  const calib::Registration r = calib::register_eye(look, a.inverse(), Vec2(319.5, 399.5));
  ASSERT_TRUE(r.converged);
  EXPECT_LT((r.steps.back().marker_px - target).norm(), 0.25 / 0.6 / 0.6);
  EXPECT_LE(r.steps.size(), 8u);
  // A frame without features ends the loop, unconverged.
  const calib::Registration lost = calib::register_eye(
      [](const Vec2&, int) { return std::optional<calib::GlintFeatures>(); }, a.inverse(), Vec2(0, 0));
  EXPECT_FALSE(lost.converged);
  EXPECT_EQ(lost.steps.size(), 1u);
  calib::RegistrationOptions bad;
  bad.alpha = 0.0;
  EXPECT_NE(test::error_of([&] { calib::register_eye(look, a, Vec2(0, 0), bad); }).find("alpha"),
            std::string::npos);
}

TEST(EyePosition, TheLabelTableLocatesHeldOutEyes) {
  // The table on exact labels (no renders): its own interpolation error, on eye positions it was
  // not built from, must be a small part of the goals (0.2 mm eye-to-lens, 0.3 mm position); 0.05 mm.
  const sim::Scene scene = headset();
  calib::GlintLutOptions options;
  options.render_spp = 0;
  const calib::GlintLut lut = calib::build_glint_lut(scene, 42, options);
  EXPECT_EQ(lut.nodes.size(), 125u);
  const calib::GlintLutCheck check = calib::check_glint_lut(scene, lut, 12);
  EXPECT_EQ(check.checked, 12);
  EXPECT_LT(check.max_mm, 0.05);
  // The file round trip, and damage named.
  const std::string path = test::write_temp("glint_lut.json", calib::encode_glint_lut(lut));
  const calib::GlintLut back = calib::read_glint_lut(path, 42);
  ASSERT_EQ(back.nodes.size(), lut.nodes.size());
  EXPECT_EQ(back.nodes[7].features.glint_center_px, lut.nodes[7].features.glint_center_px);
  EXPECT_EQ(back.nodes[7].offset_mm, lut.nodes[7].offset_mm);
  EXPECT_NE(test::error_of([&] { calib::read_glint_lut(path, 43); }).find("not for this headset"),
            std::string::npos);
  std::string text = calib::encode_glint_lut(lut);
  const auto damaged = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    const size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    t.replace(at, from.size(), to);
    return test::error_of([&] { calib::read_glint_lut(test::write_temp("damaged.json", t)); });
  };
  EXPECT_NE(damaged("hmdsim.glint-lut/1", "hmdsim.glint-lut/2").find("/format"), std::string::npos);
  EXPECT_NE(damaged("eye-camera px", "camera px").find("/units"), std::string::npos);
  EXPECT_NE(damaged("\"step_z_mm\": 2.0", "\"step_z_mm\": 3.0").find("whole number of steps"),
            std::string::npos);
  EXPECT_NE(damaged("\"glint_diameter_px\": ", "\"glint_diameter_px\": -").find("must be > 0"),
            std::string::npos);
  text = "{\"format\": \"hmdsim.glint-lut/1\"}";
  EXPECT_NE(
      test::error_of([&] { calib::read_glint_lut(test::write_temp("short.json", text)); }).find("units"),
      std::string::npos);
}

TEST(EyePosition, ARegisteredRenderedEyeMeetsTheGoals) {
  // The eye 0.6, −0.4, 0.7 mm off its nominal centre; the loop on rendered frames (4 spp, noise),
  // then a rendered table round the nominal eye (±1 mm, 27 nodes: a quadratic) inverted.
  const sim::Scene nominal = headset();
  sim::Scene truth = nominal;
  truth.eye.center_in_hmd += Vec3(0.6, -0.4, 0.7);
  const cv::Mat mask = tracking::lens_mask_from_image(
      calib::frame_from_sensor(calib::render_looking_at(truth, {319.5, 399.5}, {}, 1, 9)->image));
  const auto look = [&](const Vec2& marker, int k) -> std::optional<calib::GlintFeatures> {
    const std::optional<calib::LookingAt> seen = calib::render_looking_at(truth, marker, {}, 4, 100 + k);
    if (!seen) return std::nullopt;
    const cv::Mat frame = calib::frame_from_sensor(seen->image);
    const tracking::PupilResult tracked = tracking::track_pupil(frame, mask);
    return tracked.ellipse ? calib::frame_glint_features(frame, *tracked.ellipse) : std::nullopt;
  };
  const calib::Registration r =
      calib::register_eye(look, calib::display_from_image_step(nominal), Vec2(319.5, 399.5));
  ASSERT_TRUE(r.converged);
  calib::GlintLutOptions options;
  options.half_range_xy_mm = options.half_range_z_mm = 1.0;
  options.step_xy_mm = options.step_z_mm = 1.0;
  const calib::GlintLut lut = calib::build_glint_lut(nominal, 1, options);
  ASSERT_EQ(lut.nodes.size(), 27u);
  const calib::EyeLocation loc = calib::locate_eye(lut, *r.steps.back().features, nominal);
  EXPECT_TRUE(loc.inside);
  // The goals: position within 0.3 mm, eye-to-lens distance within 0.2 mm.
  EXPECT_LT((loc.eye_center_mm - truth.eye.center_in_hmd).norm(), 0.3);
  const double along = loc.eye_to_lens_mm - calib::eye_to_lens_distance(nominal, truth.eye.center_in_hmd);
  EXPECT_LT(std::abs(along), 0.2);
  // The first-order 1σ is there and covers the error (within 4σ).
  EXPECT_GT(loc.eye_to_lens_sd_mm, 0.0);
  EXPECT_LT(std::abs(along), 4.0 * loc.eye_to_lens_sd_mm);
}

}  // namespace
}  // namespace hmd
