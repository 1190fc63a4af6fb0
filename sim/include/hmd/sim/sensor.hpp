// The eye camera's sensor: radiance at each pixel → electrons → digital numbers, with natural
// vignetting, shot noise, read noise, gain, saturation and quantisation.
#pragma once

#include <cstdint>
#include <vector>

#include "hmd/sim/scene.hpp"

namespace hmd::sim {

struct SensorImage {
  int width = 0, height = 0, bits = 8;
  std::vector<double> mean_electrons;  ///< the noise-free signal per pixel
  std::vector<std::uint16_t> dn;       ///< digital numbers, 0 … 2^bits − 1
};

/// Electrons per W/(m²·sr) of radiance for a pixel on the optical axis: QE · π/(4N²) · A_px · t · λ/(hc)
/// (the image-side irradiance of a distant object through an f/N lens).
double electrons_per_radiance(const Sensor& sensor, double wavelength_nm);

/// Exposes a radiance image (W/(m²·sr), row-major) on the sensor. Noise draws depend on (seed, pixel)
/// only. Shot noise is Poisson: exact below 30 electrons, the normal approximation above.
SensorImage expose(const Scene& scene, const std::vector<float>& radiance, std::uint64_t seed);

}  // namespace hmd::sim
