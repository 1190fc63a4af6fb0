#include "hmd/core/image_io.hpp"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <mutex>

#include "hmd/core/error.hpp"
#include "hmd/core/output.hpp"
#include "hmd/core/text.hpp"

namespace hmd::core {
namespace {

namespace oiio = OIIO;

/// libpng prints its errors and warnings straight to stderr ("libpng error: …") besides handing
/// them to OpenImageIO, whose message says the same. While a PNG is read or written, file
/// descriptor 2 goes to a temporary file: what libpng printed is dropped (the exception's one line
/// names the problem), anything else written meanwhile (another thread's progress line) is passed
/// on. Reads and writes take one lock, so captures do not nest.
class LibpngQuiet {
 public:
  LibpngQuiet() : lock_(mutex()) {
    std::fflush(stderr);
    temp_ = std::tmpfile();
    saved_ = temp_ ? ::dup(2) : -1;
    if (saved_ >= 0) ::dup2(::fileno(temp_), 2);
  }
  ~LibpngQuiet() {
    if (saved_ < 0) {
      if (temp_) std::fclose(temp_);
      return;
    }
    std::fflush(stderr);
    ::dup2(saved_, 2);
    ::close(saved_);
    std::rewind(temp_);
    char line[1024];
    while (std::fgets(line, sizeof line, temp_))
      if (std::strncmp(line, "libpng ", 7) != 0) std::fputs(line, stderr);
    std::fclose(temp_);
    std::fflush(stderr);
  }
  LibpngQuiet(const LibpngQuiet&) = delete;
  LibpngQuiet& operator=(const LibpngQuiet&) = delete;

 private:
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  std::lock_guard<std::mutex> lock_;
  std::FILE* temp_ = nullptr;
  int saved_ = -1;
};

/// Encodes the image in memory (OpenImageIO through an IOProxy; the format from the path's
/// extension), then writes the bytes as any output: atomically, every write and the close checked,
/// so a full disk is an error and never a short image under the final name.
void write_image(const std::string& path, int width, int height, int channels, oiio::TypeDesc type,
                 const void* data) {
  // A device or pipe without an extension (-o /dev/null) gets PNG; a file needs .png or .exr.
  std::string extension = std::filesystem::path(path).extension().string();
  std::error_code ec;
  const std::filesystem::file_status status = std::filesystem::status(path, ec);
  if (extension.empty() && (std::filesystem::is_character_file(status) || std::filesystem::is_fifo(status)))
    extension = ".png";
  if (extension.empty()) throw InputError(path + ": give the image a name ending in .png or .exr");
  std::vector<unsigned char> bytes;
  {
    const LibpngQuiet quiet;
    OIIO::Filesystem::IOVecOutput memory(bytes);
    const std::string name = "image" + extension;  // only its extension is read
    auto out = oiio::ImageOutput::create(name, &memory);
    if (!out || !out->supports("ioproxy")) throw InputError(path + ": no image writer for " + extension);
    oiio::ImageSpec spec(width, height, channels, type);
    spec.attribute("DateTime", "");  // no wall-clock stamp: the same render gives the same bytes
    if (!(out->open(name, spec) && out->write_image(type, data) && out->close()))
      throw InputError(path + ": cannot encode the image: " + one_line(out->geterror()));
  }
  write_file_atomically(path, std::string(bytes.begin(), bytes.end()));
}

}  // namespace

void write_png8(const std::string& path, int width, int height, const std::vector<std::uint8_t>& pixels) {
  write_image(path, width, height, 1, oiio::TypeDesc::UINT8, pixels.data());
}

void write_png16(const std::string& path, int width, int height, const std::vector<std::uint16_t>& pixels) {
  write_image(path, width, height, 1, oiio::TypeDesc::UINT16, pixels.data());
}

void write_png_rgb8(const std::string& path, int width, int height, const std::vector<std::uint8_t>& rgb) {
  write_image(path, width, height, 3, oiio::TypeDesc::UINT8, rgb.data());
}

void write_exr(const std::string& path, int width, int height, const std::vector<float>& pixels) {
  write_image(path, width, height, 1, oiio::TypeDesc::FLOAT, pixels.data());
}

GreyImage read_grey_image(const std::string& path, ColourInput colour) {
  require_regular_file(path);
  const LibpngQuiet quiet;
  auto in = oiio::ImageInput::open(path);
  if (!in) throw InputError(path + ": cannot read the image: " + one_line(oiio::geterror()));
  const oiio::ImageSpec& spec = in->spec();
  // The header's size is checked before any pixel is allocated: a small file may claim gigabytes.
  if (static_cast<double>(spec.width) * spec.height * spec.nchannels > kMaxImageValues)
    throw InputError(path + ": the image claims " + std::to_string(spec.width) + "x" + std::to_string(spec.height) +
                     " px with " + std::to_string(spec.nchannels) + " channels, more than the " +
                     std::to_string(kMaxImageValues >> 20) + " Mi values hmdsim reads");
  const int channels = spec.nchannels;
  if (channels != 1 && (colour == ColourInput::kRefuse || channels > 4))
    throw InputError(path + ": expected a grey image (one channel), found " + std::to_string(channels) +
                     " channels");
  if (spec.width < 1 || spec.height < 1) throw InputError(path + ": the image is empty");
  GreyImage image;
  image.width = spec.width;
  image.height = spec.height;
  const size_t n = static_cast<size_t>(image.width) * image.height;
  const bool integer =
      spec.format.basetype == oiio::TypeDesc::UINT8 || spec.format.basetype == oiio::TypeDesc::UINT16;
  if (integer) image.full_scale = spec.format.basetype == oiio::TypeDesc::UINT8 ? 255.0 : 65535.0;
  std::vector<float> stored(n * static_cast<size_t>(channels));
  if (!in->read_image(0, 0, 0, channels, oiio::TypeDesc::FLOAT, stored.data()))
    throw InputError(path + ": cannot read the image: " + one_line(in->geterror()));
  image.pixels.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const float* p = &stored[i * static_cast<size_t>(channels)];
    // Grey (+ alpha) keeps its grey; RGB (+ alpha) becomes Rec. 601 luma (an IR camera's RGB file has
    // three equal channels, which this leaves as they are).
    image.pixels[i] = channels >= 3 ? 0.299f * p[0] + 0.587f * p[1] + 0.114f * p[2] : p[0];
  }
  if (integer)
    for (float& p : image.pixels) p = static_cast<float>(std::round(p * image.full_scale));
  return image;
}

}  // namespace hmd::core
