#include "hmd/sim/sensor.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "hmd/core/random.hpp"

namespace hmd::sim {
namespace {

constexpr double kPlanck = 6.62607015e-34;   // J s
constexpr double kLightSpeed = 299792458.0;  // m/s
constexpr std::uint64_t kSensorStream = 0x5E45'0000'0000'0000ull;

double poisson(core::Rng& rng, double mean) {
  if (mean <= 0.0) return 0.0;
  if (mean >= 30.0) return std::max(0.0, std::round(mean + std::sqrt(mean) * rng.normal()));
  // Inversion by sequential search.
  const double u = rng.uniform();
  double p = std::exp(-mean), cdf = p;
  int k = 0;
  while (u > cdf && k < 1000) {
    ++k;
    p *= mean / k;
    cdf += p;
  }
  return k;
}

}  // namespace

double electrons_per_radiance(const Sensor& s, double wavelength_nm) {
  const double pixel_area_m2 = std::pow(s.pixel_pitch_um * 1e-6, 2);
  const double photon_energy_j = kPlanck * kLightSpeed / (wavelength_nm * 1e-9);
  return s.quantum_efficiency * std::numbers::pi / (4.0 * s.f_number * s.f_number) * pixel_area_m2 *
         (s.exposure_ms * 1e-3) / photon_energy_j;
}

SensorImage expose(const Scene& scene, const std::vector<float>& radiance, std::uint64_t seed) {
  const optics::Camera& cam = scene.camera.intrinsics;
  const Sensor& s = scene.camera.sensor;
  SensorImage out;
  out.width = cam.width;
  out.height = cam.height;
  out.bits = s.bits;
  out.mean_electrons.resize(radiance.size());
  out.dn.resize(radiance.size());
  const double scale = electrons_per_radiance(s, scene.wavelength_nm);
  const double max_dn = std::ldexp(1.0, s.bits) - 1.0;
  const double dn_per_electron = s.gain * max_dn / s.full_well_e;
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      const size_t i = static_cast<size_t>(y) * cam.width + x;
      double falloff = 1.0;
      if (s.vignetting) {
        const std::optional<optics::Vec3> d = cam.unproject(optics::Vec2(x, y));
        falloff = d ? std::pow(d->z(), 4) : 0.0;  // cos⁴ of the angle to the optical axis
      }
      const double mean = scale * falloff * radiance[i];
      out.mean_electrons[i] = mean;
      core::Rng rng(seed, kSensorStream + i);
      double e = s.shot_noise ? poisson(rng, mean) : mean;
      e = std::min(e, s.full_well_e);
      if (s.read_noise_e > 0.0) e += s.read_noise_e * rng.normal();
      out.dn[i] = static_cast<std::uint16_t>(std::clamp(std::round(e * dn_per_electron), 0.0, max_dn));
    }
  }
  return out;
}

}  // namespace hmd::sim
