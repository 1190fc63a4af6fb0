// The display correction traced from a headset (calib/display_distortion.hpp): the chief rays against
// paraxial theory and the scene's symmetry, the mesh against the exact trace.
#include "hmd/calib/display_distortion.hpp"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "hmd/calib/gaze_lut_build.hpp"
#include "hmd/optics/system.hpp"
#include "hmd/sim/scene_file.hpp"
#include "test_support.hpp"

namespace hmd::calib {
namespace {

/// The bundled right eye without its hot mirror: eye, lens and display on one axis (x = 32 mm).
sim::Scene on_axis() {
  sim::Scene s = without_eyelids(sim::load_scene_file(test::source_path("scenes/stengel2015.json")));
  s.mirror.present = false;
  return s;
}

TEST(DisplayDistortion, NearTheAxisTheChiefRayFollowsParaxialTheory) {
  // Thick lens by its principal planes (power Φ), display at distance a behind H', the eye's
  // paraxial entrance pupil at b in front of H. The ray from display height y0 that reaches the
  // pupil's centre has slope u = −y0 (1 − bΦ) / (a + b − abΦ), and towards the eye u − Φ (y0 + a u).
  const sim::Scene s = on_axis();
  const double w = 540.0;
  const auto lens = optics::paraxial(s.lens.optics, w);
  const auto eye = optics::paraxial(s.eye.optics, w);
  ASSERT_TRUE(lens && eye && eye->entrance_pupil_mm);
  const double vertex_hmd_z = s.lens.hmd_from_lens.translation().z();  // eye-side vertex, lens z = 0
  const double z_h = lens->front_principal_mm;
  const double z_h2 = s.lens.optics.vertex_z(static_cast<size_t>(lens->last_powered_surface)) + lens->rear_principal_mm;
  const double apex_hmd_z = s.eye.center_in_hmd.z() - s.eye.apex_distance;
  const double pupil_lens_z = vertex_hmd_z - (apex_hmd_z + *eye->entrance_pupil_mm);
  const double display_lens_z = vertex_hmd_z - s.display.hmd_from_display.translation().z();
  const double phi = 1.0 / lens->efl_mm, a = display_lens_z - z_h2, b = z_h - pupil_lens_z;
  const ChiefRayTracer t(s, w);
  for (const double y0 : {0.02, -0.05}) {
    const double u = -y0 * (1 - b * phi) / (a + b - a * b * phi), u_eye = u - phi * (y0 + a * u);
    const auto ray = t.solve({0.0, y0}, t.straight_aim({0.0, y0}));
    ASSERT_TRUE(ray);
    // Paraxial to O(y0²): 1e-4 relative at 0.05 mm of a 44 mm focal length.
    EXPECT_NEAR(ray->tangent.y() / -u_eye, 1.0, 1e-4) << y0;
    EXPECT_NEAR(ray->tangent.x(), 0.0, 1e-12);
  }
}

TEST(DisplayDistortion, TheChiefRaysHaveTheSceneSymmetry) {
  // The bundled scene (hot mirror included, tilted about y) is symmetric in y → −y.
  const sim::Scene s = without_eyelids(sim::load_scene_file(test::source_path("scenes/stengel2015.json")));
  const ChiefRayTracer t(s, 610.0);
  const auto up = t.solve({4.0, 9.0}, t.straight_aim({4.0, 9.0})), down = t.solve({4.0, -9.0}, t.straight_aim({4.0, -9.0}));
  ASSERT_TRUE(up && down);
  EXPECT_NEAR(up->tangent.x(), down->tangent.x(), 1e-12);
  EXPECT_NEAR(up->tangent.y(), -down->tangent.y(), 1e-12);
  EXPECT_TRUE(up->visible);
  // The lens disperses: blue is bent more than red, so blue's view of the same point is wider.
  const ChiefRayTracer blue(s, 465.0);
  const auto b = blue.solve({4.0, 9.0}, up->aim);
  ASSERT_TRUE(b);
  EXPECT_GT(std::abs(b->tangent.y()), std::abs(up->tangent.y()));
}

TEST(DisplayDistortion, TheMeshIsTheExactTraceAtItsVerticesAndTheFovBoundsItsView) {
  const sim::Scene s = without_eyelids(sim::load_scene_file(test::source_path("scenes/stengel2015.json")));
  DistortionOptions o;
  o.columns = o.rows = 17;
  o.gaze_samples = 4;
  DistortionBuildReport report;
  const gaze_lut::DisplayCorrection c = build_display_correction(s, 7, o, &report);
  EXPECT_EQ(report.meshes, 5);
  EXPECT_GT(report.visible, 20);
  const RayGrid exact = trace_grid(posed(s, {0.0, 0.0}), o.wavelengths_nm, {c.mesh.xs[8], c.mesh.xs[5]}, {c.mesh.ys[8], c.mesh.ys[8]});
  for (int k = 0; k < 2; ++k)
    for (int ch = 0; ch < 3; ++ch) {
      ASSERT_TRUE(exact[ch][k]);
      const Eigen::Vector2d uv = c.mesh.at(k == 0 ? 8 : 5, 8, ch);
      EXPECT_LT((c.fov.tangent_of_uv(uv) - exact[ch][k]->tangent).norm(), 1e-12);
      EXPECT_GT(uv.minCoeff(), 0.0);
      EXPECT_LT(uv.maxCoeff(), 1.0);
    }
  // A gaze node's blend is that node's mesh.
  const gaze_lut::DisplayCorrectionQuery q(c);
  EXPECT_LT((q.uv({0.4, 0.55}, 30.0, -30.0)[1] - gaze_lut::interpolate_mesh(c.gaze_meshes[1], {0.4, 0.55}, 1)).norm(), 1e-15);
}

TEST(DisplayDistortion, TheEvaluationOfAMeshOnItsOwnHeadsetShrinksWithTheGrid) {
  // Linear interpolation: the residual falls about as the cell's area, so a 4x finer grid leaves
  // about 1/16 of it (more than 1/8 guards against a wrong triangle rule).
  const sim::Scene s = without_eyelids(sim::load_scene_file(test::source_path("scenes/stengel2015.json")));
  DistortionEvalOptions e;
  e.columns = e.rows = 12;
  e.gazes = 0;
  double median[2];
  for (int k = 0; k < 2; ++k) {
    DistortionOptions o;
    o.columns = o.rows = k == 0 ? 9 : 33;
    median[k] = evaluate_display_correction(s, build_display_correction(s, 1, o), e).mesh_regular.arcmin[1].median;
  }
  EXPECT_GT(median[0], 0.0);
  EXPECT_LT(median[1], median[0] / 8.0) << median[0] << " " << median[1];
}

TEST(DisplayDistortion, ReadCubicallyThe65GridMeetsTheIssuesGoals) {
  // Issue 21: ≤ 0.3 arcmin for the 65 × 65 mesh, ≤ 1 arcmin for the gaze blend over ±30° (the
  // bundled lens, regular field, worst colour; measured 0.11 / 0.25 arcmin p95 / max, and 0.38 /
  // 0.95 with the forward maps inverted where the lens's fold moves with the gaze: 7.2 without).
  // The GPU's linear read of the same vertices leaves about 2.4 arcmin p95 (docs/distortion.md).
  const sim::Scene s = without_eyelids(sim::load_scene_file(test::source_path("scenes/stengel2015.json")));
  DistortionOptions o;
  o.gaze_samples = 25;
  const DistortionEvaluation e = evaluate_display_correction(s, build_display_correction(s, 1, o), {});
  const auto worst = [](const std::array<Spread, 3>& a, double Spread::*f) { return std::max({a[0].*f, a[1].*f, a[2].*f}); };
  EXPECT_GT(e.mesh_cubic_regular.arcmin[1].count, 400);
  EXPECT_LT(worst(e.mesh_cubic_regular.arcmin, &Spread::max), 0.3);
  EXPECT_LT(worst(e.mesh_cubic_regular.arcmin, &Spread::p95), worst(e.mesh_regular.arcmin, &Spread::p95) / 10.0);
  EXPECT_LT(worst(e.gaze_blend_cubic_regular.arcmin, &Spread::max), 1.0);
  EXPECT_LT(e.mesh_cubic_regular.lateral_colour_px.max, 0.3);
}

TEST(DisplayDistortion, BadOptionsNameTheRule) {
  DistortionOptions o;
  o.gaze_samples = 10;
  EXPECT_NE(o.validate().find("square"), std::string::npos);
  o = {};
  o.wavelengths_nm[2] = 850.0;
  EXPECT_NE(o.validate().find("visible"), std::string::npos);
  o = {};
  o.columns = 1;
  EXPECT_NE(o.validate().find("grid"), std::string::npos);
}

}  // namespace
}  // namespace hmd::calib
