// Paraxial analysis: published schematic-eye values, analytic lens formulas, agreement with real traces.
#include <gtest/gtest.h>

#include <cmath>

#include "hmd/optics/system.hpp"
#include "hmd/sim/system_file.hpp"
#include "test_support.hpp"

namespace hmd::optics {
namespace {

SystemSurface surface(Shape shape, double thickness, const char* medium, bool stop = false,
                      double radius = 10.0) {
  SystemSurface s;
  s.surface = Surface{shape, CircularAperture{radius}};
  s.thickness = thickness;
  s.medium_after = *find_material(medium);
  s.is_stop = stop;
  return s;
}

TEST(Paraxial, GullstrandLeGrandEyeGoldenValues) {
  const System eye = sim::load_system_file(test::source_path("scenes/eyes/gullstrand-legrand.json"));
  const auto p = paraxial(eye, 589.0);
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->power_D, 59.94, 0.05);
  ASSERT_TRUE(p->entrance_pupil_mm && p->pupil_magnification);
  EXPECT_NEAR(*p->entrance_pupil_mm, 3.04, 0.01);  // behind the corneal apex
  EXPECT_NEAR(*p->pupil_magnification, 1.13, 0.005);
  // Le Grand's relaxed eye is emmetropic: the rear focal point lies on the retina (16.5966 mm behind
  // the lens), to the precision of the published thicknesses.
  EXPECT_NEAR(p->bfl_mm, eye.surfaces[4].thickness, 0.01);
}

TEST(Paraxial, NavarroEyeGeometryGivesItsPublishedPower) {
  // Navarro 1985 (relaxed): 60.416 D with the nominal indices 1.376/1.3374/1.42/1.336, focused on the
  // retina 16.40398 mm behind the lens. Checked with those constant indices, so this tests the file's
  // geometry; the catalogue's Navarro dispersion gives slightly lower indices at 589 nm (see below).
  System eye = sim::load_system_file(test::source_path("scenes/eyes/navarro1985.json"));
  const double nominal[] = {1.376, 1.3374, 1.3374, 1.42, 1.336, 1.336};
  for (size_t i = 0; i < eye.surfaces.size(); ++i)
    eye.surfaces[i].medium_after.dispersion = ConstantIndex{nominal[i]};
  const auto p = paraxial(eye, 589.0);
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->power_D, 60.416, 0.001);
  EXPECT_NEAR(p->bfl_mm, 16.40398, 1e-4);
  // With the dispersion formula's own 589 nm indices (up to 8e-4 below nominal) the power is 60.30 D.
  const auto dispersed =
      paraxial(sim::load_system_file(test::source_path("scenes/eyes/navarro1985.json")), 589.0);
  ASSERT_TRUE(dispersed);
  EXPECT_NEAR(dispersed->power_D, 60.30, 0.01);
}

TEST(Paraxial, ThickLensMatchesTheLensmakerFormula) {
  const double r1 = 30.0, r2 = -45.0, t = 6.0;
  System lens;
  lens.object_medium = *find_material("air");
  lens.surfaces = {surface(Sphere{1 / r1}, t, "bk7"), surface(Sphere{1 / r2}, 0.0, "air")};
  const double n = find_material("bk7")->index(587.56);
  const auto p = paraxial(lens, 587.56);
  ASSERT_TRUE(p);
  const double phi = (n - 1) * (1 / r1 - 1 / r2 + (n - 1) * t / (n * r1 * r2));
  EXPECT_NEAR(p->power_D, 1000 * phi, 1e-10);
  EXPECT_NEAR(p->efl_mm, 1 / phi, 1e-10);
  // Principal planes of a thick lens: H = −f (n−1) t / (n r2), H' = −f (n−1) t / (n r1).
  EXPECT_NEAR(p->front_principal_mm, -(1 / phi) * (n - 1) * t / (n * r2), 1e-10);
  EXPECT_NEAR(p->rear_principal_mm, -(1 / phi) * (n - 1) * t / (n * r1), 1e-10);
  EXPECT_NEAR(p->bfl_mm, 1 / phi + p->rear_principal_mm, 1e-10);
  EXPECT_FALSE(p->entrance_pupil_mm);
}

TEST(Paraxial, StopAtTheFrontIsItsOwnEntrancePupil) {
  System s;
  s.object_medium = *find_material("air");
  s.surfaces = {surface(Plane{}, 2.0, "air", true, 2.0), surface(Sphere{1 / 20.0}, 0.0, "pmma")};
  const auto p = paraxial(s, 560.0);
  ASSERT_TRUE(p);
  EXPECT_NEAR(*p->entrance_pupil_mm, 0.0, 1e-15);
  EXPECT_NEAR(*p->pupil_magnification, 1.0, 1e-15);
  // A single refracting surface: Φ = (n' − n) / R.
  EXPECT_NEAR(p->power_D, 1000 * (find_material("pmma")->index(560.0) - 1.0) / 20.0, 1e-10);
}

TEST(Paraxial, StopBehindTheLensIsImagedThroughIt) {
  // A BK7 singlet with the stop 10 mm behind it: the entrance pupil is the stop's image through the
  // lens, from the principal planes and the Gaussian lens equation (air on both sides).
  const double r1 = 30.0, r2 = -45.0, t = 6.0, gap = 10.0;
  System s;
  s.object_medium = *find_material("air");
  s.surfaces = {surface(Sphere{1 / r1}, t, "bk7"), surface(Sphere{1 / r2}, gap, "air"),
                surface(Plane{}, 0.0, "air", true, 3.0)};
  const auto p = paraxial(s, 587.56);
  ASSERT_TRUE(p && p->entrance_pupil_mm);
  const double f = p->efl_mm;
  const double u = gap - p->rear_principal_mm;  // stop distance behind the rear principal point
  const double v = 1.0 / (1.0 / f - 1.0 / u);   // image distance in front of the front principal point
  EXPECT_NEAR(*p->entrance_pupil_mm, p->front_principal_mm - v, 1e-9);
  EXPECT_NEAR(*p->pupil_magnification, -v / u, 1e-12);
}

TEST(Paraxial, StopAtTheRearFocalPointGivesATelecentricEntrancePupil) {
  const double r1 = 30.0, r2 = -45.0, t = 6.0;
  System s;
  s.object_medium = *find_material("air");
  s.surfaces = {surface(Sphere{1 / r1}, t, "bk7"), surface(Sphere{1 / r2}, 0.0, "air")};
  const auto focus = paraxial(s, 587.56);
  ASSERT_TRUE(focus);
  s.surfaces[1].thickness = focus->bfl_mm;
  s.surfaces.push_back(surface(Plane{}, 0.0, "air", true, 3.0));
  const auto p = paraxial(s, 587.56);
  ASSERT_TRUE(p);
  // To rounding the stop is at the focal point; A is ~1e-16 rather than 0, so check either outcome:
  // an entrance pupil farther than 1e9 mm, or one reported at infinity.
  EXPECT_TRUE(p->entrance_pupil_at_infinity || std::abs(*p->entrance_pupil_mm) > 1e9);
}

TEST(Paraxial, PlaneParallelPlateHasNoFocalData) {
  System plate;
  plate.object_medium = *find_material("air");
  plate.surfaces = {surface(Plane{}, 2.0, "bk7"), surface(Plane{}, 0.0, "air")};
  EXPECT_FALSE(paraxial(plate, 587.56));
}

TEST(Paraxial, RealTraceNearTheAxisFocusesAtTheBackFocalPoint) {
  // Paraxial optics is the small-height limit of the exact trace: a ray at height h crosses the axis
  // at BFL + O(h²) (spherical aberration). At h = 1e-3 mm that term is below 1e-5 mm.
  const System lens = sim::load_system_file(test::source_path("scenes/lenses/dk1.json"));
  const auto p = paraxial(lens, 830.0);
  ASSERT_TRUE(p);
  const Chain chain = lens.chain(830.0);
  const ChainTrace t = trace_chain(chain, Ray{Vec3(0.0, 1e-3, -5.0), Vec3::UnitZ()});
  ASSERT_EQ(t.status, TraceStatus::kOk);
  const double z_cross = t.ray.origin.z() - t.ray.origin.y() / t.ray.direction.y() * t.ray.direction.z();
  EXPECT_NEAR(z_cross - lens.vertex_z(1), p->bfl_mm, 1e-5);
}

TEST(Paraxial, LensPowerFollowsPmmaDispersion) {
  // A singlet's power scales with n − 1: the DK1 lens is weaker at 950 nm than at 560 nm.
  const System lens = sim::load_system_file(test::source_path("scenes/lenses/dk1.json"));
  const auto vis = paraxial(lens, 560.0), ir = paraxial(lens, 950.0);
  ASSERT_TRUE(vis && ir);
  EXPECT_GT(vis->power_D, ir->power_D);
  EXPECT_NEAR(vis->efl_mm, 43.5, 0.5);  // the documented design focal length
}

}  // namespace
}  // namespace hmd::optics
