// Media: published indices (golden values) and the dispersion models' algebra.
#include <gtest/gtest.h>

#include <cmath>

#include "hmd/optics/medium.hpp"

namespace hmd::optics {
namespace {

double n_of(const char* name, double nm) {
  const Medium* m = find_material(name);
  EXPECT_NE(m, nullptr) << name;
  return m ? m->index(nm) : NAN;
}

TEST(Medium, PmmaSultanovaGoldenValues) {
  // DESIGN.md physics reference, ±2e-5.
  EXPECT_NEAR(n_of("pmma", 560.0), 1.49202, 2e-5);
  EXPECT_NEAR(n_of("pmma", 830.0), 1.48379, 2e-5);
  EXPECT_NEAR(n_of("pmma", 950.0), 1.48220, 2e-5);
}

TEST(Medium, CatalogueGlassesMatchPublishedIndices) {
  EXPECT_NEAR(n_of("bk7", 587.56), 1.51680, 1e-5);         // Schott N-BK7 n_d
  EXPECT_NEAR(n_of("bk7", 486.13), 1.52238, 1e-5);         // n_F
  EXPECT_NEAR(n_of("polycarbonate", 587.6), 1.585, 1e-3);  // n_d of bisphenol-A polycarbonate
  EXPECT_EQ(n_of("air", 830.0), 1.0);                      // indices are relative to standard air
}

TEST(Medium, NavarroEyeMediaAt589AndNearInfrared) {
  // Navarro 1985 quotes 589 nm indices rounded to 3-4 digits; the dispersion formula reproduces them
  // to within 1e-3 (its interpolation through the 4 reference wavelengths is not exact at 589 nm).
  EXPECT_NEAR(n_of("navarro_cornea", 589.0), 1.376, 1e-3);
  EXPECT_NEAR(n_of("navarro_aqueous", 589.0), 1.3374, 1e-3);
  EXPECT_NEAR(n_of("navarro_lens", 589.0), 1.42, 1e-3);
  EXPECT_NEAR(n_of("navarro_vitreous", 589.0), 1.336, 1e-3);
  // DESIGN.md: near-IR cornea/aqueous at 850 nm ≈ 1.370/1.331.
  EXPECT_NEAR(n_of("navarro_cornea", 850.0), 1.370, 5e-4);
  EXPECT_NEAR(n_of("navarro_aqueous", 850.0), 1.331, 5e-4);
  // Normal dispersion: the index falls with wavelength over the whole validity range.
  for (const char* name : {"navarro_cornea", "navarro_aqueous", "navarro_lens", "navarro_vitreous"})
    for (double nm = 400.0; nm < 1000.0; nm += 10.0) EXPECT_GT(n_of(name, nm), n_of(name, nm + 10.0)) << name;
}

TEST(Medium, GullstrandLeGrandMediaAnchoredAt589) {
  EXPECT_NEAR(n_of("gle_cornea", 589.0), 1.3771, 1e-12);
  EXPECT_NEAR(n_of("gle_aqueous", 589.0), 1.3374, 1e-12);
  EXPECT_NEAR(n_of("gle_lens", 589.0), 1.42, 1e-12);
  EXPECT_NEAR(n_of("gle_vitreous", 589.0), 1.336, 1e-12);
  // The borrowed Navarro shape against Le Grand's own Cornu dispersion at 850 nm (DESIGN.md:
  // 1.3713 / 1.3318): this bounds the anchoring approximation's error at the eye camera's wavelength.
  EXPECT_NEAR(n_of("gle_cornea", 850.0), 1.3713, 5e-4);
  EXPECT_NEAR(n_of("gle_aqueous", 850.0), 1.3318, 5e-4);
}

TEST(Medium, PaperPresetIndices) {
  EXPECT_EQ(n_of("stengel2015_cornea", 830.0), 1.2);
  EXPECT_EQ(n_of("stengel2015_fluid", 830.0), 1.276);
}

TEST(Medium, DispersionModelsEvaluateTheirFormulas) {
  Medium cauchy{"c", Cauchy{1.5, 0.004, 1e-4}};
  const double um = 0.7;
  EXPECT_NEAR(cauchy.index(700.0), 1.5 + 0.004 / (um * um) + 1e-4 / std::pow(um, 4), 1e-15);
  Medium sellmeier{"s", Sellmeier{{1.0, 0.2}, {0.01, 100.0}}};
  EXPECT_NEAR(sellmeier.index(700.0),
              std::sqrt(1.0 + um * um / (um * um - 0.01) + 0.2 * um * um / (um * um - 100.0)), 1e-15);
  Medium table{"t", TabulatedIndex{{500.0, 600.0, 800.0}, {1.50, 1.49, 1.47}}};
  EXPECT_DOUBLE_EQ(table.index(600.0), 1.49);
  EXPECT_NEAR(table.index(700.0), 1.48, 1e-15);
  EXPECT_NEAR(table.index(550.0), 1.495, 1e-15);
}

TEST(Medium, DispersionChecksNameTheRule) {
  EXPECT_NE(check_dispersion(ConstantIndex{0.9}), "");
  EXPECT_NE(check_dispersion(Sellmeier{{}, {}}), "");
  EXPECT_NE(check_dispersion(Sellmeier{{1, 1, 1, 1}, {0, 0, 0, 0}}), "");
  EXPECT_NE(check_dispersion(TabulatedIndex{{600.0, 500.0}, {1.5, 1.5}}), "");
  EXPECT_EQ(check_dispersion(Sellmeier{{1.1819}, {0.011313}}), "");
}

TEST(Medium, CatalogueCoversTheEyeCameraBand) {
  for (const Medium& m : material_catalogue()) {
    EXPECT_TRUE(m.valid_at(400.0) && m.valid_at(1000.0)) << m.name;
    EXPECT_GE(m.index(830.0), 1.0) << m.name;
  }
}

}  // namespace
}  // namespace hmd::optics
