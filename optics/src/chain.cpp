#include "hmd/optics/chain.hpp"

#include <cmath>

#include "hmd/optics/interaction.hpp"

namespace hmd::optics {
namespace {

/// Each surface is searched from this far behind the ray's origin (the previous hit), so that two
/// surfaces meeting at one point (a stop plane on a lens vertex, zero thickness) are both found.
/// Sequential order, not an offset, keeps a ray from finding the surface it just left.
constexpr double kJunctionToleranceMm = 1e-9;

TraceStatus status_of(HitStatus s) {
  switch (s) {
    case HitStatus::kHit:
      return TraceStatus::kOk;
    case HitStatus::kMiss:
      return TraceStatus::kMiss;
    case HitStatus::kOutsideAperture:
      return TraceStatus::kOutsideAperture;
    case HitStatus::kNoConvergence:
      return TraceStatus::kNoConvergence;
  }
  return TraceStatus::kMiss;
}

}  // namespace

const char* to_string(TraceStatus status) {
  switch (status) {
    case TraceStatus::kOk:
      return "ok";
    case TraceStatus::kMiss:
      return "missed the surface";
    case TraceStatus::kOutsideAperture:
      return "outside the aperture";
    case TraceStatus::kTotalInternalReflection:
      return "total internal reflection";
    case TraceStatus::kNoConvergence:
      return "intersection did not converge";
  }
  return "?";
}

ChainTrace trace_chain(const Chain& chain, const Ray& ray_in_frame, std::vector<TraceEvent>* events) {
  ChainTrace out;
  out.ray = ray_in_frame;
  for (size_t i = 0; i < chain.size(); ++i) {
    const ChainSurface& s = chain[i];
    const Pose surface_from_frame = s.frame_from_surface.inverse();
    const Ray local = transform(surface_from_frame, out.ray);
    const HitResult hit = intersect(s.surface, local, -kJunctionToleranceMm, s.band ? &*s.band : nullptr);
    TraceEvent event;
    if (hit.status == HitStatus::kHit || hit.status == HitStatus::kOutsideAperture) {
      event.point = s.frame_from_surface * hit.hit.point;
      event.normal = s.frame_from_surface.linear() * hit.hit.normal;
      event.cos_incidence = std::abs(out.ray.direction.dot(event.normal));
    }
    event.direction_after = out.ray.direction;
    event.n_after = s.n_before;
    if (hit.status != HitStatus::kHit) {
      if (events) events->push_back(event);
      out.status = status_of(hit.status);
      out.failed_surface = static_cast<int>(i);
      return out;
    }
    if (s.interaction == Interaction::kReflect) {
      event.direction_after = reflect(out.ray.direction, event.normal).normalized();
    } else {
      const auto refracted = refract(out.ray.direction, event.normal, s.n_before, s.n_after);
      if (!refracted) {
        if (events) events->push_back(event);
        out.status = TraceStatus::kTotalInternalReflection;
        out.failed_surface = static_cast<int>(i);
        return out;
      }
      event.direction_after = *refracted;
      event.n_after = s.n_after;
    }
    if (events) events->push_back(event);
    out.ray.direction = event.direction_after;
    out.ray.origin = event.point;
    out.surfaces_passed = static_cast<int>(i) + 1;
  }
  return out;
}

}  // namespace hmd::optics
