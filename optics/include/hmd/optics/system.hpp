// Coaxial sequential optical systems and their paraxial (first-order) analysis.
// The system frame: the first surface's vertex at the origin, the optical axis +z, light travelling +z.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "hmd/optics/chain.hpp"
#include "hmd/optics/medium.hpp"

namespace hmd::optics {

struct SystemSurface {
  std::string name;
  Surface surface;
  double thickness = 0.0;  ///< mm, from this vertex to the next along +z (unused after the last)
  Medium medium_after;     ///< the medium the ray enters
  bool is_stop = false;    ///< the aperture stop (its aperture's outer radius is the stop radius)
};

struct System {
  std::string name;
  Medium object_medium;
  std::vector<SystemSurface> surfaces;
  double design_wavelength_nm = 587.56;

  double vertex_z(size_t index) const;  ///< mm
  int stop_index() const;               ///< −1 when no surface is the stop
  /// The first medium whose data range excludes this wavelength, or nullptr.
  const Medium* medium_invalid_at(double wavelength_nm) const;
  /// The surfaces placed along the axis with indices resolved at `wavelength_nm`.
  Chain chain(double wavelength_nm) const;
  /// The path of a Purkinje reflection: in through surfaces 0 … k−1, reflected at surface k, and back
  /// out through k−1 … 0 into object space (k = 0: the first Purkinje image, the corneal glint).
  Chain reflection_chain(int k, double wavelength_nm) const;
  /// A launch direction to start the solver on reflection_chain(k): the mirror-law point on surface
  /// k's vertex sphere (its vertex for a plane), ignoring the refraction on the way.
  Vec3 reflection_guess(int k, const Vec3& from, const Vec3& to) const;
  /// How many leading surfaces have their vertex strictly before `z_mm` (those a ray from object
  /// space crosses to reach a point at that depth near the axis).
  int surfaces_before(double z_mm) const;
};

/// First-order properties. Positions along +z, mm. Power is −C of the reduced (y, n·u) ray-transfer
/// matrix [A B; C D] from the first vertex to the last powered surface.
struct Paraxial {
  double power_D = 0.0;             ///< dioptres (1000 · Φ with Φ in 1/mm)
  double efl_mm = 0.0;              ///< equivalent focal length 1/Φ (in air units)
  double ffl_mm = 0.0;              ///< front focal point, from the first vertex (negative: in front)
  double bfl_mm = 0.0;              ///< rear focal point, from the last powered surface's vertex
  double front_principal_mm = 0.0;  ///< from the first vertex
  double rear_principal_mm = 0.0;   ///< from the last powered surface's vertex
  double n_object = 1.0, n_image = 1.0;
  int last_powered_surface = -1;
  /// Entrance pupil (the stop imaged into object space): position from the first vertex and its
  /// magnification (entrance pupil diameter / stop diameter). Empty without a stop, and when the
  /// stop is imaged to infinity (telecentric in object space: entrance_pupil_at_infinity).
  std::optional<double> entrance_pupil_mm;
  std::optional<double> pupil_magnification;
  bool entrance_pupil_at_infinity = false;
};

/// nullopt for an afocal or powerless system (Φ = 0, or so weak that 1/Φ overflows), where focal
/// quantities are undefined.
std::optional<Paraxial> paraxial(const System& system, double wavelength_nm);

}  // namespace hmd::optics
