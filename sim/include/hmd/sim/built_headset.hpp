// A "built" headset: the nominal (CAD) headset scene with manufacturing and fitting deviations drawn
// from 1σ tolerances and a seed (docs/pipeline.md). It is the truth a calibration has to recover.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hmd/core/json_reader.hpp"
#include "hmd/sim/scene.hpp"

namespace hmd::sim {

/// 1σ of each deviation. Each is drawn from a normal distribution truncated at ±truncation_sigma·σ;
/// a σ of 0 leaves that value nominal. Defaults and their sources: docs/pipeline.md.
struct HeadsetTolerances {
  double lens_decenter_mm = 0.05;    ///< the lens's eye-side vertex, in x and in y
  double lens_axial_mm = 0.05;       ///< the vertex along z
  double lens_tilt_deg = 0.15;       ///< the lens's yaw and pitch
  double lens_ior = 0.001;           ///< the glass batch's index offset (every wavelength)
  double mirror_position_mm = 0.1;   ///< the hot mirror's centre, each axis
  double mirror_tilt_deg = 0.15;     ///< its tilt about y
  double camera_position_mm = 0.3;   ///< the eye camera's centre, each axis
  double camera_pointing_deg = 1.0;  ///< its aim, about two axes across the view
  double camera_fov_deg = 0.3;       ///< its diagonal field of view (focal length, sensor placement)
  double eye_lateral_mm = 1.0;       ///< the user's eye centre in x
  double eye_vertical_mm = 1.0;      ///< in y
  double eye_relief_mm = 1.2;        ///< in z (eye-to-lens distance)
  double truncation_sigma = 2.5;

  /// Empty when every σ is finite and ≥ 0 and truncation_sigma is in [0.5, 6]; else the rule broken.
  std::string validate() const;
};

/// Reads tolerances from the object at `pointer` (every key optional: the defaults above; unknown
/// keys and bad values throw InputError naming the field).
HeadsetTolerances read_headset_tolerances(const core::JsonDocument& doc, const std::string& pointer);
nlohmann::json to_json(const HeadsetTolerances& t);
/// A tolerance file: {"format": "hmdsim.tolerances/1", "tolerances": {…}} (docs/pipeline.md).
inline constexpr const char* kTolerancesFormat = "hmdsim.tolerances/1";
HeadsetTolerances load_headset_tolerances(const std::string& path);

struct BuiltHeadset {
  nlohmann::json scene;       ///< the built scene document; its file names are the nominal's
  nlohmann::json deviations;  ///< every drawn deviation by name, with its unit in the name
  /// The same as `--set` overrides of the nominal scene: load_scene_file(nominal, overrides) is
  /// the built headset.
  std::vector<std::string> overrides;
};

/// Builds headsets from one nominal scene file (loaded and checked once).
class HeadsetBuilder {
 public:
  /// Throws InputError for a bad nominal scene or tolerances.
  HeadsetBuilder(const std::string& nominal_scene, const HeadsetTolerances& tolerances);
  /// The deviations of headset `seed` applied to the nominal: the same seed and eye side, the same
  /// headset; the two eyes of one seed are built independently.
  BuiltHeadset build(std::uint64_t seed) const;

 private:
  HeadsetTolerances tolerances_;
  nlohmann::json document_;
  std::string side_;
  Pose hmd_from_camera_ = Pose::Identity();
  double mirror_tilt_deg_ = 0.0;
};

/// One calibrated quantity of a headset in three versions: as designed, as built (the truth) and
/// as a calibration recovered it.
struct ComparedValue {
  std::string name, unit;
  double nominal = 0.0, truth = 0.0, recovered = 0.0;
  double error() const { return recovered - truth; }        ///< after calibration
  double nominal_error() const { return nominal - truth; }  ///< had the design been used
};

/// The quantities the calibration steps recover, in HMD millimetres and degrees: camera focal
/// lengths and principal point (px), camera centre, its viewing direction's yaw and pitch, mirror
/// centre and tilt, lens vertex, yaw and pitch, the lens glass's index at each of `ior_wavelengths_nm`
/// and the eye's rotation centre.
std::vector<ComparedValue> compare_headsets(const Scene& nominal, const Scene& truth, const Scene& recovered,
                                            const std::vector<double>& ior_wavelengths_nm);

}  // namespace hmd::sim
