#include "hmd/optics/coating.hpp"

#include <cmath>

namespace hmd::optics {

std::string_view HotMirrorCoating::validate() const {
  if (!(edge_nm > 0.0)) return "edge_nm must be > 0";
  if (!(edge_width_nm > 0.0)) return "edge_width_nm must be > 0";
  if (!(effective_index >= 1.0)) return "effective_index must be >= 1";
  if (!(max_reflectance >= 0.0 && max_reflectance <= 1.0)) return "max_reflectance must lie in [0, 1]";
  if (!(max_transmittance >= 0.0 && max_transmittance <= 1.0)) return "max_transmittance must lie in [0, 1]";
  return {};
}

double HotMirrorCoating::edge_at(double angle_of_incidence_rad) const {
  const double s = std::sin(angle_of_incidence_rad) / effective_index;
  return edge_nm * std::sqrt(1.0 - s * s);
}

/// Fraction of the way from the pass band (0) to the reflection band (1).
double HotMirrorCoating::band_fraction(double wavelength_nm, double angle_of_incidence_rad) const {
  const double x = (wavelength_nm - edge_at(angle_of_incidence_rad)) / edge_width_nm;
  return 1.0 / (1.0 + std::exp(-x));
}

double HotMirrorCoating::reflectance(double wavelength_nm, double angle_of_incidence_rad) const {
  return max_reflectance * band_fraction(wavelength_nm, angle_of_incidence_rad);
}

double HotMirrorCoating::transmittance(double wavelength_nm, double angle_of_incidence_rad) const {
  // Transmission is the complement of the reflection fraction, scaled to the pass-band maximum, so
  // R + T = Rmax·s + Tmax·(1 − s) ≤ max(Rmax, Tmax) ≤ 1; the rest is absorbed or scattered.
  return max_transmittance * (1.0 - band_fraction(wavelength_nm, angle_of_incidence_rad));
}

}  // namespace hmd::optics
