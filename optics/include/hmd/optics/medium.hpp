// Optical media: refractive index as a function of wavelength (nm), and a named catalogue.
#pragma once

#include <array>
#include <string>
#include <variant>
#include <vector>

namespace hmd::optics {

struct ConstantIndex {
  double n = 1.0;
};

/// n(λ) = A + B/λ² + C/λ⁴ with λ in µm (B in µm², C in µm⁴).
struct Cauchy {
  double a = 1.0, b = 0.0, c = 0.0;
};

/// n²(λ) − 1 = Σ B_i λ² / (λ² − C_i), λ in µm, C_i in µm²; 1 to 3 terms.
struct Sellmeier {
  std::vector<double> b;
  std::vector<double> c_um2;
};

/// Navarro, Santamaría & Bescós (1985) ocular dispersion: n(λ) = Σ α_i(λ) n_i, a weighted sum of the
/// medium's indices at 365, 486.1, 656.3 and 1014 nm with α_i = a_i + b_i λ² + c_i/λ² + d_i/λ⁴ (λ in µm;
/// the weights sum to 1 at every λ; they are a fit, not an exact interpolation through the four).
struct NavarroDispersion {
  std::array<double, 4> n_ref{};  ///< n at 365.0, 486.1, 656.3, 1014.0 nm
};

/// Linear interpolation in a table of (wavelength_nm, n), wavelengths strictly increasing.
struct TabulatedIndex {
  std::vector<double> wavelength_nm;
  std::vector<double> n;
};

using Dispersion = std::variant<ConstantIndex, Cauchy, Sellmeier, NavarroDispersion, TabulatedIndex>;

struct Medium {
  std::string name;
  Dispersion dispersion = ConstantIndex{};
  /// Added to the model's n. The Gullstrand–Le Grand media are specified at 589 nm only; they take
  /// the Navarro curve shifted to pass through their 589 nm value (approximation: docs/optics.md).
  double offset = 0.0;
  double min_wavelength_nm = 400.0;  ///< validity range of the data
  double max_wavelength_nm = 1000.0;

  /// n at λ (nm). No range check here (hot path): callers check `valid_at` once per wavelength.
  double index(double wavelength_nm) const;
  bool valid_at(double wavelength_nm) const {
    return wavelength_nm >= min_wavelength_nm && wavelength_nm <= max_wavelength_nm;
  }
};

/// The named catalogue (indices relative to standard air, so air = 1): air, pmma, bk7, polycarbonate, the
/// Gullstrand–Le Grand (gle_*) and Navarro 1985 (navarro_*) eye media, and the Stengel et al. 2015 paper
/// preset (stengel2015_*).
const std::vector<Medium>& material_catalogue();
/// A catalogue medium by name, or nullptr.
const Medium* find_material(const std::string& name);

/// Checks a dispersion model's parameters (positive indices, increasing tables, 1–3 Sellmeier
/// terms); returns an empty string when valid, else the rule that was broken.
std::string check_dispersion(const Dispersion& dispersion);

}  // namespace hmd::optics
