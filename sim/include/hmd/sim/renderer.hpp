// The eye-camera renderer: single-wavelength transport from the camera through the hot mirror, the
// lens and the cornea (docs/rendering.md). Specular interfaces split the path into its Fresnel-
// weighted reflected and transmitted branches (the transmitted one also by (n1/n2)², radiance/n²
// being what a ray conserves); diffuse surfaces take direct light from every LED by
// next-event estimation (the iris through the cornea by IrisLighting). Radiance in W/(m²·sr).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <string>
#include <vector>

#include "hmd/sim/iris_lighting.hpp"
#include "hmd/sim/render_geometry.hpp"

namespace hmd::sim {

struct RenderOptions {
  int spp = 4;  ///< samples per pixel: 1 at the pixel centre; else a jittered √spp × √spp grid when square
  std::uint64_t seed = 1;
  double split_weight = 0.01;  ///< branches at least this heavy are always traced, lighter ones by
                               ///< Russian roulette (survival weight / split_weight)
  int max_depth = 12;          ///< specular interactions per path
  bool jitter = true;          ///< false: each of several samples at its grid cell's centre
  int threads = 0;             ///< 0: every core
  /// Render only this pixel rectangle {x, y, width, height}: the radiance elsewhere stays 0, the
  /// mask is traced over the whole frame (so the labels never depend on the window); width 0: the
  /// whole image.
  std::array<int, 4> window{0, 0, 0, 0};
  /// With a window: false traces the mask inside it only (the rest stays background), for callers
  /// that read only the window's radiance (the glint LUT's renders); labels need the whole mask.
  bool mask_outside_window = true;
  /// The haze's scattered light along the camera's main path from a cache on every 16th pixel
  /// (docs/rendering.md, "Haze and smears"); false: one sampled branch a hit, the unbiased and
  /// noisier estimate the cache is measured against.
  bool cached_veil = true;
  std::string validate() const;
  /// Why the window does not lie inside a width × height image (empty when it does or is unset).
  std::string window_outside(int width, int height) const;
};

struct RenderStats {
  std::uint64_t rays = 0;         ///< intersection queries
  std::uint64_t shadow_rays = 0;  ///< occlusion queries
  /// Energy bookkeeping: splits whose children carry more throughput (weight × n²) than their
  /// parent (must stay 0), and the largest throughput of any branch (≤ 1: the camera ray's).
  std::uint64_t energy_gains = 0;
  double max_throughput = 0.0;
  double seconds = 0.0;           ///< wall time of the pixel loop
  double lighting_seconds = 0.0;  ///< wall time of the iris lighting grid
};

struct RenderResult {
  int width = 0, height = 0;
  std::vector<float> radiance;     ///< W/(m²·sr) reaching each pixel's projection centre, row-major
  std::vector<std::uint8_t> mask;  ///< MaskClass at each pixel centre
  RenderStats stats;
};

/// Called with (rows done, rows) from worker threads; must be thread-safe.
using RenderProgress = std::function<void(int, int)>;

/// Renders the eye-camera view of `scene` (geometry and iris lighting built here).
RenderResult render(const Scene& scene, const RenderOptions& options, const RenderProgress& progress = {});

}  // namespace hmd::sim
