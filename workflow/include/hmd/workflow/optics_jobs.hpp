// The optics queries of `hmdsim optics` (docs/optics.md): a material's index, a system's paraxial
// data, one ray traced through a system, and the specular path between two points. Each returns
// its JSON document and the lines a person reads.
#pragma once

#include <optional>
#include <string>

#include <Eigen/Core>

#include "hmd/workflow/report.hpp"

namespace hmd::workflow {

/// `wavelength_nm` (nm) must lie in the material's data range.
StepReport material_index(const std::string& material, double wavelength_nm);

/// The system file's first-order data at `wavelength_nm` (default: its design wavelength).
StepReport paraxial_data(const std::string& system_file, std::optional<double> wavelength_nm);

/// The ray from `origin_mm` along `direction` (any non-zero length) through every surface.
StepReport trace_ray(const std::string& system_file, std::optional<double> wavelength_nm, const Eigen::Vector3d& origin_mm,
                     const Eigen::Vector3d& direction);

struct PathQuery {
  std::string system_file;
  std::optional<double> wavelength_nm;
  Eigen::Vector3d from_mm = Eigen::Vector3d::Zero(), to_mm = Eigen::Vector3d::Zero();
  int reflect_at = -1;  ///< ≥ 0: reflect at this surface and come back out (a glint)
  int surfaces = -1;    ///< ≥ 0: refract through this many leading surfaces (default: those before to_mm's z)
  std::optional<Eigen::Vector3d> guess;  ///< the launch direction to start from (default: a geometric guess)
};
/// The specular path (optics::solve_specular_path) between the two points.
StepReport solve_path(const PathQuery& query);

}  // namespace hmd::workflow
