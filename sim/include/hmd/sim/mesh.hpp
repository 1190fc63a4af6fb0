// Triangle meshes: glTF 2.0 files (tinygltf) and the project's generated eyelids.
// glTF stores metres; these structures hold millimetres.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "hmd/optics/frames.hpp"

namespace hmd::sim {

using optics::Vec3;

/// A mesh with morph targets (per-vertex position offsets, blended by weight).
struct MorphMesh {
  std::string name;
  std::vector<Vec3> positions;  ///< mm
  std::vector<std::array<int, 3>> triangles;
  std::vector<std::string> target_names;
  std::vector<std::vector<Vec3>> targets;  ///< offsets, mm, one per target
  std::string material = "skin";
  double albedo = 0.5;  ///< the material's base colour (grey), used as the NIR reflectance
};

/// A mesh ready to render: positions with the morph weights applied and the node transforms.
struct TriangleMesh {
  std::string name, material;
  std::vector<Vec3> positions;  ///< mm
  std::vector<std::array<int, 3>> triangles;
  double albedo = 0.5;
};

/// The eyelids and the skin round the eye, in the eye's rest frame (origin at the rotation centre,
/// +z out of the eye towards the display, +y up): a sheet on a sphere of `lid_radius` (clear of the
/// cornea at any gaze) with the palpebral fissure open, and a margin ribbon from each lid edge in to
/// `margin_radius` (the lid's thickness, closing the view into the gap). Morph targets: "closed"
/// (weight 1 − openness) and "gaze_up_30" (the lids following a 30° upward gaze; weight pitch/30°).
struct EyelidOptions {
  double lid_radius = 14.1;     ///< mm
  double margin_radius = 12.3;  ///< mm
  int columns = 64;             ///< across the fissure
  int rows = 14;                ///< from each lid margin to the sheet's edge
  std::string validate() const;
};
MorphMesh generate_eyelids(const EyelidOptions& options = {});
/// Eyelashes along both lid margins of the generated eyelids: ribbons rooted on the margin that taper
/// to 40 % of their width and curl away from the eye, with the same morph targets so they follow the
/// lids. Each lash draws its own root offset, length, start angle and curl from `seed`; clumps of
/// about five gather their tips. Defaults (a scene's `eye.lashes`, docs/rendering.md): anatomy gives
/// 90–160 upper lashes of 8–12 mm and 50–80 lower ones of 6–8 mm, longest mid-lid.
struct LashOptions {
  int upper_count = 120, lower_count = 65;  ///< lashes at density 1
  double density = 1.0;  ///< scales both counts (0.25 … 2)
  double upper_length_mm = 10.0, lower_length_mm = 7.0;  ///< mid-lid lengths
  double canthal_length = 0.7;  ///< a lash's length at the canthi relative to mid-lid
  double length_spread = 0.15;  ///< relative standard deviation of a lash's length
  double curl_deg = 55.0;       ///< turn from root to tip (the first 25° above the radial)
  double angle_spread_deg = 8.0;  ///< standard deviation of a lash's start angle and curl
  double root_jitter = 0.4;     ///< root offsets along the margin, in lash spacings
  double clumping = 0.3;        ///< 0 … 1: how far each tip moves to its clump's mean tip
  double thickness_mm = 0.1;    ///< ribbon width at the root
  double reflectance = 0.15;    ///< Lambertian NIR reflectance
  /// 0 … 1: mascara coats the lashes: width × (1 + 1.5 m), reflectance × (1 − 0.7 m) (carbon black
  /// absorbs the NIR too), clumping + 0.4 m.
  double mascara = 0.0;
  /// 0 … 1: the share of the lashes under a glossy film (mascara's, index 1.5) that reflects
  /// specularly by Fresnel; a scene's `eye.lashes` takes the mascara's weight unless it sets it.
  double gloss = 0.0;
  std::uint64_t seed = 1;
  /// The bundled asset's regular comb: 64 upper lashes of 8 mm, 36 lower of 5 mm, 0.12 mm wide, all
  /// alike.
  static LashOptions comb();
  int count(bool upper) const;   ///< the lid's lashes: its count × density, rounded, ≥ 1
  std::string validate() const;  ///< names the field and its range
};
MorphMesh generate_lashes(const EyelidOptions& options = {}, const LashOptions& lashes = LashOptions::comb());

/// The tear menisci along both lid margins of the generated eyelids, over the fissure (a scene's
/// `eye.tear_meniscus_mm`): in each lid's cross-section a concave fillet (a quadratic Bézier) from
/// the margin ribbon's inner edge to the eyeball (radius `eyeball_radius`, mm), reaching
/// `height_mm` up the globe, bowed into the corner between them; the same morph targets as the lids.
/// Material "tear_meniscus" (the renderer wets it with tears, n 1.336).
MorphMesh generate_tear_meniscus(const EyelidOptions& options, double height_mm, double eyeball_radius);

/// The caruncle and the plica semilunaris in the medial canthus of the generated eyelids (a scene's
/// `eye.caruncle`). The caruncle: a rounded, slightly lobulated mound in the corner where the lids
/// meet, rising `elevation_mm` off the globe; the plica: a vertical crescent fold of conjunctiva
/// lateral to it, its free edge (concave towards the cornea) lifted 0.15 mm off the globe. Both are
/// fixed to the orbit and wet (tear film); where the limbus comes within 0.5 mm of them, they are
/// squeezed horizontally into the canthus ahead of it (the cornea never runs under them). Defaults: a few
/// millimetres of caruncle and a plica of about 1.3 mm, scaled by 0.78 to the generated lids' 22 mm fissure
/// (a real one is 28–30 mm); the NIR reflectances are chosen (docs/rendering.md, "Appearance").
struct CaruncleOptions {
  double width_mm = 2.4;         ///< the caruncle's horizontal extent
  double height_mm = 3.5;        ///< … and its vertical extent (the lids cover its ends)
  double elevation_mm = 0.8;     ///< its top above the globe
  double albedo = 0.45;          ///< its Lambertian NIR reflectance under the tears
  double plica_width_mm = 1.0;   ///< the plica's widest (0: no plica)
  double plica_albedo = 0.55;    ///< its Lambertian NIR reflectance under the tears
  std::uint64_t seed = 1;        ///< the caruncle's lobules
  std::string validate() const;  ///< names the field and its range
};
/// The meshes (materials "caruncle" and, unless its width is 0, "plica"), in the eye's rest frame;
/// `nasal` +1 for a right eye (nasal +x), −1 for a left; `optical_axis` the eye's (unit, rest
/// frame) and `limbus_angle` the limbus's angle from it at the rotation centre (rad), for the push.
std::vector<MorphMesh> generate_caruncle(const CaruncleOptions& options, double eyeball_radius, double nasal,
                                         const Vec3& optical_axis, double limbus_angle);

/// Writes a single-file glTF 2.0 (.gltf, buffers embedded) in metres, one node per mesh, atomically.
void write_gltf(const std::vector<MorphMesh>& meshes, const std::string& path);

/// The most triangles load_gltf places (every node's instance of a mesh counted): 4 Mi. A mesh
/// named by many nodes is copied for each, so a small file could otherwise ask for gigabytes.
inline constexpr std::size_t kMaxGltfTriangles = std::size_t{1} << 22;

/// Loads every triangle primitive of a glTF file's default scene with node transforms applied,
/// morph targets blended by name (`weights`; unnamed targets get the file's default weights).
/// The nodes must form trees (glTF 2.0: one parent a node, no cycle), at most 64 deep.
/// Throws InputError naming the file and what is wrong.
std::vector<TriangleMesh> load_gltf(const std::string& path,
                                    const std::map<std::string, double>& weights = {});

}  // namespace hmd::sim
