// The headset scene ("format": "hmdsim.scene/1", docs/scene-format.md): the eye and the headset
// components with named poses in the HMD frame (origin: horizontal centre of the headset's front-most
// point; +z from the display towards the eye; +y up; +x the wearer's right). Lengths mm, angles rad.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "hmd/optics/camera.hpp"
#include "hmd/optics/coating.hpp"
#include "hmd/optics/system.hpp"
#include "hmd/sim/iris_texture.hpp"
#include "hmd/sim/mesh.hpp"
#include "hmd/sim/optics_dust.hpp"
#include "hmd/sim/optics_haze.hpp"
#include "hmd/sim/sclera_texture.hpp"
#include "hmd/sim/skin_texture.hpp"
#include "hmd/sim/spectacles.hpp"

namespace hmd::sim {

using optics::Pose;
using optics::Vec3;

struct Eye {
  std::string system_file;  ///< the schematic eye (hmdsim.system/1), apex first, +z into the eye
  optics::System optics;    ///< that system with the scene's overrides applied
  std::string side = "right";
  Vec3 center_in_hmd = Vec3::Zero();  ///< rotation centre, mm
  double apex_distance = 13.5;        ///< rotation centre to corneal apex along the optical axis, mm
  double yaw = 0.0, pitch = 0.0, torsion = 0.0;         ///< optical-axis rotation (Fick): + = right, up
  /// The eye's turning during the exposure (rad/s of yaw and pitch; motion blur, render_job.hpp):
  /// yaw and pitch are the pose at mid-exposure.
  double yaw_velocity = 0.0, pitch_velocity = 0.0;
  double kappa_horizontal = 0.0, kappa_vertical = 0.0;  ///< visual axis from the optical axis: + = nasal, up
  double pupil_radius = 2.0;                            ///< mm
  double eyeball_radius = 12.0;                         ///< mm
  double iris_radius = 6.0;                             ///< outer edge of the iris, mm
  double iris_texture_contrast = 0.3;                   ///< IrisTexture's contrast (0: no fibres)
  double iris_crypts = 0.0, iris_furrows = 0.0, iris_spots = 0.0;  ///< IrisTexture's families, 0–1
  std::uint64_t iris_pattern_seed = 1;
  IrisTexture iris_texture() const {
    return {iris_texture_contrast, iris_crypts, iris_furrows, iris_spots, iris_pattern_seed};
  }
  double iris_albedo = 0.35;   ///< Lambertian NIR reflectance of the iris
  double sclera_albedo = 0.6;  ///< Lambertian NIR reflectance of the sclera under its tear film (between vessels)
  double sclera_vessels = 0.0;  ///< ScleraTexture's weight, 0–1; the vessels drawn from iris_pattern_seed
  ScleraTexture sclera_texture() const { return {sclera_vessels, iris_pattern_seed}; }
  /// Eyelids and skin (a glTF file, morphed): in the eye's rest frame (the eye frame at zero gaze),
  /// mm. Empty without eyelids.
  std::string eyelids_file;
  std::vector<TriangleMesh> eyelids;
  double eyelid_openness = 1.0;  ///< 0 closed … 1 open
  SkinTexture skin_texture;      ///< procedural detail of the eyelids' skin (off by default)
  /// > 0: the skin also takes one diffuse bounce of light (gathered with this many rays a vertex).
  int skin_bounce_rays = 0;
  /// > 0: tear menisci of this height (mm) along both lid margins (scene key `eye.tear_meniscus_mm`).
  double tear_meniscus_mm = 0.0;
  /// The caruncle and plica in the medial canthus (scene key `eye.caruncle`).
  std::optional<CaruncleOptions> caruncle;
  /// Procedural lashes in place of the eyelids file's "lashes" mesh (scene key `eye.lashes`).
  std::optional<LashOptions> lashes;
  /// Prescription spectacles in front of the eye, fixed to the head (scene key `eye.spectacles`).
  std::optional<Spectacles> spectacles;
  /// The bright-pupil term: the fraction of the light entering the pupil that the retina returns,
  /// into a Gaussian lobe of this width round the direction it came from (IrisLighting).
  double retina_retroreflectance = 0.0;
  double retro_lobe = 0.035;    ///< rad (2°)
  Pose hmd_from_orbit() const;  ///< the eye's rest frame (fixed to the head)

  /// The eye frame: origin at the rotation centre, +z the optical axis out of the eye, +y up at rest.
  Pose hmd_from_eye() const;
  /// The eye frame of an eye centred at `center_in_hmd` (mm) turned by Fick angles (rad, as the fields).
  static Pose hmd_from_eye_at(const Vec3& center_in_hmd, double yaw, double pitch, double torsion);
  /// The schematic-eye system frame (apex at the origin, +z into the eye) in the eye frame.
  Pose eye_from_system() const;
  /// The same for an eye whose corneal apex lies `apex_distance` (mm) from its rotation centre.
  static Pose eye_from_system_at(double apex_distance);
  Vec3 optical_axis_in_hmd() const;  ///< unit, pointing out of the eye
  Vec3 visual_axis_in_hmd() const;   ///< unit, pointing out of the eye
  /// The visual axis in the eye frame of a `side` eye with these kappa angles (rad, as the fields).
  static Vec3 visual_axis_in_eye(const std::string& side, double kappa_horizontal, double kappa_vertical);
  double pupil_plane_z() const;      ///< of the system's stop surface, mm in the system frame
  /// Radial distance (mm, system frame) at which the anterior cornea meets the eyeball sphere.
  /// Empty when they do not meet inside the cornea's sag domain.
  std::optional<double> sclera_junction_radius() const;
  /// The clear cornea's radius (mm): out to the limbus (iris_radius) or the junction, if nearer.
  double clear_cornea_radius() const;
  /// The iris root (mm): where the posterior cornea reaches the iris plane (the chamber angle), or
  /// the posterior cornea's rim if it does not.
  double iris_root_radius() const;
};

struct Lens {
  std::string system_file;
  optics::System optics;                  ///< eye side first, +z towards the display
  Pose hmd_from_lens = Pose::Identity();  ///< lens system frame (eye-side vertex) in the HMD frame
};

/// A small LED: a flat disc emitting along its axis with I(θ) = I0 cos^m θ, m set so that the
/// intensity halves at `half_angle` (a datasheet's half viewing angle); nothing at θ ≥ 90°.
struct LedProfile {
  double radiant_intensity_w_sr = 0.005;     ///< I0, on axis
  double half_angle = 1.2217304763960306;    ///< rad (paper: 140° emission, so 70°)
  double radius = 0.5;                       ///< emitting disc, mm
  double exponent() const;                   ///< m
  double intensity(double cos_theta) const;  ///< W/sr
};

struct LedRing {
  int count = 25;
  double radius = 18.5;                   ///< mm (paper: 37 mm inner diameter)
  Pose hmd_from_ring = Pose::Identity();  ///< ring in its local xy plane, LEDs emitting along +z
  double first_led_angle = 0.0;           ///< angle of LED 0 from the ring's +x axis, rad
  double wavelength_nm = 830.0;
  LedProfile profile;
  bool on = true;
  Vec3 led_position_in_hmd(int index) const;
  Vec3 axis_in_hmd() const { return hmd_from_ring.linear().col(2); }
};

/// The lens holder: a tube round the lens rim with a flat face towards the eye (carrying the LED ring)
/// and one towards the display and camera, which carries the white IR-reflective ring. Lengths are
/// in the lens system frame (eye-side vertex at 0, +z towards the display), mm.
struct LensHolder {
  double inner_radius = 18.0, outer_radius = 26.0;
  double eye_face_z = 3.5;       ///< eye-side face, carrying the LED ring (just behind the LEDs)
  double display_face_z = 12.0;  ///< display-side face
  double albedo = 0.05;          ///< black plastic in the NIR
  double ring_inner_radius = 19.5, ring_outer_radius = 23.5;
  double ring_albedo = 0.85;
};

/// The LEDs beside the eye camera that light the reflective ring (lens-holder calibration).
struct RingLights {
  bool on = false;
  std::vector<Vec3> positions_in_hmd;
  Vec3 aim_in_hmd = Vec3::Zero();  ///< every LED's axis points at this point
  LedProfile profile;
};

struct HotMirror {
  Pose hmd_from_mirror = Pose::Identity();  ///< coated face at local z = 0, normal +z towards the eye
  double width = 80.0, height = 80.0, thickness = 2.0;  ///< mm
  optics::HotMirrorCoating coating;
  optics::Medium glass;  ///< the substrate (default BK7)
  bool present = true;   ///< false: the mirror is taken out (the camera sees the display directly)
};

/// The eye camera's sensor: turns the radiance reaching each pixel into digital numbers.
struct Sensor {
  double pixel_pitch_um = 3.0;
  double f_number = 2.8;
  double exposure_ms = 0.35;
  double quantum_efficiency = 0.35;  ///< at the scene's wavelength
  double full_well_e = 10000.0;      ///< electrons at which the output saturates (gain 1)
  double read_noise_e = 3.0;         ///< rms, electrons
  double gain = 1.0;                 ///< analogue gain: full scale at full_well_e / gain
  int bits = 8;                      ///< 8, 10, 12 or 16
  bool shot_noise = true;
  bool vignetting = true;          ///< the natural cos⁴ fall-off of the camera lens
  double focus_distance_mm = 0.0;  ///< > 0: a thin lens of aperture f/N focused there (defocus)
  double focal_length_mm(const optics::Camera& camera) const { return camera.fx * pixel_pitch_um * 1e-3; }
};

struct EyeCamera {
  optics::Camera intrinsics;
  Pose hmd_from_camera = Pose::Identity();  ///< camera frame: +x right, +y down, +z viewing direction
  Sensor sensor;
};

/// The display (one eye's half): a plane facing the eye, black in the NIR.
struct Display {
  Pose hmd_from_display = Pose::Identity();  ///< centre; local +z towards the eye
  double width = 60.3, height = 75.4;        ///< mm (half of a 5.6" 16:10 panel)
  int width_px = 640, height_px = 800;
  double albedo = 0.04;  ///< NIR reflectance of the panel
  bool on = false;
  std::string pattern = "white";  ///< "white" or "checkerboard"
  int checker_columns = 8, checker_rows = 10;
  double radiance_w_m2_sr = 100.0;                ///< of a white pixel
  double band_lo_nm = 400.0, band_hi_nm = 700.0;  ///< it emits inside this band only
  /// Emitted radiance, W/(m²·sr), at a point of the panel (display frame, mm) and a wavelength.
  double emitted(const Vec3& point_in_display, double wavelength_nm) const;
};

/// An extra glTF mesh placed in the HMD frame (positions already transformed, mm).
struct ExtraMesh {
  std::string file;
  TriangleMesh mesh;
  std::string mask_class = "background";  ///< what the segmentation mask calls it
};

struct Scene {
  std::string file;
  std::string name;
  double wavelength_nm = 830.0;  ///< of the eye-camera path (the LED ring's)
  Eye eye;
  Lens lens;
  LedRing leds;
  HotMirror mirror;
  EyeCamera camera;
  LensHolder holder;
  RingLights ring_lights;
  Display display;
  OpticsDust dust;  ///< particles on the lens and the hot mirror (scene key `headset.dust`)
  OpticsHaze haze;  ///< scatter of the lens and the hot mirror (scene key `headset.haze`)
  std::vector<ExtraMesh> meshes;
  /// The spectacles' lens placed in front of the eye at the scene's wavelength; empty without spectacles.
  std::optional<SpectacleLens> spectacle_lens() const;
};

/// A camera pose looking from `position` at `target` with `up` (HMD frame) pointing up in the image.
Pose look_at(const Vec3& position, const Vec3& target, const Vec3& up);

}  // namespace hmd::sim
