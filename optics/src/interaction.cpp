#include "hmd/optics/interaction.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace hmd::optics {

Vec3 reflect(const Vec3& direction, const Vec3& normal) {
  return direction - 2.0 * direction.dot(normal) * normal;
}

std::optional<Vec3> refract(const Vec3& direction, const Vec3& normal, double n1, double n2) {
  // Orient the normal against the ray: cos θi = −d·n ≥ 0.
  double cos_i = -direction.dot(normal);
  const Vec3 n = cos_i < 0.0 ? Vec3(-normal) : normal;
  cos_i = std::abs(cos_i);
  const double eta = n1 / n2;
  const double sin2_t = eta * eta * std::max(0.0, 1.0 - cos_i * cos_i);
  if (sin2_t >= 1.0) return std::nullopt;  // the same TIR predicate as fresnel()
  const double cos_t = std::sqrt(1.0 - sin2_t);
  return (eta * direction + (eta * cos_i - cos_t) * n).normalized();
}

Fresnel fresnel(double cos_incidence, double n1, double n2) {
  Fresnel f;
  const double cos_i = std::clamp(cos_incidence, 0.0, 1.0);
  const double sin2_t = (n1 / n2) * (n1 / n2) * (1.0 - cos_i * cos_i);
  if (sin2_t >= 1.0) {
    f.total_internal_reflection = true;
    f.rs = f.rp = 1.0;
    f.Rs = f.Rp = 1.0;
    return f;
  }
  const double cos_t = std::sqrt(1.0 - sin2_t);
  const double ni = n1 * cos_i, nt = n2 * cos_t;  // s-polarisation admittances
  const double pi = n2 * cos_i, pt = n1 * cos_t;  // p-polarisation
  f.rs = (ni - nt) / (ni + nt);
  f.rp = (pi - pt) / (pi + pt);
  const double ts = 2.0 * ni / (ni + nt);
  const double tp = 2.0 * n1 * cos_i / (pi + pt);
  f.Rs = f.rs * f.rs;
  f.Rp = f.rp * f.rp;
  const double beam = cos_i > 0.0 ? (n2 * cos_t) / (n1 * cos_i) : 0.0;  // beam cross-section ratio
  f.Ts = beam * ts * ts;
  f.Tp = beam * tp * tp;
  return f;
}

double henyey_greenstein(double cos_theta, double g) {
  const double d = 1.0 + g * g - 2.0 * g * cos_theta;
  return (1.0 - g * g) / (4.0 * std::numbers::pi * d * std::sqrt(d));
}

Vec3 sample_henyey_greenstein(const Vec3& axis, double g, double u1, double u2) {
  // The inverse of the lobe's cumulative distribution in cos θ.
  double c = 1.0 - 2.0 * u1;
  if (std::abs(g) > 1e-6) {
    const double f = (1.0 - g * g) / (1.0 - g + 2.0 * g * u1);
    c = (1.0 + g * g - f * f) / (2.0 * g);
  }
  c = std::clamp(c, -1.0, 1.0);
  const double s = std::sqrt(std::max(0.0, 1.0 - c * c)), phi = 2.0 * std::numbers::pi * u2;
  Vec3 u, v;
  orthonormal_basis(axis, u, v);
  return (c * axis + s * std::cos(phi) * u + s * std::sin(phi) * v).normalized();
}

}  // namespace hmd::optics
