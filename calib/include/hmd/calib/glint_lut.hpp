// Step 6's glint LUT (paper §4.2): for eye positions on a grid round the nominal one, the
// characteristic gaze solved on exact labels (sim/labels) and the glint ring's centre and diameter
// there, measured on a render as in a capture (a file, "hmdsim.glint-lut/1", docs/calibration.md);
// the measured centre and diameter, inverted through a polynomial fitted to the table, give the
// eye's position and its distance to the lens.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "hmd/calib/glint_features.hpp"

namespace hmd::calib {

using optics::Vec3;

struct GlintLutOptions {
  double half_range_xy_mm = 3.0, half_range_z_mm = 4.0;  ///< offsets of the eye centre round the nominal
  double step_xy_mm = 1.5, step_z_mm = 2.0;
  /// > 0: each node's glint ring is measured on a render (rendered_glint_features) at this many
  /// samples per pixel, as the captures are, so the centroids' bias cancels; 0: the exact labels.
  int render_spp = 4;
  std::string validate() const;
};

struct GlintLutNode {
  Vec3 offset_mm = Vec3::Zero();  ///< the eye centre's offset from the nominal one (HMD frame)
  Rotation rotation;              ///< the characteristic gaze
  GlintFeatures features;         ///< there
};

struct GlintLut {
  std::uint64_t headset_hash = 0;  ///< gaze_lut::headset_file_hash() of the headset it was built from
  Vec3 nominal_eye_center_mm = Vec3::Zero();
  GlintLutOptions grid;
  std::vector<GlintLutNode> nodes;   ///< the grid's nodes that have a characteristic gaze
  std::vector<std::string> dropped;  ///< the others, with why
};

/// Builds the table for the headset's eye (its eyelids left out: the glints do not involve them);
/// `progress(done, total)` after each node. Throws InputError when fewer nodes succeed than twice the
/// fitted polynomial's terms (70 for degree 4).
GlintLut build_glint_lut(const sim::Scene& scene, std::uint64_t headset_hash, const GlintLutOptions& options,
                         const std::function<void(int, int)>& progress = {});

/// The table as its file's JSON text, and back (strict: InputError naming the file and field; a
/// hash other than `expected_hash`, when given, is refused).
std::string encode_glint_lut(const GlintLut& lut);
GlintLut read_glint_lut(const std::string& path, std::optional<std::uint64_t> expected_hash = std::nullopt);

struct EyeLocation {
  Vec3 eye_center_mm = Vec3::Zero();  ///< the eye's rotation centre, HMD frame
  /// Along the lens axis, from the lens's eye-side vertex to the corneal apex of the eye looking
  /// along that axis: (centre − vertex)·(−axis) − the eye's apex distance.
  double eye_to_lens_mm = 0.0;
  double feature_residual_px = 0.0;  ///< |model(centre) − measured| over centre x, y and diameter
  double model_rms_px = 0.0;         ///< the polynomial's RMS misfit over the table's nodes
  bool inside = false;               ///< within the table's grid
  /// 1σ, to first order through the table's inverse: the ring's centre and diameter uncertain by
  /// ring_rms·√(2/n) and 2·ring_rms/√n (a circle fit to n points), plus the table's misfit on each.
  Vec3 eye_center_sd_mm = Vec3::Zero();
  double eye_to_lens_sd_mm = 0.0;
};

/// Inverts the table at the measured features of a registered frame (Gauss–Newton on a least-squares
/// polynomial of total degree 4 in the offsets, lower on grids with fewer than 5 nodes an axis, from
/// the nearest node, kept within the grid and half a step beyond). `headset` gives the lens pose and apex
/// distance.
EyeLocation locate_eye(const GlintLut& lut, const GlintFeatures& measured, const sim::Scene& headset);

/// The table against eye positions it was not built from: `count` uniform random offsets within its
/// grid (seeded), each solved (characteristic_gaze) and measured as the table's nodes were (labels or
/// render), then located through the table, so only the table's interpolation is measured.
struct GlintLutCheck {
  int checked = 0, untraceable = 0;
  double median_mm = 0.0, max_mm = 0.0;  ///< |located − true| eye centre
  double max_z_mm = 0.0;                 ///< of its z component
};
GlintLutCheck check_glint_lut(const sim::Scene& scene, const GlintLut& lut, int count,
                              std::uint64_t seed = 1);

/// eye_to_lens_mm for an eye centre in a headset.
double eye_to_lens_distance(const sim::Scene& headset, const Vec3& eye_center_mm);

}  // namespace hmd::calib
