// Prescription spectacles worn inside the headset (scene key `eye.spectacles`, docs/scene-format.md):
// one round meniscus lens in front of the eye with a spherical front (its base curve) and a
// spherocylindrical back (optics::AnamorphicQuadric) ground to the prescription's back-vertex powers,
// an anti-reflection coating on both faces and a frame round its rim. The lens is fixed to the head:
// its axis passes through the eye's rotation centre, tilted down by the pantoscopic angle. Lengths
// mm, angles rad, powers dioptres.
#pragma once

#include <limits>
#include <optional>
#include <string>

#include "hmd/optics/chain.hpp"
#include "hmd/optics/coating.hpp"
#include "hmd/optics/medium.hpp"

namespace hmd::sim {

using optics::Pose;
using optics::Vec3;

/// The prescription's reference wavelength: back-vertex powers and n_d are given at the helium d line.
inline constexpr double kSpectacleReferenceNm = 587.56;

struct Spectacles {
  double sphere_d = 0.0;    ///< back-vertex power in the axis meridian, D (−20…+20)
  double cylinder_d = 0.0;  ///< added in the meridian 90° from the axis, D (−8…+8)
  /// The cylinder's axis, TABO: from the horizontal, counter-clockwise as the examiner facing the
  /// wearer sees it (0…π).
  double axis = 0.0;
  double index_d = 1.498;  ///< lens material's n at 587.56 nm (CR-39)
  double abbe = 58.0;      ///< its Abbe number V_d
  /// Front surface power at n_d (D); NaN: Vogel's rule (spherical equivalent + 6 D, or half of it + 6 D
  /// for minus lenses, at least 0.5 D).
  double base_curve_d = std::numeric_limits<double>::quiet_NaN();
  /// NaN: 2.0 mm for a lens with no plus meridian, else the thickness that leaves a 1.0 mm edge.
  double center_thickness_mm = std::numeric_limits<double>::quiet_NaN();
  double diameter_mm = 50.0;
  double vertex_distance_mm = 12.0;  ///< corneal apex to back vertex (along the tilted axis, see above)
  double pantoscopic_tilt = 0.13962634015954636;  ///< rad (8°): the lens's lower edge towards the cheek
  double decentre_x_mm = 0.0,
         decentre_y_mm = 0.0;  ///< optical centre moved along HMD x and (in the lens plane) y
  std::string coating_name = "broadband_visible";  ///< "none", "mgf2", "broadband_visible" or "custom"
  optics::ThinFilmStack coating = optics::ThinFilmStack::broadband_visible();
  double frame_width_mm = 3.0;  ///< the eyewire's face round the rim
  double frame_albedo = 0.08;   ///< its NIR reflectance (black acetate)

  /// Empty when valid, else "<field> …" naming the scene key that broke its rule.
  std::string validate() const;
  /// The lens material: two-term Cauchy n(λ) = A + B/λ² through n_d with n_F − n_C = (n_d − 1)/V_d
  /// (an approximation: docs/optics.md gives its error against a measured Sellmeier curve).
  optics::Medium material() const;
};

/// The coatings a scene or dataset SPEC may name, as messages list them.
inline constexpr const char* kCoatingNames = R"("none", "mgf2", "broadband_visible")";
/// The stack a coating name stands for; empty when it is none of kCoatingNames.
std::optional<optics::ThinFilmStack> named_coating(const std::string& name);

/// A Spectacles design placed in the HMD frame. Both surfaces' local frames share the lens axis, +z
/// pointing away from the eye (towards the display); local x is the cylinder's axis.
struct SpectacleLens {
  optics::Surface back;   ///< eye side, the AnamorphicQuadric, vertex at local 0
  optics::Surface front;  ///< display side, a sphere
  Pose hmd_from_back = Pose::Identity();
  Pose hmd_from_front = Pose::Identity();  ///< hmd_from_back moved center_thickness along +z
  double center_thickness_mm = 0.0;
  double base_curve_d = 0.0;
  double n = 1.0;  ///< the material's index at the design's wavelength
  /// The rim's extent along the axis (local z of the back surface's frame, mm).
  double rim_z_min = 0.0, rim_z_max = 0.0;
};

/// The lens of `spectacles` in front of an eye whose rotation centre is `eye_center_in_hmd` with its
/// corneal apex `apex_distance` mm in front, at `wavelength_nm`. The surfaces are ground at
/// kSpectacleReferenceNm whatever the wavelength (the lens is one object).
SpectacleLens design_spectacle_lens(const Spectacles& spectacles, const Vec3& eye_center_in_hmd,
                                    double apex_distance, double wavelength_nm);

/// The lens's two surfaces as chain surfaces (HMD frame), in the order light meets them going
/// towards the eye (front, back) or away from it (back, front). Named "spectacle_front/back".
optics::Chain spectacle_chain(const SpectacleLens& lens, bool towards_eye);

}  // namespace hmd::sim
