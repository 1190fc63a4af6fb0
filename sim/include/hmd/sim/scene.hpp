// The headset scene ("format": "hmdsim.scene/1", docs/scene-format.md): the eye and the headset
// components with named poses in the HMD frame (origin: horizontal centre of the headset's front-most
// point; +z from the display towards the eye; +y up; +x the wearer's right). Lengths mm, angles rad.
#pragma once

#include <string>
#include <vector>

#include "hmd/optics/camera.hpp"
#include "hmd/optics/coating.hpp"
#include "hmd/optics/system.hpp"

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
  double kappa_horizontal = 0.0, kappa_vertical = 0.0;  ///< visual axis from the optical axis: + = nasal, up
  double pupil_radius = 2.0;                            ///< mm
  double eyeball_radius = 12.0;                         ///< mm
  double iris_radius = 6.0;                             ///< limbus, mm

  /// The eye frame: origin at the rotation centre, +z the optical axis out of the eye, +y up at rest.
  Pose hmd_from_eye() const;
  /// The schematic-eye system frame (apex at the origin, +z into the eye) in the eye frame.
  Pose eye_from_system() const;
  Vec3 optical_axis_in_hmd() const;  ///< unit, pointing out of the eye
  Vec3 visual_axis_in_hmd() const;   ///< unit, pointing out of the eye
  double pupil_plane_z() const;      ///< of the system's stop surface, mm in the system frame
};

struct Lens {
  std::string system_file;
  optics::System optics;                  ///< eye side first, +z towards the display
  Pose hmd_from_lens = Pose::Identity();  ///< lens system frame (eye-side vertex) in the HMD frame
};

struct LedRing {
  int count = 25;
  double radius = 18.5;                   ///< mm (paper: 37 mm inner diameter)
  Pose hmd_from_ring = Pose::Identity();  ///< ring in its local xy plane, LEDs emitting along +z
  double first_led_angle = 0.0;           ///< angle of LED 0 from the ring's +x axis, rad
  double wavelength_nm = 830.0;
  double half_angle = 1.2217304763960306;  ///< emission half-angle, rad (paper: 140° full)
  double radiant_intensity_w_sr = 0.005;   ///< on axis
  Vec3 led_position_in_hmd(int index) const;
};

struct HotMirror {
  Pose hmd_from_mirror = Pose::Identity();  ///< coated face at local z = 0, normal +z towards the eye
  double width = 80.0, height = 80.0, thickness = 2.0;  ///< mm
  optics::HotMirrorCoating coating;
};

struct EyeCamera {
  optics::Camera intrinsics;
  Pose hmd_from_camera = Pose::Identity();  ///< camera frame: +x right, +y down, +z viewing direction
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
};

/// A camera pose looking from `position` at `target` with `up` (HMD frame) pointing up in the image.
Pose look_at(const Vec3& position, const Vec3& target, const Vec3& up);

}  // namespace hmd::sim
