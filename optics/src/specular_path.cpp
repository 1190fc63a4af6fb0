#include "hmd/optics/specular_path.hpp"

#include <cmath>
#include <numbers>

namespace hmd::optics {
namespace {

/// The residual of launch direction `d`: the final ray's offset from the target, measured in the plane
/// through the target with normal `w` (a fixed direction), in the basis (e1, e2) of that plane.
struct Residual {
  const Chain& chain;
  Vec3 start, target, w, e1, e2;

  bool operator()(const Vec3& d, Vec2& r, ChainTrace* trace_out = nullptr) const {
    const ChainTrace trace = trace_chain(chain, Ray{start, d});
    if (trace_out) *trace_out = trace;
    if (trace.status != TraceStatus::kOk) return false;
    const double along = trace.ray.direction.dot(w);
    if (!(along > 1e-12)) return false;
    const double s = (target - trace.ray.origin).dot(w) / along;
    if (!(s > 0.0)) return false;
    const Vec3 offset = trace.ray.at(s) - target;
    r = Vec2(offset.dot(e1), offset.dot(e2));
    return r.allFinite();
  }
};

double distance_to_ray(const Ray& ray, const Vec3& p) {
  const Vec3 v = p - ray.origin;
  return (v - v.dot(ray.direction) * ray.direction).norm();
}

Vec3 perturbed(const Vec3& d0, const Vec3& a, const Vec3& b, double u, double v) {
  return (d0 + u * a + v * b).normalized();
}

}  // namespace

std::string PathSolverOptions::validate() const {
  if (max_iterations < 1) return "max_iterations must be >= 1";
  if (!(tolerance_mm > 0.0)) return "tolerance_mm must be > 0";
  if (!(search_half_angle_rad >= 0.0 && search_half_angle_rad < std::numbers::pi / 2))
    return "search_half_angle_rad must lie in [0, pi/2)";
  if (search_rings < 1) return "search_rings must be >= 1";
  return {};
}

const char* to_string(PathStatus status) {
  switch (status) {
    case PathStatus::kConverged:
      return "converged";
    case PathStatus::kNoStart:
      return "no launch direction near the guess traces through the chain";
    case PathStatus::kNoConvergence:
      return "did not converge";
    case PathStatus::kTargetBehind:
      return "the target lies behind the final ray";
  }
  return "?";
}

PathSolution solve_specular_path(const Chain& chain, const Vec3& start, const Vec3& target,
                                 const Vec3& initial_direction, const PathSolverOptions& options) {
  PathSolution out;
  Vec3 d = initial_direction.normalized();

  // A valid start: the guess itself, else the first direction on rings of growing angle that traces.
  ChainTrace first = trace_chain(chain, Ray{start, d});
  if (first.status != TraceStatus::kOk && options.search_half_angle_rad > 0.0) {
    Vec3 a, b;
    orthonormal_basis(d, a, b);
    for (int ring = 1; ring <= options.search_rings && first.status != TraceStatus::kOk; ++ring) {
      const double tan_angle = std::tan(options.search_half_angle_rad * ring / options.search_rings);
      for (int k = 0; k < 8; ++k) {
        const double phi = 2.0 * std::numbers::pi * k / 8.0;
        const Vec3 candidate = perturbed(d, a, b, tan_angle * std::cos(phi), tan_angle * std::sin(phi));
        first = trace_chain(chain, Ray{start, candidate});
        if (first.status == TraceStatus::kOk) {
          d = candidate;
          break;
        }
      }
    }
  }
  out.trace = first;
  if (first.status != TraceStatus::kOk) return out;

  Residual residual{chain, start, target, Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
  residual.w = (target - first.ray.origin).normalized();
  if (first.ray.direction.dot(residual.w) <= 0.0) residual.w = first.ray.direction;
  orthonormal_basis(residual.w, residual.e1, residual.e2);

  Vec2 r;
  if (!residual(d, r)) {
    out.status = PathStatus::kTargetBehind;
    return out;
  }
  double lambda = 1e-3;
  constexpr double kStep = 1e-7;  // finite-difference step in the direction parameters (≈ radians)
  // The Jacobian is kept (with the basis it was taken in) while each step cuts the residual at least
  // tenfold: near the solution a step costs one trace instead of five. A kept Jacobian's step that
  // does not cut the residual tenfold is followed by a fresh Jacobian.
  Eigen::Matrix2d j;
  Vec3 a, b;
  bool keep = false;
  for (int iter = 0; iter < options.max_iterations; ++iter) {
    out.iterations = iter + 1;
    if (r.norm() <= 0.1 * options.tolerance_mm) break;
    const bool fresh = !keep;
    if (fresh) {
      orthonormal_basis(d, a, b);
      // Central differences; the residual is smooth where the whole chain is crossed.
      bool ok = true;
      for (int c = 0; c < 2 && ok; ++c) {
        Vec2 rp, rm;
        const double du = c == 0 ? kStep : 0.0, dv = c == 0 ? 0.0 : kStep;
        ok = residual(perturbed(d, a, b, du, dv), rp) && residual(perturbed(d, a, b, -du, -dv), rm);
        if (ok) j.col(c) = (rp - rm) / (2.0 * kStep);
      }
      if (!ok) break;
    }
    const Eigen::Matrix2d jtj = j.transpose() * j;
    const Vec2 g = j.transpose() * r;
    const double before = r.norm();
    bool accepted = false;
    for (int tries = 0; tries < (fresh ? 20 : 1) && !accepted; ++tries) {
      Eigen::Matrix2d h = jtj;
      h.diagonal() *= 1.0 + lambda;
      const Vec2 step = -h.ldlt().solve(g);
      const Vec3 candidate = perturbed(d, a, b, step.x(), step.y());
      Vec2 rc;
      if (step.allFinite() && residual(candidate, rc) && rc.norm() < r.norm()) {
        d = candidate;
        r = rc;
        lambda = std::max(lambda / 4.0, 1e-12);
        accepted = true;
      } else if (fresh) {
        lambda *= 8.0;
      }
    }
    if (!accepted && fresh) break;
    keep = accepted && r.norm() <= 0.1 * before;
  }

  out.direction = d;
  residual(d, r, &out.trace);
  out.miss_distance_mm = distance_to_ray(out.trace.ray, target);
  const bool reached = out.trace.status == TraceStatus::kOk && out.miss_distance_mm <= options.tolerance_mm;
  const bool ahead = (target - out.trace.ray.origin).dot(out.trace.ray.direction) > 0.0;
  out.status =
      reached ? (ahead ? PathStatus::kConverged : PathStatus::kTargetBehind) : PathStatus::kNoConvergence;
  return out;
}

Vec3 sphere_reflection_guess(const Vec3& start, const Vec3& target, const Vec3& centre, double radius) {
  const Vec3 bisector = ((start - centre).normalized() + (target - centre).normalized()).normalized();
  return (centre + radius * bisector - start).normalized();
}

}  // namespace hmd::optics
