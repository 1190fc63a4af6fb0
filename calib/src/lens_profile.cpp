#include "hmd/calib/lens_profile.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <Eigen/Eigenvalues>
#include <nlohmann/json.hpp>

#include "hmd/core/error.hpp"

namespace hmd::calib {
namespace {

constexpr int kMaxTerms = 7;

/// A point in the PCA frame: (e1, e2, e3) coordinates relative to μ, mm.
struct Local {
  Vec3 q;
  double r = 0.0, z = 0.0;
};

/// Linear least squares z ≈ Σ c_k f_k(r); returns the coefficients and the RMS residual (mm).
template <int N, typename Basis>
std::pair<Eigen::Matrix<double, N, 1>, double> fit_profile(const std::vector<Local>& pts,
                                                           const std::vector<int>& idx, Basis basis) {
  Eigen::MatrixXd a(idx.size(), N);
  Eigen::VectorXd b(idx.size());
  for (size_t i = 0; i < idx.size(); ++i) {
    a.row(i) = basis(pts[idx[i]].r).transpose();
    b(i) = pts[idx[i]].z;
  }
  const Eigen::Matrix<double, N, 1> c = a.colPivHouseholderQr().solve(b);
  return {c, std::sqrt((a * c - b).squaredNorm() / static_cast<double>(idx.size()))};
}

Eigen::Vector3d even_basis(double r) {
  return {1.0, r * r, r * r * r * r};
}
Eigen::Vector3d paper_basis(double r) {
  return {1.0, r, r * r};
}

/// Splits the points into the eye side (smaller z) and display side. In radial bins where the two
/// surfaces are both present, the largest gap in z separates them; a quartic per side through those
/// bins then assigns every point to the nearer curve (three rounds).
std::array<std::vector<int>, 2> split_surfaces(const std::vector<Local>& pts, double r_max) {
  constexpr int kBins = 24;
  std::vector<std::vector<int>> bins(kBins);
  for (int i = 0; i < static_cast<int>(pts.size()); ++i)
    bins[std::min(kBins - 1, static_cast<int>(pts[i].r / r_max * kBins))].push_back(i);
  std::array<std::vector<int>, 2> side;
  for (std::vector<int>& bin : bins) {
    if (bin.size() < 8) continue;
    std::sort(bin.begin(), bin.end(), [&](int a, int b) { return pts[a].z < pts[b].z; });
    size_t cut = 0;
    double widest = 0.0;
    std::vector<double> gaps;
    for (size_t k = 1; k < bin.size(); ++k) {
      const double g = pts[bin[k]].z - pts[bin[k - 1]].z;
      gaps.push_back(g);
      if (g > widest) widest = g, cut = k;
    }
    std::nth_element(gaps.begin(), gaps.begin() + gaps.size() / 2, gaps.end());
    // Two surfaces: a gap far wider than the spacing within a surface (and than scan noise).
    if (widest < std::max(0.3, 20.0 * gaps[gaps.size() / 2]) || cut < 3 || bin.size() - cut < 3) continue;
    side[0].insert(side[0].end(), bin.begin(), bin.begin() + static_cast<long>(cut));
    side[1].insert(side[1].end(), bin.begin() + static_cast<long>(cut), bin.end());
  }
  for (int round = 0; round < 3; ++round) {
    if (side[0].size() < 20 || side[1].size() < 20)
      throw InputError(
          "lens profile: the cloud does not show two surfaces along its thinnest direction (is it a "
          "scan of both faces of a lens?)");
    const auto eye = fit_profile<3>(pts, side[0], even_basis).first;
    const auto display = fit_profile<3>(pts, side[1], even_basis).first;
    side[0].clear();
    side[1].clear();
    for (int i = 0; i < static_cast<int>(pts.size()); ++i) {
      const Eigen::Vector3d f = even_basis(pts[i].r);
      side[std::abs(pts[i].z - f.dot(eye)) <= std::abs(pts[i].z - f.dot(display)) ? 0 : 1].push_back(i);
    }
  }
  return side;
}

/// Ceres residual: a point's distance from one refined surface, to first order along its normal.
/// frame = (tilt about e1, tilt about e2, axis offset along e1, e2) (rad, mm); surface = (vertex z,
/// curvature c (1/mm), conic k, a_4, a_6, …) with a_n = A_n ρ^n (mm) on the normalised radius r/ρ.
struct SurfaceResidual {
  Vec3 q;
  double rho;
  int terms;
  template <typename T>
  bool operator()(const T* frame, const T* surface, T* residual) const {
    const T w[3] = {-frame[0], -frame[1], T(0)};  // the inverse rotation
    const T shifted[3] = {T(q.x()) - frame[2], T(q.y()) - frame[3], T(q.z())};
    T p[3];
    ceres::AngleAxisRotatePoint(w, shifted, p);
    const T r2 = p[0] * p[0] + p[1] * p[1];
    const T& c = surface[1];
    const T root_arg = T(1) - (T(1) + surface[2]) * c * c * r2;
    if (!(root_arg > T(0))) return false;
    const T root = sqrt(root_arg);
    T z = c * r2 / (T(1) + root);
    T slope_over_r = c / root;
    const T u2 = r2 / T(rho * rho);
    T un = u2;  // (r/ρ)^(n−2), starting at n = 4
    for (int k = 0; k < terms; ++k) {
      const int n = 4 + 2 * k;
      slope_over_r += T(n) * surface[3 + k] * un / T(rho * rho);
      un *= u2;
      z += surface[3 + k] * un;
    }
    residual[0] = (p[2] - surface[0] - z) / sqrt(T(1) + slope_over_r * slope_over_r * r2);
    return true;
  }
};

double solve_surfaces(const std::vector<Local>& pts, std::array<std::vector<int>, 2>& side,
                      std::array<double, 4>& frame, std::array<std::array<double, 3 + kMaxTerms>, 2>& surf,
                      double rho, const LensProfileOptions& o) {
  ceres::Problem problem;
  for (int s = 0; s < 2; ++s) {
    for (const int i : side[s]) {
      auto* cost = new ceres::AutoDiffCostFunction<SurfaceResidual, 1, 4, 3 + kMaxTerms>(
          new SurfaceResidual{pts[i].q, rho, o.asphere_terms});
      problem.AddResidualBlock(cost, nullptr, frame.data(), surf[s].data());
    }
    std::vector<int> fixed;
    if (!o.conic) fixed.push_back(2);
    for (int k = o.asphere_terms; k < kMaxTerms; ++k) fixed.push_back(3 + k);
    if (!fixed.empty()) problem.SetManifold(surf[s].data(), new ceres::SubsetManifold(3 + kMaxTerms, fixed));
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 200;
  options.function_tolerance = 1e-14;
  options.parameter_tolerance = 1e-14;
  options.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  if (!summary.IsSolutionUsable())
    throw InputError("lens profile: the surface fit did not converge (" + summary.message + ")");
  return summary.final_cost;
}

/// The residual of point i against surface s with the solved parameters (mm); NaN off the sag domain.
double residual_of(const Local& p, const std::array<double, 4>& frame,
                   const std::array<double, 3 + kMaxTerms>& surf, double rho, int terms) {
  const SurfaceResidual r{p.q, rho, terms};
  double out = std::nan("");
  return r(frame.data(), surf.data(), &out) ? out : std::nan("");
}

}  // namespace

std::string LensProfileOptions::validate() const {
  if (asphere_terms < 0 || asphere_terms > kMaxTerms) return "asphere_terms must lie within 0 … 7";
  if (!(outlier_um > 0.0)) return "outlier_um must be > 0";
  if (optics::find_material(medium) == nullptr)
    return "unknown medium \"" + medium + "\" (see hmdsim optics ior)";
  return "";
}

namespace {

/// The refined lens frame in the HMD frame: the PCA axis turned by the solved tilts (frame[0, 1]),
/// through the solved offset (frame[2, 3]), with its origin at the eye-side vertex; x as near the
/// HMD's x as the axis allows.
optics::Pose refined_lens_frame(const Vec3& mu, const Eigen::Matrix3d& pca_in_hmd, const std::array<double, 4>& frame,
                                double eye_side_vertex_z) {
  const Vec3 tilt(frame[0], frame[1], 0.0);
  const Eigen::Matrix3d turn = tilt.norm() > 0
                                   ? Eigen::AngleAxisd(tilt.norm(), tilt.normalized()).toRotationMatrix()
                                   : Eigen::Matrix3d::Identity();
  const Vec3 axis = pca_in_hmd * turn * Vec3::UnitZ();
  const Vec3 on_axis = mu + pca_in_hmd * Vec3(frame[2], frame[3], 0.0);
  Vec3 x = Vec3::UnitX() - Vec3::UnitX().dot(axis) * axis;
  if (x.norm() < 1e-6) x = Vec3::UnitY() - Vec3::UnitY().dot(axis) * axis;
  x.normalize();
  optics::Pose hmd_from_lens = optics::Pose::Identity();
  hmd_from_lens.linear() << x, axis.cross(x), axis;
  // The product written out again rather than `axis`: inside this sum Eigen evaluates it in another
  // order, and the vertex's last bits follow that order (scripts/compare-cli.sh checks them).
  hmd_from_lens.translation() = on_axis + eye_side_vertex_z * (pca_in_hmd * turn * Vec3::UnitZ());
  return hmd_from_lens;
}

/// The fitted surfaces as a sequential system of `medium`, eye side first.
optics::System lens_system(const LensProfileFit& fit, const std::string& medium) {
  const optics::Medium& glass = *optics::find_material(medium);
  const optics::Medium& air = *optics::find_material("air");
  optics::System system;
  system.name = "lens fitted to a point cloud";
  system.design_wavelength_nm = 560.0;
  system.object_medium = air;
  for (int s = 0; s < 2; ++s) {
    const ProfileSurface& ps = s == 0 ? fit.eye_side : fit.display_side;
    optics::EvenAsphere shape;
    shape.curvature = 1.0 / ps.radius;
    shape.conic = ps.conic;
    for (size_t k = 0; k < ps.coefficients.size(); ++k) shape.coefficients[k] = ps.coefficients[k];
    optics::SystemSurface surface;
    surface.name = s == 0 ? "eye_side" : "display_side";
    surface.surface.shape = shape;
    surface.surface.aperture = optics::CircularAperture{ps.clear_radius};
    surface.thickness = s == 0 ? fit.display_side.vertex_z - fit.eye_side.vertex_z : 0.0;
    surface.medium_after = s == 0 ? glass : air;
    system.surfaces.push_back(surface);
  }
  return system;
}

}  // namespace

LensProfileFit fit_lens_profile(const std::vector<Vec3>& points_in_hmd, const LensProfileOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  if (const std::string why = o.validate(); !why.empty()) throw InputError("lens profile: " + why);
  if (points_in_hmd.size() < 200)
    throw InputError("lens profile: " + std::to_string(points_in_hmd.size()) +
                     " points; at least 200 are needed");
  LensProfileFit fit;
  // The PCA frame (paper: μ and the eigenvectors e1, e2, e3; e3, the thinnest direction, is the axis).
  Vec3 mu = Vec3::Zero();
  for (const Vec3& p : points_in_hmd) mu += p;
  mu /= static_cast<double>(points_in_hmd.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Vec3& p : points_in_hmd) cov += (p - mu) * (p - mu).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  const Eigen::Vector3d lambda = eig.eigenvalues();
  if (!(lambda(0) < 0.5 * lambda(1)))
    throw InputError(
        "lens profile: the cloud is not disc-like (its two smallest spreads differ by less than 2×)");
  Eigen::Matrix3d basis = eig.eigenvectors();  // columns ascending: e3 first
  Vec3 e3 = basis.col(0);
  if (e3.z() > 0) e3 = -e3;  // the lens axis points towards the display, −z in the HMD frame
  const Vec3 e1 = basis.col(2).normalized();
  const Vec3 e2 = e3.cross(e1);
  fit.centroid_in_hmd = mu;
  fit.pca_axis_in_hmd = e3;

  std::vector<Local> pts(points_in_hmd.size());
  double r_max = 0.0;
  for (size_t i = 0; i < pts.size(); ++i) {
    const Vec3 d = points_in_hmd[i] - mu;
    pts[i].q = Vec3(d.dot(e1), d.dot(e2), d.dot(e3));
    pts[i].z = pts[i].q.z();
    pts[i].r = std::hypot(pts[i].q.x(), pts[i].q.y());
    r_max = std::max(r_max, pts[i].r);
  }
  std::array<std::vector<int>, 2> side = split_surfaces(pts, r_max);
  std::array<ProfileSurface*, 2> out = {&fit.eye_side, &fit.display_side};

  // The paper's profiles, and the start of the refinement: vertex z and c = 2 b of z = a + b r² + …
  std::array<double, 4> frame{};
  std::array<std::array<double, 3 + kMaxTerms>, 2> surf{};
  for (int s = 0; s < 2; ++s) {
    const auto [paper, paper_rms] = fit_profile<3>(pts, side[s], paper_basis);
    out[s]->polynomial = {paper(0), paper(1), paper(2)};
    out[s]->polynomial_rms_um = 1e3 * paper_rms;
    const auto even = fit_profile<3>(pts, side[s], even_basis).first;
    surf[s][0] = even(0);
    surf[s][1] = 2.0 * even(1);
  }
  const double rho = r_max;
  const double first_cost = solve_surfaces(pts, side, frame, surf, rho, o);
  // Leave out points far from their surface (stray reconstruction points), then solve again: farther
  // than outlier_um, or than 4× the first solve's RMS when the scan is noisier than that.
  const double first_rms_um =
      1e3 * std::sqrt(2.0 * first_cost / static_cast<double>(side[0].size() + side[1].size()));
  const double limit_um = std::max(o.outlier_um, 4.0 * first_rms_um);
  for (int s = 0; s < 2; ++s) {
    std::vector<int> kept;
    for (const int i : side[s]) {
      const double e = residual_of(pts[i], frame, surf[s], rho, o.asphere_terms);
      if (std::isfinite(e) && std::abs(e) * 1e3 <= limit_um)
        kept.push_back(i);
      else
        ++fit.outliers;
    }
    side[s] = kept;
    if (static_cast<int>(side[s].size()) < 10 * (3 + o.asphere_terms))
      throw InputError("lens profile: the " + std::string(s == 0 ? "eye" : "display") +
                       "-side surface has too few points for its " + std::to_string(3 + o.asphere_terms) +
                       " parameters");
  }
  solve_surfaces(pts, side, frame, surf, rho, o);

  for (int s = 0; s < 2; ++s) {
    ProfileSurface& ps = *out[s];
    double sum = 0.0;
    for (const int i : side[s]) {
      sum += std::pow(residual_of(pts[i], frame, surf[s], rho, o.asphere_terms), 2);
      // The radius in the refined frame (the PCA axis is off the lens's when holes bias μ).
      const Vec3 shifted = pts[i].q - Vec3(frame[2], frame[3], 0.0);
      const Vec3 local =
          Eigen::AngleAxisd(std::hypot(frame[0], frame[1]) > 0 ? -std::hypot(frame[0], frame[1]) : 0.0,
                            std::hypot(frame[0], frame[1]) > 0 ? Vec3(frame[0], frame[1], 0.0).normalized()
                                                               : Vec3::UnitX()) *
          shifted;
      ps.clear_radius = std::max(ps.clear_radius, std::hypot(local.x(), local.y()));
    }
    // The scan's outermost points only bound the clear aperture: rounded down to 0.1 mm, so that scan
    // noise (a few µm) cannot make the lens wider than its mount.
    ps.clear_radius = std::floor(ps.clear_radius * 10.0) / 10.0;
    ps.points = static_cast<int>(side[s].size());
    ps.rms_um = 1e3 * std::sqrt(sum / ps.points);
    ps.vertex_z = surf[s][0];
    ps.radius = 1.0 / surf[s][1];
    ps.conic = surf[s][2];
    for (int k = 0; k < o.asphere_terms; ++k)
      ps.coefficients.push_back(surf[s][3 + k] / std::pow(rho, 4 + 2 * k));
  }

  fit.hmd_from_lens = refined_lens_frame(mu, (Eigen::Matrix3d() << e1, e2, e3).finished(), frame, fit.eye_side.vertex_z);
  fit.system = lens_system(fit, o.medium);
  fit.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return fit;
}

std::array<double, 2> surface_rms_error_um(const LensProfileFit& fit, const sim::Lens& truth) {
  std::array<double, 2> out{};
  const optics::Pose fit_from_true = fit.hmd_from_lens.inverse() * truth.hmd_from_lens;
  for (int s = 0; s < 2; ++s) {
    const optics::Surface& t = truth.optics.surfaces[s].surface;
    const optics::Shape& f = fit.system.surfaces[s].surface.shape;
    const double ap = optics::aperture_outer_radius(t.aperture);
    const double fit_vertex = fit.system.vertex_z(s);
    // An area-even polar grid over the true clear aperture: 60 rings × 120 angles.
    double sum = 0.0;
    int n = 0;
    for (int i = 0; i < 60; ++i) {
      const double r = ap * std::sqrt((i + 0.5) / 60.0);
      for (int j = 0; j < 120; ++j) {
        const double phi = 2.0 * std::numbers::pi * j / 120.0;
        const Vec3 p_true(r * std::cos(phi), r * std::sin(phi),
                          truth.optics.vertex_z(s) + optics::sag(t.shape, r * r));
        const Vec3 p = fit_from_true * p_true;
        const double r2 = p.x() * p.x() + p.y() * p.y();
        const double slope = optics::sag_slope_over_r(f, r2) * std::sqrt(r2);
        const double d = (p.z() - fit_vertex - optics::sag(f, r2)) / std::sqrt(1.0 + slope * slope);
        sum += d * d;
        ++n;
      }
    }
    out[s] = 1e3 * std::sqrt(sum / n);
  }
  return out;
}

std::string lens_system_json(const LensProfileFit& fit, const std::string& name) {
  nlohmann::json surfaces = nlohmann::json::array();
  for (int s = 0; s < 2; ++s) {
    const ProfileSurface& ps = s == 0 ? fit.eye_side : fit.display_side;
    nlohmann::json coefficients = nlohmann::json::object();
    for (size_t k = 0; k < ps.coefficients.size(); ++k)
      coefficients["A" + std::to_string(4 + 2 * k)] = ps.coefficients[k];
    nlohmann::json surface = {{"name", fit.system.surfaces[s].name},
                              {"type", "even_asphere"},
                              {"radius_mm", ps.radius},
                              {"conic", ps.conic},
                              {"coefficients", coefficients},
                              {"aperture", {{"type", "circular"}, {"radius_mm", ps.clear_radius}}},
                              {"thickness_mm", fit.system.surfaces[s].thickness},
                              {"medium", fit.system.surfaces[s].medium_after.name}};
    surfaces.push_back(surface);
  }
  char description[256];
  std::snprintf(
      description, sizeof description,
      "Fitted by hmdsim calibrate lens-profile: %d + %d points, RMS %.2f / %.2f um, %d outliers left out.",
      fit.eye_side.points, fit.display_side.points, fit.eye_side.rms_um, fit.display_side.rms_um,
      fit.outliers);
  const nlohmann::json doc = {
      {"format", "hmdsim.system/1"}, {"name", name},
      {"description", description},  {"design_wavelength_nm", fit.system.design_wavelength_nm},
      {"object_medium", "air"},      {"surfaces", surfaces}};
  return doc.dump(2) + "\n";
}

}  // namespace hmd::calib
