// Spectacles inside the headset (docs/scene-format.md `eye.spectacles`, docs/optics.md): the
// spherocylindrical surface, the thin-film AR coating, the lens ground to a prescription (its back-vertex
// powers checked by tracing real rays), and renders whose spectacle glints and pupil sit where the
// labels put them.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <set>
#include <utility>
#include <vector>

#include "hmd/core/error.hpp"
#include "hmd/optics/chain.hpp"
#include "hmd/optics/coating.hpp"
#include "hmd/optics/interaction.hpp"
#include "hmd/optics/medium.hpp"
#include "hmd/optics/specular_path.hpp"
#include "hmd/sim/labels.hpp"
#include "hmd/sim/render_geometry.hpp"
#include "hmd/sim/renderer.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/sim/spectacle_lighting.hpp"
#include "hmd/sim/spectacles.hpp"
#include "test_support.hpp"
#include "thread_determinism.hpp"

namespace hmd::sim {
namespace {

const std::string kScene = test::source_path("scenes/stengel2015.json");
constexpr double kDeg = std::numbers::pi / 180.0;
/// The default eye moved 10 mm back: room for spectacles 12 mm in front of the cornea.
const std::string kRoom = "eye.center_mm=[32, 0, 88.5]";

TEST(AnamorphicQuadric, WithEqualCurvaturesItIsTheSphereAndItsCrossingsLieOnItsQuadric) {
  // Equal curvatures: the sphere's crossings to 1e-12 mm. Unequal: every crossing satisfies
  // c_x x² + c_y y² + c_z z² = 2z to 1e-12, its normal is the form's gradient, its sag is the
  // crossing's z, and the principal curvatures at the vertex are c_x and c_y (from the sag at 0.01 mm).
  const optics::Surface sphere{optics::Sphere{-0.02}, optics::CircularAperture{20}};
  const optics::Surface same{optics::AnamorphicQuadric{-0.02, -0.02}, optics::CircularAperture{20}};
  const optics::AnamorphicQuadric q{-0.015, -0.024};
  const optics::Surface toric{q, optics::CircularAperture{20}};
  const double cz = 0.5 * (q.curvature_x + q.curvature_y);
  for (int i = 0; i < 200; ++i) {
    const double a = 0.37 * i, h = 18.0 * std::sqrt((i + 0.5) / 200.0);
    const optics::Ray ray{Vec3(h * std::cos(a), h * std::sin(a), -30.0),
                          Vec3(0.1 * std::sin(3 * a), 0.1 * std::cos(5 * a), 1.0).normalized()};
    const optics::HitResult s = optics::intersect(sphere, ray), e = optics::intersect(same, ray);
    ASSERT_EQ(s.status, optics::HitStatus::kHit);
    ASSERT_EQ(e.status, optics::HitStatus::kHit);
    EXPECT_NEAR((s.hit.point - e.hit.point).norm(), 0.0, 1e-12);
    EXPECT_NEAR((s.hit.normal - e.hit.normal).norm(), 0.0, 1e-12);
    const optics::HitResult t = optics::intersect(toric, ray);
    ASSERT_EQ(t.status, optics::HitStatus::kHit);
    const Vec3 p = t.hit.point;
    EXPECT_NEAR(
        q.curvature_x * p.x() * p.x() + q.curvature_y * p.y() * p.y() + cz * p.z() * p.z() - 2 * p.z(), 0.0,
        1e-12);
    const Vec3 gradient = Vec3(-q.curvature_x * p.x(), -q.curvature_y * p.y(), 1.0 - cz * p.z()).normalized();
    EXPECT_NEAR((t.hit.normal - gradient).norm(), 0.0, 1e-12);
    EXPECT_NEAR((optics::surface_normal(q, p.x(), p.y()) - gradient).norm(), 0.0, 1e-12);
    EXPECT_NEAR(optics::sag_at(q, p.x(), p.y()), p.z(), 1e-12);
  }
  const double d = 0.01;
  EXPECT_NEAR(2 * optics::sag_at(q, d, 0) / (d * d), q.curvature_x, 1e-8);
  EXPECT_NEAR(2 * optics::sag_at(q, 0, d) / (d * d), q.curvature_y, 1e-8);
  EXPECT_FALSE(optics::is_rotational(q));
  EXPECT_NEAR(optics::sag_domain_radius(q), 1.0 / std::sqrt(cz * q.curvature_y), 1e-12);
}

TEST(ThinFilmStack, BareIsFresnelAQuarterWaveMatchesItsClosedFormAndEitherSideReflectsAlike) {
  // No layers: Fresnel's unpolarised R at every angle, from either side, 1 beyond the critical
  // angle. A quarter-wave layer at its design wavelength, normal incidence: R = ((n0 ns − n1²) /
  // (n0 ns + n1²))². A lossless stack reflects the same from the air and from the glass (the same
  // ray pair, Snell's invariant shared).
  const optics::ThinFilmStack bare;
  for (int k = 0; k <= 16; ++k) {
    const double c = std::cos(k * 5.0 * kDeg);
    EXPECT_NEAR(bare.reflectance(830, c, 1.0, 1.5, true), optics::fresnel(c, 1.0, 1.5).R(), 1e-14);
    EXPECT_NEAR(bare.reflectance(830, c, 1.5, 1.0, false), optics::fresnel(c, 1.5, 1.0).R(), 1e-14);
  }
  EXPECT_EQ(bare.reflectance(830, std::cos(45 * kDeg), 1.5, 1.0, false), 1.0);
  const optics::ThinFilmStack mgf2 = optics::ThinFilmStack::single_layer_mgf2();
  const double closed = std::pow((1.5 - 1.38 * 1.38) / (1.5 + 1.38 * 1.38), 2);
  EXPECT_NEAR(mgf2.reflectance(550, 1.0, 1.0, 1.5, true), closed, 1e-14);
  const optics::ThinFilmStack qhq = optics::ThinFilmStack::broadband_visible();
  for (const double deg : {0.0, 20.0, 40.0}) {
    const double c_air = std::cos(deg * kDeg), s_glass = std::sin(deg * kDeg) / 1.5;
    const double c_glass = std::sqrt(1 - s_glass * s_glass);
    EXPECT_NEAR(qhq.reflectance(830, c_air, 1.0, 1.5, true), qhq.reflectance(830, c_glass, 1.5, 1.0, false),
                1e-13);
  }
  const double visible = qhq.reflectance(550, 1.0, 1.0, 1.5, true),
               nir = qhq.reflectance(830, 1.0, 1.0, 1.5, true);
  std::printf(
      "AR coatings on n 1.5 at normal incidence: QHQ %.4f %% at 550 nm, %.3f %% at 830 nm (bare 4 %%); "
      "MgF2 %.3f %% at 830 nm\n",
      100 * visible, 100 * nir, 100 * mgf2.reflectance(830, 1.0, 1.0, 1.5, true));
  EXPECT_LT(visible, 0.002);
  EXPECT_GT(nir, 0.04);  // a visible AR coating reflects the tracker's IR more than bare glass
}

TEST(ThinFilmStack, TheRenderersTableFollowsTheStackWithin1e5) {
  // FilmTable (linear interpolation over 1025 air-side cosines) against the stack itself at 20 000
  // cosines from each side, the glass side's critical angle included: within 1e-5.
  const optics::ThinFilmStack qhq = optics::ThinFilmStack::broadband_visible();
  const double n = 1.4915;
  const FilmTable table(qhq, 1.0, n, 830.0);
  double worst = 0.0;
  for (int i = 0; i <= 20000; ++i) {
    const double c = i / 20000.0;
    worst = std::max(worst, std::abs(table.reflectance(c, true) - qhq.reflectance(830, c, 1.0, n, true)));
    worst = std::max(worst, std::abs(table.reflectance(c, false) - qhq.reflectance(830, c, n, 1.0, false)));
  }
  std::printf("FilmTable vs the thin-film stack: worst %.2e\n", worst);
  EXPECT_LT(worst, 1e-5);
  // Grazing incidence reflects everything (the admittances' limit; a NaN there once reached the
  // renderer's shadow segments through the spectacles): stacks and the table at cos 0 and just above.
  for (const optics::ThinFilmStack& stack : {qhq, optics::ThinFilmStack{}}) {
    EXPECT_EQ(stack.reflectance(830, 0.0, 1.0, n, true), 1.0);
    EXPECT_EQ(stack.reflectance(830, 0.0, n, 1.0, false), 1.0);
    const FilmTable grazing(stack, 1.0, n, 830.0);
    for (const double c : {0.0, 1e-9, 0.5 / 1024, 1.0 / 1024})
      for (const bool from_air : {true, false}) {
        const double r = grazing.reflectance(c, from_air);
        EXPECT_TRUE(std::isfinite(r) && r >= 0.0 && r <= 1.0) << c << " " << from_air << " " << r;
      }
  }
}

/// The back-vertex power (D) of `lens` in the meridian along `direction` (a unit vector across the
/// lens axis, HMD frame): a ray 0.02 mm off the axis, parallel to it, traced from the display side
/// through both surfaces; where it meets the axis, measured from the back vertex.
double back_vertex_power(const SpectacleLens& lens, const Vec3& direction) {
  const Vec3 axis = lens.hmd_from_back.linear().col(2), vertex = lens.hmd_from_back.translation();
  const double h = 0.02;
  const optics::ChainTrace t = optics::trace_chain(spectacle_chain(lens, true),
                                                   optics::Ray{vertex + h * direction + 50.0 * axis, -axis});
  EXPECT_EQ(t.status, optics::TraceStatus::kOk);
  // The ray leaves at height y (along direction) with slope u per mm along −axis.
  const Vec3 o = t.ray.origin - vertex, d = t.ray.direction;
  const double along = -o.dot(axis), y = o.dot(direction), u = d.dot(direction) / -d.dot(axis);
  const double focus = along - y / u;  // mm from the back vertex towards the eye
  return 1000.0 / focus;
}

TEST(Spectacles, TheGroundLensHasThePrescribedBackVertexPowersAlongItsTaboMeridians) {
  // At the reference wavelength (587.56 nm) a ray traced through the exact surfaces meets the axis
  // at the prescription's back-vertex power in the axis meridian (S) and across it (S + C), within
  // 0.005 D (the 0.02 mm ray's spherical aberration is below 1e-4 D); a plus lens's thinnest edge is
  // the 1.0 mm it is ground to; the axis follows TABO (0° the examiner's right, the wearer's −x).
  struct Case {
    double sphere, cylinder, axis_deg, tilt_deg;
  };
  for (const Case c : {Case{-3.0, 0.0, 0.0, 8.0}, Case{-6.0, -2.0, 30.0, 8.0}, Case{4.0, -1.5, 120.0, 0.0},
                       Case{1.0, 2.0, 90.0, 12.0}}) {
    Spectacles s;
    s.sphere_d = c.sphere;
    s.cylinder_d = c.cylinder;
    s.axis = c.axis_deg * kDeg;
    s.pantoscopic_tilt = c.tilt_deg * kDeg;
    ASSERT_EQ(s.validate(), "");
    const SpectacleLens lens = design_spectacle_lens(s, Vec3(32, 0, 88.5), 13.5, kSpectacleReferenceNm);
    const Vec3 tabo(-std::cos(s.axis), std::sin(s.axis), 0.0);
    const Vec3 axis = lens.hmd_from_back.linear().col(2);
    const Vec3 along = (tabo - tabo.dot(axis) * axis).normalized(), across = axis.cross(along);
    const double p_along = back_vertex_power(lens, along), p_across = back_vertex_power(lens, across);
    std::printf(
        "Rx %+.2f / %+.2f x %3.0f: traced back-vertex powers %+.4f along the axis, %+.4f across; "
        "centre %.3f mm, base %.2f D\n",
        c.sphere, c.cylinder, c.axis_deg, p_along, p_across, lens.center_thickness_mm, lens.base_curve_d);
    EXPECT_NEAR(p_along, c.sphere, 0.005);
    EXPECT_NEAR(p_across, c.sphere + c.cylinder, 0.005);
    if (c.sphere > 0.0 || c.sphere + c.cylinder > 0.0) {
      const double r = 0.5 * s.diameter_mm;
      double thinnest = 1e9;
      for (int k = 0; k < 360; ++k) {
        const double x = r * std::cos(k * kDeg), y = r * std::sin(k * kDeg);
        thinnest = std::min(thinnest, lens.center_thickness_mm + optics::sag_at(lens.front.shape, x, y) -
                                          optics::sag_at(lens.back.shape, x, y));
      }
      EXPECT_NEAR(thinnest, 1.0, 1e-6);
    }
  }
}

TEST(Spectacles, TheQuadricBackDepartsFromATorusByMicrometresInTheZoneTheEyeLooksThrough) {
  // The −6 / −2 lens's back surface against the torus with the same principal radii (either meridian
  // its generating circle): the departure and the radial power (n − 1)·d²Δ/dr² it makes, at 10 mm
  // (the zone the eye and the camera look through) and at the 25 mm rim (docs/optics.md).
  Spectacles s;
  s.sphere_d = -6.0;
  s.cylinder_d = -2.0;
  const SpectacleLens lens = design_spectacle_lens(s, Vec3::Zero(), 13.5, kSpectacleReferenceNm);
  const auto& q = std::get<optics::AnamorphicQuadric>(lens.back.shape);
  const auto torus = [](double cx, double cy, double x, double y) {
    const double rx = 1.0 / cx, ry = 1.0 / cy;
    const double zx = rx - std::copysign(std::sqrt(rx * rx - x * x), rx);
    return ry - std::copysign(std::sqrt((ry - zx) * (ry - zx) - y * y), ry);
  };
  for (const double r : {10.0, 25.0}) {
    double sag = 0.0, power = 0.0;
    for (int k = 0; k <= 90; ++k) {
      const double c = std::cos(k * kDeg), si = std::sin(k * kDeg), h = 0.01;
      const auto departure = [&](double t) {
        return optics::sag_at(q, t * c, t * si) - torus(q.curvature_x, q.curvature_y, t * c, t * si);
      };
      sag = std::max(sag, std::abs(departure(r)));
      power = std::max(power, std::abs((s.index_d - 1.0) * 1000.0 *
                                       (departure(r + h) - 2 * departure(r) + departure(r - h)) / (h * h)));
    }
    std::printf("-6/-2 back surface vs a torus at r %.0f mm: sag %.4f mm, radial power %.3f D\n", r, sag,
                power);
    if (r == 10.0) {
      EXPECT_LT(sag, 0.002);
      EXPECT_LT(power, 0.1);
    }
  }
}

TEST(Spectacles, TheCauchyMaterialFromNdAndAbbeIsCloseToAMeasuredSellmeierInTheNearIr) {
  // Polycarbonate's Sellmeier curve (the catalogue's) gives n_d and V_d; the two-term Cauchy
  // through them differs from it at 830 and 950 nm by less than 0.002 (the documented error).
  const optics::Medium& pc = *optics::find_material("polycarbonate");
  Spectacles s;
  s.index_d = pc.index(kSpectacleReferenceNm);
  s.abbe = (s.index_d - 1.0) / (pc.index(486.1327) - pc.index(656.2725));
  const optics::Medium cauchy = s.material();
  EXPECT_NEAR(cauchy.index(kSpectacleReferenceNm), s.index_d, 1e-12);
  for (const double nm : {830.0, 950.0}) {
    const double err = cauchy.index(nm) - pc.index(nm);
    std::printf("Cauchy from n_d %.4f, V_d %.1f at %.0f nm: %.5f vs Sellmeier %.5f (%+.5f)\n", s.index_d,
                s.abbe, nm, cauchy.index(nm), pc.index(nm), err);
    EXPECT_LT(std::abs(err), 0.002);
  }
}

TEST(Spectacles, BadPrescriptionsAndLayoutsNameTheirField) {
  const auto message = [](const std::vector<std::string>& sets) {
    try {
      load_scene_file(kScene, sets);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const auto expect_in = [](const std::string& text, const std::string& part) {
    EXPECT_NE(text.find(part), std::string::npos) << text;
  };
  expect_in(message({kRoom, R"(eye.spectacles={"sphere_d": 30})"}),
            "/eye/spectacles/sphere_d: sphere_d must lie");
  expect_in(message({kRoom, R"(eye.spectacles={"axis_deg": 200})"}), "/eye/spectacles/axis_deg");
  expect_in(message({kRoom, R"(eye.spectacles={"material": "glass"})"}),
            "unknown spectacle material \"glass\"");
  expect_in(message({kRoom, R"(eye.spectacles={"coating": [{"index": 0.5, "thickness_nm": 100}]})"}),
            "/eye/spectacles/coating: every layer's index");
  expect_in(message({kRoom, R"(eye.spectacles={"sphere_d": -20, "diameter_mm": 70})"}),
            "/eye/spectacles/diameter_mm: a 70 mm lens");
  expect_in(message({kRoom, R"(eye.spectacles={"sphere_d": 8, "center_thickness_mm": 1})"}),
            "/eye/spectacles/center_thickness_mm: the lens would be");
  expect_in(message({R"(eye.spectacles={"sphere_d": -3})"}),
            "/eye/spectacles/vertex_distance_mm: the spectacles reach z = ");
  EXPECT_EQ(
      message({kRoom,
               R"(eye.spectacles={"sphere_d": -3, "cylinder_d": -1, "axis_deg": 170, "material": "mr7"})"}),
      "accepted");
}

TEST(Spectacles, TheLightThroughTheLensOnTheScleraIsTheExactRefractedPathsNotTheStraightSegments) {
  // The sclera and skin are lit through the spectacle lens along the refracted paths, read from
  // SpectacleLighting's grid. Here, on sclera points 30–50° off the optical axis, summed over the
  // LEDs, against the exact refracted path solved by this test (LED → front → back → point, its
  // Jacobian by central differences on the tangent plane): the grid's value within 0.5 % (trilinear
  // reading of two smooth fields at 2 mm spacing; measured under 0.1 %, docs/rendering.md), and the
  // grid's own solve at the point within 1e-6 (the same physics by another route). The straight
  // shadow segments the grid replaced are printed beside it: they miss the lens's focusing, which a
  // plus lens's oblique power makes ≈ 10 % where the LEDs see it 40–60° off its axis.
  for (const double power : {-4.0, 4.0}) {
    const Scene s =
        load_scene_file(kScene, {kRoom, "eye.spectacles={\"sphere_d\": " + std::to_string(power) + "}"});
    const SpectacleLens lens = *s.spectacle_lens();
    const RenderGeometry geometry(s);
    const SpectacleLighting through(s, geometry);
    const optics::Chain out = spectacle_chain(lens, false), towards = spectacle_chain(lens, true);
    const optics::ThinFilmStack& film = s.eye.spectacles->coating;
    const auto pass = [&](const optics::ChainSurface& c, double cos_i) {
      return 1.0 - film.reflectance(s.wavelength_nm, cos_i, c.n_before, c.n_after, c.n_before <= c.n_after);
    };
    double worst_straight = 0.0, sum_straight = 0.0, worst_grid = 0.0, sum_grid = 0.0, worst_solve = 0.0;
    int points = 0;
    for (const double theta : {30.0, 40.0, 50.0})
      for (int k = 0; k < 8; ++k) {
        const double phi = k * 45.0 * kDeg;
        const Vec3 n(std::sin(theta * kDeg) * std::cos(phi), std::sin(theta * kDeg) * std::sin(phi),
                     -std::cos(theta * kDeg));
        const Vec3 x = s.eye.center_in_hmd + s.eye.eyeball_radius * n;
        double exact = 0.0, straight = 0.0, grid = 0.0, solved = 0.0;
        for (int i = 0; i < s.leds.count; ++i) {
          const Vec3 led = s.leds.led_position_in_hmd(i), axis = s.leds.axis_in_hmd();
          // Straight: the segment's crossings of both faces.
          const Vec3 v = led - x;
          const Vec3 w = v.normalized();
          double t_straight = 1.0;
          for (const optics::ChainSurface& c : out) {
            const optics::Ray local = optics::transform(c.frame_from_surface.inverse(), optics::Ray{x, w});
            const optics::HitResult hit = optics::intersect(c.surface, local);
            ASSERT_EQ(hit.status, optics::HitStatus::kHit);
            t_straight *= pass(c, std::abs(local.direction.dot(hit.hit.normal)));
          }
          if (w.dot(n) > 0.0)
            straight += s.leds.profile.intensity(-w.dot(axis)) * t_straight * w.dot(n) / v.squaredNorm();
          // Exact: the refracted path and the area it lights per steradian at the LED.
          const optics::PathSolution p = optics::solve_specular_path(out, x, led, v);
          ASSERT_EQ(p.status, optics::PathStatus::kConverged);
          if (p.direction.dot(n) <= 0.0) continue;
          std::vector<optics::TraceEvent> events;
          optics::trace_chain(out, optics::Ray{x, p.direction.normalized()}, &events);
          const Vec3 emitted = (events.back().point - led).normalized();
          double t_exact = 1.0;
          for (size_t j = 0; j < out.size(); ++j) t_exact *= pass(out[j], events[j].cos_incidence);
          optics::Chain in = towards;
          optics::ChainSurface plane;
          plane.name = "tangent_plane";
          Vec3 a, b;
          optics::orthonormal_basis(n, a, b);
          plane.frame_from_surface.linear() << a, b, n;
          plane.frame_from_surface.translation() = x;
          in.push_back(plane);
          optics::orthonormal_basis(emitted, a, b);
          const double h = 1e-5;
          const auto land = [&](const Vec3& offset) {
            return optics::trace_chain(in, optics::Ray{led, (emitted + offset).normalized()}).ray.origin;
          };
          const double area_per_sr =
              ((land(h * a) - land(-h * a)) / (2 * h)).cross((land(h * b) - land(-h * b)) / (2 * h)).norm();
          exact += s.leds.profile.intensity(emitted.dot(axis)) * t_exact / area_per_sr;
          const std::optional<SpectacleLighting::Incoming> read = through.at(static_cast<size_t>(i), x),
                                                           own = through.exact(static_cast<size_t>(i), x);
          ASSERT_TRUE(read && own);
          grid += read->irradiance * std::max(0.0, read->direction.dot(n));
          solved += own->irradiance * std::max(0.0, own->direction.dot(n));
        }
        worst_straight = std::max(worst_straight, std::abs(straight / exact - 1.0));
        sum_straight += straight / exact - 1.0;
        worst_grid = std::max(worst_grid, std::abs(grid / exact - 1.0));
        sum_grid += grid / exact - 1.0;
        worst_solve = std::max(worst_solve, std::abs(solved / exact - 1.0));
        ++points;
      }
    std::printf(
        "%+.0f D spectacles, sclera against the exact paths: the grid mean %+.3f %%, worst %.3f %% (its own "
        "solve "
        "%.1e); straight segments mean %+.2f %%, worst %.2f %%\n",
        power, 100 * sum_grid / points, 100 * worst_grid, worst_solve, 100 * sum_straight / points,
        100 * worst_straight);
    EXPECT_LT(worst_grid, 0.005);
    EXPECT_LT(worst_solve, 1e-6);
  }
}

TEST(Spectacles, EveryLidAndLashVertexLitThroughTheLensHasTheRefractedLightOnTheGrid) {
  // Where a straight segment from the lids' or lashes' vertices to an LED crosses the lens, the grid
  // has the refracted light there (no fallback to the straight segment on the eye's surfaces).
  for (const double power : {-4.0, 4.0}) {
    const Scene s =
        load_scene_file(kScene, {kRoom, "eye.spectacles={\"sphere_d\": " + std::to_string(power) + "}"});
    const RenderGeometry geometry(s);
    const SpectacleLighting through(s, geometry);
    int crossing = 0, missing = 0;
    for (const char* name : {"eyelids_eyelids", "eyelids_lashes"}) {
      const int k = geometry.find(name);
      ASSERT_GE(k, 0) << name;
      const auto& mesh = std::get<MeshShape>(geometry.primitives()[static_cast<size_t>(k)].shape);
      for (size_t v = 0; v < mesh.vertices.size(); v += 3)
        for (size_t i = 0; i < geometry.lights().size(); ++i) {
          const Light& light = geometry.lights()[i];
          int crossings = 0;
          if (geometry.transmission(mesh.vertices[v], k, light.position, light.primitive, &crossings) ==
                  0.0 ||
              crossings == 0)
            continue;
          ++crossing;
          missing += !through.at(i, mesh.vertices[v]);
        }
    }
    std::printf("%+.0f D: %d vertex-LED segments through the lens, %d without the grid's light\n", power,
                crossing, missing);
    EXPECT_GT(crossing, 1000);
    EXPECT_EQ(missing, 0);
  }
}

TEST(Render, SpectaclesReflectTheLedsWhereTheLabelsSayShrinkThePupilAndAreDeterministic) {
  // A −4 D lens at 12 mm: each visible reflection of an LED in its front or back face (a labelled
  // spectacle glint) is a saturated spot whose centroid lies within 0.5 px of its label (median
  // below 0.2 px: the label images the LED's centre, the spot is its whole disc, obliquely); the corneal
  // glints are still where their labels say (≥ 80 % of them bright at 1 spp); the pupil's apparent ellipse
  // shrinks (a minus lens minifies) and the mask's pupil area matches the labelled ellipse's within 3 %; same
  // bytes on one and two threads.
  RenderOptions o;
  o.spp = 1;
  const Scene bare = load_scene_file(kScene, {kRoom});
  const Scene worn = load_scene_file(kScene, {kRoom, R"(eye.spectacles={"sphere_d": -4})"});
  const auto [one, two] = test::expect_same_on_one_and_two_threads(worn, o);
  const RenderGeometry geometry(worn);
  const Labels labels = compute_labels(worn, {}, &geometry), bare_labels = compute_labels(bare);
  const int w = worn.camera.intrinsics.width, h = worn.camera.intrinsics.height;
  const auto image = [&](int x, int y) { return one.radiance[static_cast<size_t>(y) * w + x]; };
  double peak = 0.0;
  for (const float v : one.radiance) peak = std::max(peak, static_cast<double>(v));
  std::vector<double> errors;
  int far = 0;
  for (const GlintLabel& g : labels.spectacle_glints) {
    if (g.status != "visible") continue;
    const int cx = static_cast<int>(std::lround(g.position_px->x())),
              cy = static_cast<int>(std::lround(g.position_px->y()));
    // The spot: the pixels brighter than a tenth of the brightest connected to the brightest
    // pixel within 2 px of the label, within 10 px (the roulette's lone firefly pixels apart).
    int bx = cx, by = cy;
    for (int y = cy - 2; y <= cy + 2; ++y)
      for (int x = cx - 2; x <= cx + 2; ++x)
        if (x >= 0 && y >= 0 && x < w && y < h && image(x, y) > image(bx, by)) bx = x, by = y;
    double sx = 0, sy = 0, n = 0;
    std::vector<std::pair<int, int>> todo{{bx, by}};
    std::set<std::pair<int, int>> seen{{bx, by}};
    while (!todo.empty() && image(bx, by) > 0.1 * peak) {
      const auto [x, y] = todo.back();
      todo.pop_back();
      sx += x;
      sy += y;
      ++n;
      for (const auto& [dx, dy] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
        const int u = x + dx, v = y + dy;
        if (u < 0 || v < 0 || u >= w || v >= h || std::abs(u - cx) > 10 || std::abs(v - cy) > 10) continue;
        if (image(u, v) > 0.1 * peak && seen.insert({u, v}).second) todo.push_back({u, v});
      }
    }
    ASSERT_GT(n, 0) << "no spot at spectacle glint of LED " << g.led << " on the " << g.surface;
    const double e = std::hypot(sx / n - g.position_px->x(), sy / n - g.position_px->y());
    errors.push_back(e);
    far += e > 0.5;
    if (e > 0.5)
      std::printf("  LED %d %s face at (%.1f, %.1f): centroid %.2f px off\n", g.led, g.surface.c_str(),
                  g.position_px->x(), g.position_px->y(), e);
  }
  std::sort(errors.begin(), errors.end());
  ASSERT_GE(errors.size(), 10u);
  const double median = errors[errors.size() / 2];
  std::printf(
      "spectacle glints: %zu visible, centroid vs label median %.3f px, max %.3f px, %d beyond 0.5 px\n",
      errors.size(), median, errors.back(), far);
  EXPECT_LT(median, 0.2);
  EXPECT_EQ(far, 0);
  int corneal = 0, bright = 0;
  for (const GlintLabel& g : labels.glints)
    if (g.status == "visible") {
      ++corneal;
      // Glints here are about a pixel across: the brightest of the 3 × 3 pixels round the label.
      const int cx = static_cast<int>(std::lround(g.position_px->x())),
                cy = static_cast<int>(std::lround(g.position_px->y()));
      double brightest = 0.0;
      for (int y = cy - 1; y <= cy + 1; ++y)
        for (int x = cx - 1; x <= cx + 1; ++x)
          brightest = std::max(brightest, static_cast<double>(image(x, y)));
      bright += brightest > 0.1 * peak;
    }
  // A −4 D lens shrinks the glints below a pixel: one sample a pixel may miss a few of them.
  std::printf("corneal glints through the spectacles: %d visible, %d of them bright in the 1-spp render\n",
              corneal, bright);
  EXPECT_GE(corneal, 10);
  EXPECT_GE(bright, 0.8 * corneal);
  ASSERT_TRUE(labels.pupil_ellipse && bare_labels.pupil_ellipse);
  const optics::Ellipse& e = *labels.pupil_ellipse;
  int pupil_px = 0;
  for (const std::uint8_t m : one.mask) pupil_px += m == static_cast<std::uint8_t>(MaskClass::kPupil);
  const double area = std::numbers::pi * e.semi_major * e.semi_minor;
  std::printf(
      "pupil through -4 D spectacles: semi-axes %.2f x %.2f px (bare %.2f x %.2f), mask %d px vs ellipse "
      "%.0f\n",
      e.semi_major, e.semi_minor, bare_labels.pupil_ellipse->semi_major,
      bare_labels.pupil_ellipse->semi_minor, pupil_px, area);
  EXPECT_LT(e.semi_major, 0.98 * bare_labels.pupil_ellipse->semi_major);
  EXPECT_NEAR(pupil_px / area, 1.0, 0.03);
  EXPECT_EQ(one.stats.energy_gains, 0u);
}

}  // namespace
}  // namespace hmd::sim
