#include "hmd/sim/spectacles.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "hmd/core/json_reader.hpp"

namespace hmd::sim {
namespace {

constexpr double kFraunhoferF = 0.4861327, kFraunhoferC = 0.6562725,
                 kHeliumD = kSpectacleReferenceNm * 1e-3;  // µm
constexpr double kMinEdgeMm = 1.0;  ///< the edge a plus lens is ground to when no thickness is given
constexpr double kMinusCentreMm = 2.0;

/// The lens's curvatures (1/mm, local +z away from the eye) and centre thickness, before placement.
struct Grind {
  double front_c = 0.0;                 ///< the sphere's
  double back_cx = 0.0, back_cy = 0.0;  ///< along the cylinder's axis and across it
  double thickness = 0.0;               ///< mm
  double base_curve_d = 0.0;
};

/// Surface power F (D) of curvature c (1/mm, light going towards −z: the display side first) between
/// air and n: the front surface's F = −(n − 1)·c, the back's F = (n − 1)·c, in 1/m.
Grind grind(const Spectacles& s) {
  Grind g;
  const double per_curvature = (s.index_d - 1.0) * 1000.0;  // D per 1/mm
  const double axis_power = s.sphere_d, cross_power = s.sphere_d + s.cylinder_d;
  const double equivalent = s.sphere_d + 0.5 * s.cylinder_d;
  g.base_curve_d = std::isnan(s.base_curve_d)
                       ? std::max(0.5, equivalent >= 0.0 ? equivalent + 6.0 : 0.5 * equivalent + 6.0)
                       : s.base_curve_d;
  g.front_c = -g.base_curve_d / per_curvature;
  const bool thickness_given = !std::isnan(s.center_thickness_mm);
  const bool minus = axis_power <= 0.0 && cross_power <= 0.0;
  g.thickness = thickness_given ? s.center_thickness_mm : minus ? kMinusCentreMm : kMinEdgeMm;
  const double r = 0.5 * s.diameter_mm;
  // Back-vertex power F_v = F1 / (1 − (t/n) F1) + F2 (t in m): F2 in each meridian from F_v. A plus
  // lens's thickness depends on its back curve (its thinnest edge is kMinEdgeMm): a fixed point,
  // reached to 1e-12 mm in a few steps (each step changes F1's vergence term by t·F1²/n ≈ 1e-3 of it).
  for (int iteration = 0; iteration < 100; ++iteration) {
    const double front = g.base_curve_d / (1.0 - g.thickness * 1e-3 / s.index_d * g.base_curve_d);
    g.back_cx = (axis_power - front) / per_curvature;
    g.back_cy = (cross_power - front) / per_curvature;
    if (thickness_given || minus) break;
    const optics::Shape back = optics::AnamorphicQuadric{g.back_cx, g.back_cy};
    const double back_rim = std::max(optics::sag_at(back, r, 0.0), optics::sag_at(back, 0.0, r));
    const double next = kMinEdgeMm - (optics::sag(optics::Sphere{g.front_c}, r * r) - back_rim);
    if (!std::isfinite(next)) break;  // validate() reports the steep surface
    const bool done = std::abs(next - g.thickness) < 1e-12;
    g.thickness = next;
    if (done) break;
  }
  return g;
}

}  // namespace

std::string Spectacles::validate() const {
  const auto within = [](double x, double lo, double hi) { return x >= lo && x <= hi; };
  if (!within(sphere_d, -20.0, 20.0)) return "sphere_d must lie within [-20, 20] D";
  if (!within(cylinder_d, -8.0, 8.0)) return "cylinder_d must lie within [-8, 8] D";
  if (!within(axis, 0.0, std::numbers::pi)) return "axis_deg must lie within [0, 180]";
  if (!within(index_d, 1.4, 1.9)) return "index_d must lie within [1.4, 1.9]";
  if (!within(abbe, 20.0, 70.0)) return "abbe must lie within [20, 70]";
  if (!std::isnan(base_curve_d) && !within(base_curve_d, 0.0, 14.0))
    return "base_curve_d must lie within [0, 14] D";
  if (!std::isnan(center_thickness_mm) && !within(center_thickness_mm, 0.8, 12.0))
    return "center_thickness_mm must lie within [0.8, 12]";
  if (!within(diameter_mm, 20.0, 70.0)) return "diameter_mm must lie within [20, 70]";
  if (!within(vertex_distance_mm, 6.0, 30.0)) return "vertex_distance_mm must lie within [6, 30]";
  if (!within(std::abs(pantoscopic_tilt), 0.0, 20.0 * std::numbers::pi / 180.0))
    return "pantoscopic_tilt_deg must lie within ±20";
  if (!within(std::hypot(decentre_x_mm, decentre_y_mm), 0.0, 10.0))
    return "decentre_mm must lie within 10 mm of 0";
  if (const std::string why = coating.validate(); !why.empty()) return "coating: " + why;
  if (!within(frame_width_mm, 0.0, 15.0)) return "frame_width_mm must lie within [0, 15]";
  if (!within(frame_albedo, 0.0, 1.0)) return "frame_albedo must lie within [0, 1]";
  const Grind g = grind(*this);
  const double r = 0.5 * diameter_mm;
  const optics::Shape back = optics::AnamorphicQuadric{g.back_cx, g.back_cy};
  const double rim_x = optics::sag_at(back, r, 0.0), rim_y = optics::sag_at(back, 0.0, r);
  const double front_rim = optics::sag(optics::Sphere{g.front_c}, r * r);
  if (!std::isfinite(rim_x) || !std::isfinite(rim_y) || !std::isfinite(front_rim) ||
      optics::sag_domain_radius(back) <= r * 1.0001)
    return "diameter_mm: a " + core::format_number(diameter_mm) +
           " mm lens of this power and base curve has a surface too steep to reach its rim";
  const double thinnest = g.thickness + front_rim - std::max(rim_x, rim_y);
  if (!(g.thickness > 0.0) || thinnest < 0.3)
    return "center_thickness_mm: the lens would be " + core::format_number(thinnest) +
           " mm thick at its edge (at least 0.3 mm)";
  return {};
}

std::optional<optics::ThinFilmStack> named_coating(const std::string& name) {
  if (name == "none") return optics::ThinFilmStack{};
  if (name == "mgf2") return optics::ThinFilmStack::single_layer_mgf2();
  if (name == "broadband_visible") return optics::ThinFilmStack::broadband_visible();
  return std::nullopt;
}

optics::Medium Spectacles::material() const {
  // n = A + B/λ²: n_F − n_C = B (1/λ_F² − 1/λ_C²) = (n_d − 1)/V_d, and n(λ_d) = n_d.
  const double b =
      (index_d - 1.0) / abbe / (1.0 / (kFraunhoferF * kFraunhoferF) - 1.0 / (kFraunhoferC * kFraunhoferC));
  optics::Medium m;
  m.name = "spectacle";
  m.dispersion = optics::Cauchy{index_d - b / (kHeliumD * kHeliumD), b, 0.0};
  m.min_wavelength_nm = 400.0;
  m.max_wavelength_nm = 1000.0;
  return m;
}

SpectacleLens design_spectacle_lens(const Spectacles& s, const Vec3& eye_center_in_hmd, double apex_distance,
                                    double wavelength_nm) {
  const Grind g = grind(s);
  SpectacleLens lens;
  lens.center_thickness_mm = g.thickness;
  lens.base_curve_d = g.base_curve_d;
  lens.n = s.material().index(wavelength_nm);
  const double r = 0.5 * s.diameter_mm;
  lens.back = optics::Surface{optics::AnamorphicQuadric{g.back_cx, g.back_cy}, optics::CircularAperture{r}};
  lens.front = optics::Surface{optics::Sphere{g.front_c}, optics::CircularAperture{r}};
  // The axis out of the eye (HMD −z at rest) tilted down; x along the cylinder's TABO axis, seen by an
  // examiner facing the wearer (whose right is the wearer's left, HMD −x).
  const double a = s.pantoscopic_tilt;
  const Vec3 forward(0.0, -std::sin(a), -std::cos(a));
  const Vec3 tabo(-std::cos(s.axis), std::sin(s.axis), 0.0);
  const Vec3 x = (tabo - tabo.dot(forward) * forward).normalized();
  Pose hmd_from_back = Pose::Identity();
  hmd_from_back.linear().col(0) = x;
  hmd_from_back.linear().col(1) = forward.cross(x);
  hmd_from_back.linear().col(2) = forward;
  const Vec3 up_in_lens(0.0, std::cos(a), -std::sin(a));
  hmd_from_back.translation() = eye_center_in_hmd + (apex_distance + s.vertex_distance_mm) * forward +
                                s.decentre_x_mm * Vec3::UnitX() + s.decentre_y_mm * up_in_lens;
  lens.hmd_from_back = hmd_from_back;
  lens.hmd_from_front = hmd_from_back;
  lens.hmd_from_front.translation() += g.thickness * forward;
  const double back_x = optics::sag_at(lens.back.shape, r, 0.0),
               back_y = optics::sag_at(lens.back.shape, 0.0, r);
  const double front_rim = g.thickness + optics::sag(lens.front.shape, r * r);
  lens.rim_z_min = std::min({back_x, back_y, front_rim});
  lens.rim_z_max = std::max({back_x, back_y, front_rim});
  return lens;
}

optics::Chain spectacle_chain(const SpectacleLens& lens, bool towards_eye) {
  optics::ChainSurface front, back;
  front.name = "spectacle_front";
  front.surface = lens.front;
  front.frame_from_surface = lens.hmd_from_front;
  back.name = "spectacle_back";
  back.surface = lens.back;
  back.frame_from_surface = lens.hmd_from_back;
  front.n_before = back.n_after = towards_eye ? 1.0 : lens.n;
  front.n_after = back.n_before = towards_eye ? lens.n : 1.0;
  front.medium_before = back.medium_after = towards_eye ? "air" : "spectacle";
  front.medium_after = back.medium_before = towards_eye ? "spectacle" : "air";
  if (towards_eye) return {front, back};
  return {back, front};
}

}  // namespace hmd::sim
