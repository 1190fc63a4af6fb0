// Specular interactions at an interface: reflection, Snell refraction, total internal reflection,
// Fresnel coefficients for dielectrics. Directions and normals are unit vectors; the normal may face
// either way (it is flipped to face the incoming ray).
#pragma once

#include <optional>

#include "hmd/optics/frames.hpp"

namespace hmd::optics {

/// Mirror reflection of `direction` about the plane with normal `normal`.
Vec3 reflect(const Vec3& direction, const Vec3& normal);

/// Snell refraction from index n1 into n2; nullopt on total internal reflection.
std::optional<Vec3> refract(const Vec3& direction, const Vec3& normal, double n1, double n2);

/// Fresnel power coefficients for light going from n1 into n2 (both real, non-absorbing).
struct Fresnel {
  double rs = 0.0, rp = 0.0;                    ///< amplitude reflection coefficients (s, p)
  double Rs = 0.0, Rp = 0.0;                    ///< power reflectance
  double Ts = 0.0, Tp = 0.0;                    ///< power transmittance, (n2 cos θt)/(n1 cos θi)·|t|²
  double R() const { return 0.5 * (Rs + Rp); }  ///< unpolarised
  double T() const { return 0.5 * (Ts + Tp); }
  bool total_internal_reflection = false;
};

/// `cos_incidence` is cos θi in [0, 1] (angle to the normal on the incoming side).
Fresnel fresnel(double cos_incidence, double n1, double n2);

/// The Henyey–Greenstein phase function (1/sr) at cos θ from its axis, asymmetry g in (−1, 1):
/// (1 − g²) / (4π (1 + g² − 2g cos θ)^1.5), normalised over the sphere; its mean cos θ is g.
double henyey_greenstein(double cos_theta, double g);

/// A direction drawn from the Henyey–Greenstein lobe round the unit `axis` (u1, u2 uniform on [0, 1)).
Vec3 sample_henyey_greenstein(const Vec3& axis, double g, double u1, double u2);

}  // namespace hmd::optics
