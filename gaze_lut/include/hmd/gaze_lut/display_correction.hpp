// The display correction file (hmdsim.display-correction/1, docs/distortion.md): per eye, the mesh
// that pre-distorts a rendered view for the headset lens (display vertices with red, green and blue
// texture coordinates, as Monado's distortion mesh), the rendered view's field of view (as OpenXR's
// XrFovf), a Panotools / OpenHMD polynomial fit, and optionally meshes over eye rotations (pupil
// swim) that DisplayCorrectionQuery blends for a tracked gaze. Like the gaze LUT reader, this
// embeds with the standard library, Eigen and the header-only nlohmann/json.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace hmd::gaze_lut {

/// The largest mesh a file holds (vertices a side; Monado's has 65), the most gaze samples an axis,
/// and the largest forward map (nodes a side).
inline constexpr int kMaxCorrectionGrid = 257;
inline constexpr int kMaxGazeSamplesAxis = 33;
inline constexpr int kMaxForwardNodes = 129;

/// The rendered view's frustum: angles (rad) of its four edges from the view axis (the HMD frame's
/// −z, +x right, +y up), as XrFovf: left and down negative.
struct ViewFov {
  double angle_left = 0.0, angle_right = 0.0, angle_up = 0.0, angle_down = 0.0;
  /// A view direction's tangents (x/−z, y/−z) → texture coordinates: u right, v down, (0, 0) the
  /// top-left corner of the rendered view, (1, 1) the bottom-right.
  Eigen::Vector2d uv_of_tangent(const Eigen::Vector2d& tangent) const;
  Eigen::Vector2d tangent_of_uv(const Eigen::Vector2d& uv) const;
};

/// Texture coordinates at display grid vertices: vertex (i, j) (column i of `columns`, row j of
/// `rows`, row 0 at the top) is the display point (xs[i], ys[j]) in display coordinates (0, 0) = the
/// panel's top-left corner, (1, 1) its bottom-right (pixel edges). The grid may be graded (denser
/// where the lens bends the view most); outside it the panel is not drawn.
struct CorrectionMesh {
  int columns = 0, rows = 0;
  std::vector<double> xs, ys;  ///< strictly increasing, within 0 … 1
  /// Per vertex, row-major: u, v of red, green, blue (6 values; the file rounds them to 1e-7).
  std::vector<double> uv;
  /// Per vertex: 1 when its chief ray passes every aperture (cornea, lens, mirror); 0 where the
  /// lens's rim hides the display (its values are the unvignetted optics', for a smooth mesh).
  std::vector<std::uint8_t> visible;
  Eigen::Vector2d at(int column, int row, int channel) const;
};

/// The Panotools / OpenHMD radial form for one eye. With p = (P − centre) / normalization_radius
/// (P a display point in mm, x right and y up from the panel's centre) and r = |p|:
///   tangent_c = tangent_of_centre + tangent_scale · aberration[c] · (a r³ + b r² + c r + d) · p,
/// d = 1 − a − b − c (OpenHMD's universal_distortion_k = {a, b, c, d}, universal_aberration_k =
/// aberration). Fitted to the exact trace over the visible display; the residual is its RMS and max.
struct PanotoolsFit {
  double a = 0.0, b = 0.0, c = 0.0, d = 1.0;
  std::array<double, 3> aberration{1.0, 1.0, 1.0};  ///< red, green (1), blue
  Eigen::Vector2d centre_mm = Eigen::Vector2d::Zero();
  double normalization_radius_mm = 1.0;
  Eigen::Vector2d tangent_of_centre = Eigen::Vector2d::Zero();
  double tangent_scale = 1.0;
  double rms_arcmin = 0.0, max_arcmin = 0.0;  ///< against the exact trace at the mesh's visible vertices
  Eigen::Vector2d tangent(const Eigen::Vector2d& display_mm, int channel) const;
};

/// The gaze meshes' forward maps (optional): for each gaze mesh's eye pose, on one uniform grid of
/// `nodes` × `nodes` aims (the tangents x/−z, y/−z, HMD frame, of the chief ray as it leaves the
/// pupil's centre) over aim_range, where that ray lands on the display's plane (display
/// coordinates, through the optics without their rims) and its view tangent, per colour. This map
/// is smooth in the gaze where the display meshes are not: past the lens's fold a display point has
/// no chief ray, and the fold moves with the eye. So a cubic gaze query inverts the blended maps
/// where some of the gaze meshes around it do not see the point (docs/distortion.md).
struct ForwardMaps {
  int nodes = 0;                      ///< a side; 0 when the file has none
  std::array<double, 4> aim_range{};  ///< aim x from, x to, y from, y to
  /// Per gaze mesh (its order), nodes row-major (aim y, then x), 12 values a node: for red, green
  /// and blue the display x, y and the view tangent x, y.
  std::vector<std::vector<double>> values;
};

struct DisplayCorrection {
  std::string eye;                 ///< "left" or "right"
  std::uint64_t headset_hash = 0;  ///< headset_file_hash() of the headset file it was traced from
  std::array<double, 2> display_mm{};   ///< panel width, height (this eye's half)
  std::array<int, 2> display_px{};      ///< its pixels
  std::array<double, 3> wavelengths_nm{};  ///< red, green, blue
  ViewFov fov;
  CorrectionMesh mesh;  ///< the eye looking straight ahead
  PanotoolsFit panotools;
  /// Meshes over eye rotations: gaze_yaw_deg.size() × gaze_pitch_deg.size(), pitch-major (mesh
  /// index = pitch index × yaw count + yaw index); yaw and pitch are the optical axis's (Fick, as a
  /// scene's eye.yaw_deg / pitch_deg), strictly increasing. Empty without gaze samples.
  std::vector<double> gaze_yaw_deg, gaze_pitch_deg;
  std::vector<CorrectionMesh> gaze_meshes;
  ForwardMaps gaze_forward;
};

/// The JSON text; throws InputError when the correction is not consistent (as decoding checks).
std::string encode_display_correction(const DisplayCorrection& c);
/// Parses and checks a file's text; `source` names it in errors (with the JSON pointer of the field).
DisplayCorrection decode_display_correction(const std::string& text, const std::string& source);
DisplayCorrection read_display_correction(const std::string& path);

/// How the mesh is read between its vertices.
enum class MeshInterpolation {
  kLinear,  ///< as the GPU interpolates the file's triangles (each cell split top-left to bottom-right)
  kCubic,   ///< tensor-product cubic Lagrange over the 4 × 4 nearest vertices (a shader or CPU that
            ///< samples the vertex grid itself; docs/distortion.md gives both residuals)
};

/// Texture coordinates for a display point, from the mesh read as `interpolation` says.
class DisplayCorrectionQuery {
 public:
  explicit DisplayCorrectionQuery(DisplayCorrection correction,
                                  MeshInterpolation interpolation = MeshInterpolation::kLinear);
  /// `display` in display coordinates ((0, 0) top-left, (1, 1) bottom-right), clamped to the grid;
  /// returns red, green and blue (u, v). Throws InputError for a non-finite position.
  std::array<Eigen::Vector2d, 3> uv(const Eigen::Vector2d& display) const;
  /// The same for the eye turned to (yaw, pitch) (deg, optical axis): the gaze meshes blended over
  /// their grid (clamped to it), bilinearly, or with kCubic by cubic Lagrange over the 4 × 4 nearest
  /// whose meshes all see the display point; where some do not, the forward maps blended over the
  /// 4 × 4 and inverted by Newton's method for the point (without forward maps: 3 or 2 gaze meshes
  /// a side, else one side's only). Throws InputError without gaze meshes.
  std::array<Eigen::Vector2d, 3> uv(const Eigen::Vector2d& display, double yaw_deg, double pitch_deg) const;
  const DisplayCorrection& correction() const { return c_; }

 private:
  /// kCubic, a gaze mesh or more around the gaze not seeing the point: `uv` (the blend's guess)
  /// replaced, per colour, by the forward maps' inverse where Newton's method converges.
  void invert(const Eigen::Vector2d& display, double yaw_deg, double pitch_deg,
              std::array<Eigen::Vector2d, 3>& uv) const;
  DisplayCorrection c_;
  MeshInterpolation interpolation_;
  std::vector<double> aim_xs_, aim_ys_;  ///< the forward maps' node aims
};

/// The grid cell holding a display point (clamped to the grid) and the fractions across it.
struct MeshCell {
  int column = 0, row = 0;
  double fx = 0.0, fy = 0.0;
};
MeshCell locate_cell(const CorrectionMesh& mesh, const Eigen::Vector2d& display);
/// One mesh's interpolated (u, v) of one channel: the GPU's triangle rule (MeshInterpolation::kLinear).
Eigen::Vector2d interpolate_mesh(const CorrectionMesh& mesh, const Eigen::Vector2d& display, int channel);
/// The same read as MeshInterpolation::kCubic (the display point clamped to the grid; a grid of
/// fewer than 4 vertices a side is read at the order its vertices allow).
Eigen::Vector2d interpolate_mesh_cubic(const CorrectionMesh& mesh, const Eigen::Vector2d& display, int channel);

}  // namespace hmd::gaze_lut
