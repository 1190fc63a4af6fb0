#include "hmd/sim/lens_mask.hpp"

#include "hmd/sim/renderer.hpp"

namespace hmd::sim {

std::vector<std::uint8_t> compute_lens_mask(const Scene& scene, int margin_px) {
  RenderOptions options;
  options.spp = 1;  // one ray at each pixel centre: the mask of that main path
  const RenderResult r = render(scene, options);
  const int w = r.width, h = r.height;
  std::vector<std::uint8_t> eye(r.mask.size(), 0);
  for (size_t i = 0; i < r.mask.size(); ++i) {
    const auto c = static_cast<MaskClass>(r.mask[i]);
    eye[i] = c == MaskClass::kPupil || c == MaskClass::kIris || c == MaskClass::kSclera ||
                     c == MaskClass::kSkin || c == MaskClass::kLashes || c == MaskClass::kCaruncle
                 ? 255
                 : 0;
  }
  // Erosion by a disc: a pixel stays when every pixel within margin_px is in.
  std::vector<std::uint8_t> out(eye.size(), 0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      bool keep = eye[static_cast<size_t>(y) * w + x] != 0;
      for (int dy = -margin_px; keep && dy <= margin_px; ++dy)
        for (int dx = -margin_px; keep && dx <= margin_px; ++dx) {
          if (dx * dx + dy * dy > margin_px * margin_px) continue;
          const int u = x + dx, v = y + dy;
          keep = u >= 0 && v >= 0 && u < w && v < h && eye[static_cast<size_t>(v) * w + u] != 0;
        }
      out[static_cast<size_t>(y) * w + x] = keep ? 255 : 0;
    }
  return out;
}

}  // namespace hmd::sim
