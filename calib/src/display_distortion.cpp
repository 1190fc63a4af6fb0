#include "hmd/calib/display_distortion.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>

#include <ceres/ceres.h>
#include <tbb/parallel_for.h>
#include <Eigen/LU>
#include <Eigen/SVD>

#include "hmd/calib/gaze_lut_build.hpp"
#include "hmd/core/error.hpp"
#include "statistics.hpp"

namespace hmd::calib {
namespace {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
constexpr double kArcminPerRad = 180.0 * 60.0 / std::numbers::pi;

Vec2 tangent_of(const Vec3& d) { return {d.x() / -d.z(), d.y() / -d.z()}; }
Vec3 direction_of(const Vec2& t) { return Vec3(t.x(), t.y(), -1.0).normalized(); }
double angle_arcmin(const Vec2& a, const Vec2& b) {
  const Vec3 u = direction_of(a), v = direction_of(b);
  return std::atan2(u.cross(v).norm(), u.dot(v)) * kArcminPerRad;
}

std::vector<double> cell_centres(int n) {
  std::vector<double> v;
  for (int i = 0; i < n; ++i) v.push_back((i + 0.5) / n);
  return v;
}
std::vector<double> vertices(int n) {
  std::vector<double> v;
  for (int i = 0; i < n; ++i) v.push_back(static_cast<double>(i) / (n - 1));
  return v;
}

/// The radical inverse of i in `base` (Halton), in [0, 1).
double halton(int i, int base) {
  double f = 1.0, r = 0.0;
  for (int k = i; k > 0; k /= base) {
    f /= base;
    r += f * (k % base);
  }
  return r;
}

/// A panel-frame point (mm from its centre, y up) → display coordinates: display_mm's inverse.
Vec2 coordinate_of(const sim::Display& d, const Vec2& mm) {
  return {mm.x() / d.width + 0.5, 0.5 - mm.y() / d.height};
}

/// Where the lens's axis meets the panel, in display coordinates (the centre of its distortion).
Vec2 lens_axis_on_display(const sim::Scene& s) {
  const optics::Pose display_from_lens = s.display.hmd_from_display.inverse() * s.lens.hmd_from_lens;
  const Vec3 o = display_from_lens.translation(), a = display_from_lens.linear() * Vec3::UnitZ();
  const Vec2 mm = std::abs(a.z()) > 1e-9 ? Vec2((o + (-o.z() / a.z()) * a).head<2>()) : Vec2::Zero();
  return coordinate_of(s.display, mm);
}

Spread spread(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return {detail::rank_quantile(v, 0.5), detail::rank_quantile(v, 0.95), detail::rank_quantile(v, 1.0),
          static_cast<int>(v.size())};
}

/// The Panotools form's residual at one vertex and colour, in tangent units (autodiff).
struct PanotoolsResidual {
  Vec2 p;  ///< (P − 0) / R: the display point, normalised
  Vec2 target;
  int channel;
  double weight;  ///< sqrt of the panel area the vertex stands for (the grid may be graded)
  template <class T>
  bool operator()(const T* k, const T* centre, const T* t0, const T* scale, const T* aberration, T* out) const {
    const T px = T(p.x()) - centre[0], py = T(p.y()) - centre[1];
    const T r = ceres::sqrt(px * px + py * py + T(1e-30));
    const T rho = ((k[0] * r + k[1]) * r + k[2]) * r + (T(1.0) - k[0] - k[1] - k[2]);
    const T s = channel == 1 ? T(1.0) : aberration[channel == 0 ? 0 : 1];
    out[0] = T(weight) * (t0[0] + scale[0] * s * rho * px - T(target.x()));
    out[1] = T(weight) * (t0[1] + scale[0] * s * rho * py - T(target.y()));
    return true;
  }
};

gaze_lut::PanotoolsFit fit_panotools(const sim::Scene& scene, const gaze_lut::CorrectionMesh& mesh,
                                     const gaze_lut::ViewFov& fov) {
  gaze_lut::PanotoolsFit fit;
  const sim::Display& d = scene.display;
  fit.normalization_radius_mm = 0.5 * std::hypot(d.width, d.height);
  // Start: the centre where the lens's axis meets the panel, and a linear map fitted in closed form.
  const Vec2 axis_mm = display_mm(d, lens_axis_on_display(scene));
  std::vector<Vec2> p, t;
  std::vector<int> ch;
  std::vector<double> weight;
  const auto half_span = [](const std::vector<double>& axis, int i) {
    const size_t u = static_cast<size_t>(i);
    return 0.5 * (axis[std::min(u + 1, axis.size() - 1)] - axis[u > 0 ? u - 1 : 0]);
  };
  for (int j = 0; j < mesh.rows; ++j)
    for (int i = 0; i < mesh.columns; ++i) {
      if (!mesh.visible[static_cast<size_t>(j) * mesh.columns + i]) continue;
      const Vec2 mm = display_mm(d, {mesh.xs[static_cast<size_t>(i)], mesh.ys[static_cast<size_t>(j)]});
      for (int c = 0; c < 3; ++c) {
        p.push_back(mm / fit.normalization_radius_mm);
        t.push_back(fov.tangent_of_uv(mesh.at(i, j, c)));
        ch.push_back(c);
        weight.push_back(std::sqrt(half_span(mesh.xs, i) * half_span(mesh.ys, j)));
      }
    }
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  const Vec2 c0 = axis_mm / fit.normalization_radius_mm;
  for (size_t k = 0; k < p.size(); ++k)
    for (int axis = 0; axis < 2; ++axis) {
      Eigen::Vector3d row(axis == 0, axis == 1, (p[k] - c0)[axis]);
      ata += weight[k] * weight[k] * row * row.transpose();
      atb += weight[k] * weight[k] * row * t[k][axis];
    }
  const Eigen::Vector3d lin = ata.fullPivLu().solve(atb);
  double k[3] = {0, 0, 0}, centre[2] = {c0.x(), c0.y()}, t0[2] = {lin[0], lin[1]}, scale[1] = {lin[2]},
         aberration[2] = {1, 1};
  ceres::Problem problem;
  for (size_t n = 0; n < p.size(); ++n)
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<PanotoolsResidual, 2, 3, 2, 2, 1, 2>(new PanotoolsResidual{p[n], t[n], ch[n], weight[n]}),
        nullptr, k, centre, t0, scale, aberration);
  ceres::Solver::Options options;
  options.max_num_iterations = 200;
  options.function_tolerance = 1e-14;
  options.parameter_tolerance = 1e-14;
  options.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  if (!summary.IsSolutionUsable())
    throw InputError("distortion: the Panotools fit did not converge (" + summary.message + ")");
  fit.a = k[0];
  fit.b = k[1];
  fit.c = k[2];
  fit.d = 1.0 - k[0] - k[1] - k[2];
  fit.aberration = {aberration[0], 1.0, aberration[1]};
  fit.centre_mm = Vec2(centre[0], centre[1]) * fit.normalization_radius_mm;
  fit.tangent_of_centre = {t0[0], t0[1]};
  fit.tangent_scale = scale[0];
  double sum = 0.0, area = 0.0, worst = 0.0;  // the RMS over the panel area (weights²)
  for (size_t n = 0; n < p.size(); ++n) {
    const double e = angle_arcmin(fit.tangent(p[n] * fit.normalization_radius_mm, ch[n]), t[n]);
    sum += weight[n] * weight[n] * e * e;
    area += weight[n] * weight[n];
    worst = std::max(worst, e);
  }
  fit.rms_arcmin = area > 0.0 ? std::sqrt(sum / area) : 0.0;
  fit.max_arcmin = worst;
  return fit;
}

/// Residual sums of one form over points and colours.
struct Accumulator {
  std::array<std::vector<double>, 3> arcmin, px;
  std::vector<double> lateral;
  FormResidual done() const {
    FormResidual r;
    for (int c = 0; c < 3; ++c) {
      r.arcmin[static_cast<size_t>(c)] = spread(arcmin[static_cast<size_t>(c)]);
      r.px[static_cast<size_t>(c)] = spread(px[static_cast<size_t>(c)]);
    }
    r.lateral_colour_px = spread(lateral);
    return r;
  }
};

/// Exact chief rays at the held-out points of one pose, with the local map from tangent to
/// display pixels (to express an angular error where it lands on the panel).
struct ExactPoint {
  std::array<Vec2, 3> tangent;
  std::array<Eigen::Matrix2d, 3> px_from_tangent;
  double stretch = 0.0;  ///< green's largest tangent change per mm of panel (1/mm)
  bool ok = false;
};
std::vector<ExactPoint> exact_points(const sim::Scene& posed, const std::array<double, 3>& wavelengths,
                                     const std::vector<double>& xs, const std::vector<double>& ys) {
  const RayGrid grid = trace_grid(posed, wavelengths, xs, ys);
  std::vector<ExactPoint> out(xs.size() * ys.size());
  std::vector<ChiefRayTracer> tracers;
  for (double w : wavelengths) tracers.emplace_back(posed, w);
  const sim::Display& d = posed.display;
  const Vec2 px_per_mm(d.width_px / d.width, d.height_px / d.height);
  tbb::parallel_for(0, static_cast<int>(out.size()), [&](int n) {
    ExactPoint& e = out[static_cast<size_t>(n)];
    const Vec2 mm = display_mm(d, {xs[static_cast<size_t>(n) % xs.size()], ys[static_cast<size_t>(n) / xs.size()]});
    e.ok = true;
    for (size_t c = 0; c < 3; ++c) {
      const auto& ray = grid[c][static_cast<size_t>(n)];
      if (!ray || !ray->visible) {
        e.ok = false;
        return;
      }
      constexpr double h = 0.01;  // mm
      const auto dx = tracers[c].solve(mm + Vec2(h, 0), ray->aim), dy = tracers[c].solve(mm + Vec2(0, h), ray->aim);
      if (!dx || !dy) {
        e.ok = false;
        return;
      }
      Eigen::Matrix2d tangent_from_mm;
      tangent_from_mm.col(0) = (dx->tangent - ray->tangent) / h;
      tangent_from_mm.col(1) = (dy->tangent - ray->tangent) / h;
      e.tangent[c] = ray->tangent;
      e.px_from_tangent[c] = px_per_mm.asDiagonal() * tangent_from_mm.inverse();
      if (c == 1) e.stretch = Eigen::JacobiSVD<Eigen::Matrix2d>(tangent_from_mm).singularValues()[0];
    }
  });
  return out;
}

/// Adds a form's errors at the exact points: `uv_of(n)` its red, green, blue (u, v) at point n.
/// The points whose stretch is at most kRegularStretch times the least (the centre's) form the
/// regular field; beyond it the view folds at the lens's edge (docs/distortion.md).
constexpr double kRegularStretch = 2.0;
double least_stretch(const std::vector<ExactPoint>& exact) {
  double least = std::numeric_limits<double>::infinity();
  for (const ExactPoint& e : exact)
    if (e.ok) least = std::min(least, e.stretch);
  return least;
}
template <class UvOf>
void accumulate(const std::vector<ExactPoint>& exact, const gaze_lut::ViewFov& fov, const UvOf& uv_of,
                Accumulator& acc, std::vector<double>* map, Accumulator* regular = nullptr) {
  const double least = least_stretch(exact);
  for (size_t n = 0; n < exact.size(); ++n) {
    const ExactPoint& e = exact[n];
    if (!e.ok) continue;
    const std::array<Vec2, 3> uv = uv_of(n);
    std::array<Vec2, 3> landed;
    double worst = 0.0;
    for (size_t c = 0; c < 3; ++c) {
      const Vec2 t = fov.tangent_of_uv(uv[c]);
      const double arcmin = angle_arcmin(t, e.tangent[c]);
      landed[c] = e.px_from_tangent[c] * (t - e.tangent[c]);
      acc.arcmin[c].push_back(arcmin);
      acc.px[c].push_back(landed[c].norm());
      worst = std::max(worst, arcmin);
    }
    acc.lateral.push_back(std::max((landed[0] - landed[1]).norm(), (landed[2] - landed[1]).norm()));
    if (regular && e.stretch <= kRegularStretch * least) {
      for (size_t c = 0; c < 3; ++c) {
        regular->arcmin[c].push_back(acc.arcmin[c].back());
        regular->px[c].push_back(acc.px[c].back());
      }
      regular->lateral.push_back(acc.lateral.back());
    }
    if (map) (*map)[n] = std::isnan((*map)[n]) ? worst : std::max((*map)[n], worst);
  }
}

/// Fills the values missing along one line (`at(k)`, k = 0 … n − 1) outwards from the solved run:
/// quadratically for the first two steps (the cells that meet the lens's rim), linearly beyond.
template <class At>
void extend_line(int n, const At& at) {
  int first = -1, last = -1;
  for (int k = 0; k < n; ++k)
    if (at(k)) {
      if (first < 0) first = k;
      last = k;
    }
  if (first < 0) return;
  for (int k = first + 1; k < last; ++k)  // a gap inside the run: linear between its ends
    if (!at(k)) {
      int e = k;
      while (!at(e)) ++e;
      for (int q = k; q < e; ++q) at(q) = *at(k - 1) + (*at(e) - *at(k - 1)) * (static_cast<double>(q - k + 1) / (e - k + 1));
    }
  const auto known = [&](int k) { return k >= 0 && k < n && at(k).has_value(); };
  const auto step = [&](int k, int dir, int taken) {
    const Vec2 a = *at(k - dir);
    if (known(k - 3 * dir) && known(k - 2 * dir) && taken < 2)
      at(k) = 3.0 * a - 3.0 * *at(k - 2 * dir) + *at(k - 3 * dir);
    else if (known(k - 2 * dir))
      at(k) = 2.0 * a - *at(k - 2 * dir);
    else
      at(k) = a;
  };
  for (int k = last + 1, taken = 0; k < n; ++k, ++taken) step(k, 1, taken);
  for (int k = first - 1, taken = 0; k >= 0; --k, ++taken) step(k, -1, taken);
}

/// A grid's unsolved values (beyond the lens's reach: the display points no chief ray meets)
/// continued smoothly from the solved ones, along rows, then along columns for empty rows.
/// Approximation (docs/distortion.md): those vertices are hidden, and only the cells that meet the
/// lens's rim show their values, blended with solved ones.
void extrapolate(std::vector<std::optional<Vec2>>& t, int nx, int ny) {
  const auto cell = [&](int i, int j) -> std::optional<Vec2>& { return t[static_cast<size_t>(j) * nx + i]; };
  for (int j = 0; j < ny; ++j) extend_line(nx, [&](int i) -> std::optional<Vec2>& { return cell(i, j); });
  for (int i = 0; i < nx; ++i) extend_line(ny, [&](int j) -> std::optional<Vec2>& { return cell(i, j); });
}

/// A graded axis of n vertex coordinates over 0 … 1: linear interpolation's error on a line is
/// about h² |t''| / 8, so the vertices are spread with density ∝ sqrt |t''| (equidistribution),
/// t'' measured on 513 chief rays (green) along the line through the lens's axis. Where the view
/// barely bends the density is held at 0.3 × its median, where no chief ray is seen (beyond the
/// lens's reach) at 0.02 ×; it is capped at 8 × the median so the fold at the lens's edge takes no
/// more. (Also tried, for the cubic read as for the linear: grading for every gaze mesh's pose at
/// once, and 0.3 or 1 × beyond the lens's reach; each was worse, docs/distortion.md.)
std::vector<double> graded_axis(const sim::Scene& posed_scene, const std::array<double, 3>& wavelengths, int n,
                                bool horizontal) {
  constexpr int kSamples = 513;
  const Vec2 centre = lens_axis_on_display(posed_scene).cwiseMax(Vec2(0.05, 0.05)).cwiseMin(Vec2(0.95, 0.95));
  const std::vector<double> line = vertices(kSamples), across{horizontal ? centre.y() : centre.x()};
  const RayGrid g = horizontal ? trace_grid(posed_scene, wavelengths, line, across)
                               : trace_grid(posed_scene, wavelengths, across, line);
  const auto& green = g[1];
  std::vector<double> density(kSamples, -1.0), known;
  for (int k = 1; k + 1 < kSamples; ++k) {
    const size_t u = static_cast<size_t>(k);
    if (!green[u - 1] || !green[u] || !green[u + 1] || !green[u]->visible) continue;
    density[u] = std::sqrt((green[u + 1]->tangent - 2.0 * green[u]->tangent + green[u - 1]->tangent).norm());
    known.push_back(density[u]);
  }
  std::sort(known.begin(), known.end());
  const double median = known.empty() ? 1.0 : std::max(detail::rank_quantile(known, 0.5), 1e-12);
  for (double& d : density) d = d < 0.0 ? 0.02 * median : std::clamp(d, 0.3 * median, 8.0 * median);
  std::vector<double> cdf(kSamples, 0.0);
  for (int k = 1; k < kSamples; ++k)
    cdf[static_cast<size_t>(k)] = cdf[static_cast<size_t>(k) - 1] + 0.5 * (density[static_cast<size_t>(k)] + density[static_cast<size_t>(k) - 1]);
  std::vector<double> axis{0.0};
  for (int i = 1; i + 1 < n; ++i) {
    const double target = cdf.back() * i / (n - 1);
    const size_t k = static_cast<size_t>(std::upper_bound(cdf.begin(), cdf.end(), target) - cdf.begin());
    const double f = (target - cdf[k - 1]) / (cdf[k] - cdf[k - 1]);
    axis.push_back(line[k - 1] + f * (line[k] - line[k - 1]));
  }
  axis.push_back(1.0);
  return axis;
}

/// The forward maps (gaze_lut::ForwardMaps) of the eye at `poses`, on kForwardNodes² aims over
/// every solved chief ray's aim in `grids` (their meshes' rays), a twentieth wider a side. 33 nodes
/// a side: 49, 65 or 97 leave the cubic gaze blend's worst point in the regular field within 0.01
/// arcmin of 33's (docs/distortion.md); what is left is the blend's over the gaze.
constexpr int kForwardNodes = 33;
gaze_lut::ForwardMaps forward_maps(const sim::Scene& optics, const std::vector<Rotation>& poses,
                                   const std::vector<RayGrid>& grids,
                                   const std::array<double, 3>& wavelengths) {
  Vec2 lo = Vec2::Constant(1e300), hi = Vec2::Constant(-1e300);
  for (const RayGrid& g : grids)
    for (const auto& channel : g)
      for (const auto& ray : channel)
        if (ray) {
          lo = lo.cwiseMin(ray->aim);
          hi = hi.cwiseMax(ray->aim);
        }
  gaze_lut::ForwardMaps f;
  if (!(lo.x() < hi.x() && lo.y() < hi.y())) return f;
  const Vec2 pad = 0.05 * (hi - lo);
  lo -= pad;
  hi += pad;
  const int n = kForwardNodes;
  f.nodes = n;
  f.aim_range = {lo.x(), hi.x(), lo.y(), hi.y()};
  f.values.assign(poses.size(), std::vector<double>(12 * static_cast<size_t>(n) * n, 0.0));
  const sim::Display& d = optics.display;
  tbb::parallel_for(0, static_cast<int>(3 * poses.size()), [&](int task) {
    const size_t m = static_cast<size_t>(task) / 3, c = static_cast<size_t>(task) % 3;
    const ChiefRayTracer tracer(posed(optics, poses[m]), wavelengths[c]);
    std::vector<std::optional<Vec2>> at(static_cast<size_t>(n) * n), tangent(at.size());
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const Vec2 aim(lo.x() + (hi.x() - lo.x()) * i / (n - 1), lo.y() + (hi.y() - lo.y()) * j / (n - 1));
        if (const auto l = tracer.forward(aim)) {
          const size_t k = static_cast<size_t>(j) * n + i;
          at[k] = coordinate_of(d, l->display_mm);
          tangent[k] = l->tangent;
        }
      }
    // Aims whose ray misses (far beyond the lens's reach) continued from their neighbours, as the
    // meshes' unsolved vertices are: no query inverts the map there.
    extrapolate(at, n, n);
    extrapolate(tangent, n, n);
    for (size_t k = 0; k < at.size(); ++k)
      for (int q = 0; q < 2; ++q) {
        f.values[m][12 * k + 4 * c + static_cast<size_t>(q)] = at[k] ? (*at[k])[q] : 0.0;
        f.values[m][12 * k + 4 * c + 2 + static_cast<size_t>(q)] = tangent[k] ? (*tangent[k])[q] : 0.0;
      }
  });
  return f;
}

}  // namespace

std::string DistortionOptions::validate() const {
  const int most = gaze_lut::kMaxCorrectionGrid, side = gaze_lut::kMaxGazeSamplesAxis;
  if (columns < 2 || rows < 2 || columns > most || rows > most)
    return "the grid must be 2 … " + std::to_string(most) + " vertices a side";
  for (double w : wavelengths_nm)
    if (!(w >= 380.0 && w <= 780.0)) return "each wavelength must lie within 380 … 780 nm (visible light)";
  if (gaze_samples != 0) {
    const int k = static_cast<int>(std::lround(std::sqrt(static_cast<double>(gaze_samples))));
    if (k < 2 || k > side || k * k != gaze_samples)
      return "gaze_samples must be 0 or a square k × k with k = 2 … " + std::to_string(side) + " (4, 9, 16, 25, …)";
  }
  if (!(gaze_range_deg > 0.0 && gaze_range_deg <= 45.0)) return "gaze_range_deg must lie in (0, 45]";
  return {};
}

std::string DistortionEvalOptions::validate() const {
  if (columns < 1 || rows < 1 || columns > 1000 || rows > 1000) return "the held-out grid must be 1 … 1000 points a side";
  if (gazes < 0 || gazes > 1000) return "gazes must lie within 0 … 1000";
  if (!(gaze_range_deg > 0.0 && gaze_range_deg <= 45.0)) return "gaze_range_deg must lie in (0, 45]";
  return {};
}

Eigen::Vector2d display_mm(const sim::Display& display, const Eigen::Vector2d& coordinate) {
  return {(coordinate.x() - 0.5) * display.width, (0.5 - coordinate.y()) * display.height};
}

ChiefRayTracer::ChiefRayTracer(const sim::Scene& s, double w) {
  const auto refuse = [&](const std::string& what, const std::string& medium) {
    throw InputError("distortion: the " + what + " medium \"" + medium + "\" has no index data at " +
                     std::to_string(w) + " nm");
  };
  if (const optics::Medium* m = s.eye.optics.medium_invalid_at(w)) refuse("eye's", m->name);
  if (const optics::Medium* m = s.lens.optics.medium_invalid_at(w)) refuse("lens's", m->name);
  if (s.mirror.present && !s.mirror.glass.valid_at(w)) refuse("hot mirror's", s.mirror.glass.name);
  const optics::Pose hmd_from_system = s.eye.hmd_from_eye() * s.eye.eye_from_system();
  pupil_in_hmd_ = hmd_from_system * Vec3(0.0, 0.0, s.eye.pupil_plane_z());
  const optics::Chain eye = s.eye.optics.chain(w);
  // Out of the eye: the posterior cornea, then the anterior (clear to the limbus, as labels do).
  for (int i = 1; i >= 0; --i) {
    optics::ChainSurface c = eye[static_cast<size_t>(i)];
    std::swap(c.n_before, c.n_after);
    std::swap(c.medium_before, c.medium_after);
    c.surface.aperture = optics::CircularAperture{i == 0 ? s.eye.clear_cornea_radius() : s.eye.iris_root_radius()};
    c.frame_from_surface = hmd_from_system * c.frame_from_surface;
    bounded_.push_back(c);
  }
  for (optics::ChainSurface c : s.lens.optics.chain(w)) {
    c.frame_from_surface = s.lens.hmd_from_lens * c.frame_from_surface;
    bounded_.push_back(c);
  }
  if (s.mirror.present) {
    const double n = s.mirror.glass.index(w);
    const optics::Aperture rect = optics::RectangularAperture{0.5 * s.mirror.width, 0.5 * s.mirror.height};
    optics::ChainSurface front{"hot_mirror_coated_face", optics::Surface{optics::Plane{}, rect}, s.mirror.hmd_from_mirror,
                               optics::Interaction::kRefract, 1.0, n, "air", s.mirror.glass.name, std::nullopt};
    optics::ChainSurface back = front;
    back.name = "hot_mirror_back_face";
    back.frame_from_surface = s.mirror.hmd_from_mirror * Eigen::Translation3d(0.0, 0.0, -s.mirror.thickness);
    std::swap(back.n_before, back.n_after);
    std::swap(back.medium_before, back.medium_after);
    bounded_.push_back(front);
    bounded_.push_back(back);
  }
  optics::ChainSurface panel{"display",
                             optics::Surface{optics::Plane{}, optics::RectangularAperture{0.5 * s.display.width + 1e-6,
                                                                                          0.5 * s.display.height + 1e-6}},
                             s.display.hmd_from_display, optics::Interaction::kRefract, 1.0, 1.0, "air", "air", std::nullopt};
  bounded_.push_back(panel);
  unbounded_ = bounded_;
  // Without the rims, so that the mesh runs on smoothly where the lens hides the panel. An even
  // asphere's polynomial is only meant near its aperture: it is searched out to twice its rim.
  for (optics::ChainSurface& c : unbounded_) {
    if (const auto* a = std::get_if<optics::EvenAsphere>(&c.surface.shape)) {
      c.surface.aperture = optics::CircularAperture{2.0 * optics::aperture_outer_radius(c.surface.aperture)};
      c.band = optics::asphere_sag_band(*a, c.surface.aperture);
    } else {
      c.surface.aperture = optics::Unbounded{};
    }
  }
  display_from_hmd_ = s.display.hmd_from_display.inverse();
}

std::optional<Eigen::Vector2d> ChiefRayTracer::land(const Eigen::Vector2d& aim) const {
  const optics::ChainTrace t = optics::trace_chain(unbounded_, optics::Ray{pupil_in_hmd_, direction_of(aim)});
  if (t.status != optics::TraceStatus::kOk) return std::nullopt;
  const Vec3 p = display_from_hmd_ * t.ray.origin;
  return Vec2(p.x(), p.y());
}

std::optional<ChiefRayTracer::Landing> ChiefRayTracer::forward(const Eigen::Vector2d& aim) const {
  std::vector<optics::TraceEvent> events;
  const optics::ChainTrace t =
      optics::trace_chain(unbounded_, optics::Ray{pupil_in_hmd_, direction_of(aim)}, &events);
  if (t.status != optics::TraceStatus::kOk) return std::nullopt;
  const Vec3 p = display_from_hmd_ * t.ray.origin;
  return Landing{Vec2(p.x(), p.y()),
                 tangent_of(events[1].direction_after)};  // after the anterior cornea: in air
}

Eigen::Vector2d ChiefRayTracer::straight_aim(const Eigen::Vector2d& mm) const {
  const Vec3 target = display_from_hmd_.inverse() * Vec3(mm.x(), mm.y(), 0.0);
  return tangent_of((target - pupil_in_hmd_).normalized());
}

std::optional<ChiefRayTracer::Ray> ChiefRayTracer::solve(const Eigen::Vector2d& mm, const Eigen::Vector2d& guess) const {
  // Damped Newton on the panel point; the Jacobian by forward differences of the aim's tangents.
  Vec2 aim = guess;
  std::optional<Vec2> at = land(aim);
  if (!at) return std::nullopt;
  constexpr double h = 1e-7;
  for (int it = 0; it < 40 && (*at - mm).norm() > 1e-9; ++it) {
    const std::optional<Vec2> ax = land(aim + Vec2(h, 0)), ay = land(aim + Vec2(0, h));
    if (!ax || !ay) return std::nullopt;
    Eigen::Matrix2d j;
    j.col(0) = (*ax - *at) / h;
    j.col(1) = (*ay - *at) / h;
    if (!(std::abs(j.determinant()) > 0.0)) return std::nullopt;
    const Vec2 step = j.inverse() * (mm - *at);
    double f = 1.0;
    for (; f > 1e-4; f *= 0.5) {
      const std::optional<Vec2> next = land(aim + f * step);
      if (next && (*next - mm).norm() < (*at - mm).norm()) {
        aim += f * step;
        at = next;
        break;
      }
    }
    if (!(f > 1e-4)) return std::nullopt;
  }
  if (!((*at - mm).norm() <= 1e-9)) return std::nullopt;
  const std::optional<Landing> landing = forward(aim);
  if (!landing) return std::nullopt;
  Ray r;
  r.aim = aim;
  r.tangent = landing->tangent;
  r.visible =
      optics::trace_chain(bounded_, optics::Ray{pupil_in_hmd_, direction_of(aim)}).status == optics::TraceStatus::kOk;
  return r;
}

RayGrid trace_grid(const sim::Scene& posed, const std::array<double, 3>& wavelengths, const std::vector<double>& xs,
                   const std::vector<double>& ys) {
  const int nx = static_cast<int>(xs.size()), ny = static_cast<int>(ys.size());
  RayGrid grid;
  std::vector<ChiefRayTracer> tracers;
  for (double w : wavelengths) tracers.emplace_back(posed, w);
  for (auto& g : grid) g.assign(xs.size() * ys.size(), std::nullopt);
  const auto mm = [&](int i, int j) {
    return display_mm(posed.display, {xs[static_cast<size_t>(i)], ys[static_cast<size_t>(j)]});
  };
  // Continuation from the centre: down the middle column, then out along each row, each solve
  // starting from its neighbour's aim (the straight line when the neighbour has none). Two misses
  // in a row end a walk: past the fold at the lens's edge no chief ray lands (docs/distortion.md).
  const int ci = nx / 2, cj = ny / 2;
  tbb::parallel_for(0, 3, [&](int c) {
    const ChiefRayTracer& t = tracers[static_cast<size_t>(c)];
    auto& g = grid[static_cast<size_t>(c)];
    const auto solve_at = [&](int i, int j, const std::optional<ChiefRayTracer::Ray>& neighbour) {
      std::optional<ChiefRayTracer::Ray> r;
      if (neighbour) r = t.solve(mm(i, j), neighbour->aim);
      if (!r) r = t.solve(mm(i, j), t.straight_aim(mm(i, j)));
      return g[static_cast<size_t>(j) * nx + i] = r;
    };
    // Walks k = from, from + step, … (not `to`) at the vertex `vertex(k)` from the solution `seed`.
    const auto walk = [&](int from, int to, int step, std::optional<ChiefRayTracer::Ray> seed, const auto& vertex) {
      for (int k = from, misses = 0; k != to && misses < 2; k += step) {
        const auto [i, j] = vertex(k);
        const std::optional<ChiefRayTracer::Ray> r = solve_at(i, j, seed);
        misses = r ? 0 : misses + 1;
        if (r) seed = r;
      }
    };
    const auto in_column = [&](int j) { return std::pair{ci, j}; };
    const std::optional<ChiefRayTracer::Ray> centre = solve_at(ci, cj, std::nullopt);
    walk(cj - 1, -1, -1, centre, in_column);
    walk(cj + 1, ny, 1, centre, in_column);
    tbb::parallel_for(0, ny, [&](int j) {
      const auto in_row = [j](int i) { return std::pair{i, j}; };
      const std::optional<ChiefRayTracer::Ray> start = g[static_cast<size_t>(j) * nx + ci];
      if (!start) return;  // beyond the fold along the middle column: the whole row is
      walk(ci - 1, -1, -1, start, in_row);
      walk(ci + 1, nx, 1, start, in_row);
    });
  });
  return grid;
}

gaze_lut::DisplayCorrection build_display_correction(const sim::Scene& scene, std::uint64_t headset_hash,
                                                     const DistortionOptions& options, DistortionBuildReport* report) {
  if (const std::string why = options.validate(); !why.empty()) throw InputError("distortion: " + why);
  const auto t0 = std::chrono::steady_clock::now();
  const sim::Scene optics = without_eyelids(scene);
  std::vector<Rotation> poses{{0.0, 0.0}};
  const int k = static_cast<int>(std::lround(std::sqrt(static_cast<double>(options.gaze_samples))));
  std::vector<double> axis;
  for (int i = 0; options.gaze_samples > 0 && i < k; ++i)
    axis.push_back(-options.gaze_range_deg + 2.0 * options.gaze_range_deg * i / (k - 1));
  for (double pitch : axis)
    for (double yaw : axis) poses.push_back({yaw, pitch});
  const sim::Scene ahead = posed(optics, poses[0]);
  const std::vector<double> xs = graded_axis(ahead, options.wavelengths_nm, options.columns, true),
                            ys = graded_axis(ahead, options.wavelengths_nm, options.rows, false);
  std::vector<RayGrid> grids;
  for (const Rotation& r : poses) grids.push_back(trace_grid(posed(optics, r), options.wavelengths_nm, xs, ys));
  // The view's field of view: every visible chief ray of every mesh and colour.
  double lo_x = 1e300, hi_x = -1e300, lo_y = 1e300, hi_y = -1e300;
  int visible = 0, unsolved = 0;
  for (size_t m = 0; m < grids.size(); ++m)
    for (size_t c = 0; c < 3; ++c)
      for (const auto& ray : grids[m][c]) {
        if (!ray) {
          ++unsolved;
          continue;
        }
        if (!ray->visible) continue;
        if (m == 0 && c == 1) ++visible;
        lo_x = std::min(lo_x, ray->tangent.x());
        hi_x = std::max(hi_x, ray->tangent.x());
        lo_y = std::min(lo_y, ray->tangent.y());
        hi_y = std::max(hi_y, ray->tangent.y());
      }
  if (visible == 0)
    throw InputError("distortion: no display point is seen through the lens from the eye's pupil (check the eye, lens "
                     "and display positions)");
  gaze_lut::DisplayCorrection out;
  out.eye = scene.eye.side;
  out.headset_hash = headset_hash;
  out.display_mm = {scene.display.width, scene.display.height};
  out.display_px = {scene.display.width_px, scene.display.height_px};
  out.wavelengths_nm = options.wavelengths_nm;
  out.fov = {std::atan(lo_x), std::atan(hi_x), std::atan(hi_y), std::atan(lo_y)};
  const auto mesh_of = [&](const RayGrid& g) {
    gaze_lut::CorrectionMesh m;
    m.columns = options.columns;
    m.rows = options.rows;
    m.xs = xs;
    m.ys = ys;
    m.uv.assign(6 * xs.size() * ys.size(), 0.0);
    m.visible.assign(xs.size() * ys.size(), 1);
    for (size_t c = 0; c < 3; ++c) {
      std::vector<std::optional<Vec2>> t(g[c].size());
      for (size_t v = 0; v < t.size(); ++v) {
        if (g[c][v]) t[v] = g[c][v]->tangent;
        if (!g[c][v] || !g[c][v]->visible) m.visible[v] = 0;
      }
      extrapolate(t, options.columns, options.rows);
      for (size_t v = 0; v < t.size(); ++v) {
        const Vec2 uv = t[v] ? out.fov.uv_of_tangent(*t[v]) : Vec2(-1.0, -1.0);
        m.uv[6 * v + 2 * c] = uv.x();
        m.uv[6 * v + 2 * c + 1] = uv.y();
      }
    }
    return m;
  };
  out.mesh = mesh_of(grids[0]);
  out.panotools = fit_panotools(optics, out.mesh, out.fov);
  if (options.gaze_samples > 0) {
    out.gaze_yaw_deg = out.gaze_pitch_deg = axis;
    for (size_t m = 1; m < grids.size(); ++m) out.gaze_meshes.push_back(mesh_of(grids[m]));
    out.gaze_forward = forward_maps(optics, {poses.begin() + 1, poses.end()},
                                    {grids.begin() + 1, grids.end()}, options.wavelengths_nm);
  }
  if (report) {
    report->meshes = static_cast<int>(grids.size());
    report->vertices = options.columns * options.rows;
    report->visible = visible;
    report->unsolved = unsolved;
    report->forward_nodes = out.gaze_forward.nodes;
    report->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  return out;
}

DistortionEvaluation evaluate_display_correction(const sim::Scene& truth, const gaze_lut::DisplayCorrection& c,
                                                 const DistortionEvalOptions& options) {
  if (const std::string why = options.validate(); !why.empty()) throw InputError("eval distortion: " + why);
  const sim::Scene optics = without_eyelids(truth);
  const gaze_lut::DisplayCorrectionQuery query(c), cubic(c, gaze_lut::MeshInterpolation::kCubic);
  const std::vector<double> xs = cell_centres(options.columns), ys = cell_centres(options.rows);
  const auto point = [&](size_t n) { return Vec2(xs[n % xs.size()], ys[n / xs.size()]); };
  DistortionEvaluation e;
  e.map_columns = options.columns;
  e.map_rows = options.rows;
  e.mesh_map_arcmin.assign(xs.size() * ys.size(), std::numeric_limits<double>::quiet_NaN());
  e.mesh_cubic_map_arcmin = e.gaze_map_arcmin = e.gaze_cubic_map_arcmin = e.mesh_map_arcmin;
  {
    const std::vector<ExactPoint> exact = exact_points(posed(optics, {0.0, 0.0}), c.wavelengths_nm, xs, ys);
    Accumulator mesh, mesh_cubic, pano, mesh_regular, mesh_cubic_regular, pano_regular;
    accumulate(exact, c.fov, [&](size_t n) { return query.uv(point(n)); }, mesh, &e.mesh_map_arcmin, &mesh_regular);
    accumulate(exact, c.fov, [&](size_t n) { return cubic.uv(point(n)); }, mesh_cubic, &e.mesh_cubic_map_arcmin,
               &mesh_cubic_regular);
    accumulate(
        exact, c.fov,
        [&](size_t n) {
          std::array<Vec2, 3> uv;
          for (int ch = 0; ch < 3; ++ch)
            uv[static_cast<size_t>(ch)] = c.fov.uv_of_tangent(c.panotools.tangent(display_mm(truth.display, point(n)), ch));
          return uv;
        },
        pano, nullptr, &pano_regular);
    e.mesh = mesh.done();
    e.mesh_cubic = mesh_cubic.done();
    e.panotools = pano.done();
    e.mesh_regular = mesh_regular.done();
    e.mesh_cubic_regular = mesh_cubic_regular.done();
    e.panotools_regular = pano_regular.done();
    std::vector<double> lateral;
    for (const ExactPoint& x : exact)
      if (x.ok)
        lateral.push_back(std::max((x.px_from_tangent[0] * (x.tangent[1] - x.tangent[0])).norm(),
                                   (x.px_from_tangent[2] * (x.tangent[1] - x.tangent[2])).norm()));
    e.uncorrected_lateral_colour_px = spread(lateral);
  }
  if (!c.gaze_meshes.empty() && options.gazes > 0) {
    Accumulator blend, blend_cubic, fixed, blend_regular, blend_cubic_regular, fixed_regular;
    for (int g = 0; g < options.gazes; ++g) {
      const Rotation r{options.gaze_range_deg * (2.0 * halton(g + 1, 2) - 1.0),
                       options.gaze_range_deg * (2.0 * halton(g + 1, 3) - 1.0)};
      const std::vector<ExactPoint> exact = exact_points(posed(optics, r), c.wavelengths_nm, xs, ys);
      accumulate(exact, c.fov, [&](size_t n) { return query.uv(point(n), r.yaw_deg, r.pitch_deg); }, blend,
                 &e.gaze_map_arcmin, &blend_regular);
      accumulate(exact, c.fov, [&](size_t n) { return cubic.uv(point(n), r.yaw_deg, r.pitch_deg); }, blend_cubic,
                 &e.gaze_cubic_map_arcmin, &blend_cubic_regular);
      accumulate(exact, c.fov, [&](size_t n) { return query.uv(point(n)); }, fixed, nullptr, &fixed_regular);
    }
    e.gaze_blend = blend.done();
    e.gaze_blend_cubic = blend_cubic.done();
    e.gaze_static = fixed.done();
    e.gaze_blend_regular = blend_regular.done();
    e.gaze_blend_cubic_regular = blend_cubic_regular.done();
    e.gaze_static_regular = fixed_regular.done();
    e.gazes = options.gazes;
  }
  return e;
}

std::vector<std::uint8_t> draw_residual_map(const std::vector<double>& values, int columns, int rows, double full_scale,
                                            int scale) {
  std::vector<std::uint8_t> rgb(static_cast<size_t>(columns) * scale * rows * scale * 3, 0);
  for (int y = 0; y < rows * scale; ++y)
    for (int x = 0; x < columns * scale; ++x) {
      const double v = values[static_cast<size_t>(y / scale) * columns + x / scale];
      const size_t k = 3 * (static_cast<size_t>(y) * columns * scale + x);
      if (std::isnan(v)) {
        rgb[k] = rgb[k + 1] = rgb[k + 2] = 60;
        continue;
      }
      const double f = std::clamp(v / full_scale, 0.0, 1.0);
      rgb[k] = static_cast<std::uint8_t>(std::lround(255.0 * f));
      rgb[k + 1] = static_cast<std::uint8_t>(std::lround(255.0 * (1.0 - f)));
    }
  return rgb;
}

}  // namespace hmd::calib
