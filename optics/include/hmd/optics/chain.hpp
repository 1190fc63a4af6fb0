// A chain of placed surfaces traced in order: the common core of sequential systems, of the
// specular-path solver and (later) of the renderer's labels. Lengths in mm.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "hmd/optics/surface.hpp"

namespace hmd::optics {

enum class Interaction { kRefract, kReflect };

struct ChainSurface {
  std::string name;
  Surface surface;
  Pose frame_from_surface = Pose::Identity();  ///< places the surface in the chain's frame
  Interaction interaction = Interaction::kRefract;
  double n_before = 1.0;                    ///< index on the incoming side
  double n_after = 1.0;                     ///< index on the outgoing side (= n_before for a reflection)
  std::string medium_before, medium_after;  ///< names, for reports
  /// An even asphere's search band, precomputed (System::chain sets it); must match `surface`.
  std::optional<SagBand> band;
};
using Chain = std::vector<ChainSurface>;

enum class TraceStatus { kOk, kMiss, kOutsideAperture, kTotalInternalReflection, kNoConvergence };
const char* to_string(TraceStatus status);

/// What happened at one surface, in the chain's frame.
struct TraceEvent {
  Vec3 point = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();           ///< unit surface normal (n_z > 0 in the surface frame)
  Vec3 direction_after = Vec3::UnitZ();  ///< unit
  double n_after = 1.0;
  double cos_incidence = 1.0;  ///< |d·n| of the incoming ray
};

struct ChainTrace {
  TraceStatus status = TraceStatus::kOk;
  int failed_surface = -1;  ///< index of the surface where the trace stopped, −1 if it completed
  Ray ray;                  ///< the ray leaving the last surface reached (chain frame)
  int surfaces_passed = 0;
};

/// Traces `ray_in_frame` (unit direction) through every surface in order. When `events` is given, it
/// receives one entry per surface reached (including the failing one, whose direction is unchanged).
ChainTrace trace_chain(const Chain& chain, const Ray& ray_in_frame,
                       std::vector<TraceEvent>* events = nullptr);

}  // namespace hmd::optics
