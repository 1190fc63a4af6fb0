// Thin-film coatings as spectral reflectance/transmittance curves.
#pragma once

#include <string>
#include <string_view>
#include <vector>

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

struct ThinFilmLayer {
  double index = 1.38;         ///< refractive index (lossless, no dispersion)
  double thickness_nm = 99.6;  ///< physical thickness
};

/// A stack of thin films between an ambient medium and a substrate (an anti-reflection coating).
/// Reflectance by the characteristic-matrix (Abelès) method: exact for plane waves and homogeneous,
/// lossless layers; unpolarised (the mean of s and p). The layers' indices do not vary with the
/// wavelength (an approximation: real MgF₂ or ZrO₂ change by ≈ 0.01 from 550 to 830 nm). No layers is the
/// bare interface (Fresnel). A lossless stack reflects the same from either side.
struct ThinFilmStack {
  std::vector<ThinFilmLayer> layers;  ///< from the ambient side towards the substrate

  /// Empty when valid, else the rule that was broken (indices 1–3, thicknesses 0–5000 nm, ≤ 64 layers).
  std::string validate() const;
  /// Reflectance of light meeting the stack from medium `n_from` at incidence cosine `cos_incidence`,
  /// passing into `n_to`; `from_ambient` says which side it comes from. 1 under total internal
  /// reflection and at grazing incidence (cos 0).
  double reflectance(double wavelength_nm, double cos_incidence, double n_from, double n_to,
                     bool from_ambient) const;

  /// A single quarter-wave MgF₂ layer (n 1.38) at 550 nm: the classic single-layer AR coating.
  static ThinFilmStack single_layer_mgf2();
  /// The quarter–half–quarter broadband visible AR coating (from the air: MgF₂ 1.38 λ/4, ZrO₂ 2.10
  /// λ/2, Al₂O₃ 1.63 λ/4 at λ = 510 nm), the textbook three-layer design; in the near-IR it reflects
  /// more than bare glass (4.9 % at 830 nm on n 1.5).
  static ThinFilmStack broadband_visible();
};

}  // namespace hmd::optics
