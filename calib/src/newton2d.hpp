// Newton's method for two equations in two unknowns with a forward-difference Jacobian: the gaze
// solves (a rotation reaching a display point, the characteristic gaze of the glints) use it.
#pragma once

#include <functional>
#include <optional>

#include <Eigen/Dense>

namespace hmd::calib {

using Map2 = std::function<std::optional<Eigen::Vector2d>(const Eigen::Vector2d&)>;

/// A root of `f` from `start`: stops when |f| < tolerance; difference step `h`; each step at most
/// `max_step` long (so the map stays near where it was linearised). nullopt when `f` fails on the
/// way, the Jacobian is singular, or there is no convergence in `max_iterations`.
inline std::optional<Eigen::Vector2d> newton_2d(const Map2& f, Eigen::Vector2d q, double tolerance, double h,
                                                double max_step, int max_iterations = 30) {
  for (int iteration = 0; iteration < max_iterations; ++iteration) {
    const std::optional<Eigen::Vector2d> r = f(q);
    if (!r) return std::nullopt;
    if (r->norm() < tolerance) return q;
    Eigen::Matrix2d jacobian;
    for (int k = 0; k < 2; ++k) {
      Eigen::Vector2d dq = q;
      dq[k] += h;
      const std::optional<Eigen::Vector2d> rk = f(dq);
      if (!rk) return std::nullopt;
      jacobian.col(k) = (*rk - *r) / h;
    }
    Eigen::Vector2d step = -jacobian.fullPivLu().solve(*r);
    if (!step.allFinite()) return std::nullopt;
    if (step.norm() > max_step) step *= max_step / step.norm();
    q += step;
  }
  return std::nullopt;
}

}  // namespace hmd::calib
