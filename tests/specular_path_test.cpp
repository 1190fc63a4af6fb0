// The specular-path solver: round trips for refraction chains (pupil edge seen through cornea and
// lens) and reflection chains (glints), and honest failure reports.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "hmd/optics/specular_path.hpp"
#include "hmd/optics/system.hpp"
#include "hmd/sim/system_file.hpp"
#include "test_support.hpp"

namespace hmd::optics {
namespace {

constexpr double kWavelength = 850.0;
constexpr double kRoundTripMm = 1e-6;  // the criterion for the forward re-trace

double distance_to_ray(const Ray& ray, const Vec3& p) {
  const Vec3 v = p - ray.origin;
  return (v - v.dot(ray.direction) * ray.direction).norm();
}

/// Cornea (anterior, posterior) of the Gullstrand–Le Grand eye in the eye frame (apex at 0, +z inwards).
Chain cornea_chain() {
  const System eye = sim::load_system_file(test::source_path("scenes/eyes/gullstrand-legrand.json"));
  Chain chain = eye.chain(kWavelength);
  chain.resize(2);
  return chain;
}

/// The DK1 lens in front of the eye, display side towards the camera: eye-side vertex at z = −15 mm.
Chain lens_then_cornea() {
  const System lens = sim::load_system_file(test::source_path("scenes/lenses/dk1.json"));
  Pose eye_from_lens = Pose::Identity();
  eye_from_lens.translation() = Vec3(0, 0, -15);
  eye_from_lens.linear() = Eigen::AngleAxisd(std::numbers::pi, Vec3::UnitX()).toRotationMatrix();
  const double n_pmma = lens.surfaces[0].medium_after.index(kWavelength);
  Chain chain(2);
  chain[0].surface = lens.surfaces[1].surface;
  chain[0].frame_from_surface = eye_from_lens * Eigen::Translation3d(0, 0, lens.vertex_z(1));
  chain[0].n_before = 1.0;
  chain[0].n_after = n_pmma;
  chain[1].surface = lens.surfaces[0].surface;
  chain[1].frame_from_surface = eye_from_lens;
  chain[1].n_before = n_pmma;
  chain[1].n_after = 1.0;
  for (const ChainSurface& c : cornea_chain()) chain.push_back(c);
  return chain;
}

void expect_round_trip(const Chain& chain, const Vec3& start, const Vec3& target, const PathSolution& s) {
  ASSERT_EQ(s.status, PathStatus::kConverged) << to_string(s.status) << ", miss " << s.miss_distance_mm;
  const ChainTrace forward = trace_chain(chain, Ray{start, s.direction});
  ASSERT_EQ(forward.status, TraceStatus::kOk);
  EXPECT_LT(distance_to_ray(forward.ray, target), kRoundTripMm);
  EXPECT_GT((target - forward.ray.origin).dot(forward.ray.direction), 0.0);  // ahead, not behind
}

TEST(SpecularPath, PupilEdgeThroughTheCornea) {
  const Chain chain = cornea_chain();
  const Vec3 camera(8.0, -6.0, -30.0);
  for (int k = 0; k < 64; ++k) {
    const double phi = 2.0 * std::numbers::pi * k / 64.0;
    const Vec3 edge(2.0 * std::cos(phi), 2.0 * std::sin(phi), 3.6);
    const PathSolution s = solve_specular_path(chain, camera, edge, edge - camera);
    expect_round_trip(chain, camera, edge, s);
    EXPECT_LE(s.miss_distance_mm, 1e-9);
  }
}

TEST(SpecularPath, PupilEdgeThroughTheHeadsetLensAndCornea) {
  const Chain chain = lens_then_cornea();
  const Vec3 camera(0.0, -5.0, -60.0);
  for (int k = 0; k < 32; ++k) {
    const double phi = 2.0 * std::numbers::pi * k / 32.0;
    const Vec3 edge(2.5 * std::cos(phi), 2.5 * std::sin(phi), 3.6);
    const PathSolution s = solve_specular_path(chain, camera, edge, edge - camera);
    expect_round_trip(chain, camera, edge, s);
  }
}

TEST(SpecularPath, GlintsObeyTheLawOfReflection) {
  const Vec3 centre(0.0, 0.0, 7.8);
  ChainSurface cornea;
  cornea.surface = Surface{Sphere{1.0 / 7.8}, Unbounded{}};
  cornea.interaction = Interaction::kReflect;
  const Chain chain{cornea};
  const Vec3 camera(10.0, -12.0, -35.0);
  for (int led = 0; led < 25; ++led) {
    const double phi = 2.0 * std::numbers::pi * led / 25.0;
    const Vec3 light(18.5 * std::cos(phi), 18.5 * std::sin(phi), -12.0);
    const PathSolution s =
        solve_specular_path(chain, camera, light, sphere_reflection_guess(camera, light, centre, 7.8));
    expect_round_trip(chain, camera, light, s);
    // Independent check at the reflection point P: the unit vectors to camera and LED make equal
    // angles with the outward normal, in one plane with it.
    std::vector<TraceEvent> events;
    trace_chain(chain, Ray{camera, s.direction}, &events);
    const Vec3 p = events.at(0).point;
    const Vec3 n = (p - centre).normalized() * -1.0;  // outward from the eye (towards −z)
    const Vec3 to_camera = (camera - p).normalized(), to_light = (light - p).normalized();
    EXPECT_NEAR(to_camera.dot(n), to_light.dot(n), 1e-9);
    EXPECT_NEAR((to_camera + to_light).normalized().cross(n).norm(), 0.0, 1e-9);
  }
}

TEST(SpecularPath, GlintThroughTheLens) {
  // camera → lens → cornea (reflection) → LED on the eye side of the lens holder.
  Chain chain = lens_then_cornea();
  chain.resize(3);
  chain[2].interaction = Interaction::kReflect;
  chain[2].n_after = chain[2].n_before;
  const Vec3 camera(0.0, -5.0, -60.0), centre(0.0, 0.0, 7.8);
  PathSolverOptions options;
  options.search_half_angle_rad = 0.1;
  for (int led = 0; led < 25; ++led) {
    const double phi = 2.0 * std::numbers::pi * led / 25.0;
    const Vec3 light(18.5 * std::cos(phi), 18.5 * std::sin(phi), -13.0);
    const PathSolution s = solve_specular_path(chain, camera, light,
                                               sphere_reflection_guess(camera, light, centre, 7.8), options);
    expect_round_trip(chain, camera, light, s);
  }
}

TEST(SpecularPath, ReportsFailureInsteadOfAWrongAnswer) {
  const Chain chain = cornea_chain();
  // From behind the eye the chain cannot be traversed in order.
  const PathSolution behind_eye = solve_specular_path(chain, Vec3(0, 0, 40), Vec3(2, 0, 3.6), Vec3(0, 0, -1));
  EXPECT_EQ(behind_eye.status, PathStatus::kNoStart);
  // A target in front of the cornea is never reached by a ray that ends inside the eye.
  const PathSolution target_outside =
      solve_specular_path(chain, Vec3(0, 0, -60), Vec3(0.5, 0, -50), Vec3(0, 0, 1));
  EXPECT_EQ(target_outside.status, PathStatus::kTargetBehind);
  // A pupil point far outside the corneal aperture: every path to it leaves the cornea's clear
  // aperture, so the solver cannot converge and says so.
  const PathSolution outside_aperture =
      solve_specular_path(chain, Vec3(0, 0, -30), Vec3(9, 0, 3.6), Vec3(0.2, 0, 1));
  EXPECT_NE(outside_aperture.status, PathStatus::kConverged);
  if (outside_aperture.status == PathStatus::kNoConvergence) {
    EXPECT_GT(outside_aperture.miss_distance_mm, 1e-9);
  }
}

TEST(SpecularPath, FirstPurkinjeImageOfADistantLightMatchesTheMirrorLaw) {
  // Camera far along the axis, light far at angle θ: the corneal reflection point is where the
  // normal bisects the two directions, at height R sin(θ/2) (here 7.8 · sin 10° = 1.35446 mm). At
  // 1e7 mm the finite distances shift it by ~R²/L ≈ 1e-5 mm.
  const System eye = sim::load_system_file(test::source_path("scenes/eyes/gullstrand-legrand.json"));
  const Chain chain = eye.reflection_chain(0, kWavelength);
  ASSERT_EQ(chain.size(), 1u);
  const double theta = 20.0 * std::numbers::pi / 180.0, far = 1e7;
  const Vec3 camera(0, 0, -far), light(far * std::sin(theta), 0, -far * std::cos(theta));
  PathSolverOptions options;
  options.tolerance_mm = 1e-6 * far * 1e-9;  // relative to the distance
  const PathSolution s = solve_specular_path(
      chain, camera, light, sphere_reflection_guess(camera, light, Vec3(0, 0, 7.8), 7.8), options);
  ASSERT_EQ(s.status, PathStatus::kConverged) << s.miss_distance_mm;
  std::vector<TraceEvent> events;
  trace_chain(chain, Ray{camera, s.direction}, &events);
  EXPECT_NEAR(events[0].point.x(), 7.8 * std::sin(theta / 2), 1e-4);
  EXPECT_NEAR(events[0].point.y(), 0.0, 1e-9);
}

TEST(SpecularPath, FourthPurkinjeImageThroughTheWholeAnteriorEye) {
  // Reflection off the posterior lens surface: in through cornea, pupil and lens, back out again.
  const System eye = sim::load_system_file(test::source_path("scenes/eyes/gullstrand-legrand.json"));
  const Chain chain = eye.reflection_chain(4, kWavelength);
  ASSERT_EQ(chain.size(), 9u);
  EXPECT_EQ(chain[4].interaction, Interaction::kReflect);
  EXPECT_EQ(chain[5].n_after, chain[3].n_before);  // the way back swaps the sides
  const Vec3 camera(0, -5, -40), light(15, 0, -20);
  PathSolverOptions options;
  options.search_half_angle_rad = 0.3;
  const PathSolution s =
      solve_specular_path(chain, camera, light, eye.reflection_guess(4, camera, light), options);
  expect_round_trip(chain, camera, light, s);
}

TEST(SpecularPath, OptionsValidate) {
  PathSolverOptions o;
  EXPECT_EQ(o.validate(), "");
  o.tolerance_mm = 0.0;
  EXPECT_NE(o.validate(), "");
}

}  // namespace
}  // namespace hmd::optics
