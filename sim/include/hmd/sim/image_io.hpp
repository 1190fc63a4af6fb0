// Images through OpenImageIO, written atomically (a temporary name beside the target, then renamed).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace hmd::sim {

/// A single-channel 8-bit PNG (mask classes, 8-bit sensor output).
void write_png8(const std::string& path, int width, int height, const std::vector<std::uint8_t>& pixels);
/// A single-channel 16-bit PNG.
void write_png16(const std::string& path, int width, int height, const std::vector<std::uint16_t>& pixels);
/// A single-channel float OpenEXR image (channel "Y").
void write_exr(const std::string& path, int width, int height, const std::vector<float>& pixels);

/// A single-channel image read back as floats (for tests and tools): values as stored (8/16-bit
/// integers as 0 … 255 / 0 … 65535). Throws InputError naming the file when it cannot be read.
std::vector<float> read_grey_image(const std::string& path, int& width, int& height);

}  // namespace hmd::sim
