#include "hmd/gaze_lut/gaze_lut.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <sstream>
#include <string_view>

#include "hmd/core/error.hpp"
#include "hmd/core/hash.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/core/output.hpp"
#include "hmd/core/text.hpp"

namespace hmd::gaze_lut {
namespace {

constexpr char kMagic[8] = {'H', 'M', 'D', 'G', 'L', 'U', 'T', '\0'};
constexpr std::uint32_t kVersion = 1;
constexpr std::size_t kHeaderBytes = 72;  // magic … the two texts' lengths (docs/lut-format.md)
/// The units of version 1, recorded in every file and checked on reading.
constexpr std::string_view kUnits =
    "pupil_px: eye-camera px, centres at integers; screen_px: display px, centres at integers, y down; "
    "view: unit vector, HMD frame; wavelength: nm";
constexpr std::size_t kSampleBytes = 7 * 8;
constexpr std::size_t kTriangleBytes = 3 * 4;
constexpr double kUnitTolerance = 1e-9;  // |view| − 1 allowed (the writer normalises in double)

// Little-endian fields, whatever the host.
template <typename T>
void put(std::string& out, T value) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &value, sizeof(T));
  for (std::size_t i = 0; i < sizeof(T); ++i) out.push_back(static_cast<char>((bits >> (8 * i)) & 0xFFu));
}

template <typename T>
T get(const std::string& in, std::size_t at) {
  std::uint64_t bits = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i)
    bits |= static_cast<std::uint64_t>(static_cast<std::uint8_t>(in[at + i])) << (8 * i);
  T value;
  std::memcpy(&value, &bits, sizeof(T));
  return value;
}

std::string hex(std::uint64_t v) {
  std::ostringstream s;
  s << std::hex << v;
  return s.str();
}

/// The content checks shared by encoding and decoding; `source` prefixes the message.
/// The point-location grid of GazeLutIndex: about two triangles a cell over the samples' bounding box.
struct IndexGrid {
  Eigen::Vector2d origin, lo, hi;  ///< px
  double cell_px = 1.0;
  int cols = 0, rows = 0;

  explicit IndexGrid(const GazeLut& lut) {
    lo = hi = lut.samples[0].pupil_px;
    for (const GazeLutSample& s : lut.samples) {
      lo = lo.cwiseMin(s.pupil_px);
      hi = hi.cwiseMax(s.pupil_px);
    }
    const Eigen::Vector2d extent = (hi - lo).cwiseMax(1e-9);
    // About two triangles a cell; for a table much longer than wide, cells no smaller than its
    // length over 2 T, so that there are at most 4.5 T + 1 cells (T triangles) whatever its shape.
    const double triangles = static_cast<double>(lut.triangles.size());
    cell_px = std::sqrt(extent.x() * extent.y() * 2.0 / triangles);
    cell_px = std::max(cell_px, extent.maxCoeff() / (2.0 * triangles));
    origin = lo;
    cols = static_cast<int>(std::floor(extent.x() / cell_px)) + 1;
    rows = static_cast<int>(std::floor(extent.y() / cell_px)) + 1;
  }
  std::size_t cells() const { return static_cast<std::size_t>(cols) * static_cast<std::size_t>(rows); }
  /// The cells a triangle's bounding box covers: first and last column, first and last row.
  std::array<int, 4> cells_of(const GazeLut& lut, const std::array<std::uint32_t, 3>& tri) const {
    Eigen::Vector2d a = lut.samples[tri[0]].pupil_px, b = a;
    for (std::uint32_t v : tri) {
      a = a.cwiseMin(lut.samples[v].pupil_px);
      b = b.cwiseMax(lut.samples[v].pupil_px);
    }
    return {static_cast<int>((a.x() - origin.x()) / cell_px),
            std::min(static_cast<int>((b.x() - origin.x()) / cell_px), cols - 1),
            static_cast<int>((a.y() - origin.y()) / cell_px),
            std::min(static_cast<int>((b.y() - origin.y()) / cell_px), rows - 1)};
  }
};

/// A triangle of a triangulation spans a few grid cells; the index holds at most this many entries
/// a triangle (or a cell, and there are at most 4.5 cells a triangle), so its memory is bounded by
/// the file's size.
constexpr std::size_t kMaxCellsPerTriangle = 64;

void check(const GazeLut& lut, const std::string& source) {
  const auto fail = [&](const std::string& why) { throw InputError(source + ": " + why); };
  if (lut.eye != LutEye::kLeft && lut.eye != LutEye::kRight) fail("eye must be 0 (left) or 1 (right)");
  if (!(lut.wavelength_nm > 0.0) || !std::isfinite(lut.wavelength_nm))
    fail("wavelength_nm must be a positive number");
  if (lut.camera_px[0] == 0 || lut.camera_px[1] == 0 || lut.screen_px[0] == 0 || lut.screen_px[1] == 0)
    fail("camera and screen sizes must be positive");
  // Printed by `lut inspect` and kept in JSON: no terminal escapes, valid UTF-8.
  if (!is_printable_text(lut.sampling))
    fail("the sampling text " + core::quoted(lut.sampling) +
         " is not printable (a control character or invalid UTF-8)");
  if (lut.samples.size() < 3)
    fail("a table needs at least 3 samples, it has " + std::to_string(lut.samples.size()));
  if (lut.triangles.empty()) fail("a table needs at least 1 triangle");
  for (std::size_t i = 0; i < lut.samples.size(); ++i) {
    const GazeLutSample& s = lut.samples[i];
    if (!s.pupil_px.allFinite() || !s.screen_px.allFinite() || !s.view.allFinite())
      fail("sample " + std::to_string(i) + " has a value that is not a finite number");
    if (std::abs(s.view.norm() - 1.0) > kUnitTolerance)
      fail("sample " + std::to_string(i) +
           ": view is not a unit vector (|v| = " + std::to_string(s.view.norm()) + ")");
  }
  for (std::size_t t = 0; t < lut.triangles.size(); ++t) {
    const auto& tri = lut.triangles[t];
    for (std::uint32_t v : tri)
      if (v >= lut.samples.size())
        fail("triangle " + std::to_string(t) + " names sample " + std::to_string(v) + " of " +
             std::to_string(lut.samples.size()));
    const Eigen::Vector2d a = lut.samples[tri[1]].pupil_px - lut.samples[tri[0]].pupil_px,
                          b = lut.samples[tri[2]].pupil_px - lut.samples[tri[0]].pupil_px;
    if (a.x() * b.y() - a.y() * b.x() == 0.0) fail("triangle " + std::to_string(t) + " has no area");
  }
  // A triangulation's triangles do not overlap, so their areas sum to at most the samples' bounding
  // box (a relative 1e-9 for rounding). Copies of one triangle would pass every check above and make
  // the cell index grow as triangles × cells.
  const IndexGrid grid(lut);
  double area = 0.0;
  for (const auto& tri : lut.triangles) {
    const Eigen::Vector2d a = lut.samples[tri[1]].pupil_px - lut.samples[tri[0]].pupil_px,
                          b = lut.samples[tri[2]].pupil_px - lut.samples[tri[0]].pupil_px;
    area += 0.5 * std::abs(a.x() * b.y() - a.y() * b.x());
  }
  const double box = (grid.hi - grid.lo).prod();
  if (area > box * (1.0 + 1e-9))
    fail("the triangles overlap: their areas sum to " + core::format_number(area) +
         " px², more than the samples' bounding box (" + core::format_number(box) + " px²)");
  // Slivers that cross the whole table pass the checks above but would each fill a row of index cells.
  std::size_t entries = 0;
  for (const auto& tri : lut.triangles) {
    const std::array<int, 4> r = grid.cells_of(lut, tri);
    entries += static_cast<std::size_t>(r[1] - r[0] + 1) * static_cast<std::size_t>(r[3] - r[2] + 1);
  }
  if (entries > kMaxCellsPerTriangle * std::max(lut.triangles.size(), grid.cells()))
    fail("its " + std::to_string(lut.triangles.size()) + " triangles span " + std::to_string(entries) +
         " index cells in total, more than " + std::to_string(kMaxCellsPerTriangle) +
         " a triangle (slivers across the table; `lut build` makes triangles that span a few)");
}

}  // namespace

std::uint32_t crc32(const char* data, std::size_t n) {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) c = table[(c ^ static_cast<std::uint8_t>(data[i])) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

std::uint64_t headset_file_hash(const std::string& path) {
  core::require_regular_file(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot read the headset file");
  std::uint64_t h = core::kFnv1aOffset;
  std::array<char, 1 << 16> buffer;
  while (in.read(buffer.data(), buffer.size()) || in.gcount() > 0)
    h = core::fnv1a(std::string_view(buffer.data(), static_cast<size_t>(in.gcount())), h);
  // A read error (a directory opens, then fails to read) must not pass as a short file's hash.
  if (in.bad()) throw InputError(path + ": cannot read the headset file");
  return h;
}

std::string encode_gaze_lut(const GazeLut& lut) {
  check(lut, "gaze LUT");
  std::string out(kMagic, sizeof kMagic);
  put<std::uint32_t>(out, kVersion);
  put<std::uint32_t>(out, 0);  // the checksum, filled in below
  put<std::uint8_t>(out, static_cast<std::uint8_t>(lut.eye));
  for (int i = 0; i < 7; ++i) put<std::uint8_t>(out, 0);
  put<std::uint64_t>(out, lut.headset_hash);
  put<double>(out, lut.wavelength_nm);
  for (std::uint32_t v : lut.camera_px) put<std::uint32_t>(out, v);
  for (std::uint32_t v : lut.screen_px) put<std::uint32_t>(out, v);
  put<std::uint32_t>(out, static_cast<std::uint32_t>(lut.samples.size()));
  put<std::uint32_t>(out, static_cast<std::uint32_t>(lut.triangles.size()));
  put<std::uint32_t>(out, static_cast<std::uint32_t>(kUnits.size()));
  put<std::uint32_t>(out, static_cast<std::uint32_t>(lut.sampling.size()));
  out += kUnits;
  out += lut.sampling;
  for (const GazeLutSample& s : lut.samples)
    for (double v : {s.pupil_px.x(), s.pupil_px.y(), s.screen_px.x(), s.screen_px.y(), s.view.x(), s.view.y(),
                     s.view.z()})
      put<double>(out, v);
  for (const auto& tri : lut.triangles)
    for (std::uint32_t v : tri) put<std::uint32_t>(out, v);
  const std::uint32_t sum = crc32(out.data() + 16, out.size() - 16);
  for (int i = 0; i < 4; ++i)
    out[12 + static_cast<std::size_t>(i)] = static_cast<char>((sum >> (8 * i)) & 0xFFu);
  return out;
}

GazeLut decode_gaze_lut(const std::string& bytes, const std::string& source,
                        std::optional<std::uint64_t> expected_headset_hash) {
  const auto fail = [&](const std::string& why) { throw InputError(source + ": " + why); };
  const auto short_header = [&] {
    fail("truncated: " + std::to_string(bytes.size()) + " bytes, shorter than the header");
  };
  if (bytes.size() < sizeof kMagic) short_header();
  if (std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    fail("not a gaze LUT file (its first 8 bytes are not \"HMDGLUT\\0\")");
  if (bytes.size() < 12) short_header();
  const auto version = get<std::uint32_t>(bytes, 8);
  if (version != kVersion)
    fail("format version " + std::to_string(version) + ", this reader knows version " +
         std::to_string(kVersion));
  if (bytes.size() < kHeaderBytes) short_header();
  const auto samples = get<std::uint32_t>(bytes, 56), triangles = get<std::uint32_t>(bytes, 60);
  const auto units = get<std::uint32_t>(bytes, 64), text = get<std::uint32_t>(bytes, 68);
  const std::size_t expected = kHeaderBytes + static_cast<std::size_t>(units) +
                               static_cast<std::size_t>(text) + samples * kSampleBytes +
                               static_cast<std::size_t>(triangles) * kTriangleBytes;
  if (bytes.size() < expected)
    fail("truncated: " + std::to_string(bytes.size()) + " bytes, the header's counts need " +
         std::to_string(expected));
  if (bytes.size() > expected)
    fail(std::to_string(bytes.size() - expected) + " bytes after the end of the table");
  if (get<std::uint32_t>(bytes, 12) != crc32(bytes.data() + 16, bytes.size() - 16))
    fail("corrupt: the CRC-32 checksum does not match the contents");
  GazeLut lut;
  lut.eye = static_cast<LutEye>(get<std::uint8_t>(bytes, 16));
  lut.headset_hash = get<std::uint64_t>(bytes, 24);
  lut.wavelength_nm = get<double>(bytes, 32);
  lut.camera_px = {get<std::uint32_t>(bytes, 40), get<std::uint32_t>(bytes, 44)};
  lut.screen_px = {get<std::uint32_t>(bytes, 48), get<std::uint32_t>(bytes, 52)};
  std::size_t at = kHeaderBytes;
  if (const std::string u = bytes.substr(at, units); u != kUnits)
    fail("its units are " + core::quoted(u) + "; version " + std::to_string(kVersion) + " means \"" +
         std::string(kUnits) + "\"");
  at += units;
  lut.sampling = bytes.substr(at, text);
  at += text;
  lut.samples.resize(samples);
  for (GazeLutSample& s : lut.samples) {
    double v[7];
    for (double& x : v) {
      x = get<double>(bytes, at);
      at += 8;
    }
    s.pupil_px = {v[0], v[1]};
    s.screen_px = {v[2], v[3]};
    s.view = {v[4], v[5], v[6]};
  }
  lut.triangles.resize(triangles);
  for (auto& tri : lut.triangles)
    for (std::uint32_t& v : tri) {
      v = get<std::uint32_t>(bytes, at);
      at += 4;
    }
  check(lut, source);
  if (expected_headset_hash && *expected_headset_hash != lut.headset_hash)
    fail("built for headset " + hex(lut.headset_hash) + ", not for this headset (" +
         hex(*expected_headset_hash) + "); rebuild it with `hmdsim lut build`");
  return lut;
}

GazeLut read_gaze_lut(const std::string& path, std::optional<std::uint64_t> expected_headset_hash) {
  core::require_regular_file(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open the gaze LUT file");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return decode_gaze_lut(bytes, path, expected_headset_hash);
}

std::string gaze_lut_csv(const GazeLut& lut) {
  std::ostringstream out;
  out.precision(17);
  out << "# hmdsim gaze LUT, format version " << kVersion << " (" << kUnits << "); eye "
      << (lut.eye == LutEye::kLeft ? "left" : "right") << "; headset " << hex(lut.headset_hash)
      << "; wavelength_nm " << lut.wavelength_nm << "; camera " << lut.camera_px[0] << "x" << lut.camera_px[1]
      << " px; screen " << lut.screen_px[0] << "x" << lut.screen_px[1] << " px; sampling: " << lut.sampling
      << "\n";
  out << "kind,index,pupil_x_px,pupil_y_px,screen_x_px,screen_y_px,view_x,view_y,view_z\n";
  for (std::size_t i = 0; i < lut.samples.size(); ++i) {
    const GazeLutSample& s = lut.samples[i];
    out << "sample," << i << ',' << s.pupil_px.x() << ',' << s.pupil_px.y() << ',' << s.screen_px.x() << ','
        << s.screen_px.y() << ',' << s.view.x() << ',' << s.view.y() << ',' << s.view.z() << "\n";
  }
  out << "kind,index,sample_a,sample_b,sample_c\n";
  for (std::size_t t = 0; t < lut.triangles.size(); ++t)
    out << "triangle," << t << ',' << lut.triangles[t][0] << ',' << lut.triangles[t][1] << ','
        << lut.triangles[t][2] << "\n";
  return out.str();
}

GazeLutIndex::GazeLutIndex(GazeLut lut) : lut_(std::move(lut)) {
  check(lut_, "gaze LUT");
  const IndexGrid grid(lut_);
  origin_ = grid.origin;
  cell_px_ = grid.cell_px;
  cols_ = grid.cols;
  rows_ = grid.rows;
  std::vector<std::vector<std::uint32_t>> cells(grid.cells());
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> edge_uses;
  for (std::uint32_t t = 0; t < lut_.triangles.size(); ++t) {
    const auto& tri = lut_.triangles[t];
    const std::array<int, 4> r = grid.cells_of(lut_, tri);
    for (int y = r[2]; y <= r[3]; ++y)
      for (int x = r[0]; x <= r[1]; ++x)
        cells[static_cast<std::size_t>(y) * static_cast<std::size_t>(cols_) + static_cast<std::size_t>(x)]
            .push_back(t);
    for (int k = 0; k < 3; ++k)
      ++edge_uses[std::minmax(tri[static_cast<std::size_t>(k)], tri[static_cast<std::size_t>((k + 1) % 3)])];
  }
  cell_start_.push_back(0);
  for (const auto& c : cells) {
    cell_triangles_.insert(cell_triangles_.end(), c.begin(), c.end());
    cell_start_.push_back(static_cast<std::uint32_t>(cell_triangles_.size()));
  }
  for (const auto& [edge, uses] : edge_uses)
    if (uses == 1) boundary_.push_back({edge.first, edge.second});
}

std::size_t GazeLutIndex::index_bytes() const {
  return sizeof(std::uint32_t) * (cell_start_.size() + cell_triangles_.size()) +
         sizeof(boundary_[0]) * boundary_.size();
}

GazeLutIndex::Result GazeLutIndex::query(const Eigen::Vector2d& p) const {
  const Eigen::Vector2d cell = (p - origin_) / cell_px_;
  if (!p.allFinite()) throw InputError("gaze LUT query: the pupil position is not a finite number");
  if (cell.x() < 0.0 || cell.y() < 0.0 || cell.x() >= cols_ || cell.y() >= rows_) return at_boundary(p);
  const std::size_t c = static_cast<std::size_t>(cell.y()) * static_cast<std::size_t>(cols_) +
                        static_cast<std::size_t>(cell.x());
  for (std::uint32_t i = cell_start_[c]; i < cell_start_[c + 1]; ++i) {
    const auto& tri = lut_.triangles[cell_triangles_[i]];
    const GazeLutSample &s0 = lut_.samples[tri[0]], &s1 = lut_.samples[tri[1]], &s2 = lut_.samples[tri[2]];
    const Eigen::Vector2d e1 = s1.pupil_px - s0.pupil_px, e2 = s2.pupil_px - s0.pupil_px, d = p - s0.pupil_px;
    const double det = e1.x() * e2.y() - e1.y() * e2.x();
    const double u = (d.x() * e2.y() - d.y() * e2.x()) / det, v = (e1.x() * d.y() - e1.y() * d.x()) / det;
    // A point on a shared edge is inside either triangle; the tolerance covers rounding there.
    constexpr double kEdge = -1e-12;
    if (u >= kEdge && v >= kEdge && u + v <= 1.0 - kEdge) {
      const double w = 1.0 - u - v;
      return {w * s0.screen_px + u * s1.screen_px + v * s2.screen_px,
              (w * s0.view + u * s1.view + v * s2.view).normalized(), true};
    }
  }
  return at_boundary(p);
}

GazeLutIndex::Result GazeLutIndex::at_boundary(const Eigen::Vector2d& p) const {
  // The nearest point of the hull's edges, interpolated along that edge.
  double best = std::numeric_limits<double>::infinity();
  Result r;
  for (const auto& [i, j] : boundary_) {
    const GazeLutSample &a = lut_.samples[i], &b = lut_.samples[j];
    const Eigen::Vector2d e = b.pupil_px - a.pupil_px;
    const double t = std::clamp((p - a.pupil_px).dot(e) / e.squaredNorm(), 0.0, 1.0);
    const double d = (a.pupil_px + t * e - p).squaredNorm();
    if (d < best) {
      best = d;
      r.screen_px = (1.0 - t) * a.screen_px + t * b.screen_px;
      r.view = ((1.0 - t) * a.view + t * b.view).normalized();
    }
  }
  r.inside = false;
  return r;
}

}  // namespace hmd::gaze_lut
