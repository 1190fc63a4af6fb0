#include "hmd/optics/medium.hpp"

#include <algorithm>
#include <cmath>

#include "hmd/core/overloaded.hpp"

namespace hmd::optics {
namespace {

using core::Overloaded;

double navarro_index(const NavarroDispersion& m, double lambda_um) {
  // α_i(λ) = a + b λ² + c / λ² + d / λ⁴ (Navarro et al. 1985, dispersion coefficients).
  static constexpr double kAlpha[4][4] = {
      {0.66147196, -0.40352796, -0.28046790, 0.03385979},
      {-4.20146383, 2.73508956, 1.50543784, -0.11593235},
      {6.29834237, -4.69409935, -1.57508650, 0.10293038},
      {-1.75835059, 2.36253794, 0.35011657, -0.02085782},
  };
  const double l2 = lambda_um * lambda_um;
  double n = 0.0;
  for (int i = 0; i < 4; ++i) {
    const double alpha = kAlpha[i][0] + kAlpha[i][1] * l2 + kAlpha[i][2] / l2 + kAlpha[i][3] / (l2 * l2);
    n += alpha * m.n_ref[i];
  }
  return n;
}

double tabulated_index(const TabulatedIndex& m, double wavelength_nm) {
  const auto& w = m.wavelength_nm;
  if (w.size() == 1) return m.n.front();
  auto it = std::upper_bound(w.begin(), w.end(), wavelength_nm);
  size_t hi = std::clamp<size_t>(static_cast<size_t>(it - w.begin()), 1, w.size() - 1);
  const double f = (wavelength_nm - w[hi - 1]) / (w[hi] - w[hi - 1]);
  return m.n[hi - 1] + f * (m.n[hi] - m.n[hi - 1]);
}

Medium make(std::string name, Dispersion dispersion, double min_nm, double max_nm, double offset = 0.0) {
  Medium m;
  m.name = std::move(name);
  m.dispersion = std::move(dispersion);
  m.offset = offset;
  m.min_wavelength_nm = min_nm;
  m.max_wavelength_nm = max_nm;
  return m;
}

// Navarro 1985 reference indices at 365, 486.1, 656.3, 1014 nm (unaccommodated lens).
constexpr NavarroDispersion kNavarroCornea{{1.3975, 1.3807, 1.37405, 1.3668}};
constexpr NavarroDispersion kNavarroAqueous{{1.3593, 1.3422, 1.3354, 1.3278}};
constexpr NavarroDispersion kNavarroLens{{1.4492, 1.4263, 1.4175, 1.4097}};
constexpr NavarroDispersion kNavarroVitreous{{1.3565, 1.3407, 1.3341, 1.3273}};

/// A Gullstrand–Le Grand medium: its 589 nm index with the Navarro curve's wavelength dependence.
Medium gle(std::string name, const NavarroDispersion& shape, double n_589) {
  return make(std::move(name), shape, 365.0, 1014.0, n_589 - navarro_index(shape, 0.589));
}

std::vector<Medium> build_catalogue() {
  std::vector<Medium> c;
  // Indices here are relative to standard air, as glass catalogues and the eye models publish them, so
  // air is exactly 1 (absolute air is ~1.00027 in the visible; using it with air-relative glass
  // indices would double-count it and shift the Gullstrand-Le Grand eye's power by 0.035 D).
  c.push_back(make("air", ConstantIndex{1.0}, 0.0, 1e9));
  // PMMA, Sultanova et al. (2009): n² − 1 = 1.1819 λ² / (λ² − 0.011313).
  c.push_back(make("pmma", Sellmeier{{1.1819}, {0.011313}}, 400.0, 1100.0));
  // Polycarbonate, Sultanova et al. (2009): n² − 1 = 1.4182 λ² / (λ² − 0.021304).
  c.push_back(make("polycarbonate", Sellmeier{{1.4182}, {0.021304}}, 400.0, 1100.0));
  // Schott N-BK7 catalogue Sellmeier coefficients.
  c.push_back(
      make("bk7", Sellmeier{{1.03961212, 0.231792344, 1.01046945}, {0.00600069867, 0.0200179144, 103.560653}},
           300.0, 2500.0));
  c.push_back(make("navarro_cornea", kNavarroCornea, 365.0, 1014.0));
  c.push_back(make("navarro_aqueous", kNavarroAqueous, 365.0, 1014.0));
  c.push_back(make("navarro_lens", kNavarroLens, 365.0, 1014.0));
  c.push_back(make("navarro_vitreous", kNavarroVitreous, 365.0, 1014.0));
  c.push_back(gle("gle_cornea", kNavarroCornea, 1.3771));
  c.push_back(gle("gle_aqueous", kNavarroAqueous, 1.3374));
  c.push_back(gle("gle_lens", kNavarroLens, 1.42));
  c.push_back(gle("gle_vitreous", kNavarroVitreous, 1.336));
  // The paper's eye indices (§4.2, N_D = 1.2 and 1.276): not physiological, kept as a named preset.
  c.push_back(make("stengel2015_cornea", ConstantIndex{1.2}, 0.0, 1e9));
  c.push_back(make("stengel2015_fluid", ConstantIndex{1.276}, 0.0, 1e9));
  return c;
}

}  // namespace

double Medium::index(double wavelength_nm) const {
  const double um = wavelength_nm * 1e-3;
  const double n = std::visit(
      Overloaded{[](const ConstantIndex& m) { return m.n; },
                 [&](const Cauchy& m) { return m.a + m.b / (um * um) + m.c / (um * um * um * um); },
                 [&](const Sellmeier& m) {
                   double n2 = 1.0;
                   for (size_t i = 0; i < m.b.size(); ++i) n2 += m.b[i] * um * um / (um * um - m.c_um2[i]);
                   return std::sqrt(n2);
                 },
                 [&](const NavarroDispersion& m) { return navarro_index(m, um); },
                 [&](const TabulatedIndex& m) { return tabulated_index(m, wavelength_nm); }},
      dispersion);
  return n + offset;
}

const std::vector<Medium>& material_catalogue() {
  static const std::vector<Medium> catalogue = build_catalogue();
  return catalogue;
}

const Medium* find_material(const std::string& name) {
  for (const Medium& m : material_catalogue())
    if (m.name == name) return &m;
  return nullptr;
}

std::string check_dispersion(const Dispersion& dispersion) {
  return std::visit(
      Overloaded{[](const ConstantIndex& m) -> std::string {
                   return m.n >= 1.0 ? "" : "refractive index must be >= 1";
                 },
                 [](const Cauchy& m) -> std::string { return m.a >= 1.0 ? "" : "Cauchy A must be >= 1"; },
                 [](const Sellmeier& m) -> std::string {
                   if (m.b.empty() || m.b.size() > 3) return "Sellmeier needs 1 to 3 terms";
                   if (m.b.size() != m.c_um2.size()) return "Sellmeier B and C need the same number of terms";
                   return "";
                 },
                 [](const NavarroDispersion& m) -> std::string {
                   for (double n : m.n_ref)
                     if (n < 1.0) return "Navarro reference indices must be >= 1";
                   return "";
                 },
                 [](const TabulatedIndex& m) -> std::string {
                   if (m.wavelength_nm.empty() || m.wavelength_nm.size() != m.n.size())
                     return "table needs as many indices as wavelengths, at least one";
                   for (size_t i = 0; i < m.n.size(); ++i) {
                     if (m.n[i] < 1.0) return "refractive index must be >= 1";
                     if (i > 0 && !(m.wavelength_nm[i] > m.wavelength_nm[i - 1]))
                       return "table wavelengths must increase strictly";
                   }
                   return "";
                 }},
      dispersion);
}

}  // namespace hmd::optics
