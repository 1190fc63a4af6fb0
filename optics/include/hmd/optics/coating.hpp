// Thin-film coatings as spectral reflectance/transmittance curves.
#pragma once

#include <string_view>

namespace hmd::optics {

/// A dichroic short-pass ("hot") mirror: reflects above its edge, transmits below it.
/// Model (an approximation, named and measured in docs/optics.md): a logistic edge of width
/// `edge_width_nm` centred at λ_e(θ) = edge_nm · sqrt(1 − (sin θ / effective_index)²), the standard
/// first-order blue shift of an interference stack with angle of incidence θ; unpolarised.
struct HotMirrorCoating {
  double edge_nm = 725.0;           ///< 50 % point at normal incidence
  double edge_width_nm = 1.5;       ///< logistic scale: 10–90 % over ≈ 4.4 × this
  double effective_index = 1.8;     ///< of the stack, sets the angle shift
  double max_reflectance = 0.98;    ///< in the reflection band (IR)
  double max_transmittance = 0.95;  ///< in the pass band (visible)

  /// Returns an empty string when valid, else the rule that was broken.
  std::string_view validate() const;
  double edge_at(double angle_of_incidence_rad) const;  ///< nm
  double reflectance(double wavelength_nm, double angle_of_incidence_rad) const;
  double transmittance(double wavelength_nm, double angle_of_incidence_rad) const;

 private:
  double band_fraction(double wavelength_nm, double angle_of_incidence_rad) const;
};

}  // namespace hmd::optics
