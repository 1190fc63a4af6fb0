#include "hmd/optics/system.hpp"

#include <cmath>
#include <variant>

#include <Eigen/Core>

#include "hmd/optics/specular_path.hpp"

namespace hmd::optics {
namespace {

/// Reduced ray-transfer matrices acting on (y, n·u).
Eigen::Matrix2d refraction(double power_per_mm) {
  Eigen::Matrix2d m;
  m << 1.0, 0.0, -power_per_mm, 1.0;
  return m;
}
Eigen::Matrix2d transfer(double thickness_mm, double n) {
  Eigen::Matrix2d m;
  m << 1.0, thickness_mm / n, 0.0, 1.0;
  return m;
}

}  // namespace

double System::vertex_z(size_t index) const {
  double z = 0.0;
  for (size_t i = 0; i < index; ++i) z += surfaces[i].thickness;
  return z;
}

int System::stop_index() const {
  for (size_t i = 0; i < surfaces.size(); ++i)
    if (surfaces[i].is_stop) return static_cast<int>(i);
  return -1;
}

const Medium* System::medium_invalid_at(double wavelength_nm) const {
  if (!object_medium.valid_at(wavelength_nm)) return &object_medium;
  for (const SystemSurface& s : surfaces)
    if (!s.medium_after.valid_at(wavelength_nm)) return &s.medium_after;
  return nullptr;
}

Chain System::chain(double wavelength_nm) const {
  Chain chain;
  chain.reserve(surfaces.size());
  double n_before = object_medium.index(wavelength_nm);
  std::string medium_before = object_medium.name;
  double z = 0.0;
  for (const SystemSurface& s : surfaces) {
    ChainSurface c;
    c.name = s.name;
    c.surface = s.surface;
    c.frame_from_surface = Pose::Identity();
    c.frame_from_surface.translation() = Vec3(0.0, 0.0, z);
    c.n_before = n_before;
    c.n_after = s.medium_after.index(wavelength_nm);
    c.medium_before = medium_before;
    c.medium_after = s.medium_after.name;
    if (const auto* asphere = std::get_if<EvenAsphere>(&s.surface.shape))
      c.band = asphere_sag_band(*asphere, s.surface.aperture);
    chain.push_back(c);
    n_before = c.n_after;
    medium_before = c.medium_after;
    z += s.thickness;
  }
  return chain;
}

Chain System::reflection_chain(int k, double wavelength_nm) const {
  const Chain forward = chain(wavelength_nm);
  Chain out(forward.begin(), forward.begin() + k + 1);
  out.back().interaction = Interaction::kReflect;
  out.back().n_after = out.back().n_before;
  out.back().medium_after = out.back().medium_before;
  for (int i = k - 1; i >= 0; --i) {
    ChainSurface back = forward[i];
    std::swap(back.n_before, back.n_after);
    std::swap(back.medium_before, back.medium_after);
    out.push_back(back);
  }
  return out;
}

Vec3 System::reflection_guess(int k, const Vec3& from, const Vec3& to) const {
  const double c = vertex_curvature(surfaces[k].surface.shape);
  const Vec3 vertex(0.0, 0.0, vertex_z(k));
  if (c == 0.0) return (vertex - from).normalized();
  return sphere_reflection_guess(from, to, vertex + Vec3(0.0, 0.0, 1.0 / c), std::abs(1.0 / c));
}

int System::surfaces_before(double z_mm) const {
  int n = 0;
  // 1 nm of slack: a vertex at the point's own depth (a stop plane under a pupil point) is not before
  // it, even when the summed thicknesses round just below.
  while (n < static_cast<int>(surfaces.size()) && vertex_z(n) < z_mm - 1e-6) ++n;
  return n;
}

std::optional<Paraxial> paraxial(const System& system, double wavelength_nm) {
  const Chain chain = system.chain(wavelength_nm);
  Paraxial p;
  p.n_object = system.object_medium.index(wavelength_nm);
  for (size_t i = 0; i < chain.size(); ++i)
    if (chain[i].n_after != chain[i].n_before && vertex_curvature(chain[i].surface.shape) != 0.0)
      p.last_powered_surface = static_cast<int>(i);
  if (p.last_powered_surface < 0) return std::nullopt;

  // M maps (y, n·u) at the first vertex to just after the last powered surface.
  Eigen::Matrix2d m = Eigen::Matrix2d::Identity();
  const int stop = system.stop_index();
  Eigen::Matrix2d to_stop = Eigen::Matrix2d::Identity();  // first vertex -> stop vertex (before it)
  for (int i = 0; i <= p.last_powered_surface || i <= stop; ++i) {
    if (i > 0) {
      const Eigen::Matrix2d t = transfer(system.surfaces[i - 1].thickness, chain[i - 1].n_after);
      if (i <= p.last_powered_surface) m = t * m;
      if (i <= stop) to_stop = t * to_stop;
    }
    const double c = vertex_curvature(chain[i].surface.shape);
    const Eigen::Matrix2d r = refraction((chain[i].n_after - chain[i].n_before) * c);
    if (i <= p.last_powered_surface) m = r * m;
    if (i < stop) to_stop = r * to_stop;
  }
  const double a = m(0, 0), cc = m(1, 0), d = m(1, 1);
  if (cc == 0.0) return std::nullopt;
  p.n_image = chain[p.last_powered_surface].n_after;
  const double phi = -cc;
  p.power_D = 1000.0 * phi;
  p.efl_mm = 1.0 / phi;
  p.bfl_mm = -a * p.n_image / cc;
  p.ffl_mm = p.n_object * d / cc;
  p.rear_principal_mm = p.bfl_mm - p.n_image / phi;
  p.front_principal_mm = p.ffl_mm + p.n_object / phi;
  for (double v : {p.efl_mm, p.bfl_mm, p.ffl_mm, p.rear_principal_mm, p.front_principal_mm})
    if (!std::isfinite(v)) return std::nullopt;

  if (stop >= 0) {
    // The chief ray crosses the stop on axis: A y1 + B (n u1) = 0, so in object space it crosses the
    // axis at z = n B / A; the entrance pupil plane is conjugate to the stop with magnification 1/A.
    const double sa = to_stop(0, 0), sb = to_stop(0, 1);
    if (sa != 0.0) {
      p.entrance_pupil_mm = p.n_object * sb / sa;
      p.pupil_magnification = 1.0 / sa;
    } else {
      p.entrance_pupil_at_infinity = true;
    }
  }
  return p;
}

}  // namespace hmd::optics
