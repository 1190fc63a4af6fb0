// The renderer against its own labels and against physics: the mask's pupil is the label ellipse,
// every visible label glint sits on a rendered glint, the iris lighting through the cornea is exact
// where solved and close where interpolated, hits lie on the analytic surfaces, and the image does not
// depend on the thread count.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <numbers>

#include <nlohmann/json.hpp>

#include "hmd/core/error.hpp"
#include "hmd/optics/interaction.hpp"
#include "hmd/core/image_io.hpp"
#include "hmd/sim/iris_lighting.hpp"
#include "hmd/sim/iris_texture.hpp"
#include "hmd/sim/labels.hpp"
#include "hmd/core/random.hpp"
#include "hmd/sim/render_job.hpp"
#include "hmd/sim/renderer.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/sim/sensor.hpp"
#include "hmd/sim/surface_lighting.hpp"
#include "first_hits.hpp"
#include "thread_determinism.hpp"
#include "test_support.hpp"

namespace hmd::sim {
namespace {

const std::string kScene = test::source_path("scenes/stengel2015.json");

Scene load(const std::vector<std::string>& overrides = {}) {
  return load_scene_file(kScene, overrides);
}

struct Gaze {
  double yaw, pitch;
};

class PupilMask : public ::testing::TestWithParam<Gaze> {};

// The mask's pupil pixels (pixel centres whose main path ends in the pupil) against the label
// ellipse rasterised at the same centres. IoU ≥ 0.95 and centres within 0.5 px (issue tolerance);
// both are sampled at the same points, so they differ only by how far the true apparent pupil
// departs from an ellipse and by boundary pixels.
TEST_P(PupilMask, MatchesTheLabelEllipse) {
  const Gaze g = GetParam();
  const Scene s = load({"eye.yaw_deg=" + std::to_string(g.yaw), "eye.pitch_deg=" + std::to_string(g.pitch)});
  const RenderGeometry geometry(s);
  const Labels labels = compute_labels(s, {}, &geometry);
  ASSERT_TRUE(labels.pupil_ellipse);
  const optics::Ellipse& e = *labels.pupil_ellipse;
  RenderOptions o;
  o.spp = 1;
  const int margin = static_cast<int>(e.semi_major) + 4;
  o.window = {static_cast<int>(e.center.x()) - margin, static_cast<int>(e.center.y()) - margin, 2 * margin,
              2 * margin};
  const RenderResult r = render(s, o);
  int both = 0, either = 0;
  double sx = 0, sy = 0;
  int n = 0;
  const double c = std::cos(e.angle), si = std::sin(e.angle);
  for (int y = 0; y < r.height; ++y) {
    for (int x = 0; x < r.width; ++x) {
      const bool in_mask = r.mask[y * r.width + x] == static_cast<std::uint8_t>(MaskClass::kPupil);
      const double dx = x - e.center.x(), dy = y - e.center.y();
      const double u = (c * dx + si * dy) / e.semi_major, v = (-si * dx + c * dy) / e.semi_minor;
      const bool in_ellipse = u * u + v * v <= 1.0;
      both += in_mask && in_ellipse;
      either += in_mask || in_ellipse;
      if (in_mask) {
        sx += x;
        sy += y;
        ++n;
      }
    }
  }
  ASSERT_GT(n, 100);
  EXPECT_GE(static_cast<double>(both) / either, 0.95) << both << " / " << either;
  EXPECT_LT(std::hypot(sx / n - e.center.x(), sy / n - e.center.y()), 0.5);
}

INSTANTIATE_TEST_SUITE_P(GazeSweep, PupilMask,
                         ::testing::Values(Gaze{0, 0}, Gaze{-20, 0}, Gaze{20, 0}, Gaze{0, 15}, Gaze{0, -15},
                                           Gaze{15, 10}),
                         [](const ::testing::TestParamInfo<Gaze>& param_info) {
                           const auto name = [](double a) {
                             return (a < 0 ? "m" : "p") + std::to_string(static_cast<int>(std::abs(a)));
                           };
                           return "yaw_" + name(param_info.param.yaw) + "_pitch_" +
                                  name(param_info.param.pitch);
                         });

TEST(Render, EveryVisibleLabelGlintIsARenderedGlint) {
  // Each visible glint's intensity centroid (radiance above the window's median, within 2.5 px of
  // the brightest pixel) in a 64-spp render lies within 0.5 px of its label.
  const Scene s = load({"eye.yaw_deg=8", "eye.pitch_deg=-5"});
  const RenderGeometry geometry(s);
  const Labels labels = compute_labels(s, {}, &geometry);
  int checked = 0;
  for (const GlintLabel& g : labels.glints) {
    if (g.occluded) continue;
    RenderOptions o;
    o.spp = 64;
    const int x0 = static_cast<int>(std::lround(g.position_px->x())) - 5;
    const int y0 = static_cast<int>(std::lround(g.position_px->y())) - 5;
    o.window = {x0, y0, 11, 11};
    const RenderResult r = render(s, o);
    std::vector<float> window;
    int peak = -1;
    for (int y = y0; y < y0 + 11; ++y)
      for (int x = x0; x < x0 + 11; ++x) {
        const int i = y * r.width + x;
        window.push_back(r.radiance[i]);
        if (peak < 0 || r.radiance[i] > r.radiance[peak]) peak = i;
      }
    std::nth_element(window.begin(), window.begin() + window.size() / 2, window.end());
    const double background = window[window.size() / 2];
    const int px = peak % r.width, py = peak / r.width;
    double sum = 0, sx = 0, sy = 0;
    for (int y = py - 3; y <= py + 3; ++y)
      for (int x = px - 3; x <= px + 3; ++x) {
        if (std::hypot(x - px, y - py) > 2.5) continue;
        const double v = std::max(0.0, r.radiance[y * r.width + x] - background);
        sum += v;
        sx += v * x;
        sy += v * y;
      }
    ASSERT_GT(sum, 0.0) << "LED " << g.led;
    EXPECT_GT(r.radiance[peak], 3.0 * background) << "LED " << g.led << " is not a bright blob";
    EXPECT_LT(std::hypot(sx / sum - g.position_px->x(), sy / sum - g.position_px->y()), 0.5)
        << "LED " << g.led;
    ++checked;
    if (checked == 8) break;  // eight LEDs round the ring keep the test fast
  }
  EXPECT_EQ(checked, 8);
}

TEST(Render, GlintLabelsFollowTheRenderedCorneaAndTheLedsSwitch) {
  // At 30° yaw some reflection points lie on the clear cornea beyond the eye file's 5.5 mm aperture
  // (the renderer's cornea reaches the 6 mm limbus): they are rendered, so they are labelled; every
  // visible label sits on a rendered bright blob. With the LEDs off, no glint is labelled visible.
  const Scene s = load({"eye.yaw_deg=30"});
  const RenderGeometry geometry(s);
  const Labels labels = compute_labels(s, {}, &geometry);
  int visible = 0;
  for (const GlintLabel& g : labels.glints) {
    EXPECT_NE(g.status, "no reflection path through the lens and on the cornea") << g.led;
    if (g.occluded) continue;
    ++visible;
    RenderOptions o;
    o.spp = 4;
    o.window = {static_cast<int>(std::lround(g.position_px->x())) - 1,
                static_cast<int>(std::lround(g.position_px->y())) - 1, 3, 3};
    const RenderResult r = render(s, o);
    float peak = 0;
    for (float v : r.radiance) peak = std::max(peak, v);
    EXPECT_GT(peak, 50.0f) << "LED " << g.led;  // glints ≈ 180 W/(m²·sr); the iris ≈ 8
    if (visible == 6) break;
  }
  EXPECT_EQ(visible, 6);
  const Scene off = load({"headset.led_ring.on=false"});
  const RenderGeometry off_geometry(off);
  for (const GlintLabel& g : compute_labels(off, {}, &off_geometry).glints) {
    EXPECT_TRUE(g.occluded);
    EXPECT_EQ(g.status, "LED off");
  }
}

TEST(Render, EnergyNeverGrowsAlongAPath) {
  // At every split of every path (Fresnel at dielectrics incl. TIR, the coating's R and T, the wet
  // sclera's reflection plus its diffuse part) the children's throughput (weight × n²) stays within
  // the parent's, and no branch carries more than the camera ray's 1. Three gazes, 4 spp.
  for (const char* yaw : {"eye.yaw_deg=-25", "eye.yaw_deg=0", "eye.yaw_deg=25"}) {
    RenderOptions o;
    o.window = {250, 170, 140, 140};
    const RenderResult r = render(load({yaw}), o);
    EXPECT_EQ(r.stats.energy_gains, 0u) << yaw;
    EXPECT_LE(r.stats.max_throughput, 1.0 + 1e-12) << yaw;
    EXPECT_GT(r.stats.max_throughput, 0.5) << yaw;
  }
}

TEST(Render, SameSeedSameImageForAnyThreadCount) {
  const Scene s = load({"eye.yaw_deg=5"});
  RenderOptions o;
  o.spp = 4;
  o.seed = 77;
  o.window = {250, 160, 140, 140};
  const auto [one, two] = test::expect_same_on_one_and_two_threads(s, o);
  ASSERT_EQ(one.radiance.size(), two.radiance.size());
  EXPECT_EQ(expose(s, one.radiance, 77).dn, expose(s, two.radiance, 77).dn);
  // And another seed changes the sampling.
  o.seed = 78;
  const RenderResult other = render(s, o);
  EXPECT_NE(0, std::memcmp(one.radiance.data(), other.radiance.data(), one.radiance.size() * sizeof(float)));
}

TEST(Render, AWindowChangesNoLabelAndMustLieInsideTheImage) {
  // A window over half the pupil: the mask, and so the pupil's visibility, are still the full frame's.
  const Scene s = load({"eye.yaw_deg=8"});
  RenderOptions o;
  o.spp = 1;
  const RenderOutputs full = render_frame(s, o);
  o.window = {300, 180, 30, 120};
  const RenderOutputs windowed = render_frame(s, o);
  EXPECT_EQ(full.render.mask, windowed.render.mask);
  EXPECT_EQ(full.document["pupil"]["visibility"], windowed.document["pupil"]["visibility"]);
  EXPECT_EQ(windowed.document["pupil"]["visibility"]["state"], "visible");
  EXPECT_EQ(windowed.document["render"]["window"], nlohmann::json({300, 180, 30, 120}));
  EXPECT_TRUE(full.document["render"]["window"].is_null());
  // Outside the window the radiance is 0; inside it is the full frame's (same seed, same pixel).
  EXPECT_EQ(windowed.render.radiance[10], 0.0f);
  const size_t inside = 200 * 640 + 310;
  EXPECT_EQ(windowed.render.radiance[inside], full.render.radiance[inside]);
  // Without the mask outside (the glint LUT's renders) only the window's pixels are classified.
  o.mask_outside_window = false;
  ASSERT_NE(full.render.mask[10], static_cast<std::uint8_t>(MaskClass::kBackground));  // the lens holder
  EXPECT_EQ(render(s, o).mask[10], static_cast<std::uint8_t>(MaskClass::kBackground));
  // The preview's colours tell every class apart.
  for (int a = 0; a < kMaskClassCount; ++a)
    for (int b = a + 1; b < kMaskClassCount; ++b)
      EXPECT_NE(mask_class_rgb(static_cast<MaskClass>(a)), mask_class_rgb(static_cast<MaskClass>(b))) << a << " " << b;
  for (const std::array<int, 4> w : {std::array<int, 4>{600, 400, 100, 100}, std::array<int, 4>{0, 0, 641, 1}}) {
    o.window = w;
    try {
      render(s, o);
      ADD_FAILURE() << "a window outside the image rendered";
    } catch (const ParameterError& e) {
      EXPECT_EQ(e.parameter(), "window");
      EXPECT_NE(std::string(e.reason()).find("does not lie inside the 640x480 image"), std::string::npos) << e.what();
    }
  }
}

TEST(Render, HitsLieOnTheAnalyticSurfacesAndNeverOnTheirOwnOrigin) {
  // Camera rays across the image, followed through every specular interface: each hit point lies on
  // its surface to 1e-9 mm, and a ray leaving a surface never meets it again within 1e-3 mm.
  const Scene s = load({"eye.yaw_deg=12"});
  const RenderGeometry geometry(s);
  int hits = 0;
  for (int k = 0; k < 400; ++k) {
    const optics::Vec2 px(16 + (k % 20) * 31.0, 12 + (k / 20) * 23.0);
    optics::Ray ray = optics::transform(s.camera.hmd_from_camera, *s.camera.intrinsics.pixel_ray(px));
    int from = -1;
    for (int depth = 0; depth < 10; ++depth) {
      const auto hit = geometry.intersect(ray, from);
      if (!hit) break;
      const Primitive& p = geometry.primitives()[hit->primitive];
      if (hit->primitive == from) {
        EXPECT_GT(hit->t, 1e-3) << p.name;
      }
      if (const auto* sag = std::get_if<SagShape>(&p.shape)) {
        const Vec3 local = p.hmd_from_local.inverse() * hit->point;
        EXPECT_NEAR(local.z(), optics::sag(sag->surface.shape, local.head<2>().squaredNorm()), 1e-9)
            << p.name;
      }
      ++hits;
      const bool front = ray.direction.dot(hit->normal) < 0;
      const Face& f = front ? p.front : p.back;
      if (f.kind != FaceKind::kDielectric && f.kind != FaceKind::kHotMirror) break;
      const Vec3 facing = front ? hit->normal : Vec3(-hit->normal);
      const auto refracted =
          optics::refract(ray.direction, facing, front ? p.n_front : p.n_back, front ? p.n_back : p.n_front);
      ray = optics::Ray{hit->point, refracted ? *refracted : optics::reflect(ray.direction, facing)};
      if (f.kind == FaceKind::kHotMirror) ray.direction = optics::reflect(ray.direction, facing);
      from = hit->primitive;
    }
  }
  EXPECT_GT(hits, 1000);
}

TEST(IrisLighting, GridInterpolationIsCloseToTheExactSolveAndStraightShadowsAreNot) {
  // Manifold NEE through the cornea, solved exactly at 200 iris points, against (a) the renderer's
  // interpolated 16 × 64 grid and (b) shadow rays that go straight through the cornea. Measured with
  // the default eyelids (whose shadows fall on the upper iris): grid mean error 1.4 % (1.0 % without
  // lids; largest where an LED's path is cut off between nodes), straight rays 34 % (they ignore the
  // cornea's focusing). Tolerances: grid ≤ 1.5 % (below the renderer's 2 % noise aim), straight
  // ≥ 10 %.
  const Scene s = load({"eye.yaw_deg=10", "eye.pitch_deg=5"});
  const RenderGeometry geometry(s);
  const IrisLighting iris(s, geometry);
  double grid_error = 0, straight_error = 0, total = 0;
  core::Rng rng(5, 0);
  for (int k = 0; k < 200; ++k) {
    const double r =
        iris.inner_radius() + (iris.outer_radius() - iris.inner_radius()) * (0.05 + 0.9 * rng.uniform());
    const double phi = 2 * std::numbers::pi * rng.uniform();
    const Vec3 p = iris.hmd_from_iris() * Vec3(r * std::cos(phi), r * std::sin(phi), 0.0);
    const double exact = iris.irradiance_exact(p);
    ASSERT_GE(exact, 0.0);
    grid_error += std::abs(iris.irradiance(p) - exact);
    straight_error += std::abs(iris.irradiance_straight(p) - exact);
    total += exact;
  }
  std::printf("iris lighting: grid mean relative error %.4f, straight shadow rays %.4f\n", grid_error / total,
              straight_error / total);
  EXPECT_LT(grid_error / total, 0.015);
  EXPECT_GT(straight_error / total, 0.10);
}

TEST(SurfaceLighting, CachedSkinAndScleraLightingIsCloseToExactNextEventEstimation) {
  // Camera rays over the image: at every first hit on the skin or the sclera, the per-frame cache
  // (skin: per vertex, interpolated; sclera: 48 × 128 grid) against next-event estimation at the hit
  // with the same shading normal.
  // Near a shadow edge (nodes that see different lights) the cache falls back to the exact value.
  // Measured: mean error 0.05 % on the skin (the lashes, their own class, left out), 0.01 % on the
  // sclera; tolerance 2 % (the renderer's noise aim), both.
  const Scene s = load({"eye.yaw_deg=10", "eye.pitch_deg=-5"});
  const RenderGeometry geometry(s);
  const SurfaceLighting cache(s, geometry);
  double error[2] = {0, 0}, total[2] = {0, 0};
  std::uint64_t shadow = 0;
  test::for_each_first_hit(s, geometry, 8, [&](const Hit& hit, bool front, const Face& f, const Vec3& facing) {
    const int kind = f.mask == MaskClass::kSkin                                        ? 0
                     : f.mask == MaskClass::kSclera && f.kind == FaceKind::kWetDiffuse ? 1
                                                                                       : -1;
    if (kind < 0) return;
    const double exact = direct_irradiance(s, geometry, hit, cache.shading_normal(hit, front), shadow);
    error[kind] += std::abs(cache.irradiance(hit, front, facing, shadow) - exact);
    total[kind] += exact;
  });
  ASSERT_GT(total[0], 0.0);
  ASSERT_GT(total[1], 0.0);
  std::printf("surface lighting cache: skin mean relative error %.4f, sclera %.4f\n", error[0] / total[0],
              error[1] / total[1]);
  EXPECT_LT(error[0] / total[0], 0.02);
  EXPECT_LT(error[1] / total[1], 0.02);
}

TEST(IrisLighting, ThePatternKeepsTheMeanReflectanceAndVanishesAtZeroContrast) {
  // Averaged over the iris's area, the pattern's factor is 1 within 1 % (iris_albedo stays the mean
  // reflectance), with and without the stroma families (tests/appearance_test.cpp); its fibres give
  // it a real spread; contrast 0 is uniform; the seed changes it.
  for (const IrisTexture& texture : {IrisTexture{0.3, 0.0, 0.0, 0.0, 1}, IrisTexture{0.3, 1.0, 1.0, 1.0, 1},
                                     IrisTexture{0.6, 0.5, 1.0, 0.3, 9}}) {
    const IrisPattern pattern(texture);
    double sum = 0, sum2 = 0, area = 0;
    for (int i = 0; i < 200; ++i)
      for (int j = 0; j < 720; ++j) {
        const double rho = (i + 0.5) / 200, phi = 2 * std::numbers::pi * (j + 0.5) / 720;
        const double w = 2.0 + 4.0 * rho;  // area element ∝ radius (pupil 2 mm, root ≈ 6 mm)
        const double f = pattern(rho, phi);
        sum += w * f;
        sum2 += w * f * f;
        area += w;
      }
    const double mean = sum / area;
    EXPECT_NEAR(mean, 1.0, 0.01) << texture.crypts;
    EXPECT_GT(std::sqrt(sum2 / area - mean * mean), 0.05);
  }
  EXPECT_EQ(IrisPattern(IrisTexture{0.0, 0.0, 0.0, 0.0, 1})(0.4, 1.0), 1.0);
  EXPECT_NE(IrisPattern(IrisTexture{0.3, 0.0, 0.0, 0.0, 1})(0.4, 1.0),
            IrisPattern(IrisTexture{0.3, 0.0, 0.0, 0.0, 2})(0.4, 1.0));
}

TEST(IrisLighting, ConservesTheFluxOfAnLedOnAnUnrefractedEye) {
  // With cornea and aqueous set to air nothing refracts or reflects: the solved irradiance must equal
  // the inverse-square law I cos θ / d² exactly (the Jacobian by differences to 1e-6).
  const Scene s = load({"eye.cornea_medium=\"air\"", "eye.aqueous_medium=\"air\""});
  const RenderGeometry geometry(s);
  const IrisLighting iris(s, geometry);
  for (double r : {2.5, 3.5, 4.5}) {
    const Vec3 p = iris.hmd_from_iris() * Vec3(r, 0.3, 0.0);
    const double exact = iris.irradiance_exact(p), straight = iris.irradiance_straight(p);
    ASSERT_GT(straight, 0.0);
    EXPECT_NEAR(exact / straight, 1.0, 1e-6) << r;
  }
}

TEST(Render, TheCrystallineLensShowsPurkinjeImagesInThePupil) {
  // Behind the pupil the camera's paths meet the crystalline lens; its two faces reflect the LEDs
  // (Purkinje III and IV, R ≈ 1e-3 each): small spots in the otherwise black pupil, far dimmer than
  // the corneal glints (≈ 180 W/(m²·sr)). Measured: brightest pupil pixel ≈ 0.5 W/(m²·sr)
  // at 16 spp; bounds: above 0.05, below 20.
  RenderOptions o;
  o.spp = 16;
  o.window = {320, 220, 40, 40};
  const RenderResult r = render(load({"eye.iris_texture_contrast=0"}), o);
  float brightest = 0;
  int pupil = 0;
  for (size_t i = 0; i < r.radiance.size(); ++i)
    if (r.mask[i] == static_cast<std::uint8_t>(MaskClass::kPupil)) {
      brightest = std::max(brightest, r.radiance[i]);
      ++pupil;
    }
  EXPECT_GT(pupil, 400);
  EXPECT_GT(brightest, 0.05f);
  EXPECT_LT(brightest, 20.0f);
}

TEST(Render, TheRetinaReturnsLightOnlyTowardsTheLights) {
  // The LEDs sit 18.5 mm off the lens axis, the camera looks along it: with a 2° retro lobe the pupil
  // stays dark (a dark-pupil system); a 40° lobe lets the camera see the returned light (bright pupil).
  RenderOptions o;
  o.spp = 1;
  o.window = {330, 230, 20, 20};
  const auto pupil_radiance = [&](const std::vector<std::string>& overrides) {
    const RenderResult r = render(load(overrides), o);
    double sum = 0;
    int n = 0;
    for (size_t i = 0; i < r.radiance.size(); ++i)
      if (r.mask[i] == static_cast<std::uint8_t>(MaskClass::kPupil)) {
        sum += r.radiance[i];
        ++n;
      }
    EXPECT_GT(n, 100);
    return sum / n;
  };
  const double dark = pupil_radiance({});
  const double narrow = pupil_radiance({"eye.retina_retroreflectance=0.1"});
  const double wide = pupil_radiance({"eye.retina_retroreflectance=0.1", "eye.retro_lobe_deg=40"});
  EXPECT_LT(narrow - dark, 1e-6);
  EXPECT_GT(wide, dark + 0.1);  // W/(m²·sr); the iris is ≈ 13
}

TEST(Render, CorneaOverridesReshapeTheCornea) {
  // A flatter cornea (8.5 mm, k = −0.1, 0.6 mm thick) is the one rendered and labelled: its apex
  // curvature reaches the geometry and the glint ring widens (a convex mirror of longer focal length
  // images the LED ring larger).
  const Scene base = load(), flat = load({"eye.cornea_anterior_radius_mm=8.5", "eye.cornea_conic=-0.1",
                                          "eye.cornea_thickness_mm=0.6"});
  const auto& conic = std::get<optics::Conic>(flat.eye.optics.surfaces[0].surface.shape);
  EXPECT_DOUBLE_EQ(1.0 / conic.curvature, 8.5);
  EXPECT_DOUBLE_EQ(conic.conic, -0.1);
  EXPECT_DOUBLE_EQ(flat.eye.optics.surfaces[0].thickness, 0.6);
  const RenderGeometry geometry(flat);
  const auto& shape = std::get<SagShape>(geometry.primitives()[geometry.find("eye_cornea_anterior")].shape);
  EXPECT_DOUBLE_EQ(optics::vertex_curvature(shape.surface.shape), 1.0 / 8.5);
  const auto ring_radius = [](const Labels& l) {
    std::vector<optics::Vec2> ring;
    for (const GlintLabel& g : l.glints)
      if (g.position_px) ring.push_back(*g.position_px);
    return optics::fit_ellipse(ring)->semi_major;
  };
  EXPECT_GT(ring_radius(compute_labels(flat)), 1.05 * ring_radius(compute_labels(base)));
}

TEST(Render, DefocusBlursThePupilEdge) {
  // A thin lens of aperture f/2.8 focused at 20 mm (the eye is ~100 mm away along the folded path)
  // against the pinhole, along a row across the pupil's left edge: the pixels between 20 % and 80 %
  // of the iris-to-pupil step. Measured: 1 for the pinhole, about 10 defocused; bounds ≤ 2 and ≥ 5.
  RenderOptions o;
  o.spp = 64;
  o.window = {290, 239, 60, 1};
  const auto edge_width = [&](const std::vector<std::string>& overrides) {
    const RenderResult r = render(load(overrides), o);
    const float* row = &r.radiance[239 * r.width + 290];
    double iris = 0, pupil = 0;
    for (int k = 0; k < 8; ++k) {
      iris += row[k] / 8.0;
      pupil += row[52 + k] / 8.0;
    }
    int width = 0;
    for (int k = 0; k < 60; ++k) {
      const double f = (row[k] - pupil) / (iris - pupil);
      width += f > 0.2 && f < 0.8;
    }
    return width;
  };
  EXPECT_LE(edge_width({"eye.iris_texture_contrast=0"}), 2);
  EXPECT_GE(edge_width({"eye.iris_texture_contrast=0", "headset.camera.sensor.focus_distance_mm=20"}), 5);
}

TEST(Render, TheLabelDocumentCarriesTheResolvedSceneAndExplicitIntrinsicsLoad) {
  std::ifstream in(kScene);
  nlohmann::json doc = nlohmann::json::parse(in);
  doc["headset"]["camera"].erase("diagonal_fov_deg");
  doc["headset"]["camera"]["intrinsics"] = {{"fx", 700.0}, {"fy", 705.0}, {"cx", 320.5}, {"cy", 238.0}};
  doc["eye"]["system"] = test::source_path("scenes/eyes/navarro1985.json");
  doc["headset"]["lens"]["system"] = test::source_path("scenes/lenses/dk1.json");
  doc["eye"]["eyelids"] = test::source_path("assets/eyelids.gltf");
  const Scene s = load_scene_file(test::write_temp("intrinsics.json", doc.dump()));
  EXPECT_EQ(s.camera.intrinsics.fy, 705.0);
  const nlohmann::json labels = labels_to_json(s, compute_labels(s));
  const nlohmann::json& p = labels["scene_parameters"];
  EXPECT_EQ(p["camera"]["fx"], 700.0);
  EXPECT_EQ(p["camera"]["cy"], 238.0);
  EXPECT_EQ(p["led_ring"]["positions_mm"].size(), 25u);
  EXPECT_NEAR(p["eye"]["surfaces"][0]["radius_mm"].get<double>(), 7.72, 1e-12);
  EXPECT_NEAR(p["lens"]["hmd_from_lens"]["position_mm"][2].get<double>(), 52.0, 1e-12);
  EXPECT_EQ(p["hot_mirror"]["coating"]["edge_nm"], 725.0);
}

TEST(Render, BadRenderScenesAndOptionsGetTheirOwnErrors) {
  const auto error = [](const std::vector<std::string>& overrides) {
    try {
      load(overrides);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  test::expect_contains_all(error({"headset.camera.sensor={\"bits\": 9}"}),
                            {"/headset/camera/sensor/bits", "8, 10, 12 or 16"});
  test::expect_contains_all(error({"headset.camera.sensor={\"exposure_ms\": -1}"}),
                            {"exposure_ms must be > 0"});
  test::expect_contains_all(error({"headset.camera.sensor={\"shutter\": 1}"}), {"unknown key", "shutter"});
  test::expect_contains_all(error({"headset.lens_holder={\"ring_inner_diameter_mm\": 60}"}),
                            {"/headset/lens_holder", "ring_inner_diameter"});
  test::expect_contains_all(error({"headset.lens_holder={\"inner_diameter_mm\": 30}"}),
                            {"smaller than the lens"});
  test::expect_contains_all(
      error({"headset.ring_lights={\"positions_mm\": [[1, 2]], \"aim_mm\": [0, 0, 0]}"}),
      {"/headset/ring_lights/positions_mm", "entry 0"});
  test::expect_contains_all(
      error({"headset.display={\"center_mm\": [0, 0, 5], \"size_mm\": [0, 1], \"resolution_px\": [2, 2]}"}),
      {"/headset/display/size_mm"});
  test::expect_contains_all(error({"headset.led_ring.emission_half_angle_deg=89"}), {"within [1, 85]"});
  test::expect_contains_all(error({"eye.iris_albedo=1.5"}), {"/eye/iris_albedo", "within [0, 1]"});
  test::expect_contains_all(error({"eye.system=\"eyes/stengel2015.json\"", "eye.lens_medium=\"pmma\""}),
                            {"/eye/lens_medium", "no crystalline lens"});
  test::expect_contains_all(error({"eye.cornea_thickness_mm=0.01", "eye.cornea_posterior_radius_mm=9"}),
                            {"/eye/cornea_thickness_mm", "surfaces cross"});
  test::expect_contains_all(error({"eye.cornea_anterior_radius_mm=0.5"}),
                            {"/eye/cornea_anterior_radius_mm", "1 … 100"});
  test::expect_contains_all(error({"eye.apex_distance_mm=10.5"}),
                            {"/eye/apex_distance_mm", "does not meet the eyeball"});
  RenderOptions o;
  o.spp = 0;
  test::expect_contains_all(o.validate(), {"spp must lie within"});
  o.spp = 1;
  o.split_weight = 0.0;
  test::expect_contains_all(o.validate(), {"split_weight"});
}

TEST(Render, TheEyeIsSeenByWayOfTheHotMirrorsReflectanceAndLensGhosts) {
  // Scaling the coating's maximum reflectance by 3/4 (0.98 → 0.735; at 830 nm, 55 edge widths above
  // the 725 nm edge, the curve is saturated): paths of up to 6 specular events meet the mirror once,
  // so the iris's radiance scales by exactly 3/4. Deeper paths add the lens's ghosts: camera →
  // mirror → reflection on the lens's display side → mirror again → lens → cornea → iris (7 events),
  // which scale with R². Measured: where a ghost lands it carries up to 3 % of an iris pixel's light
  // (ratio 0.7445); bounds: between (3/4)² and 3/4 everywhere, below 0.749 somewhere. No roulette
  // (split_weight 1e-9), so both renders trace the same tree.
  RenderOptions o;
  o.spp = 1;
  o.split_weight = 1e-9;
  o.window = {300, 230, 8, 4};
  const std::vector<std::string> dim_mirror{"headset.hot_mirror.coating={\"max_reflectance\": 0.735}"};
  for (const int depth : {6, 12}) {
    o.max_depth = depth;
    const RenderResult full = render(load(), o);
    const RenderResult dim = render(load(dim_mirror), o);
    int checked = 0, ghosted = 0;
    for (size_t i = 0; i < full.radiance.size(); ++i) {
      if (full.mask[i] != static_cast<std::uint8_t>(MaskClass::kIris) || full.radiance[i] <= 0.0f) continue;
      const double ratio = dim.radiance[i] / full.radiance[i];
      if (depth == 6) {
        EXPECT_NEAR(ratio, 0.75, 1e-6) << i;
      } else {
        EXPECT_LE(ratio, 0.75 + 1e-6) << i;
        EXPECT_GT(ratio, 0.5625) << i;
        ghosted += ratio < 0.749;
      }
      ++checked;
    }
    EXPECT_GT(checked, 10);
    if (depth == 12) {
      EXPECT_GT(ghosted, 0);
    }
  }
}

TEST(Render, TheHotMirrorPassesTheDisplaysVisibleLightAndReflectsTheEyesInfrared) {
  // A white display (100 W/(m²·sr), 400–700 nm) behind the mirror. At 550 nm the centre pixel sees
  // it through the mirror: 100 × T_coating(550 nm, θ) × T_Fresnel(glass → air at the back face), to
  // 1e-4 relative (the coating reflects < 1e-30 there, so no inter-reflections). At 830 nm the
  // display emits nothing: the frame is bit-identical with the display off.
  const std::vector<std::string> on{"headset.display.on=true"};
  const Scene visible = load({"headset.display.on=true", "wavelength_nm=550"});
  RenderOptions o;
  o.spp = 1;
  o.window = {317, 237, 5, 5};
  const optics::Ray ray =
      optics::transform(visible.camera.hmd_from_camera, *visible.camera.intrinsics.pixel_ray({319, 239}));
  const Vec3 n = visible.mirror.hmd_from_mirror.linear().col(2);
  const double cos_air = std::abs(ray.direction.dot(n));
  const double n_glass = visible.mirror.glass.index(550.0);
  const double sin_glass = std::sqrt(1 - cos_air * cos_air) / n_glass;
  const double expected = 100.0 * visible.mirror.coating.transmittance(550.0, std::acos(cos_air)) *
                          optics::fresnel(std::sqrt(1 - sin_glass * sin_glass), n_glass, 1.0).T();
  // The pixel's jittered sample moves the ray by < 0.5 px: the white display is uniform, and the
  // angle changes T by < 1e-5 over that.
  const RenderResult r = render(visible, o);
  EXPECT_NEAR(r.radiance[239 * r.width + 319] / expected, 1.0, 1e-4);
  EXPECT_GT(expected, 90.0);
  o.window = {290, 210, 60, 60};
  const RenderResult ir_on = render(load(on), o), ir_off = render(load(), o);
  EXPECT_EQ(
      0, std::memcmp(ir_on.radiance.data(), ir_off.radiance.data(), ir_on.radiance.size() * sizeof(float)));
}

TEST(Render, AnIrisPixelIsTheProductAlongItsPathWithRadianceOverNSquaredConserved) {
  // The pixel-centre ray (no jitter) of an iris pixel, followed by hand: mirror reflectance, Fresnel
  // transmittance at the lens's and the cornea's four surfaces, and (n_air/n_aqueous)² (radiance/n²
  // is invariant along a ray), times the iris's ρE/π in the aqueous. With max_depth 5 the render
  // holds that path and a few side branches (the cornea's 2.5 % reflection landing on lit skin):
  // measured 0.19–0.21 % more; tolerance +0.5 %. Without the n² factor the iris would be 1.78× too
  // bright.
  const Scene s = load({"eye.iris_texture_contrast=0"});
  const RenderGeometry geometry(s);
  const IrisLighting iris(s, geometry);
  RenderOptions o;
  o.spp = 1;
  o.jitter = false;
  o.max_depth = 5;
  o.split_weight = 1e-9;
  o.window = {300, 200, 6, 1};
  const RenderResult r = render(s, o);
  int checked = 0;
  for (int x = 300; x < 306; ++x) {
    optics::Ray ray = optics::transform(s.camera.hmd_from_camera, *s.camera.intrinsics.pixel_ray({x, 200}));
    double weight = 1.0;
    int from = -1;
    for (int depth = 0; depth < 6; ++depth) {
      const auto hit = geometry.intersect(ray, from);
      ASSERT_TRUE(hit);
      const Primitive& p = geometry.primitives()[hit->primitive];
      const bool front = ray.direction.dot(hit->normal) < 0;
      const Face& f = front ? p.front : p.back;
      const Vec3 facing = front ? hit->normal : Vec3(-hit->normal);
      const double cos_i = std::abs(ray.direction.dot(hit->normal));
      if (f.kind == FaceKind::kHotMirror) {
        weight *= p.coating->reflectance(s.wavelength_nm, std::acos(cos_i));
        ray = optics::Ray{hit->point, optics::reflect(ray.direction, facing)};
      } else if (f.kind == FaceKind::kDielectric) {
        const double n1 = front ? p.n_front : p.n_back, n2 = front ? p.n_back : p.n_front;
        weight *= (1.0 - optics::fresnel(cos_i, n1, n2).R()) * (n1 / n2) * (n1 / n2);
        ray = optics::Ray{hit->point, *optics::refract(ray.direction, facing, n1, n2)};
      } else {
        ASSERT_EQ(f.kind, FaceKind::kIris) << p.name;
        const double expected = 1e6 * weight * f.albedo / std::numbers::pi * iris.irradiance(hit->point);
        const double ratio = r.radiance[200 * r.width + x] / expected;
        EXPECT_GE(ratio, 1.0 - 1e-6) << x;  // float storage
        EXPECT_LT(ratio, 1.005) << x;
        ++checked;
        break;
      }
      from = hit->primitive;
    }
  }
  EXPECT_EQ(checked, 6);
}

TEST(ImageIo, PngAndExrRoundTripExactly) {
  const std::string dir = test::private_temp_dir();
  std::vector<std::uint8_t> mask(6 * 4);
  std::vector<std::uint16_t> deep(mask.size());
  std::vector<float> radiance(mask.size());
  for (size_t i = 0; i < mask.size(); ++i) {
    mask[i] = static_cast<std::uint8_t>(i % kMaskClassCount);
    deep[i] = static_cast<std::uint16_t>(i * 2731);
    radiance[i] = 0.1f * static_cast<float>(i) + 1e-3f;
  }
  core::write_png8(dir + "/m.png", 6, 4, mask);
  core::write_png16(dir + "/d.png", 6, 4, deep);
  core::write_exr(dir + "/r.exr", 6, 4, radiance);
  const core::GreyImage m = core::read_grey_image(dir + "/m.png");
  EXPECT_EQ(m.width, 6);
  EXPECT_EQ(m.height, 4);
  EXPECT_EQ(m.full_scale, 255.0);
  for (size_t i = 0; i < mask.size(); ++i) EXPECT_EQ(m.pixels[i], mask[i]);
  const core::GreyImage d = core::read_grey_image(dir + "/d.png");
  EXPECT_EQ(d.full_scale, 65535.0);
  for (size_t i = 0; i < deep.size(); ++i) EXPECT_EQ(d.pixels[i], deep[i]);
  EXPECT_EQ(core::read_grey_image(dir + "/r.exr").pixels, radiance);
  // Missing folders on the way are made; a file where a folder belongs is named.
  core::write_png8(dir + "/new/sub/m.png", 6, 4, mask);
  EXPECT_EQ(core::read_grey_image(dir + "/new/sub/m.png").pixels, m.pixels);
  test::expect_contains_all(
      [&] {
        try {
          core::write_png8(dir + "/m.png/inside.png", 6, 4, mask);
        } catch (const InputError& e) {
          return std::string(e.what());
        }
        return std::string();
      }(),
      {"m.png/inside.png", "exists and is not a directory"});
}

TEST(Sensor, ElectronsFollowTheRadiometryAndNoiseHasPoissonVariance) {
  Scene s = load();
  Sensor& sensor = s.camera.sensor;
  sensor.vignetting = false;
  sensor.read_noise_e = 0.0;
  // QE·π/(4N²)·A·t·λ/(hc) by hand: 0.35·π/31.36·9e-12·3.5e-4·830e-9/(6.62607015e-34·299792458).
  const double expected =
      0.35 * std::numbers::pi / 31.36 * 9e-12 * 3.5e-4 * 830e-9 / (6.62607015e-34 * 299792458.0);
  EXPECT_NEAR(electrons_per_radiance(sensor, 830.0), expected, 1e-9 * expected);
  const int n = s.camera.intrinsics.width * s.camera.intrinsics.height;
  const float radiance = static_cast<float>(2000.0 / expected);  // 2000 e- per pixel
  const SensorImage img = expose(s, std::vector<float>(n, radiance), 3);
  double mean = 0, var = 0;
  const double dn_per_e = 255.0 / sensor.full_well_e;
  for (std::uint16_t v : img.dn) mean += v / dn_per_e;
  mean /= n;
  for (std::uint16_t v : img.dn) var += std::pow(v / dn_per_e - mean, 2);
  var /= n - 1;
  EXPECT_NEAR(mean, 2000.0, 5.0);
  // Poisson variance 2000 e² plus quantisation (step 39.2 e: step²/12 = 128 e²).
  EXPECT_NEAR(var, 2000.0 + std::pow(1.0 / dn_per_e, 2) / 12.0, 150.0);
  // Saturation at the full well.
  const SensorImage bright = expose(s, std::vector<float>(n, 10.0f * radiance), 3);
  EXPECT_EQ(*std::min_element(bright.dn.begin(), bright.dn.end()), 255);
}

}  // namespace
}  // namespace hmd::sim
