#include "hmd/sim/image_io.hpp"

#include <OpenImageIO/imageio.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>

#include "hmd/optics/error.hpp"

namespace hmd::sim {
namespace {

namespace oiio = OIIO;

void write_image(const std::string& path, int width, int height, oiio::TypeDesc type, const void* data) {
  const std::filesystem::path target(path);
  const std::filesystem::path dir =
      target.has_parent_path() ? target.parent_path() : std::filesystem::path(".");
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec))
    throw InputError(path + ": the directory " + dir.string() + " does not exist");
  // The temporary name keeps the extension: OpenImageIO picks the format from it.
  const std::string temp = (dir / ("." + target.stem().string() + ".tmp" + std::to_string(::getpid()) +
                                   target.extension().string()))
                               .string();
  auto out = oiio::ImageOutput::create(temp);
  if (!out) throw InputError(path + ": no image writer for " + target.extension().string());
  oiio::ImageSpec spec(width, height, 1, type);
  spec.attribute("DateTime", "");  // no wall-clock stamp: the same render gives the same bytes
  bool ok = out->open(temp, spec) && out->write_image(type, data) && out->close();
  if (!ok) {
    const std::string message = out->geterror();
    std::remove(temp.c_str());
    throw InputError(path + ": cannot write the image: " + message);
  }
  std::filesystem::rename(temp, target, ec);
  if (ec) {
    std::remove(temp.c_str());
    throw InputError(path + ": cannot rename the finished image into place: " + ec.message());
  }
}

}  // namespace

void write_png8(const std::string& path, int width, int height, const std::vector<std::uint8_t>& pixels) {
  write_image(path, width, height, oiio::TypeDesc::UINT8, pixels.data());
}

void write_png16(const std::string& path, int width, int height, const std::vector<std::uint16_t>& pixels) {
  write_image(path, width, height, oiio::TypeDesc::UINT16, pixels.data());
}

void write_exr(const std::string& path, int width, int height, const std::vector<float>& pixels) {
  write_image(path, width, height, oiio::TypeDesc::FLOAT, pixels.data());
}

std::vector<float> read_grey_image(const std::string& path, int& width, int& height) {
  auto in = oiio::ImageInput::open(path);
  if (!in) throw InputError(path + ": cannot read the image: " + oiio::geterror());
  const oiio::ImageSpec& spec = in->spec();
  if (spec.nchannels != 1)
    throw InputError(path + ": expected one channel, found " + std::to_string(spec.nchannels));
  width = spec.width;
  height = spec.height;
  std::vector<float> pixels(static_cast<size_t>(width) * height);
  const bool integer =
      spec.format.basetype == oiio::TypeDesc::UINT8 || spec.format.basetype == oiio::TypeDesc::UINT16;
  const double range = spec.format.basetype == oiio::TypeDesc::UINT8 ? 255.0 : 65535.0;
  if (!in->read_image(0, 0, 0, 1, oiio::TypeDesc::FLOAT, pixels.data()))
    throw InputError(path + ": cannot read the image: " + in->geterror());
  if (integer)
    for (float& p : pixels) p = static_cast<float>(std::round(p * range));
  return pixels;
}

}  // namespace hmd::sim
