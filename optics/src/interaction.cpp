#include "hmd/optics/interaction.hpp"

#include <cmath>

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

}  // namespace hmd::optics
