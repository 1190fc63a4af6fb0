// The specular-path solver: the launch direction from a start point whose path through a chain of
// refracting/reflecting surfaces passes through a target point (a pupil-edge point seen through the
// cornea, an LED seen as a glint). Levenberg–Marquardt on two direction parameters.
#pragma once

#include "hmd/optics/chain.hpp"

namespace hmd::optics {

struct PathSolverOptions {
  int max_iterations = 60;
  double tolerance_mm = 1e-9;  ///< the target must lie this close to the final ray
  /// When the initial direction does not trace through the chain, directions within this cone
  /// (radians) around it are sampled for a start that does. 0 disables the search.
  double search_half_angle_rad = 0.0;
  int search_rings = 6;  ///< rings of that search (8 directions per ring)
  /// Validates the options; empty when valid.
  std::string validate() const;
};

enum class PathStatus { kConverged, kNoStart, kNoConvergence, kTargetBehind };
const char* to_string(PathStatus status);

struct PathSolution {
  PathStatus status = PathStatus::kNoStart;
  Vec3 direction = Vec3::UnitZ();  ///< unit launch direction (chain frame), valid when converged
  double miss_distance_mm = 0.0;   ///< distance of the target from the final ray
  int iterations = 0;
  ChainTrace trace;  ///< the forward trace of `direction`
};

/// Solves for the path start → chain → target. `initial_direction` need not be unit.
PathSolution solve_specular_path(const Chain& chain, const Vec3& start, const Vec3& target,
                                 const Vec3& initial_direction, const PathSolverOptions& options = {});

/// A launch direction for a single reflection off a sphere (centre, radius mm): towards the sphere
/// point whose outward normal bisects the directions to start and target. Exact for start and target
/// at infinity; a good initial guess otherwise.
Vec3 sphere_reflection_guess(const Vec3& start, const Vec3& target, const Vec3& centre, double radius);

}  // namespace hmd::optics
