// Images through OpenImageIO, encoded in memory and written atomically (a temporary name beside the
// target, then renamed; core/output.hpp).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace hmd::core {

/// A single-channel 8-bit PNG (mask classes, 8-bit sensor output).
void write_png8(const std::string& path, int width, int height, const std::vector<std::uint8_t>& pixels);
/// A single-channel 16-bit PNG.
void write_png16(const std::string& path, int width, int height, const std::vector<std::uint16_t>& pixels);
/// An 8-bit RGB PNG, `rgb` interleaved row-major (overlays for people to look at).
void write_png_rgb8(const std::string& path, int width, int height, const std::vector<std::uint8_t>& rgb);
/// A single-channel float OpenEXR image (channel "Y").
void write_exr(const std::string& path, int width, int height, const std::vector<float>& pixels);
/// An RGB OpenEXR image stored as 16-bit half floats, `rgb` interleaved row-major (UV maps).
void write_exr_half_rgb(const std::string& path, int width, int height, const std::vector<float>& rgb);

/// A single-channel image as floats: values as stored (8/16-bit integers as 0 … 255 / 0 … 65535),
/// with the value of full scale (255, 65535, or 1 for float images).
struct GreyImage {
  int width = 0, height = 0;
  std::vector<float> pixels;  ///< row-major
  double full_scale = 1.0;
};
/// The most pixels (width × height) read_grey_image decodes: 16 Mi, a 4096 × 4096 frame, far above any
/// eye camera's (and the most hmdsim renders). Tracking holds about 30 bytes a pixel (483 MiB at the
/// bound), so no frame, not even a 65 KB PNG of 8192 × 8192 zeros, takes 1 GiB.
inline constexpr long kMaxImagePixels = 16L << 20;
/// The most values (width × height × channels) it decodes: 64 Mi, a 4096 × 4096 RGBA frame.
inline constexpr long kMaxImageValues = 64L << 20;

/// What read_grey_image does with a colour file: refuse it, or take its Rec. 601 luma (RGB or RGBA;
/// grey + alpha keeps the grey).
enum class ColourInput { kRefuse, kToLuma };
/// Throws InputError naming the file when it cannot be read or is not a regular file, is empty,
/// claims more than kMaxImagePixels or kMaxImageValues, or has more than one channel and `colour` refuses that (or more
/// than four channels).
GreyImage read_grey_image(const std::string& path, ColourInput colour = ColourInput::kRefuse);

}  // namespace hmd::core
