// Scene files and exact labels: the bundled headset loads; bad scenes and overrides give their own
// errors; labels agree with the optics (forward re-trace) and, with every index set to 1, with the
// plain perspective projection of the pupil circle seen in the hot mirror.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "hmd/core/error.hpp"
#include "hmd/optics/specular_path.hpp"
#include "hmd/sim/labels.hpp"
#include "hmd/sim/scene_file.hpp"
#include "test_support.hpp"

namespace hmd::sim {
namespace {

const std::string kScene = test::source_path("scenes/stengel2015.json");

Scene load(const std::vector<std::string>& overrides = {}) {
  return load_scene_file(kScene, overrides);
}

std::string scene_error(const std::vector<std::string>& overrides) {
  try {
    load(overrides);
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
    return e.what();
  }
  return "";
}

#define EXPECT_SCENE_ERROR(overrides, ...) test::expect_contains_all(scene_error(overrides), {__VA_ARGS__})

TEST(Scene, DefaultHeadsetLoads) {
  const Scene s = load();
  EXPECT_EQ(s.leds.count, 25);
  EXPECT_DOUBLE_EQ(2 * s.leds.radius, 37.0);
  EXPECT_EQ(s.camera.intrinsics.width, 640);
  EXPECT_NEAR(s.camera.intrinsics.fx, 400.0 / std::tan(28.0 * std::numbers::pi / 180.0), 1e-9);
  // Looking straight ahead the optical axis is the HMD's −z, the eye's frame is right-handed.
  EXPECT_NEAR((s.eye.optical_axis_in_hmd() - Vec3(0, 0, -1)).norm(), 0.0, 1e-15);
  EXPECT_NEAR(s.eye.hmd_from_eye().linear().determinant(), 1.0, 1e-15);
  // Kappa: the right eye's visual axis turns nasally (−x) and up by 5° and 1.5°.
  const Vec3 v = s.eye.visual_axis_in_hmd();
  EXPECT_LT(v.x(), 0.0);
  EXPECT_GT(v.y(), 0.0);
  EXPECT_NEAR(std::acos(-v.z()), std::hypot(5.0, 1.5) * std::numbers::pi / 180.0, 2e-4);
  // The corneal apex sits apex_distance in front of the rotation centre.
  const Vec3 apex = s.eye.hmd_from_eye() * s.eye.eye_from_system() * Vec3::Zero();
  EXPECT_NEAR((apex - Vec3(32, 0, 65)).norm(), 0.0, 1e-12);
}

TEST(Scene, OverridesChangeTheScene) {
  const Scene s = load({"eye.yaw_deg=20", "eye.pupil_diameter_mm=6", "eye.center_mm.2=80"});
  EXPECT_NEAR(s.eye.yaw, 20.0 * std::numbers::pi / 180.0, 1e-15);
  EXPECT_DOUBLE_EQ(s.eye.pupil_radius, 3.0);
  EXPECT_DOUBLE_EQ(s.eye.center_in_hmd.z(), 80.0);
  EXPECT_GT(s.eye.optical_axis_in_hmd().x(), 0.0);  // positive yaw looks to the wearer's right (+x)
}

TEST(Scene, BadScenesAndOverrides) {
  EXPECT_SCENE_ERROR({"eye.yaw_deg=abc"}, "--set eye.yaw_deg=abc: /eye/yaw_deg: expected a number");
  EXPECT_SCENE_ERROR({"eye.yaw_dg=3"}, "/eye/yaw_dg: unknown key");
  EXPECT_SCENE_ERROR({"eye.pupil_diameter_mm=13"}, "must be smaller than the iris");
  EXPECT_SCENE_ERROR({"eye.pupil_diameter_mm=-1"}, "pupil_diameter_mm must be > 0");
  EXPECT_SCENE_ERROR({"eye.system=\"eyes/none.json\""}, "/eye/system", "does not exist");
  EXPECT_SCENE_ERROR({"headset.led_ring.wavelength_nm=2000"}, "/headset/led_ring/wavelength_nm",
                     "outside medium");
  EXPECT_SCENE_ERROR({"headset.camera.resolution_px=[640]"}, "/headset/camera/resolution_px",
                     "[width, height]");
  EXPECT_SCENE_ERROR({"headset.camera.look_at_mm=[70.225, 0.0, 46.2]"}, "must differ from position_mm");
  EXPECT_SCENE_ERROR({"headset.hot_mirror.coating={\"max_reflectance\": 2}"}, "/headset/hot_mirror/coating",
                     "max_reflectance must lie in [0, 1]");
  EXPECT_SCENE_ERROR({"format=\"hmdsim.scene/9\""}, "unsupported format");
  EXPECT_SCENE_ERROR({"nothing.x=1"}, "/nothing does not exist");
  EXPECT_SCENE_ERROR({"eye.center_mm.5=1"}, "is not an element of the array");
  EXPECT_SCENE_ERROR({"no-equals-sign"}, "expected key.path=value");
  EXPECT_SCENE_ERROR({"eye.cornea_medium=\"unobtainium\""}, "unknown medium");
}

TEST(Scene, FileErrorsNameTheFile) {
  const std::string bad = test::write_temp("scene_bad.json", "{\"format\": \"hmdsim.scene/1\", \"name\": 3}");
  try {
    load_scene_file(bad);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("scene_bad.json:1:38: /name: expected a string"), std::string::npos)
        << e.what();
  }
}

double distance_to_ray(const optics::Ray& ray, const Vec3& p) {
  const Vec3 v = p - ray.origin;
  return (v - v.dot(ray.direction) * ray.direction).norm();
}

TEST(Labels, PupilEdgePixelsTraceBackOntoThePupilCircle) {
  // Forward check of every label: the ray through the labelled pixel, traced camera → mirror → lens
  // → cornea, passes within 1e-6 mm of the pupil circle's plane point at the pupil radius.
  for (const char* gaze : {"eye.yaw_deg=0", "eye.yaw_deg=25", "eye.pitch_deg=-20"}) {
    const Scene s = load({gaze});
    const Labels labels = compute_labels(s);
    ASSERT_EQ(labels.pupil_edge_unsolved, 0) << gaze;
    ASSERT_TRUE(labels.pupil_ellipse) << gaze;
    const optics::Chain chain = camera_to_eye_chain(s, false);
    const Pose hmd_from_system = s.eye.hmd_from_eye() * s.eye.eye_from_system();
    const Pose system_from_hmd = hmd_from_system.inverse();
    for (size_t k = 0; k < labels.pupil_edge_px.size(); ++k) {
      ASSERT_TRUE(labels.pupil_edge_px[k]);
      const auto ray_in_camera = s.camera.intrinsics.pixel_ray(*labels.pupil_edge_px[k]);
      ASSERT_TRUE(ray_in_camera);
      const optics::ChainTrace t =
          optics::trace_chain(chain, optics::transform(s.camera.hmd_from_camera, *ray_in_camera));
      ASSERT_EQ(t.status, optics::TraceStatus::kOk);
      // Where the final ray meets the pupil plane (system frame z = pupil_plane_z()).
      const optics::Ray in_system = optics::transform(system_from_hmd, t.ray);
      const double along = (s.eye.pupil_plane_z() - in_system.origin.z()) / in_system.direction.z();
      const Vec3 hit = in_system.at(along);
      EXPECT_NEAR(std::hypot(hit.x(), hit.y()), s.eye.pupil_radius, 1e-6) << gaze << " point " << k;
      const double phi =
          2 * std::numbers::pi * static_cast<double>(k) / static_cast<double>(labels.pupil_edge_px.size());
      EXPECT_NEAR(std::remainder(std::atan2(hit.y(), hit.x()) - phi, 2 * std::numbers::pi), 0.0, 1e-6);
    }
    int visible = 0;
    for (const GlintLabel& g : labels.glints) {
      if (g.occluded) continue;
      ++visible;
      const auto ray_in_camera = s.camera.intrinsics.pixel_ray(*g.position_px);
      const optics::ChainTrace t = optics::trace_chain(
          camera_to_eye_chain(s, true), optics::transform(s.camera.hmd_from_camera, *ray_in_camera));
      ASSERT_EQ(t.status, optics::TraceStatus::kOk);
      EXPECT_LT(distance_to_ray(t.ray, s.leds.led_position_in_hmd(g.led)), 1e-6) << gaze << " LED " << g.led;
    }
    EXPECT_GE(visible, 10) << gaze;
  }
}

TEST(Labels, CameraPathThroughTheLensIsTheReverseOfTheForwardLens) {
  // Light is reversible: the camera's path between hot mirror and eye, reversed and traced through
  // the lens file in its own order (eye side first, System::chain), must come back to the mirror
  // point. This checks the chain's reversal of the lens independently of camera_to_eye_chain.
  const Scene s = load({"eye.yaw_deg=15", "eye.pitch_deg=-8"});
  const Labels labels = compute_labels(s);
  const optics::Chain chain = camera_to_eye_chain(s, false);
  optics::Chain lens = s.lens.optics.chain(s.wavelength_nm);
  for (optics::ChainSurface& c : lens) c.frame_from_surface = s.lens.hmd_from_lens * c.frame_from_surface;
  int checked = 0;
  for (const auto& px : labels.pupil_edge_px) {
    const auto ray = s.camera.intrinsics.pixel_ray(*px);
    std::vector<optics::TraceEvent> events;
    optics::trace_chain(chain, optics::transform(s.camera.hmd_from_camera, *ray), &events);
    ASSERT_EQ(events.size(), chain.size());
    const Vec3 out_of_lens = events[2].direction_after;  // towards the eye, after the eye-side surface
    const optics::Ray back{events[2].point + 3.0 * out_of_lens, -out_of_lens};
    const optics::ChainTrace t = optics::trace_chain(lens, back);
    ASSERT_EQ(t.status, optics::TraceStatus::kOk);
    EXPECT_LT(distance_to_ray(t.ray, events[0].point), 1e-9);
    EXPECT_NEAR(t.ray.direction.dot(-events[0].direction_after), 1.0, 1e-12);
    ++checked;
  }
  EXPECT_EQ(checked, 64);
}

TEST(Labels, GazeMovesThePupilTheRightWay) {
  // The camera's image x is the HMD's +x and its image y the HMD's −y: looking right moves the pupil
  // right in the image, looking up moves it up (smaller y).
  const auto centre = [](const std::vector<std::string>& o) {
    return compute_labels(load(o)).pupil_ellipse->center;
  };
  const optics::Vec2 ahead = centre({}), right = centre({"eye.yaw_deg=15"}),
                     up = centre({"eye.pitch_deg=15"});
  EXPECT_GT(right.x(), ahead.x() + 20.0);
  EXPECT_LT(up.y(), ahead.y() - 20.0);
  EXPECT_GT(load({"eye.pitch_deg=15"}).eye.optical_axis_in_hmd().y(), 0.2);
  // Kappa is nasal for either eye: −x for the right eye, +x for the left.
  EXPECT_LT(load({}).eye.visual_axis_in_hmd().x(), 0.0);
  EXPECT_GT(load({"eye.side=\"left\""}).eye.visual_axis_in_hmd().x(), 0.0);
}

TEST(Labels, GlintsReflectOnTheAnteriorCornea) {
  const Scene s = load({"eye.yaw_deg=10"});
  const Labels labels = compute_labels(s);
  const Pose system_from_hmd = (s.eye.hmd_from_eye() * s.eye.eye_from_system()).inverse();
  int checked = 0;
  for (const GlintLabel& g : labels.glints) {
    if (g.occluded) continue;
    const Vec3 p = system_from_hmd * g.point_in_hmd;
    EXPECT_NEAR(p.z(), optics::sag(s.eye.optics.surfaces[0].surface.shape, p.x() * p.x() + p.y() * p.y()),
                1e-9);
    ++checked;
  }
  EXPECT_GT(checked, 10);
}

TEST(Labels, OcclusionAndVignettingAreReportedNotInvented) {
  // Narrow LEDs (half intensity at 5°) send almost nothing towards the cornea's reflection points,
  // which lie 15–40° off their axes.
  for (const GlintLabel& g : compute_labels(load({"headset.led_ring.emission_half_angle_deg=5"})).glints) {
    EXPECT_LT(g.relative_intensity, 1e-3) << g.led;
  }
  for (const GlintLabel& g : compute_labels(load()).glints) {
    EXPECT_GT(g.relative_intensity, 0.5) << g.led;
  }
  // A camera aimed away: the pupil and glints fall off the sensor.
  const Labels away = compute_labels(load({"headset.camera.look_at_mm=[40, 30, 20]"}));
  EXPECT_FALSE(away.pupil_in_image);
  for (const GlintLabel& g : away.glints) EXPECT_TRUE(g.occluded);
  // Far to the side the lens rim hides part of the pupil: no ellipse is made up from the arc.
  const Labels side = compute_labels(load({"eye.yaw_deg=40"}));
  EXPECT_GT(side.pupil_edge_unsolved, 0);
  EXPECT_LT(side.pupil_edge_unsolved, 64);
  EXPECT_FALSE(side.pupil_ellipse);
  EXPECT_EQ(side.pupil_edge_px.size(), 64u);
  // At 30° the rim hides a few edge points, which are solved through the widened lens: the label
  // keeps the whole pupil, and those points (only those) are hidden.
  const Labels rim = compute_labels(load({"eye.yaw_deg=30"}));
  ASSERT_TRUE(rim.pupil_ellipse);
  EXPECT_EQ(rim.pupil_edge_unsolved, 0);
  EXPECT_GT(rim.pupil_edge_hidden, 0);
  EXPECT_LT(rim.pupil_edge_hidden, 32);
  EXPECT_EQ(compute_labels(load({"eye.yaw_deg=20"})).pupil_edge_hidden, 0);
}

TEST(Scene, ImpossibleLayoutsAreErrors) {
  EXPECT_SCENE_ERROR({"eye.center_mm.2=60"}, "--set eye.center_mm.2=60",
                     "must lie at least 1 mm behind the lens");
  EXPECT_SCENE_ERROR({"headset.led_ring.wavelength_nm=600"}, "the hot mirror reflects only");
  const std::vector<std::string> behind_mirror{"headset.camera.position_mm=[30, 0, 0]",
                                               "headset.camera.look_at_mm=[40, 0, 20]"};
  EXPECT_SCENE_ERROR(behind_mirror, "coated side");
  EXPECT_SCENE_ERROR({"headset.led_ring.count=4294967297"}, "integer out of range");
  EXPECT_SCENE_ERROR({"eye.center_mm.01=1"}, "not a valid array index");
  EXPECT_SCENE_ERROR({"eye.yaw_deg.=5"}, "empty key");
}

TEST(Labels, WithEveryIndexOneThePupilIsThePerspectiveProjectionOfItsCircle) {
  // Cornea, aqueous and lens set to n = 1: nothing refracts, so the apparent pupil is the pupil circle
  // seen straight in the hot mirror, i.e. its mirror image projected by the pinhole camera.
  const Scene s = load({"eye.yaw_deg=18", "eye.pitch_deg=7", "eye.cornea_medium=\"air\"",
                        "eye.aqueous_medium=\"air\"", "headset.lens.medium=\"air\""});
  const Labels labels = compute_labels(s);
  ASSERT_TRUE(labels.pupil_ellipse);
  const Vec3 n = s.mirror.hmd_from_mirror.linear().col(2), o = s.mirror.hmd_from_mirror.translation();
  const Pose hmd_from_system = s.eye.hmd_from_eye() * s.eye.eye_from_system();
  const Pose camera_from_hmd = s.camera.hmd_from_camera.inverse();
  std::vector<optics::Vec2> projected;
  for (int k = 0; k < 360; ++k) {
    const double phi = 2 * std::numbers::pi * k / 360;
    const Vec3 p = hmd_from_system * Vec3(s.eye.pupil_radius * std::cos(phi),
                                          s.eye.pupil_radius * std::sin(phi), s.eye.pupil_plane_z());
    const Vec3 mirrored = p - 2.0 * (p - o).dot(n) * n;
    projected.push_back(*s.camera.intrinsics.project(camera_from_hmd * mirrored));
  }
  const auto reference = optics::fit_ellipse(projected);
  ASSERT_TRUE(reference);
  const optics::Ellipse& e = *labels.pupil_ellipse;
  EXPECT_NEAR((e.center - reference->center).norm(), 0.0, 1e-6);
  EXPECT_NEAR(e.semi_major, reference->semi_major, 1e-6);
  EXPECT_NEAR(e.semi_minor, reference->semi_minor, 1e-6);
  EXPECT_NEAR(std::sin(2 * (e.angle - reference->angle)), 0.0, 1e-6);
  // And the refracting eye differs measurably: the cornea magnifies the pupil (the entrance pupil is
  // ~13 % larger than the real one).
  const Labels real =
      compute_labels(load({"eye.yaw_deg=18", "eye.pitch_deg=7", "headset.lens.medium=\"air\""}));
  EXPECT_GT(real.pupil_ellipse->semi_major / e.semi_major, 1.08);
}

TEST(Labels, PaperEyePresetMagnifiesThePupilLess) {
  // The paper's eye (cornea 1.2, fluid 1.276) refracts less than the Navarro eye, so its entrance
  // pupil, and so the apparent pupil, is smaller: paraxially 1.111× against 1.133× the real pupil
  // (hmdsim optics paraxial), a ratio of 0.98.
  const Labels navarro = compute_labels(load());
  const Labels paper = compute_labels(load({"eye.system=\"eyes/stengel2015.json\""}));
  ASSERT_TRUE(navarro.pupil_ellipse && paper.pupil_ellipse);
  const double ratio = paper.pupil_ellipse->semi_major / navarro.pupil_ellipse->semi_major;
  EXPECT_LT(ratio, 0.99);
  EXPECT_GT(ratio, 0.9);
}

TEST(Labels, LookingAheadAllGlintsAreVisibleAndRingThePupil) {
  const Labels labels = compute_labels(load());
  ASSERT_EQ(labels.glints.size(), 25u);
  std::vector<optics::Vec2> ring;
  for (const GlintLabel& g : labels.glints) {
    EXPECT_FALSE(g.occluded) << g.led << ": " << g.status;
    if (g.position_px) ring.push_back(*g.position_px);
  }
  const auto circle = optics::fit_ellipse(ring);
  ASSERT_TRUE(circle);
  // The glint ellipse surrounds the pupil and is nearly round (paper §4.2: an almost perfect circle
  // when the eye looks along the camera's axis; ours is viewed 10° off-axis through the lens).
  EXPECT_LT((circle->center - labels.pupil_ellipse->center).norm(), 10.0);
  EXPECT_GT(circle->semi_minor / circle->semi_major, 0.9);
  EXPECT_GT(circle->semi_minor, labels.pupil_ellipse->semi_major);
}

}  // namespace
}  // namespace hmd::sim
