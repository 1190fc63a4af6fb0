// Triangle meshes: glTF 2.0 files (tinygltf) and the project's generated eyelids.
// glTF stores metres; these structures hold millimetres.
#pragma once

#include <array>
#include <cstddef>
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
/// Eyelashes along both lid margins (64 upper, 8 mm; 36 lower, 5 mm; 0.12 mm wide, tapering,
/// curling away from the eye), with the same morph targets so they follow the lids.
MorphMesh generate_lashes(const EyelidOptions& options = {});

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
