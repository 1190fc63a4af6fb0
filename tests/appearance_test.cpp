// The realism features of the renders (docs/rendering.md, "Appearance"): the skin's procedural
// texture keeps its mean reflectance, its relief normals follow its height field and are shaded close
// to exact next-event estimation; procedural lashes grow where and as drawn; everything is
// deterministic and labelled (the lashes' mask class).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <set>

#include <nlohmann/json.hpp>

#include "first_hits.hpp"
#include "hmd/core/error.hpp"
#include "hmd/core/random.hpp"
#include "hmd/optics/interaction.hpp"
#include "hmd/sim/iris_texture.hpp"
#include "hmd/sim/labels.hpp"
#include "hmd/sim/mesh.hpp"
#include "hmd/sim/optics_dust.hpp"
#include "hmd/sim/optics_haze.hpp"
#include "hmd/sim/render_job.hpp"
#include "hmd/sim/renderer.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/sim/sclera_texture.hpp"
#include "hmd/sim/skin_texture.hpp"
#include "hmd/sim/surface_lighting.hpp"
#include "test_support.hpp"
#include "thread_determinism.hpp"

namespace hmd::sim {
namespace {

const std::string kScene = test::source_path("scenes/stengel2015.json");
constexpr double kDeg = std::numbers::pi / 180.0;

/// A point of the lid sheet (the generated eyelids' 14.1 mm sphere) at azimuth u, elevation v.
Vec3 sheet(double u, double v) {
  return 14.1 * Vec3(std::sin(u) * std::cos(v), std::sin(v), std::cos(u) * std::cos(v));
}

TEST(SkinTexture, TheReflectanceFactorAveragesOneAndVariesWithTheSeed) {
  // Over the lid sheet (±75° × ±62°, area-weighted) and 20 seeds, the factor at full contrast
  // averages 1 within 1 % (skin_albedo stays the skin's mean reflectance) and spreads by more than
  // 5 %; contrast 0 is 1 exactly; another seed is another skin.
  double sum = 0, sum2 = 0, area = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const SkinTexture t{1.0, 0.0, seed};
    for (int i = 0; i < 120; ++i)
      for (int j = 0; j < 150; ++j) {
        const double v = (-62.0 + 124.0 * (i + 0.5) / 120) * kDeg,
                     u = (-75.0 + 150.0 * (j + 0.5) / 150) * kDeg;
        const double w = std::cos(v), f = skin_albedo_factor(sheet(u, v), t);
        EXPECT_GE(f, 0.0);
        sum += w * f;
        sum2 += w * f * f;
        area += w;
      }
  }
  const double mean = sum / area;
  std::printf("skin texture: mean factor %.5f, sd %.4f\n", mean, std::sqrt(sum2 / area - mean * mean));
  EXPECT_NEAR(mean, 1.0, 0.01);
  EXPECT_GT(std::sqrt(sum2 / area - mean * mean), 0.05);
  EXPECT_EQ(skin_albedo_factor(sheet(0.1, 0.5), SkinTexture{0.0, 1.0, 1}), 1.0);
  EXPECT_NE(skin_albedo_factor(sheet(0.1, 0.5), SkinTexture{1.0, 0.0, 1}),
            skin_albedo_factor(sheet(0.1, 0.5), SkinTexture{1.0, 0.0, 2}));
}

TEST(SkinTexture, ReliefNormalsTiltDownTheHeightFieldsSlope) {
  // Finite-difference check of the bumped normal: for a tangent step δ = 0.2 µm (a fifth of the
  // normal's own step, so an independent difference), the height changes by −(tilt · t) δ, where the
  // tilt n'/(n'·n) − n is what the relief bends the normal by. Over 400 points with slopes up to
  // about 1, agreement within 2 % of the largest slope (central differences of a C² field).
  const SkinTexture t{0.0, 1.0, 7};
  core::Rng rng(3, 5);
  double worst = 0.0, largest = 0.0;
  for (int k = 0; k < 400; ++k) {
    const double u = (-60 + 120 * rng.uniform()) * kDeg, v = (25 + 30 * rng.uniform()) * kDeg;
    const Vec3 p = sheet(u, v), n = p.normalized();
    const Vec3 bent = skin_bumped_normal(p, n, t);
    const Vec3 tilt = bent / bent.dot(n) - n;
    const Vec3 e1 = Vec3::UnitY().cross(n).normalized(), e2 = n.cross(e1);
    for (const Vec3& dir : {e1, e2}) {
      constexpr double delta = 2e-4;
      const double slope = (skin_height(p + delta * dir, t) - skin_height(p - delta * dir, t)) / (2 * delta);
      worst = std::max(worst, std::abs(slope + tilt.dot(dir)));
      largest = std::max(largest, std::abs(slope));
    }
  }
  std::printf("relief: largest slope %.3f, worst normal disagreement %.2e\n", largest, worst);
  EXPECT_GT(largest, 0.3);
  EXPECT_LT(worst, 0.02 * largest);
}

TEST(SkinTexture, ReliefShadingIsCloseToExactNextEventEstimationAndOffIsTheSmoothSkin) {
  // Camera rays over the image that first meet the lids' skin: the relief's shading E + V·(n' − n)
  // from the cached nodes against next-event estimation at the hit with the bent normal n'. The
  // approximation keeps the lights above the smooth normal's horizon; mean error tolerance 2 % (the
  // renderer's noise aim, as for the caches). With the texture off the skin's irradiance is the
  // cache's, exactly.
  const Scene s = load_scene_file(kScene, {"eye.yaw_deg=10", "eye.pitch_deg=-5", "eye.skin_relief=1",
                                           "eye.skin_texture_contrast=1", "eye.skin_texture_seed=4"});
  const Scene smooth = load_scene_file(kScene, {"eye.yaw_deg=10", "eye.pitch_deg=-5"});
  const RenderGeometry geometry(s), smooth_geometry(smooth);
  const SurfaceLighting cache(s, geometry), smooth_cache(smooth, smooth_geometry);
  const Pose orbit_from_hmd = s.eye.hmd_from_orbit().inverse();
  double error = 0, total = 0, bent_by = 0;
  int hits = 0;
  std::uint64_t shadow = 0;
  test::for_each_first_hit(
      s, geometry, 4, [&](const Hit& hit, bool front, const Face& f, const Vec3& facing) {
        if (f.kind == FaceKind::kSkin) {
          const Vec3 n = cache.shading_normal(hit, front);
          const Vec3 bent =
              orbit_from_hmd.linear().transpose() *
              skin_bumped_normal(orbit_from_hmd * hit.point, orbit_from_hmd.linear() * n, s.eye.skin_texture);
          double factor = 0.0;
          const double shaded = cache.skin_irradiance(hit, front, factor, shadow);
          const double exact = direct_irradiance(s, geometry, hit, bent, shadow);
          error += std::abs(shaded - exact);
          total += exact;
          bent_by += std::acos(std::min(1.0, bent.dot(n)));
          ++hits;
          EXPECT_NEAR(factor, skin_albedo_factor(orbit_from_hmd * hit.point, s.eye.skin_texture), 1e-15);
          double one = 0.0;
          EXPECT_EQ(smooth_cache.skin_irradiance(hit, front, one, shadow),
                    smooth_cache.irradiance(hit, front, facing, shadow));
          EXPECT_EQ(one, 1.0);
        }
      });
  ASSERT_GT(hits, 1000);
  std::printf("relief shading: %d skin hits, mean bend %.2f deg, mean relative error %.4f\n", hits,
              bent_by / hits / kDeg, error / total);
  EXPECT_GT(bent_by / hits / kDeg, 0.5);  // the relief does bend the normals
  EXPECT_LT(error / total, 0.02);
}

TEST(Lashes, ProceduralLashesGrowFromTheMarginsAsDrawn) {
  // Density 1: 120 upper and 65 lower lashes, 4 segments (8 triangles) each; every root on the
  // margin's sphere (0.2 mm inside the lid sheet); mid-lid lashes longer than those at the canthi;
  // lengths spread; the same seed gives the same mesh and another seed another one; the bundled comb
  // keeps its 64 + 36 alike lashes.
  LashOptions l;
  l.seed = 9;
  const MorphMesh mesh = generate_lashes({}, l);
  ASSERT_EQ(mesh.triangles.size(), static_cast<size_t>((120 + 65) * 8));
  ASSERT_EQ(mesh.positions.size(), static_cast<size_t>((120 + 65) * 10));
  std::vector<double> lengths;
  for (int k = 0; k < 185; ++k) {
    const Vec3* q = &mesh.positions[static_cast<size_t>(k) * 10];
    EXPECT_NEAR((0.5 * (q[0] + q[1])).norm(), 14.1 - 0.2, 1e-9);
    double length = 0;
    for (int j = 0; j < 4; ++j)
      length += (0.5 * (q[2 * j + 2] + q[2 * j + 3]) - 0.5 * (q[2 * j] + q[2 * j + 1])).norm();
    lengths.push_back(length);
  }
  // Upper lashes 0..119: the middle 20 against the outer 10 at each end (expected ratio 1.2, the
  // spread's share of it ±0.04).
  double middle = 0, outer = 0;
  for (int k = 0; k < 10; ++k) {
    middle += lengths[50 + k] + lengths[60 + k];
    outer += lengths[k] + lengths[110 + k];
  }
  EXPECT_GT(middle, 1.1 * outer);
  const auto [lo, hi] = std::minmax_element(lengths.begin(), lengths.begin() + 120);
  EXPECT_GT(*hi / *lo, 1.5);
  EXPECT_LT(*hi, 10.0 * 1.8);
  EXPECT_EQ(generate_lashes({}, l).positions, mesh.positions);
  l.seed = 10;
  EXPECT_NE(generate_lashes({}, l).positions, mesh.positions);
  EXPECT_EQ(generate_lashes().triangles.size(), static_cast<size_t>((64 + 36) * 8));
  // Mascara: wider ribbons, darker.
  l.mascara = 1.0;
  const MorphMesh coated = generate_lashes({}, l);
  EXPECT_NEAR((coated.positions[1] - coated.positions[0]).norm(),
              2.5 * (mesh.positions[1] - mesh.positions[0]).norm(), 1e-9);
  EXPECT_NEAR(coated.albedo, 0.3 * mesh.albedo, 1e-12);
}

TEST(Lashes, AreTheirOwnMaskClassFollowTheLidsAndNameTheirBadFields) {
  const Scene s = load_scene_file(kScene, {R"(eye.lashes={"seed": 2, "mascara": 0.5})"});
  const auto lashes = std::find_if(s.eye.eyelids.begin(), s.eye.eyelids.end(),
                                   [](const TriangleMesh& m) { return m.material == "lashes"; });
  ASSERT_NE(lashes, s.eye.eyelids.end());
  EXPECT_EQ(lashes->triangles.size(), static_cast<size_t>((120 + 65) * 8));
  EXPECT_EQ(std::count_if(s.eye.eyelids.begin(), s.eye.eyelids.end(),
                          [](const TriangleMesh& m) { return m.material == "lashes"; }),
            1);
  // A closing lid carries its lashes down.
  const Scene shut =
      load_scene_file(kScene, {R"(eye.lashes={"seed": 2, "mascara": 0.5})", "eye.eyelid_openness=0.2"});
  const auto shut_lashes = std::find_if(shut.eye.eyelids.begin(), shut.eye.eyelids.end(),
                                        [](const TriangleMesh& m) { return m.material == "lashes"; });
  EXPECT_LT(shut_lashes->positions[600].y(), lashes->positions[600].y() - 3.0);  // mid-lid upper lash's root
  RenderOptions o;
  o.spp = 1;
  o.window = {0, 0, 1, 1};
  const RenderResult r = render(s, o);
  EXPECT_GT(std::count(r.mask.begin(), r.mask.end(), static_cast<std::uint8_t>(MaskClass::kLashes)), 500);
  const auto error_of = [](const std::vector<std::string>& overrides) -> std::string {
    try {
      load_scene_file(kScene, overrides);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error_of({R"(eye.lashes={"clumping": 2})"}).find("/eye/lashes/clumping"), std::string::npos);
  EXPECT_NE(error_of({R"(eye.lashes={"curly": 2})"}).find("curly"), std::string::npos);
  EXPECT_NE(error_of({"eye.skin_relief=-1"}).find("skin_relief"), std::string::npos);
  EXPECT_NE(error_of({"eye.skin_texture_contrast=2"}).find("skin_texture_contrast"), std::string::npos);
}

TEST(Lashes, MascarasGlossReflectsLightsOffTheLashesWithoutChangingTheMask) {
  // Mascara 1, its film on every lash (gloss 1) against none (gloss 0): the same mask; lash pixels
  // that mirror an LED or bright skin at least 1.5× brighter, the rest a little darker (the film's
  // Fresnel share no longer reaches the diffuse lash under it); energy never gained. By default a
  // scene's gloss is its mascara.
  RenderOptions o;
  o.spp = 1;
  o.window = {180, 40, 280, 240};
  o.mask_outside_window = false;
  const Scene matte = load_scene_file(kScene, {R"(eye.lashes={"mascara": 1, "gloss": 0, "seed": 3})"});
  const Scene glossy = load_scene_file(kScene, {R"(eye.lashes={"mascara": 1, "seed": 3})"});
  ASSERT_EQ(glossy.eye.lashes->gloss, 1.0);
  const RenderResult a = render(matte, o), b = render(glossy, o);
  ASSERT_EQ(a.mask, b.mask);
  EXPECT_EQ(b.stats.energy_gains, 0u);
  int lash = 0, mirrored = 0, dimmer = 0;
  for (size_t i = 0; i < a.mask.size(); ++i) {
    if (a.mask[i] != static_cast<std::uint8_t>(MaskClass::kLashes)) continue;
    ++lash;
    mirrored += b.radiance[i] > 1.5f * a.radiance[i];
    dimmer += b.radiance[i] < a.radiance[i];
  }
  std::printf("mascara gloss: %d lash pixels, %d at least 1.5x brighter, %d dimmer\n", lash, mirrored, dimmer);
  ASSERT_GT(lash, 5000);
  EXPECT_GT(mirrored, lash / 100);
  EXPECT_GT(dimmer, lash / 2);
  EXPECT_EQ(labels_to_json(glossy, compute_labels(glossy))["scene_parameters"]["eye"]["lashes"]["gloss"], 1.0);
  try {
    load_scene_file(kScene, {R"(eye.lashes={"gloss": 1.5})"});
    ADD_FAILURE() << "gloss 1.5 was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("gloss"), std::string::npos) << e.what();
  }
}

TEST(Render, TheAppearanceFeaturesAreTheSameForAnyThreadCountAndFollowTheirSeeds) {
  const std::vector<std::string> on = {"eye.skin_relief=1",
                                       "eye.skin_texture_contrast=1",
                                       R"(eye.lashes={"seed": 5})",
                                       "eye.sclera_vessels=1",
                                       "eye.skin_bounce_rays=9",
                                       R"(headset.dust={"lens": 1, "hot_mirror": 1})",
                                       R"(headset.haze={"lens": 0.01, "hot_mirror": 0.01, "smears": 1})"};
  Scene s = load_scene_file(kScene, on);
  RenderOptions o;
  o.spp = 1;
  o.seed = 3;
  o.window = {200, 60, 240, 120};
  const RenderResult one = test::expect_same_on_one_and_two_threads(s, o).first;
  std::vector<std::string> other = on;
  other.push_back("eye.skin_texture_seed=2");
  const RenderResult skin = render(load_scene_file(kScene, other), o);
  EXPECT_NE(0, std::memcmp(one.radiance.data(), skin.radiance.data(), one.radiance.size() * sizeof(float)));
  EXPECT_EQ(one.mask, skin.mask);  // the texture changes the shading, not the geometry
  other.back() = R"(eye.lashes={"seed": 6})";
  EXPECT_NE(render(load_scene_file(kScene, other), o).mask, one.mask);
}

TEST(IrisTexture, WithoutFamiliesThePatternIsTheFibresOfBefore) {
  // Golden values of the fibres pattern as it was before the families (seed 7, contrast 0.3,
  // 2026-12-24): a scene that sets no family renders the iris it did.
  const IrisPattern pattern(IrisTexture{0.3, 0.0, 0.0, 0.0, 7});
  const double golden[][3] = {{0.05, 0.3, 1.105168350438307},
                              {0.30, 1.7, 0.80104412795352142},
                              {0.55, 3.1, 1.0133987492107228},
                              {0.80, 4.4, 0.96500877155404874},
                              {0.97, 6.0, 0.87011735203644902}};
  for (const auto& g : golden) EXPECT_DOUBLE_EQ(pattern(g[0], g[1]), g[2]);
}

TEST(IrisTexture, EachFamilyDarkensItsOwnZoneAndGrowsWithItsWeight) {
  // Contrast 0 isolates a family. Its factor, averaged over rings of the iris, is lowest where its
  // features live (crypts round the collarette at ρ 0.18–0.48, furrows in the ciliary zone at ρ
  // 0.55–0.93, spots over ρ 0.15–0.92) and highest, the renormalisation's 1 / mean, where none can
  // be (the pupil's margin, ρ < 0.08); raising a weight keeps the features drawn before.
  const auto ring_mean = [](const IrisPattern& p, double lo, double hi) {
    double sum = 0.0;
    int n = 0;
    for (int i = 0; i < 40; ++i)
      for (int j = 0; j < 720; ++j, ++n)
        sum += p(lo + (hi - lo) * (i + 0.5) / 40, 2 * std::numbers::pi * j / 720);
    return sum / n;
  };
  const auto lowest = [](const IrisPattern& p) {
    double least = 1e9;
    for (int i = 0; i < 400; ++i)
      for (int j = 0; j < 1440; ++j)
        least = std::min(least, p((i + 0.5) / 400, 2 * std::numbers::pi * j / 1440));
    return least;
  };
  const IrisPattern crypts(IrisTexture{0.0, 1.0, 0.0, 0.0, 3}), furrows(IrisTexture{0.0, 0.0, 1.0, 0.0, 3}),
      spots(IrisTexture{0.0, 0.0, 0.0, 1.0, 3});
  const double margin = ring_mean(crypts, 0.0, 0.08);
  EXPECT_GT(margin, 1.01);  // the crypts darken at least 1 % of the iris's mean
  EXPECT_LT(ring_mean(crypts, 0.2, 0.45), margin - 0.04);
  EXPECT_LT(lowest(crypts), 0.6 * margin);
  const double inner = ring_mean(furrows, 0.0, 0.5);
  EXPECT_NEAR(ring_mean(furrows, 0.0, 0.08), inner, 1e-12);  // no furrow reaches inside ρ = 0.5
  EXPECT_LT(ring_mean(furrows, 0.55, 0.95), inner - 0.01);
  EXPECT_LT(lowest(furrows), 0.8 * inner);
  EXPECT_LT(lowest(spots), 0.75 * ring_mean(spots, 0.0, 0.08));
  std::printf("iris families: crypts margin %.3f collarette %.3f lowest %.3f; furrows inner %.3f ciliary "
              "%.3f lowest %.3f; spots margin %.3f lowest %.3f\n",
              margin, ring_mean(crypts, 0.2, 0.45), lowest(crypts), inner, ring_mean(furrows, 0.55, 0.95),
              lowest(furrows), ring_mean(spots, 0.0, 0.08), lowest(spots));
  // Half the crypts: a crypt of the half set is also one of the full set.
  const IrisPattern half(IrisTexture{0.0, 0.5, 0.0, 0.0, 3});
  int dark_in_half = 0, dark_in_both = 0;
  for (int i = 0; i < 200; ++i)
    for (int j = 0; j < 720; ++j) {
      const double rho = (i + 0.5) / 200, phi = 2 * std::numbers::pi * j / 720;
      if (half(rho, phi) < 0.7) {
        ++dark_in_half;
        dark_in_both += crypts(rho, phi) < 0.8;
      }
    }
  EXPECT_GT(dark_in_half, 100);
  EXPECT_EQ(dark_in_both, dark_in_half);
}

TEST(Render, TheIrisFamiliesKeepTheIrisMeanChangeItsPixelsAndAreLabelled) {
  // The families' renormalisation keeps the iris's mean radiance (within 3 %: the pattern's 1 % and
  // the iris's uneven lighting under the features); they change pixels, not the mask.
  RenderOptions o;
  o.spp = 1;
  o.window = {200, 120, 240, 220};
  o.mask_outside_window = false;
  const RenderResult plain = render(load_scene_file(kScene, {}), o);
  const Scene featured =
      load_scene_file(kScene, {"eye.iris_crypts=1", "eye.iris_furrows=1", "eye.iris_spots=1"});
  const RenderResult families = render(featured, o);
  ASSERT_EQ(plain.mask, families.mask);
  double a = 0.0, b = 0.0;
  int n = 0, changed = 0;
  for (size_t i = 0; i < plain.mask.size(); ++i) {
    if (plain.mask[i] != static_cast<std::uint8_t>(MaskClass::kIris)) continue;
    a += plain.radiance[i];
    b += families.radiance[i];
    changed += std::abs(plain.radiance[i] - families.radiance[i]) > 0.1f * plain.radiance[i];
    ++n;
  }
  ASSERT_GT(n, 5000);
  std::printf("iris families in a render: %d iris pixels, mean radiance ratio %.4f, %d changed by > 10 %%\n",
              n, b / a, changed);
  EXPECT_NEAR(b / a, 1.0, 0.03);
  EXPECT_GT(changed, n / 20);
  const nlohmann::json doc = labels_to_json(featured, compute_labels(featured));
  EXPECT_EQ(doc["scene_parameters"]["eye"]["iris_features"]["furrows"], 1.0);
  EXPECT_FALSE(labels_to_json(load_scene_file(kScene, {}), compute_labels(load_scene_file(kScene, {})))
                   ["scene_parameters"]["eye"]
                   .contains("iris_features"));
  const auto error_of = [](const std::string& override) -> std::string {
    try {
      load_scene_file(kScene, {override});
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error_of("eye.iris_crypts=1.5").find("iris_crypts"), std::string::npos);
  EXPECT_NE(error_of("eye.iris_spots=-0.1").find("iris_spots"), std::string::npos);
}

TEST(ScleraTexture, AVesselPassesBeerLambertTwiceThroughItsBlood) {
  // exp(−4 μa √(r² − d²)) with μa = 0.52/mm: a 0.1 mm vessel at its axis lets 0.90122 through
  // (exp(−0.104)), 0.03 mm off it 0.92017 (exp(−0.0832)); none outside it.
  EXPECT_NEAR(vessel_transmittance(0.05, 0.0), 0.901225, 1e-6);
  EXPECT_NEAR(vessel_transmittance(0.05, 0.03), 0.920167, 1e-6);
  EXPECT_EQ(vessel_transmittance(0.05, -0.03), vessel_transmittance(0.05, 0.03));
  EXPECT_EQ(vessel_transmittance(0.05, 0.05), 1.0);
  EXPECT_EQ(vessel_transmittance(0.05, 0.2), 1.0);
}

TEST(ScleraTexture, VesselsOnlyDarkenStopShortOfTheLimbusAndMoreOfThemKeepTheFirst) {
  // On a 0.02° grid over a band of the sclera (polar angle limbus … 80°, azimuth 0 … 40°): off, the
  // factor is 1; on, it lies in (0, 1], each vessel darkening by at most its own axis's Beer–Lambert
  // value (≥ exp(−4 μa · 0.07 mm) = 0.864 for the thickest trunk), so only a crossing of vessels
  // goes below 0.864² = 0.75; a weight of 1 darkens wherever 0.5 does (its trees include them);
  // nothing within 1 mm of the limbus.
  const double radius = 12.0, limbus = std::asin(6.0 / 12.0);
  const Pose hmd_from_eye = Pose::Identity();
  const ScleraPattern off({0.0, 4}, hmd_from_eye, radius, limbus), half({0.5, 4}, hmd_from_eye, radius, limbus),
      full({1.0, 4}, hmd_from_eye, radius, limbus);
  EXPECT_FALSE(off.on());
  int dark = 0, n = 0;
  double lowest = 1.0;
  for (double theta = limbus; theta < 80 * kDeg; theta += 0.02 * kDeg)
    for (double phi = 0.0; phi < 40 * kDeg; phi += 0.02 * kDeg) {
      const Vec3 p = radius * Vec3(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
      const double f = full(p), h = half(p);
      ASSERT_EQ(off(p), 1.0);
      ASSERT_GT(f, 0.0);
      ASSERT_LE(f, 1.0);
      ASSERT_LE(f, h + 1e-15);
      if (theta < limbus + 1.0 / radius) {
        ASSERT_EQ(f, 1.0);
      }
      lowest = std::min(lowest, f);
      dark += f < 0.99;
      ++n;
    }
  std::printf("sclera vessels: %.2f %% of the band darker than 0.99, lowest factor %.3f\n", 100.0 * dark / n,
              lowest);
  EXPECT_GT(dark, n / 200);
  EXPECT_LT(dark, n / 5);
  EXPECT_GE(lowest, 0.75 * 0.75);
}

TEST(Render, ScleraVesselsDarkenTheScleraOnlyAndAreLabelled) {
  RenderOptions o;
  o.spp = 1;
  o.window = {170, 150, 160, 160};
  o.mask_outside_window = false;
  const RenderResult plain = render(load_scene_file(kScene, {"eye.yaw_deg=15"}), o);
  const Scene s = load_scene_file(kScene, {"eye.yaw_deg=15", "eye.sclera_vessels=1"});
  const RenderResult vessels = render(s, o);
  ASSERT_EQ(plain.mask, vessels.mask);
  int sclera = 0, darker = 0, others_changed = 0, others = 0;
  for (size_t i = 0; i < plain.mask.size(); ++i) {
    if (plain.mask[i] == static_cast<std::uint8_t>(MaskClass::kSclera)) {
      ++sclera;
      ASSERT_LE(vessels.radiance[i], plain.radiance[i]);
      darker += vessels.radiance[i] < 0.99f * plain.radiance[i];
    } else if (plain.radiance[i] > 0.0f) {  // inside the window
      ++others;
      others_changed += vessels.radiance[i] != plain.radiance[i];
    }
  }
  std::printf("sclera vessels in a render: %d of %d sclera pixels darker by > 1 %%; %d of %d others changed\n",
              darker, sclera, others_changed, others);
  ASSERT_GT(sclera, 3000);
  EXPECT_GT(darker, sclera / 50);
  // Other pixels change only where a branch of their path meets the sclera (through the cornea's edge).
  EXPECT_LT(others_changed, others / 1000);
  EXPECT_EQ(labels_to_json(s, compute_labels(s))["scene_parameters"]["eye"]["sclera_vessels"], 1.0);
  try {
    load_scene_file(kScene, {"eye.sclera_vessels=2"});
    ADD_FAILURE() << "sclera_vessels=2 was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("sclera_vessels"), std::string::npos);
  }
}

TEST(OpticsDust, ParticlesCoverTheAreaTheirSizesPredict) {
  // 2000 particles on a 5 mm disc, sampled on a 10 µm grid. Radii: nine in ten 10·6^u µm
  // (E[r²] = 1e-4 · 35/ln 36 = 9.767e-4 mm²), one in ten 60–200 µm (E[r²] = 0.018533 mm²), so
  // E[πr²] = 8.583e-3 mm² and the particles' summed area is 17.17 mm² of the disc's 78.54: placed
  // independently, 1 − exp(−17.17/78.54) = 19.6 % of the disc is covered (tolerance 1.5 points: the
  // disc's rim, where particles reach out of it, moves it by about 1 %; the draw's spread is ±0.7).
  // Coverage is the particles' opacity (0.6–1) inside them, softened over the rim's outer 15 %.
  const double radius = 5.0;
  const DustLayer layer(2000, radius, 0.0, 0.0, Pose::Identity(), 3, 0xD057);
  ASSERT_TRUE(layer.on());
  int covered = 0, n = 0, opaque = 0;
  double highest = 0.0;
  for (double x = -radius; x < radius; x += 0.01)
    for (double y = -radius; y < radius; y += 0.01) {
      if (x * x + y * y > radius * radius) continue;
      const DustCover c = layer.at(Vec3(x, y, 0.0));
      ASSERT_GE(c.coverage, 0.0);
      ASSERT_LT(c.coverage, 1.0);
      if (c.coverage > 0.0) {
        ++covered;
        ASSERT_GE(c.albedo, 0.3);
        ASSERT_LE(c.albedo, 0.7);
      }
      opaque += c.coverage >= 0.6;
      highest = std::max(highest, c.coverage);
      ++n;
    }
  const double fraction = static_cast<double>(covered) / n;
  std::printf("optics dust: %.2f %% of the disc covered (1 - exp(-17.17/78.54) = 19.63 %%), highest %.3f\n",
              100.0 * fraction, highest);
  EXPECT_NEAR(fraction, 1.0 - std::exp(-17.17 / 78.54), 0.015);
  EXPECT_GT(opaque, covered / 2);
  EXPECT_FALSE(DustLayer(0, radius, 0.0, 0.0, Pose::Identity(), 3, 0xD057).on());
  EXPECT_EQ(DustLayer(10, radius, 0.0, 0.0, Pose::Identity(), 3, 0xD057).at(Vec3(2 * radius, 0, 0)).coverage, 0.0);
}

TEST(Render, DustOnTheOpticsStopsLightIsLitByWhatLightsItAndIsItsOwnMaskClass) {
  // The default LEDs face the eye, away from the dusty faces: the particles mostly darken (dark
  // specks); only those near the lens's rim, which curves back past the LEDs' plane, catch their
  // light. The ring lights beside the camera light the mirror's coated face: more particles glow.
  // Only pixels whose centre's path the dust mostly blocks change class, to dust; energy is never
  // gained.
  RenderOptions o;
  o.spp = 1;
  const std::string dust = R"(headset.dust={"lens": 1, "hot_mirror": 1, "seed": 4})";
  const RenderResult clean = render(load_scene_file(kScene, {}), o);
  const Scene s = load_scene_file(kScene, {dust});
  const RenderResult dusty = render(s, o);
  EXPECT_EQ(dusty.stats.energy_gains, 0u);
  int dust_px = 0, darker = 0, brighter = 0;
  for (size_t i = 0; i < clean.mask.size(); ++i) {
    if (dusty.mask[i] != clean.mask[i]) {
      ASSERT_EQ(dusty.mask[i], static_cast<std::uint8_t>(MaskClass::kDust));
      ++dust_px;
    }
    darker += dusty.radiance[i] < clean.radiance[i];
    brighter += dusty.radiance[i] > clean.radiance[i];
  }
  std::printf("optics dust in a render: %d dust pixels, %d darker, %d brighter\n", dust_px, darker, brighter);
  EXPECT_GT(dust_px, 20);
  EXPECT_GT(darker, dust_px / 2);
  EXPECT_LT(brighter, darker / 4);
  const std::vector<std::string> lit = {"headset.ring_lights.on=true", "headset.camera.sensor.exposure_ms=2"};
  std::vector<std::string> lit_dust = lit;
  lit_dust.push_back(dust);
  const RenderResult lit_clean = render(load_scene_file(kScene, lit), o), lit_dusty = render(load_scene_file(kScene, lit_dust), o);
  int glowing = 0;
  for (size_t i = 0; i < lit_clean.mask.size(); ++i) glowing += lit_dusty.radiance[i] > lit_clean.radiance[i];
  std::printf("optics dust under the ring lights: %d pixels brighter\n", glowing);
  EXPECT_GT(glowing, brighter + 10);
  EXPECT_EQ(lit_dusty.stats.energy_gains, 0u);
  EXPECT_EQ(labels_to_json(s, compute_labels(s))["scene_parameters"]["dust"]["lens"], 1.0);
  try {
    load_scene_file(kScene, {R"(headset.dust={"lens": 2})"});
    ADD_FAILURE() << "dust lens 2 was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/headset/dust/lens"), std::string::npos) << e.what();
  }
}

TEST(OpticsHaze, SmearsCoverTheAreaTheirSizesPredictOnTopOfTheSurfacesOwnScatter) {
  // 2000 smears on a 200 mm disc, sampled on a 1 mm grid inside r = 194 mm (a smear reaches at most
  // 6 mm from its centre, so there the disc's rim takes nothing away). Semi-axes a = 2–6 mm, b =
  // a·(0.4–1): E[πab] = π·(208/12)·0.7 = 38.12 mm², and a point is outside all of them with
  // probability (1 − 38.12/125664)^2000, so 45.49 % is covered (tolerance 3 points: the draw's
  // spread is about 1.3). Everywhere the TIS is at least the surface's own (0.002) and at most
  // kMaxScatter; inside a smear it is more.
  const double radius = 200.0, base = 0.002;
  const HazeLayer layer(base, 2000, radius, 0.0, 0.0, Pose::Identity(), 3, 0x4A2E);
  int covered = 0, n = 0;
  double highest = 0.0;
  for (double x = -194.0; x <= 194.0; x += 1.0)
    for (double y = -194.0; y <= 194.0; y += 1.0) {
      if (x * x + y * y > 194.0 * 194.0) continue;
      const double tis = layer.at(Vec3(x, y, 0.0));
      ASSERT_GE(tis, base);
      ASSERT_LE(tis, kMaxScatter);
      covered += tis > base;
      highest = std::max(highest, tis);
      ++n;
    }
  const double fraction = static_cast<double>(covered) / n;
  const double expected = 1.0 - std::pow(1.0 - 38.12 / (std::numbers::pi * radius * radius), 2000);
  std::printf("optics haze: %.2f %% under smears (expected %.2f %%), highest TIS %.3f\n", 100.0 * fraction,
              100.0 * expected, highest);
  EXPECT_NEAR(fraction, expected, 0.03);
  EXPECT_GT(highest, 0.15);
  const HazeLayer clean(base, 0, 20.0, 0.0, 0.0, Pose::Identity(), 3, 0x4A2E);
  EXPECT_EQ(clean.at(Vec3(1.0, 2.0, 0.0)), base);
}

TEST(Render, HazeOnTheOpticsGreysThePupilKeepsTheMaskAndNeverGainsEnergy) {
  // Scatter on the lens and the hot mirror (1 % TIS each, smears at full weight) takes light from
  // the specular paths and spreads it into a veil: the black pupil greys, the bright skin loses a
  // little, the mask (which follows the specular main path) does not change, energy is never
  // gained. Under the ring lights, which light the mirror's coated face straight, next-event
  // estimation adds their glare to the veil.
  RenderOptions o;
  o.spp = 1;
  const std::string haze = R"(headset.haze={"lens": 0.01, "hot_mirror": 0.01, "smears": 1, "seed": 2})";
  const RenderResult clean = render(load_scene_file(kScene, {}), o);
  const Scene s = load_scene_file(kScene, {haze});
  const RenderResult hazy = render(s, o);
  EXPECT_EQ(hazy.stats.energy_gains, 0u);
  EXPECT_EQ(hazy.mask, clean.mask);
  const auto mean = [](const RenderResult& r, const RenderResult& labels, MaskClass c) {
    double sum = 0.0;
    int n = 0;
    for (size_t i = 0; i < r.mask.size(); ++i)
      if (labels.mask[i] == static_cast<std::uint8_t>(c)) {
        sum += r.radiance[i];
        ++n;
      }
    return sum / std::max(n, 1);
  };
  const double pupil0 = mean(clean, clean, MaskClass::kPupil), pupil1 = mean(hazy, clean, MaskClass::kPupil);
  const double skin0 = mean(clean, clean, MaskClass::kSkin), skin1 = mean(hazy, clean, MaskClass::kSkin);
  std::printf(
      "optics haze: pupil %.4f -> %.4f W/(m2 sr) (%.1f %% -> %.1f %% of the skin), skin %.3f -> %.3f\n",
      pupil0, pupil1, 100.0 * pupil0 / skin0, 100.0 * pupil1 / skin1, skin0, skin1);
  // Over the seeds 1–12 the hazy pupil's mean is 0.399 with a standard deviation of 0.0065 (the
  // clean one 0.315 at this seed): 1.2 × 0.315 = 0.378 lies 3 deviations below.
  EXPECT_GT(pupil1, 1.2 * pupil0);
  EXPECT_LT(skin1, skin0);
  EXPECT_GT(skin1, 0.95 * skin0);
  const std::vector<std::string> lit = {"headset.ring_lights.on=true", "headset.camera.sensor.exposure_ms=2"};
  std::vector<std::string> lit_haze = lit;
  lit_haze.push_back(R"(headset.haze={"hot_mirror": 0.01})");
  const RenderResult lit_clean = render(load_scene_file(kScene, lit), o);
  const RenderResult lit_hazy = render(load_scene_file(kScene, lit_haze), o);
  EXPECT_EQ(lit_hazy.stats.energy_gains, 0u);
  const double bg0 = mean(lit_clean, lit_clean, MaskClass::kBackground),
               bg1 = mean(lit_hazy, lit_clean, MaskClass::kBackground);
  std::printf("optics haze under the ring lights: background %.4f -> %.4f W/(m2 sr)\n", bg0, bg1);
  EXPECT_GT(bg1, 2.0 * bg0);
  const nlohmann::json p = labels_to_json(s, compute_labels(s))["scene_parameters"]["haze"];
  EXPECT_EQ(p["smears"], 1.0);
  EXPECT_EQ(p["seed"], 2);
  for (const std::string bad : {R"(headset.haze={"lens": 0.2})", R"(headset.haze={"smears": -1})"}) try {
      load_scene_file(kScene, {bad});
      ADD_FAILURE() << bad << " was accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("/headset/haze/"), std::string::npos) << e.what();
    }
}

TEST(Render, TheHazeVeilCacheMatchesSampledScatterAndCutsItsNoise) {
  // The haze of the test above, in a window round the pupil at 64 spp: the veil (hazy − clean, at
  // the same seed and spp) with the cached lobes against one sampled branch a hit (the unbiased
  // reference), over the pupil's pixels (all gain) within 8 % (the cache's 32 stratified directions
  // a face and node miss the lobes' rare bright directions more often than not: over the seeds 1–4
  // it came out 2.3–4.8 % low) and over the iris's (gain less the specular light
  // lost) within 1 % of the iris's radiance; and the noise on the iris at 1 spp (two seeds'
  // difference / √2, relative): at most 1.5 % cached, a tenth of the sampled's.
  RenderOptions o;
  o.spp = 1;
  o.window = {296, 196, 88, 88};
  const std::string haze = R"(headset.haze={"lens": 0.01, "hot_mirror": 0.01, "smears": 1, "seed": 2})";
  const Scene clean_scene = load_scene_file(kScene, {}), s = load_scene_file(kScene, {haze});
  RenderOptions many = o;
  many.spp = 64;
  const RenderResult clean = render(clean_scene, many), cached = render(s, many);
  RenderOptions reference = many;
  reference.cached_veil = false;
  const RenderResult sampled = render(s, reference);
  EXPECT_EQ(cached.stats.energy_gains, 0u);
  const auto mean = [&](const RenderResult& r, MaskClass c, const RenderResult* minus) {
    double sum = 0.0;
    int n = 0;
    for (size_t i = 0; i < r.mask.size(); ++i)
      if (clean.mask[i] == static_cast<std::uint8_t>(c) && clean.radiance[i] > 0.0f) {
        sum += r.radiance[i] - (minus ? minus->radiance[i] : 0.0f);
        ++n;
      }
    return sum / std::max(n, 1);
  };
  const double pupil_c = mean(cached, MaskClass::kPupil, &clean),
               pupil_s = mean(sampled, MaskClass::kPupil, &clean);
  const double iris_c = mean(cached, MaskClass::kIris, &clean),
               iris_s = mean(sampled, MaskClass::kIris, &clean),
               iris = mean(clean, MaskClass::kIris, nullptr);
  reference.spp = 1;
  RenderOptions other = o;
  other.seed = 2;
  const RenderResult c1 = render(s, o), c2 = render(s, other), s1 = render(s, reference);
  reference.seed = 2;
  const RenderResult s2 = render(s, reference);
  const auto noise = [&](const RenderResult& a, const RenderResult& b) {
    double diff2 = 0.0, sum = 0.0;
    int n = 0;
    for (size_t i = 0; i < a.mask.size(); ++i)
      if (clean.mask[i] == static_cast<std::uint8_t>(MaskClass::kIris) && clean.radiance[i] > 0.0f) {
        diff2 += std::pow(a.radiance[i] - b.radiance[i], 2);
        sum += a.radiance[i];
        ++n;
      }
    return std::sqrt(diff2 / n / 2.0) / (sum / n);
  };
  const double noise_c = noise(c1, c2), noise_s = noise(s1, s2);
  std::printf(
      "haze veil, cached vs sampled (64 spp): pupil %.5f vs %.5f W/(m2 sr) (%+.2f %%), iris %.5f vs %.5f "
      "(%+.3f %% of the iris's %.4f); iris noise at 1 spp: cached %.3f %%, sampled %.3f %%\n",
      pupil_c, pupil_s, 100 * (pupil_c / pupil_s - 1), iris_c, iris_s, 100 * (iris_c - iris_s) / iris, iris,
      100 * noise_c, 100 * noise_s);
  EXPECT_NEAR(pupil_c / pupil_s, 1.0, 0.08);
  EXPECT_LT(std::abs(iris_c - iris_s), 0.01 * iris);
  EXPECT_LT(noise_c, 0.015);
  EXPECT_LT(noise_c, 0.1 * noise_s);
}

TEST(Render, MotionBlurSpreadsThePupilOverTheEyesSweepAndKeepsTheMidExposurePose) {
  // The eye turning at 300°/s through an 8 ms exposure sweeps 2.4° (11 slices). Blurring by a sweep
  // of s pixels along x convolves the image with a box s wide: the pupil's darkness keeps its sum
  // and centroid and its x variance grows by s²/12, its y variance not at all. s is the distance of
  // the label centres at the exposure's ends (the pupil moves as a whole but for its foreshortening).
  const std::vector<std::string> base = {"eye.iris_texture_contrast=0",
                                         "headset.camera.sensor.exposure_ms=8"};
  std::vector<std::string> moving = base;
  moving.push_back("eye.yaw_velocity_deg_s=300");
  const Scene still = load_scene_file(kScene, base), turning = load_scene_file(kScene, moving);
  EXPECT_EQ(exposure_slices(still), 1);
  EXPECT_EQ(exposure_slices(turning), 11);
  const auto centre = [&](const std::string& yaw) {
    std::vector<std::string> o = base;
    o.push_back("eye.yaw_deg=" + yaw);
    return compute_labels(load_scene_file(kScene, o)).pupil_ellipse->center;
  };
  const double sweep = (centre("1.2") - centre("-1.2")).norm();
  const optics::Ellipse pupil = *compute_labels(still).pupil_ellipse;
  const int pad = static_cast<int>(sweep) + 6, r = static_cast<int>(pupil.semi_major);
  RenderOptions o;
  o.spp = 1;
  o.window = {static_cast<int>(pupil.center.x()) - r - pad, static_cast<int>(pupil.center.y()) - r - 6,
              2 * (r + pad), 2 * (r + 6)};
  const RenderResult a = render_exposure(still, o), b = render_exposure(turning, o);
  EXPECT_EQ(b.stats.energy_gains, 0u);
  EXPECT_EQ(b.mask, a.mask);  // the mid-exposure pose's
  // Darkness against the iris round the pupil (its median in the window), bright pixels (glints) 0.
  std::vector<float> iris;
  for (int y = o.window[1]; y < o.window[1] + o.window[3]; ++y)
    for (int x = o.window[0]; x < o.window[0] + o.window[2]; ++x)
      if (a.mask[static_cast<size_t>(y) * a.width + x] == static_cast<std::uint8_t>(MaskClass::kIris))
        iris.push_back(a.radiance[static_cast<size_t>(y) * a.width + x]);
  std::nth_element(iris.begin(), iris.begin() + iris.size() / 2, iris.end());
  const double level = iris[iris.size() / 2];
  struct Moments {
    double sum = 0, x = 0, y = 0, xx = 0, yy = 0;
  };
  const auto moments = [&](const RenderResult& f) {
    Moments m;
    for (int y = o.window[1]; y < o.window[1] + o.window[3]; ++y)
      for (int x = o.window[0]; x < o.window[0] + o.window[2]; ++x) {
        const double d = std::max(0.0, level - f.radiance[static_cast<size_t>(y) * f.width + x]);
        m.sum += d;
        m.x += d * x;
        m.y += d * y;
        m.xx += d * x * x;
        m.yy += d * y * y;
      }
    m.x /= m.sum;
    m.y /= m.sum;
    m.xx = m.xx / m.sum - m.x * m.x;
    m.yy = m.yy / m.sum - m.y * m.y;
    return m;
  };
  const Moments ma = moments(a), mb = moments(b);
  std::printf(
      "motion blur: sweep %.2f px; darkness sum %.1f -> %.1f, centre (%.2f, %.2f) -> (%.2f, %.2f), "
      "x variance %.2f -> %.2f px² (+%.2f, s²/12 = %.2f), y variance %.2f -> %.2f\n",
      sweep, ma.sum, mb.sum, ma.x, ma.y, mb.x, mb.y, ma.xx, mb.xx, mb.xx - ma.xx, sweep * sweep / 12.0, ma.yy,
      mb.yy);
  // Tolerances: the slices' sampling (11 poses 0.22° apart) and the pupil's foreshortening, which
  // changes over the sweep, move the sums and centres by a fraction of these (measured: 0.25 %,
  // 0.12 px, 0.0 % of s²/12, 0.3 % of the y variance).
  EXPECT_NEAR(mb.sum / ma.sum, 1.0, 0.01);
  EXPECT_NEAR(mb.x, ma.x, 0.3);
  EXPECT_NEAR(mb.y, ma.y, 0.3);
  EXPECT_NEAR((mb.xx - ma.xx) / (sweep * sweep / 12.0), 1.0, 0.1);
  EXPECT_NEAR(mb.yy / ma.yy, 1.0, 0.01);
  try {
    load_scene_file(kScene, {"eye.yaw_velocity_deg_s=2000"});
    ADD_FAILURE() << "a yaw velocity of 2000°/s was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/eye/yaw_velocity_deg_s"), std::string::npos) << e.what();
  }
}

TEST(SkinBounce, TheGatheredBounceConvergesBrightensTheLidMarginsAndIsOffByDefault) {
  // One diffuse bounce onto the skin, gathered at the vertices: at camera-ray hits on the skin, the
  // bounce (irradiance with it minus without) from 64 rays a vertex against 1024. Unbiased: the
  // means agree within 2 %; noise: the mean |difference| stays below 15 % of the mean bounce (an
  // unstratified estimator's is 1/√64 = 12.5 % rms; the stratified grid does better); never
  // negative; it lights the lid margins (the brightest tenth of the bounce is at least 2 % of the
  // direct light there).
  const std::vector<std::string> base = {"eye.yaw_deg=-8"};
  const auto with = [&](int rays) {
    std::vector<std::string> o = base;
    o.push_back("eye.skin_bounce_rays=" + std::to_string(rays));
    return load_scene_file(kScene, o);
  };
  const Scene off = load_scene_file(kScene, base), coarse = with(64), fine = with(1024);
  const RenderGeometry g_off(off), g_coarse(coarse), g_fine(fine);
  const SurfaceLighting l_off(off, g_off), l_coarse(coarse, g_coarse), l_fine(fine, g_fine);
  std::vector<std::pair<double, double>> bounce_direct;
  double mean_fine = 0, mean_coarse = 0, mean_diff = 0;
  std::uint64_t shadow = 0;
  test::for_each_first_hit(off, g_off, 4, [&](const Hit& hit, bool front, const Face& f, const Vec3& facing) {
    if (f.kind == FaceKind::kSkin) {
      const double direct = l_off.irradiance(hit, front, facing, shadow);
      const double b_fine = l_fine.irradiance(hit, front, facing, shadow) - direct;
      const double b_coarse = l_coarse.irradiance(hit, front, facing, shadow) - direct;
      EXPECT_GE(b_fine, -1e-12 * direct);
      mean_fine += b_fine;
      mean_coarse += b_coarse;
      mean_diff += std::abs(b_coarse - b_fine);
      bounce_direct.emplace_back(b_fine, direct);
    }
  });
  ASSERT_GT(bounce_direct.size(), 1000u);
  std::sort(bounce_direct.begin(), bounce_direct.end());
  double top_bounce = 0, top_direct = 0;
  for (size_t i = bounce_direct.size() * 9 / 10; i < bounce_direct.size(); ++i) {
    top_bounce += bounce_direct[i].first;
    top_direct += bounce_direct[i].second;
  }
  std::printf(
      "skin bounce: %zu hits, 64 vs 1024 rays: means differ by %.4f, |difference| %.3f of the bounce; top "
      "tenth "
      "%.3f of direct\n",
      bounce_direct.size(), std::abs(mean_coarse - mean_fine) / mean_fine, mean_diff / mean_fine,
      top_bounce / top_direct);
  EXPECT_LT(std::abs(mean_coarse - mean_fine) / mean_fine, 0.02);
  EXPECT_LT(mean_diff / mean_fine, 0.15);
  EXPECT_GT(top_bounce / top_direct, 0.02);
}

TEST(TearMeniscus, FilletsTheCornerBetweenTheLidMarginAndTheGlobe) {
  // Every vertex lies between the eyeball (12 mm) and the margin ribbon's inner edge (12.3 mm) from
  // the eye's centre; each cross-section's middle point lies inside the corner's triangle (concave:
  // bowed towards the corner, not across it); 2 lids × 96 columns × 4 segments × 2 triangles.
  const EyelidOptions o;
  const MorphMesh m = generate_tear_meniscus(o, 0.3, 12.0);
  EXPECT_EQ(m.triangles.size(), 2u * 96 * 4 * 2);
  EXPECT_EQ(m.targets.size(), 2u);
  for (const Vec3& p : m.positions) {
    EXPECT_GE(p.norm(), 12.0 - 1e-9);
    EXPECT_LE(p.norm(), o.margin_radius + 1e-9);
  }
  int concave = 0;
  for (size_t c = 0; c + 4 < m.positions.size(); c += 5) {
    const Vec3 a = m.positions[c], mid = m.positions[c + 2], b = m.positions[c + 4];
    // The chord's midpoint lies farther from the eye centre than the fillet's middle.
    concave += mid.norm() < (0.5 * (a + b)).norm();
  }
  EXPECT_EQ(concave, static_cast<int>(m.positions.size() / 5));
}

TEST(Render, TearMenisciLineTheLidMarginsWithSpecularHighlightsAndKeepThePupil) {
  // 0.3 mm menisci against none, 1 spp: the pupil's mask pixels are the same; the pixels that turn
  // to skin were sclera or iris at the margins (each within 10 px, 0.45 mm, of the dry frame's skin:
  // the strip is 0.3–0.5 mm across at 22 px/mm), at most 15 % of them; some pixels light up by tears'
  // mirror (at least 3 × brighter: LED highlights), energy is never gained; out-of-range heights
  // name the field.
  RenderOptions o;
  o.spp = 1;
  const Scene dry = load_scene_file(kScene, {}), wet = load_scene_file(kScene, {"eye.tear_meniscus_mm=0.3"});
  const RenderResult a = render(dry, o), b = render(wet, o);
  EXPECT_EQ(b.stats.energy_gains, 0u);
  int pupil_changed = 0, to_skin = 0, far_from_skin = 0, eye_px = 0, highlights = 0;
  for (size_t i = 0; i < a.mask.size(); ++i) {
    const auto pupil = static_cast<std::uint8_t>(MaskClass::kPupil);
    pupil_changed += (a.mask[i] == pupil) != (b.mask[i] == pupil);
    const bool eye = a.mask[i] == static_cast<std::uint8_t>(MaskClass::kSclera) ||
                     a.mask[i] == static_cast<std::uint8_t>(MaskClass::kIris);
    eye_px += eye;
    if (eye && b.mask[i] == static_cast<std::uint8_t>(MaskClass::kSkin)) {
      ++to_skin;
      const int x = static_cast<int>(i % a.width), y = static_cast<int>(i / a.width);
      bool near_skin = false;
      for (int dy = -10; dy <= 10 && !near_skin; ++dy)
        for (int dx = -10; dx <= 10 && !near_skin; ++dx) {
          const int u = x + dx, v = y + dy;
          near_skin =
              u >= 0 && v >= 0 && u < a.width && v < a.height &&
              a.mask[static_cast<size_t>(v) * a.width + u] == static_cast<std::uint8_t>(MaskClass::kSkin);
        }
      far_from_skin += !near_skin;
    }
    highlights += b.radiance[i] > 3.0 * a.radiance[i] + 0.5;
  }
  std::printf(
      "tear menisci 0.3 mm: %d eye pixels became skin (of %d), %d highlight pixels, pupil changed %d\n",
      to_skin, eye_px, highlights, pupil_changed);
  EXPECT_EQ(pupil_changed, 0);
  EXPECT_GT(to_skin, 50);
  EXPECT_LT(to_skin, eye_px * 15 / 100);
  EXPECT_EQ(far_from_skin, 0);
  EXPECT_GT(highlights, 5);
  EXPECT_EQ(labels_to_json(wet, compute_labels(wet))["scene_parameters"]["eye"]["tear_meniscus_mm"], 0.3);
  for (const char* bad : {"eye.tear_meniscus_mm=2", "eye.tear_meniscus_mm=-0.1"}) {
    try {
      load_scene_file(kScene, {bad});
      ADD_FAILURE() << bad << " was accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("/eye/tear_meniscus_mm: tear_meniscus_mm must lie within"),
                std::string::npos)
          << e.what();
    }
  }
}

/// The azimuth (rad, + = the +x side) of a rest-frame point, as the generated lids measure it.
double azimuth(const Vec3& p) {
  return std::atan2(p.x(), p.z());
}

TEST(Caruncle, SitsInTheMedialCanthusOnTheGlobeWithThePlicaLateralAndMirrorsForTheLeftEye) {
  // Straight-ahead eye (limbus 30° from the axis), 12 mm globe: the caruncle's vertices lie 10 µm to
  // 10 µm + 1.1 × its elevation off the globe (its top at least the elevation: the lobules add up to
  // up to a tenth), between the canthus (52°) and its width inwards; the plica lies lateral of it, 10 µm to
  // 0.16 mm off the globe, its free edge concave towards the cornea (the middle row's edge nearer the
  // nose than the quarter rows'); the left eye's meshes are the right's mirrored in x; 2 meshes.
  const CaruncleOptions o;
  const double r = 12.0, limbus = std::asin(0.5), canthus = 52.0 * kDeg;
  const std::vector<MorphMesh> right = generate_caruncle(o, r, 1.0, Vec3::UnitZ(), limbus),
                               left = generate_caruncle(o, r, -1.0, Vec3::UnitZ(), limbus);
  ASSERT_EQ(right.size(), 2u);
  EXPECT_EQ(right[0].material, "caruncle");
  EXPECT_EQ(right[1].material, "plica");
  double top = 0.0, caruncle_lateral = 1.0;
  for (const Vec3& p : right[0].positions) {
    EXPECT_GE(p.norm(), r + 0.01 - 1e-9);
    EXPECT_LE(p.norm(), r + 0.01 + 1.1 * o.elevation_mm + 1e-9);
    EXPECT_LE(azimuth(p), canthus + 1e-9);
    EXPECT_GE(azimuth(p), canthus - o.width_mm / r - 1e-9);
    top = std::max(top, p.norm() - r);
    caruncle_lateral = std::min(caruncle_lateral, azimuth(p));
  }
  EXPECT_GE(top, o.elevation_mm);
  for (const Vec3& p : right[1].positions) {
    EXPECT_GE(p.norm(), r + 0.01 - 1e-9);
    EXPECT_LE(p.norm(), r + 0.16 + 1e-9);
    EXPECT_LE(azimuth(p), caruncle_lateral - 0.3 / r + 1e-9);
    EXPECT_GE(std::acos(p.normalized().z()), limbus + 0.5 / r);  // 0.5 mm of sclera to the limbus
  }
  // The free edge is column 0 of rows of 5 vertices, 33 rows: the middle row 16, the quarters 8, 24.
  const auto edge = [&](int row) { return azimuth(right[1].positions[static_cast<size_t>(row) * 5]); };
  EXPECT_GT(edge(16), edge(8));
  EXPECT_GT(edge(16), edge(24));
  for (size_t m = 0; m < 2; ++m) {
    ASSERT_EQ(left[m].positions.size(), right[m].positions.size());
    for (size_t i = 0; i < right[m].positions.size(); ++i)
      EXPECT_LT((left[m].positions[i] - Vec3(-1, 1, 1).cwiseProduct(right[m].positions[i])).norm(), 1e-12);
    for (const auto& target : right[m].targets)
      for (const Vec3& d : target) EXPECT_EQ(d, Vec3::Zero());  // fixed to the orbit
  }
  CaruncleOptions none = o;
  none.plica_width_mm = 0.0;
  EXPECT_EQ(generate_caruncle(none, r, 1.0, Vec3::UnitZ(), limbus).size(), 1u);
}

TEST(Caruncle, IsSqueezedIntoTheCanthusAheadOfTheLimbusUnderAdduction) {
  // The eye turned 8° towards the nose (right eye: +x) and 5° up: every vertex of both meshes stays
  // at least 0.5 mm of sclera beyond the limbus (angle from the axis ≥ limbus + 0.5 mm / r), the
  // medial border (the canthus) does not move, the tissue's azimuths keep their order along a row
  // (the squeeze is monotonic), and nothing moves radially.
  const CaruncleOptions o;
  const double r = 12.0, limbus = std::asin(0.5);
  const Vec3 axis = Vec3(std::sin(8 * kDeg) * std::cos(5 * kDeg), std::sin(5 * kDeg),
                         std::cos(8 * kDeg) * std::cos(5 * kDeg));
  const std::vector<MorphMesh> rest = generate_caruncle(o, r, 1.0, Vec3::UnitZ(), limbus),
                               turned = generate_caruncle(o, r, 1.0, axis, limbus);
  double rest_medial = 0.0, turned_medial = 0.0;
  int moved = 0;
  for (size_t m = 0; m < 2; ++m)
    for (size_t i = 0; i < rest[m].positions.size(); ++i) {
      const Vec3 &a = rest[m].positions[i], &b = turned[m].positions[i];
      EXPECT_NEAR(a.norm(), b.norm(), 1e-12);
      EXPECT_GE(std::acos(b.normalized().dot(axis)), limbus + 0.5 / r - 1e-9) << m << " " << i;
      rest_medial = std::max(rest_medial, azimuth(a));
      turned_medial = std::max(turned_medial, azimuth(b));
      moved += (a - b).norm() > 1e-6;
    }
  EXPECT_NEAR(rest_medial, turned_medial, 1e-12);
  EXPECT_GT(moved, 100);
  // Rows of 5; the first and last rows, where the crescent's width is 0, are one point.
  for (size_t i = 5; i + 1 < turned[1].positions.size() - 5; ++i) {
    if ((i + 1) % 5 == 0) continue;  // the last vertex of a row
    EXPECT_LT(azimuth(turned[1].positions[i]), azimuth(turned[1].positions[i + 1]));
  }
}

TEST(Render, TheCaruncleIsWetItsOwnMaskClassOnTheNasalSideAndDeterministic) {
  // The default right eye with and without `eye.caruncle={}`, 1 spp: the caruncle class covers at
  // least 300 pixels, all nasal of the iris (the camera sees the eye in the hot mirror: nasal is the
  // image's left); the pupil's pixels are the same; the tears' mirror lights some of its pixels
  // (3 × its median, with the lobules of seed 3); energy is never gained; the left eye's caruncle covers as
  // many pixels (within 2 %); the labels record it; the same bytes on one and two threads; bad fields are
  // named.
  RenderOptions o;
  o.spp = 1;
  const Scene plain = load_scene_file(kScene, {}), with = load_scene_file(kScene, {"eye.caruncle={}"});
  const RenderResult a = render(plain, o), b = render(with, o);
  EXPECT_EQ(b.stats.energy_gains, 0u);
  const auto caruncle = static_cast<std::uint8_t>(MaskClass::kCaruncle),
             pupil = static_cast<std::uint8_t>(MaskClass::kPupil),
             iris = static_cast<std::uint8_t>(MaskClass::kIris);
  int count = 0, pupil_changed = 0, right_most = 0;
  double iris_x = 0.0;
  int iris_px = 0;
  std::vector<float> values;
  for (size_t i = 0; i < b.mask.size(); ++i) {
    const int x = static_cast<int>(i % b.width);
    pupil_changed += (a.mask[i] == pupil) != (b.mask[i] == pupil);
    if (b.mask[i] == iris) iris_x += x, ++iris_px;
    if (b.mask[i] != caruncle) continue;
    ++count;
    right_most = std::max(right_most, x);
    values.push_back(b.radiance[i]);
  }
  ASSERT_GT(count, 300);
  EXPECT_LT(right_most, iris_x / iris_px);
  EXPECT_EQ(pupil_changed, 0);
  std::sort(values.begin(), values.end());
  const float median = values[values.size() / 2];
  const RenderResult left =
      render(load_scene_file(test::source_path("scenes/stengel2015-left.json"), {"eye.caruncle={}"}), o);
  const auto left_count = std::count(left.mask.begin(), left.mask.end(), caruncle);
  // Lobules seeded 3 catch an LED's highlight (one and two threads, a window round the caruncle).
  RenderOptions window = o;
  window.window = {200, 190, 80, 110};
  const RenderResult lobed =
      test::expect_same_on_one_and_two_threads(
          load_scene_file(kScene, {R"(eye.caruncle={"seed": 3})", "eye.skin_bounce_rays=9"}), window)
          .first;
  int highlights = 0;
  for (size_t i = 0; i < lobed.mask.size(); ++i)
    highlights += lobed.mask[i] == caruncle && lobed.radiance[i] > 3.0f * median;
  std::printf(
      "caruncle: %d px right, %d px left, median radiance %.4g, brightest %.4g; seed 3: %d highlight px\n",
      count, static_cast<int>(left_count), median, values.back(), highlights);
  EXPECT_GT(highlights, 0);
  EXPECT_NEAR(static_cast<double>(left_count), count, 0.02 * count);
  const nlohmann::json labels = labels_to_json(with, compute_labels(with));
  EXPECT_EQ(labels["scene_parameters"]["eye"]["caruncle"]["width_mm"], 2.4);
  EXPECT_STREQ(to_string(MaskClass::kCaruncle), "caruncle");
  for (const auto& [bad, message] : std::initializer_list<std::pair<const char*, const char*>>{
           {R"(eye.caruncle={"width_mm": 9})", "/eye/caruncle/width_mm: width_mm must lie within [1, 5] mm"},
           {R"(eye.caruncle={"plica_albedo": 2})",
            "/eye/caruncle/plica_albedo: plica_albedo must lie within"},
           {R"(eye.caruncle={"colour": 1})", "/eye/caruncle/colour"}}) {
    try {
      load_scene_file(kScene, {bad});
      ADD_FAILURE() << bad << " was accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace hmd::sim
