#include "hmd/core/image_io.hpp"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <map>
#include <fstream>
#include <mutex>

#include "hmd/core/error.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/core/output.hpp"
#include "hmd/core/text.hpp"

namespace hmd::core {
namespace {

namespace oiio = OIIO;

const std::string kMaxPixelsText = std::to_string(kMaxImagePixels >> 20) + " Mi px (4096 x 4096) hmdsim reads";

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
                 const void* data, oiio::TypeDesc stored = oiio::TypeDesc::UNKNOWN) {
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
    oiio::ImageSpec spec(width, height, channels, stored == oiio::TypeDesc::UNKNOWN ? type : stored);
    spec.attribute("DateTime", "");  // no wall-clock stamp: the same render gives the same bytes
    if (!(out->open(name, spec) && out->write_image(type, data) && out->close()))
      throw InputError(path + ": cannot encode the image: " + one_line(out->geterror()));
  }
  write_file_atomically(path, std::string(bytes.begin(), bytes.end()));
}

/// OpenEXR 3.1 allocates what a header declares before it reads it: an attribute's value by its
/// stated size, the chunk offset table by the data window. A 1 KB file can so claim gigabytes. The
/// headers (every part of a multi-part file) are walked here first (docs/reliability.md): each
/// attribute must fit in the file, the data window must hold at most kMaxImagePixels pixels, and the
/// offset table it implies (8 bytes a chunk, stored in the file) must fit in the file.
/// The value sizes (bytes) of OpenEXR's fixed-size attribute types.
const std::map<std::string, std::int32_t> kFixedSizes = {
    {"box2i", 16},       {"box2f", 16},     {"chromaticities", 32}, {"compression", 1}, {"deepImageState", 1},
    {"double", 8},       {"envmap", 1},     {"float", 4},           {"int", 4},         {"keycode", 28},
    {"lineOrder", 1},    {"m33f", 36},      {"m33d", 72},           {"m44f", 64},       {"m44d", 128},
    {"rational", 8},     {"tiledesc", 9},   {"timecode", 8},        {"v2i", 8},         {"v2f", 8},
    {"v2d", 16},         {"v3i", 12},       {"v3f", 12},            {"v3d", 24}};

void check_exr_header(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  in.seekg(0, std::ios::end);
  const std::int64_t file_size = in.tellg();
  in.seekg(0);
  const auto fail = [&](const std::string& why) { throw InputError(path + ": a damaged OpenEXR header: " + why); };
  const auto int32 = [&] {
    unsigned char b[4];
    if (!in.read(reinterpret_cast<char*>(b), 4)) fail("it ends inside the header");
    return static_cast<std::int32_t>(b[0] | b[1] << 8 | b[2] << 16 | static_cast<std::uint32_t>(b[3]) << 24);
  };
  int32();  // the magic number, checked by the caller
  const std::int32_t version = int32();
  const bool tiled_single_part = version & 0x200, multipart = version & 0x1000;
  // A name or type name must end (NUL) within 31 bytes, or 255 with the long-names flag, as the
  // format says. OpenEXR reads longer ones in its own way, and this walk could lose step with it.
  const std::size_t max_name = (version & 0x400) ? 255 : 31;
  const auto text = [&] {
    std::string t;
    char c = 0;
    while (in.get(c) && c != '\0')
      if (t.size() == max_name) fail("an attribute or type name longer than " + std::to_string(max_name) + " bytes");
      else t.push_back(c);
    if (!in) fail("it ends inside the header");
    return t;
  };
  for (int part = 0;; ++part) {
    if (multipart && part > 0 && in.peek() == 0) break;  // the empty header after the last part
    std::int64_t width = 0, height = 0, tile_x = 0, tile_y = 0;
    int lines_per_chunk = 1;
    bool tiled = tiled_single_part;
    for (std::string name = text(); !name.empty(); name = text()) {
      const std::string type = text();
      const std::int32_t size = int32();
      const std::int64_t left = file_size - static_cast<std::int64_t>(in.tellg());
      if (size < 0 || size > left)
        fail("attribute " + core::quoted(name) + " claims " + std::to_string(size) + " bytes, " + std::to_string(left) +
             " are left in the file");
      const std::streampos value = in.tellg();
      // OpenEXR reads a value of a fixed-size type, and a channel list up to its empty name,
      // without looking at the stated size: a size that disagrees makes it read the rest of the
      // header out of step with this walk (a 790-byte file then made it allocate over 1 GiB).
      if (const auto fixed = kFixedSizes.find(type); fixed != kFixedSizes.end() && fixed->second != size)
        fail("attribute " + core::quoted(name) + " of type " + core::quoted(type) + " claims " + std::to_string(size) +
             " bytes; the type has " + std::to_string(fixed->second));
      if (type == "chlist") {
        // Channels: a name, then 16 bytes (type, pLinear + 3 reserved, x and y sampling); an empty
        // name ends the list, which must end where the size says.
        std::int64_t read = 0;
        for (std::string channel = text(); !channel.empty(); channel = text()) {
          read += static_cast<std::int64_t>(channel.size()) + 1 + 16;
          if (read >= size) break;
          in.seekg(16, std::ios::cur);
        }
        if (read + 1 != size)
          fail("attribute " + core::quoted(name) + ": its channel list does not end at its stated " +
               std::to_string(size) + " bytes");
      }
      if (name == "dataWindow" && type == "box2i" && size == 16) {
        const std::int64_t x0 = int32(), y0 = int32(), x1 = int32(), y1 = int32();
        width = x1 - x0 + 1;
        height = y1 - y0 + 1;
        if (width < 1 || height < 1) fail("the data window is empty");
        if (static_cast<double>(width) * static_cast<double>(height) > kMaxImagePixels)
          fail("the data window claims " + std::to_string(width) + "x" + std::to_string(height) + " px, more than the " +
               kMaxPixelsText);
      } else if (name == "tiles" && type == "tiledesc" && size == 9) {
        tile_x = static_cast<std::uint32_t>(int32());
        tile_y = static_cast<std::uint32_t>(int32());
        tiled = true;
      } else if (name == "compression" && type == "compression" && size == 1) {
        // Scan lines a chunk by compression (OpenEXR's file layout); an unknown one counts as 256.
        static constexpr int kLines[] = {1, 1, 1, 16, 32, 16, 32, 32, 32, 256};
        const int c = in.get();
        lines_per_chunk = c >= 0 && c < 10 ? kLines[c] : 256;
      } else if (type == "preview" && size >= 8) {
        // A preview image allocates width × height RGBA pixels from its own two counts.
        const std::int64_t w = static_cast<std::uint32_t>(int32()), h = static_cast<std::uint32_t>(int32());
        if (static_cast<double>(w) * static_cast<double>(h) * 4.0 > static_cast<double>(size - 8))
          fail("attribute " + core::quoted(name) + " claims a " + std::to_string(w) + "x" + std::to_string(h) +
               " preview in " + std::to_string(size) + " bytes");
      } else if (type == "stringvector") {
        // Each string allocates its own stated length.
        for (std::int64_t read = 0; read + 4 <= size;) {
          const std::int32_t length = int32();
          if (length < 0 || length > size - read - 4)
            fail("attribute " + core::quoted(name) + " holds a string of " + std::to_string(length) +
                 " bytes in " + std::to_string(size));
          in.seekg(length, std::ios::cur);
          read += 4 + length;
        }
      } else if (name == "type" && type == "string" && size <= 64) {
        std::string kind(static_cast<std::size_t>(size), '\0');
        in.read(kind.data(), size);
        tiled = kind == "tiledimage" || kind == "deeptile";
      }
      in.seekg(value + static_cast<std::streamoff>(size));
    }
    if (width == 0) continue;  // no data window: OpenEXR reports that itself
    if (tiled && (tile_x < 1 || tile_y < 1)) fail("a tile size of 0");
    const std::int64_t chunks = tiled ? ((width + tile_x - 1) / tile_x) * ((height + tile_y - 1) / tile_y)
                                      : (height + lines_per_chunk - 1) / lines_per_chunk;
    if (static_cast<double>(chunks) * 8.0 > static_cast<double>(file_size))
      fail("its data window needs " + std::to_string(chunks) + " chunks, whose offset table alone is larger than the " +
           std::to_string(file_size) + "-byte file");
    if (!multipart) break;
  }
}

/// libpng allocates a chunk's stated length before it reads it (Debian's build sets no limit): a
/// 300-byte PNG whose text chunk claims 1.9 GB made it allocate that. Every chunk must fit in the file.
void check_png_chunks(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  in.seekg(0, std::ios::end);
  const std::int64_t file_size = in.tellg();
  for (std::int64_t at = 8; at + 8 <= file_size;) {
    unsigned char head[8];
    in.seekg(at);
    if (!in.read(reinterpret_cast<char*>(head), 8)) break;
    const std::int64_t length = static_cast<std::int64_t>(static_cast<std::uint32_t>(head[0]) << 24 |
                                                          head[1] << 16 | head[2] << 8 | head[3]);
    const std::string type(reinterpret_cast<const char*>(head + 4), 4);
    const std::int64_t left = file_size - at - 12;  // after the length, type and CRC
    if (length > left)
      throw InputError(path + ": a damaged PNG: chunk " + core::quoted(type) + " claims " + std::to_string(length) +
                       " bytes, " + std::to_string(std::max<std::int64_t>(left, 0)) + " are left in the file");
    if (type == "IEND") break;
    at += 12 + length;
  }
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

void write_exr_half_rgb(const std::string& path, int width, int height, const std::vector<float>& rgb) {
  write_image(path, width, height, 3, oiio::TypeDesc::FLOAT, rgb.data(), oiio::TypeDesc::HALF);
}

GreyImage read_grey_image(const std::string& path, ColourInput colour) {
  require_regular_file(path);
  {
    char magic[4] = {};
    std::ifstream(path, std::ios::binary).read(magic, 4);
    if (std::memcmp(magic, "\x76\x2f\x31\x01", 4) == 0) check_exr_header(path);
    if (std::memcmp(magic, "\x89PNG", 4) == 0) check_png_chunks(path);
  }
  const LibpngQuiet quiet;
  auto in = oiio::ImageInput::open(path);
  if (!in) throw InputError(path + ": cannot read the image: " + one_line(oiio::geterror()));
  const oiio::ImageSpec& spec = in->spec();
  // The header's size is checked before any pixel is allocated: a small file may claim gigabytes.
  if (static_cast<double>(spec.width) * spec.height > kMaxImagePixels)
    throw InputError(path + ": the image claims " + std::to_string(spec.width) + "x" + std::to_string(spec.height) +
                     " px, more than the " + kMaxPixelsText);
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
