// The pupil-to-screen lookup table (docs/lut-format.md): samples of (apparent pupil centre in the
// eye-camera image → display pixel and visual axis), triangulated in camera space, interpolated
// barycentrically. This header and gaze_lut.cpp use only the standard library and Eigen, so that a
// real tracker can embed the reader.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace hmd::gaze_lut {

enum class LutEye : std::uint8_t { kLeft = 0, kRight = 1 };

struct GazeLutSample {
  Eigen::Vector2d pupil_px;   ///< apparent pupil centre in the eye-camera image (px, centres at integers)
  Eigen::Vector2d screen_px;  ///< display pixel the visual axis reaches through the lens (px)
  Eigen::Vector3d view;       ///< the visual axis, a unit vector in the HMD frame
};

struct GazeLut {
  LutEye eye = LutEye::kLeft;
  std::uint64_t headset_hash = 0;  ///< headset_file_hash() of the headset file the table was built from
  double wavelength_nm = 0.0;      ///< the eye camera's wavelength
  std::array<std::uint32_t, 2> camera_px{};  ///< eye-camera image width, height
  std::array<std::uint32_t, 2> screen_px{};  ///< display width, height
  std::string sampling;                      ///< how the rotations were drawn, for people (free text)
  std::vector<GazeLutSample> samples;
  std::vector<std::array<std::uint32_t, 3>> triangles;  ///< indices into samples, in camera space
};

/// FNV-1a (64 bit) of a file's bytes: the headset identity a table records. Throws InputError
/// naming the file when it cannot be read.
std::uint64_t headset_file_hash(const std::string& path);

/// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320, as zlib's crc32) of the bytes: the
/// checksum a table stores at offset 12 over its bytes from offset 16.
std::uint32_t crc32(const char* data, std::size_t n);

/// The binary form of docs/lut-format.md (version 1). Throws InputError when the table is not valid
/// (the same checks as decoding).
std::string encode_gaze_lut(const GazeLut& lut);
/// Decodes and checks a table; `source` names it in errors. Each kind of damage has its own
/// message: truncated, bad magic, wrong version, checksum, bad counts, bad values, wrong headset.
GazeLut decode_gaze_lut(const std::string& bytes, const std::string& source,
                        std::optional<std::uint64_t> expected_headset_hash = std::nullopt);
GazeLut read_gaze_lut(const std::string& path,
                      std::optional<std::uint64_t> expected_headset_hash = std::nullopt);
/// The readable export: a comment line with the header, then one CSV row per sample and triangle.
std::string gaze_lut_csv(const GazeLut& lut);

/// Point location and barycentric interpolation over a table's triangles.
class GazeLutIndex {
 public:
  explicit GazeLutIndex(GazeLut lut);

  struct Result {
    Eigen::Vector2d screen_px;
    Eigen::Vector3d view;  ///< unit
    bool inside = false;   ///< false: outside the triangulated hull; the values are at its nearest point
  };
  /// Throws InputError for a non-finite position.
  Result query(const Eigen::Vector2d& pupil_px) const;
  const GazeLut& lut() const { return lut_; }
  /// The index's own memory beside the table, bytes: at most 1.2 kB a triangle and 300 bytes.
  std::size_t index_bytes() const;

 private:
  Result at_boundary(const Eigen::Vector2d& pupil_px) const;

  GazeLut lut_;
  Eigen::Vector2d origin_ = Eigen::Vector2d::Zero();
  double cell_px_ = 1.0;
  int cols_ = 0, rows_ = 0;
  std::vector<std::uint32_t> cell_start_;  ///< CSR over cells: triangle lists
  std::vector<std::uint32_t> cell_triangles_;
  std::vector<std::array<std::uint32_t, 2>> boundary_;  ///< edges that belong to one triangle only
};

}  // namespace hmd::gaze_lut
