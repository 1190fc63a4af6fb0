#include "hmd/optics/coating.hpp"

#include <cmath>
#include <complex>
#include <numbers>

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

std::string ThinFilmStack::validate() const {
  if (layers.size() > 64) return "at most 64 layers";
  for (const ThinFilmLayer& l : layers) {
    if (!(l.index >= 1.0 && l.index <= 3.0)) return "every layer's index must lie within [1, 3]";
    if (!(l.thickness_nm >= 0.0 && l.thickness_nm <= 5000.0))
      return "every layer's thickness_nm must lie within [0, 5000]";
  }
  return {};
}

double ThinFilmStack::reflectance(double wavelength_nm, double cos_incidence, double n_from, double n_to,
                                  bool from_ambient) const {
  using Complex = std::complex<double>;
  const double c = std::min(1.0, std::abs(cos_incidence));
  const double invariant =
      n_from * std::sqrt(std::max(0.0, 1.0 - c * c));  // n sin θ, the same in every layer
  // Total internal reflection, and grazing incidence (where the admittances' 0 / 0 has the limit 1).
  if (invariant >= n_to || c <= 0.0) return 1.0;
  const double n_ambient = from_ambient ? n_from : n_to, n_substrate = from_ambient ? n_to : n_from;
  const auto cosine = [&](double n) {
    return std::sqrt(Complex(1.0 - (invariant / n) * (invariant / n), 0.0));
  };
  double r_sum = 0.0;
  for (const bool s_polarised : {true, false}) {
    // Tilted admittances: η = n cos θ (s) or n / cos θ (p).
    const auto admittance = [&](double n) { return s_polarised ? n * cosine(n) : n / cosine(n); };
    // [B, C]ᵀ = Π M_j [1, η_substrate]ᵀ, multiplied from the substrate outwards.
    Complex b(1.0, 0.0), cc = admittance(n_substrate);
    for (auto it = layers.rbegin(); it != layers.rend(); ++it) {
      const Complex delta =
          2.0 * std::numbers::pi / wavelength_nm * it->index * it->thickness_nm * cosine(it->index);
      const Complex eta = admittance(it->index);
      const Complex cos_d = std::cos(delta), i_sin_d = Complex(0.0, 1.0) * std::sin(delta);
      const Complex nb = cos_d * b + i_sin_d / eta * cc;
      const Complex nc = i_sin_d * eta * b + cos_d * cc;
      b = nb;
      cc = nc;
    }
    const Complex eta0 = admittance(n_ambient);
    r_sum += std::norm((eta0 * b - cc) / (eta0 * b + cc));
  }
  return 0.5 * r_sum;
}

ThinFilmStack ThinFilmStack::single_layer_mgf2() {
  return {{{1.38, 550.0 / (4.0 * 1.38)}}};
}

ThinFilmStack ThinFilmStack::broadband_visible() {
  constexpr double kDesignNm = 510.0;
  return {
      {{1.38, kDesignNm / (4.0 * 1.38)}, {2.10, kDesignNm / (2.0 * 2.10)}, {1.63, kDesignNm / (4.0 * 1.63)}}};
}

}  // namespace hmd::optics
