// Exact image labels through the real optics: the apparent pupil (edge points solved camera → mirror
// → lens → cornea → pupil plane, and the ellipse through their images), the image of the 3D pupil
// centre, and every LED's corneal glint (camera → mirror → lens → cornea reflection → LED).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hmd/optics/chain.hpp"
#include "hmd/optics/ellipse.hpp"
#include "hmd/sim/scene.hpp"

namespace hmd::sim {

struct LabelOptions {
  int pupil_points = 64;  ///< edge points solved on the pupil circle
  bool glints = true;     ///< false: the pupil only (the gaze LUT needs no glints; most of the cost)
  std::string validate() const;
};

struct GlintLabel {
  int led = 0;
  std::optional<optics::Vec2> position_px;  ///< empty when no unobstructed reflection path exists
  Vec3 point_in_hmd = Vec3::Zero();         ///< reflection point on the cornea (when solved)
  bool occluded = true;
  double relative_intensity = 0.0;  ///< the LED's intensity towards the cornea over its on-axis value
  std::string status;               ///< "visible", or why not
  std::string surface;              ///< spectacle glints: "front" or "back" face; empty on the cornea
};

struct Labels {
  Vec3 eye_center_in_hmd, optical_axis, visual_axis, pupil_center_in_hmd;
  Vec3 cornea_center_in_hmd;  ///< centre of curvature of the anterior cornea's vertex, mm
  double pupil_radius_mm = 0.0;
  /// Edge point k (at angle 2πk/N round the pupil circle) as imaged; empty without a path.
  std::vector<std::optional<optics::Vec2>> pupil_edge_px;
  /// Edge points without a path, even through the lens widened to 1.5× its aperture.
  int pupil_edge_unsolved = 0;
  /// Entry k: edge point k has a path, but the camera does not see it: its path passes outside the
  /// lens's aperture (solved through the widened lens: hidden by the rim), or, when labelled with
  /// render geometry, another surface (eyelid, lashes, lens holder) blocks it.
  std::vector<bool> pupil_edge_occluded;
  int pupil_edge_hidden = 0;    ///< how many entries of pupil_edge_occluded are true
  bool pupil_in_image = false;  ///< every edge point solved and on the sensor
  /// Fitted to the edge images when every edge point has a path (hidden ones included): the whole
  /// pupil's apparent ellipse, also where the lid or the lens rim hides part of it.
  std::optional<optics::Ellipse> pupil_ellipse;
  std::optional<optics::Vec2> pupil_center_px;  ///< image of the 3D pupil centre through the optics
  std::vector<GlintLabel> glints;
  /// With spectacles: every LED's reflection in their lens's front face, then in its back face.
  std::vector<GlintLabel> spectacle_glints;
};

/// The surfaces from the eye camera to the eye in the HMD frame at the scene's wavelength: hot mirror
/// (reflection), lens (display side, eye side), the spectacle lens when worn (front, back), cornea
/// anterior, and — unless `glint` — the cornea's posterior surface (ending in the aqueous); with
/// `glint` the anterior cornea reflects and the chain goes back out through the spectacle lens.
optics::Chain camera_to_eye_chain(const Scene& scene, bool glint);

class RenderGeometry;
/// With `geometry`, every solved path is also checked segment by segment against the scene's other
/// surfaces: a pupil-edge point or glint whose path something blocks is unsolved / occluded.
Labels compute_labels(const Scene& scene, const LabelOptions& options = {},
                      const RenderGeometry* geometry = nullptr);

/// The documented label document (docs/labels.md): key names with units.
nlohmann::json labels_to_json(const Scene& scene, const Labels& labels);

}  // namespace hmd::sim
