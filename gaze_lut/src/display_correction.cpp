#include "hmd/gaze_lut/display_correction.hpp"

#include <algorithm>
#include <cctype>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>

#include <Eigen/LU>
#include <nlohmann/json.hpp>

#include "hmd/core/error.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/core/output.hpp"

namespace hmd::gaze_lut {
namespace {

constexpr const char* kFormat = "hmdsim.display-correction/1";
constexpr const char* kUvConvention =
    "u = (tan_x - tan(angle_left)) / (tan(angle_right) - tan(angle_left)), v = (tan(angle_up) - tan_y) / "
    "(tan(angle_up) - tan(angle_down)); tan_x = d.x / -d.z, tan_y = d.y / -d.z of the chief ray's direction d "
    "between the eye and the lens in the HMD frame; (0, 0) is the rendered view's top-left corner";
constexpr const char* kForwardLayout =
    "per gaze mesh, nodes row-major over aim y then aim x, uniform over aim_range (x from, x to, y from, "
    "y to; aims are the tangents x/-z, y/-z in the HMD frame of the chief ray leaving the pupil centre); "
    "per node for red, green, blue: display x, y where it lands (display coordinates), its view tangent x, y";
constexpr int kMaxGrid = kMaxCorrectionGrid;
constexpr int kMaxGazeSide = kMaxGazeSamplesAxis;
constexpr const char* kBase64 = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

double rounded(double x) { return std::round(x * 1e7) / 1e7; }

/// The gaze meshes' values: float32 little-endian, base64 (a 65 × 65 mesh is 135 KB of text
/// instead of about 300 KB of JSON numbers, and parses without a position per number).
std::string base64_floats(const std::vector<double>& values) {
  std::string bytes(values.size() * 4, '\0');
  for (size_t i = 0; i < values.size(); ++i) {
    const float f = static_cast<float>(values[i]);
    std::uint32_t u = 0;
    std::memcpy(&u, &f, 4);
    for (int k = 0; k < 4; ++k) bytes[4 * i + k] = static_cast<char>((u >> (8 * k)) & 0xFF);
  }
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    std::uint32_t v = static_cast<std::uint8_t>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) v |= static_cast<std::uint8_t>(bytes[i + 1]) << 8;
    if (i + 2 < bytes.size()) v |= static_cast<std::uint8_t>(bytes[i + 2]);
    out += kBase64[(v >> 18) & 63];
    out += kBase64[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? kBase64[(v >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kBase64[v & 63] : '=';
  }
  return out;
}

/// The inverse; false on a character outside the alphabet, bad padding or a wrong length.
bool floats_of_base64(const std::string& text, size_t count, std::vector<double>& values) {
  if (text.size() % 4 != 0) return false;
  std::string bytes;
  for (size_t i = 0; i < text.size(); i += 4) {
    std::uint32_t v = 0;
    int pad = 0;
    for (int k = 0; k < 4; ++k) {
      const char ch = text[i + k];
      if (ch == '=' && i + 4 == text.size() && k >= 2) {
        ++pad;
        v <<= 6;
        continue;
      }
      const char* at = ch == '\0' || pad ? nullptr : std::strchr(kBase64, ch);
      if (!at) return false;
      v = (v << 6) | static_cast<std::uint32_t>(at - kBase64);
    }
    bytes += static_cast<char>((v >> 16) & 0xFF);
    if (pad < 2) bytes += static_cast<char>((v >> 8) & 0xFF);
    if (pad < 1) bytes += static_cast<char>(v & 0xFF);
  }
  if (bytes.size() != count * 4) return false;
  values.resize(count);
  for (size_t i = 0; i < count; ++i) {
    std::uint32_t u = 0;
    for (int k = 0; k < 4; ++k) u |= static_cast<std::uint32_t>(static_cast<std::uint8_t>(bytes[4 * i + k])) << (8 * k);
    float f = 0.0f;
    std::memcpy(&f, &u, 4);
    values[i] = f;
  }
  return true;
}

/// Why a mesh is not usable, or empty.
std::string mesh_problem(const CorrectionMesh& m) {
  if (m.columns < 2 || m.rows < 2 || m.columns > kMaxGrid || m.rows > kMaxGrid)
    return "the grid must be 2 … " + std::to_string(kMaxGrid) + " vertices a side";
  for (const std::vector<double>* axis : {&m.xs, &m.ys}) {
    if (axis->size() != static_cast<size_t>(axis == &m.xs ? m.columns : m.rows))
      return "expected one display coordinate a column and a row";
    for (size_t i = 0; i < axis->size(); ++i)
      if (!((*axis)[i] >= 0.0 && (*axis)[i] <= 1.0) || (i > 0 && !((*axis)[i] > (*axis)[i - 1])))
        return "the vertices' display coordinates must increase strictly along each row and column, within 0 … 1";
  }
  const size_t n = static_cast<size_t>(m.columns) * m.rows;
  if (m.uv.size() != 6 * n) return "expected 6 texture coordinates a vertex";
  if (m.visible.size() != n) return "expected one visibility flag a vertex";
  for (double x : m.uv)
    if (!std::isfinite(x) || std::abs(x) > 1e3) return "a texture coordinate is not finite or beyond ±1000";
  for (std::uint8_t v : m.visible)
    if (v > 1) return "a visibility flag is not 0 or 1";
  return {};
}

std::vector<std::uint32_t> triangle_indices(int columns, int rows) {
  std::vector<std::uint32_t> idx;
  for (int j = 0; j + 1 < rows; ++j)
    for (int i = 0; i + 1 < columns; ++i) {
      const auto v = [&](int di, int dj) { return static_cast<std::uint32_t>((j + dj) * columns + i + di); };
      idx.insert(idx.end(), {v(0, 0), v(1, 0), v(1, 1), v(0, 0), v(1, 1), v(0, 1)});
    }
  return idx;
}

std::string correction_problem(const DisplayCorrection& c) {
  if (c.eye != "left" && c.eye != "right") return "/eye: expected \"left\" or \"right\"";
  if (!(c.display_mm[0] > 0 && c.display_mm[1] > 0 && c.display_px[0] > 0 && c.display_px[1] > 0))
    return "/display: the size and resolution must be positive";
  for (double w : c.wavelengths_nm)
    if (!(w >= 300.0 && w <= 2000.0)) return "/wavelengths_nm: each must lie within 300 … 2000 nm";
  const ViewFov& f = c.fov;
  if (!(f.angle_left > -1.5 && f.angle_left < f.angle_right && f.angle_right < 1.5 && f.angle_down > -1.5 &&
        f.angle_down < f.angle_up && f.angle_up < 1.5))
    return "/fov_rad: expected -1.5 < left < right < 1.5 and -1.5 < down < up < 1.5 (rad)";
  if (const std::string why = mesh_problem(c.mesh); !why.empty()) return "/mesh: " + why;
  const size_t g = c.gaze_yaw_deg.size() * c.gaze_pitch_deg.size();
  if (g == 0 ? !c.gaze_meshes.empty() || !c.gaze_yaw_deg.empty() || !c.gaze_pitch_deg.empty()
             : c.gaze_meshes.size() != g)
    return "/gaze: expected one mesh per (yaw, pitch) pair";
  for (const std::vector<double>* axis : {&c.gaze_yaw_deg, &c.gaze_pitch_deg}) {
    if (!axis->empty() && (axis->size() < 2 || axis->size() > kMaxGazeSide))
      return "/gaze: expected 2 … " + std::to_string(kMaxGazeSide) + " angles an axis";
    for (size_t i = 0; i < axis->size(); ++i)
      if (!(std::abs((*axis)[i]) <= 90.0) || (i > 0 && !((*axis)[i] > (*axis)[i - 1])))
        return "/gaze: the angles must be strictly increasing within ±90 deg";
  }
  for (const CorrectionMesh& m : c.gaze_meshes) {
    if (const std::string why = mesh_problem(m); !why.empty()) return "/gaze/meshes: " + why;
    if (m.xs != c.mesh.xs || m.ys != c.mesh.ys) return "/gaze/meshes: every mesh has the static mesh's grid";
  }
  const ForwardMaps& forward = c.gaze_forward;
  if (forward.nodes == 0 && forward.values.empty()) return {};
  if (c.gaze_meshes.empty()) return "/gaze/forward: forward maps come with gaze meshes";
  if (forward.nodes < 4 || forward.nodes > kMaxForwardNodes)
    return "/gaze/forward/nodes: expected 4 … " + std::to_string(kMaxForwardNodes) + " a side";
  const auto& r = forward.aim_range;
  if (!(std::abs(r[0]) <= 10.0 && std::abs(r[1]) <= 10.0 && std::abs(r[2]) <= 10.0 &&
        std::abs(r[3]) <= 10.0 && r[0] < r[1] && r[2] < r[3]))
    return "/gaze/forward/aim_range: expected x from < x to, y from < y to, within ±10 (tangents)";
  if (forward.values.size() != c.gaze_meshes.size())
    return "/gaze/forward/maps_f32le_base64: expected one map a gaze mesh";
  for (const std::vector<double>& m : forward.values) {
    if (m.size() != 12 * static_cast<size_t>(forward.nodes) * forward.nodes)
      return "/gaze/forward/maps_f32le_base64: expected 12 values a node";
    for (double x : m)
      if (!std::isfinite(x) || std::abs(x) > 1e3)
        return "/gaze/forward/maps_f32le_base64: a value is not finite or beyond ±1000";
  }
  return {};
}

/// The interval of a strictly increasing axis (2 or more values) holding x, clamped to the axis,
/// and the fraction of the way across it.
void along(const std::vector<double>& axis, double x, int& i, double& f) {
  x = std::clamp(x, axis.front(), axis.back());
  i = static_cast<int>(std::upper_bound(axis.begin(), axis.end(), x) - axis.begin()) - 1;
  i = std::clamp(i, 0, static_cast<int>(axis.size()) - 2);
  f = (x - axis[static_cast<size_t>(i)]) / (axis[static_cast<size_t>(i) + 1] - axis[static_cast<size_t>(i)]);
}

/// Interpolation along one axis (x clamped to it): the first node and the weights of the nodes
/// used, linearly (the interval's two ends) or by Lagrange through the (up to) 4 nodes nearest x.
struct Stencil {
  int first = 0, size = 0;
  std::array<double, 4> weight{};
  bool holds = true;  ///< its nodes hold x's interval (else it extrapolates from one side)
};
Stencil linear_stencil(const std::vector<double>& axis, double x) {
  Stencil s;
  double f = 0.0;
  along(axis, x, s.first, f);
  s.size = 2;
  s.weight = {1.0 - f, f, 0.0, 0.0};
  return s;
}
/// Lagrange weights at x through the `size` nodes from `first` on.
Stencil lagrange(const std::vector<double>& axis, double x, int first, int size) {
  Stencil s;
  s.first = first;
  s.size = size;
  const auto node = [&](int k) { return axis[static_cast<size_t>(s.first + k)]; };
  for (int k = 0; k < s.size; ++k) {
    double w = 1.0;
    for (int m = 0; m < s.size; ++m)
      if (m != k) w *= (x - node(m)) / (node(k) - node(m));
    s.weight[static_cast<size_t>(k)] = w;
  }
  return s;
}
/// The derivatives along x of a stencil's weights at x (0 beyond the axis, where reads are clamped).
std::array<double, 4> lagrange_slopes(const std::vector<double>& axis, const Stencil& s, double x) {
  std::array<double, 4> d{};
  if (x < axis.front() || x > axis.back()) return d;
  const auto node = [&](int k) { return axis[static_cast<size_t>(s.first + k)]; };
  for (int k = 0; k < s.size; ++k)
    for (int m = 0; m < s.size; ++m) {
      if (m == k) continue;
      double term = 1.0 / (node(k) - node(m));
      for (int l = 0; l < s.size; ++l)
        if (l != k && l != m) term *= (x - node(l)) / (node(k) - node(l));
      d[static_cast<size_t>(k)] += term;
    }
  return d;
}
Stencil lagrange_stencil(const std::vector<double>& axis, double x) {
  int i = 0;
  double f = 0.0;
  along(axis, x, i, f);
  const int size = std::min(4, static_cast<int>(axis.size()));
  return lagrange(axis, std::clamp(x, axis.front(), axis.back()), std::clamp(i - 1, 0, static_cast<int>(axis.size()) - size),
                  size);
}
/// The Lagrange stencils of up to 4 nodes worth trying at x (clamped to the axis), best first:
/// those that hold x's interval (4, 3, then 2 nodes; of one size the one centred nearest x first),
/// then those that reach x from one side only, ending at the interval's nearer end, else at its
/// farther (4, 3, 2, then 1 node: extrapolation over less than the interval).
std::vector<Stencil> stencils_around(const std::vector<double>& axis, double x) {
  int i = 0;
  double f = 0.0;
  along(axis, x, i, f);
  x = std::clamp(x, axis.front(), axis.back());
  const int n = static_cast<int>(axis.size());
  std::vector<Stencil> out;
  for (int size = std::min(4, n); size >= 2; --size) {
    std::vector<int> firsts;
    for (int first = std::max(0, i + 2 - size); first <= i && first + size <= n; ++first) firsts.push_back(first);
    const auto off_centre = [&](int first) { return std::abs(first + 0.5 * (size - 1) - (i + f)); };
    std::stable_sort(firsts.begin(), firsts.end(), [&](int a, int b) { return off_centre(a) < off_centre(b); });
    for (int first : firsts) out.push_back(lagrange(axis, x, first, size));
  }
  const bool low_nearer = f <= 0.5;
  for (int size = std::min(4, n - 1); size >= 1; --size)
    for (const bool low : {low_nearer, !low_nearer}) {
      const int first = low ? i + 1 - size : i + 1;  // ends at node i, or starts at node i + 1
      if (first < 0 || first + size > n) continue;
      out.push_back(lagrange(axis, x, first, size));
      out.back().holds = false;
    }
  return out;
}

}  // namespace

Eigen::Vector2d ViewFov::uv_of_tangent(const Eigen::Vector2d& t) const {
  const double l = std::tan(angle_left), r = std::tan(angle_right), u = std::tan(angle_up), d = std::tan(angle_down);
  return {(t.x() - l) / (r - l), (u - t.y()) / (u - d)};
}

Eigen::Vector2d ViewFov::tangent_of_uv(const Eigen::Vector2d& uv) const {
  const double l = std::tan(angle_left), r = std::tan(angle_right), u = std::tan(angle_up), d = std::tan(angle_down);
  return {l + uv.x() * (r - l), u - uv.y() * (u - d)};
}

Eigen::Vector2d CorrectionMesh::at(int column, int row, int channel) const {
  const size_t k = 6 * (static_cast<size_t>(row) * columns + column) + 2 * channel;
  return {uv[k], uv[k + 1]};
}

Eigen::Vector2d PanotoolsFit::tangent(const Eigen::Vector2d& display_mm, int channel) const {
  const Eigen::Vector2d p = (display_mm - centre_mm) / normalization_radius_mm;
  const double r = p.norm();
  return tangent_of_centre + tangent_scale * aberration[static_cast<size_t>(channel)] *
                                 (((a * r + b) * r + c) * r + d) * p;
}

MeshCell locate_cell(const CorrectionMesh& m, const Eigen::Vector2d& display) {
  MeshCell c;
  along(m.xs, display.x(), c.column, c.fx);
  along(m.ys, display.y(), c.row, c.fy);
  return c;
}

namespace {

/// Where a display point falls in a grid, for either read (every mesh of a file shares the grid).
struct MeshRead {
  bool cubic = false;
  MeshCell cell;      ///< the linear read's
  Stencil sx, sy;     ///< the cubic read's
};
MeshRead mesh_read(const CorrectionMesh& m, const Eigen::Vector2d& display, bool cubic) {
  MeshRead r;
  r.cubic = cubic;
  if (cubic) {
    r.sx = lagrange_stencil(m.xs, display.x());
    r.sy = lagrange_stencil(m.ys, display.y());
  } else {
    r.cell = locate_cell(m, display);
  }
  return r;
}
/// Whether any corner of a cell is seen through the lens.
bool corner_seen(const CorrectionMesh& m, const MeshCell& cell) {
  const auto seen = [&](int i, int j) { return m.visible[static_cast<size_t>(j) * m.columns + i] != 0; };
  return seen(cell.column, cell.row) || seen(cell.column + 1, cell.row) || seen(cell.column, cell.row + 1) ||
         seen(cell.column + 1, cell.row + 1);
}
/// Whether every vertex the cubic read `r` weighs is seen through the lens.
bool read_seen(const CorrectionMesh& m, const MeshRead& r) {
  for (int b = 0; b < r.sy.size; ++b)
    for (int a = 0; a < r.sx.size; ++a)
      if (!m.visible[static_cast<size_t>(r.sy.first + b) * m.columns + static_cast<size_t>(r.sx.first + a)])
        return false;
  return true;
}
Eigen::Vector2d value(const CorrectionMesh& m, const MeshRead& r, int channel) {
  if (r.cubic) {
    Eigen::Vector2d out = Eigen::Vector2d::Zero();
    for (int b = 0; b < r.sy.size; ++b) {
      Eigen::Vector2d row = Eigen::Vector2d::Zero();
      for (int a = 0; a < r.sx.size; ++a)
        row += r.sx.weight[static_cast<size_t>(a)] * m.at(r.sx.first + a, r.sy.first + b, channel);
      out += r.sy.weight[static_cast<size_t>(b)] * row;
    }
    return out;
  }
  const int i = r.cell.column, j = r.cell.row;
  const double fx = r.cell.fx, fy = r.cell.fy;
  const Eigen::Vector2d v00 = m.at(i, j, channel), v10 = m.at(i + 1, j, channel), v11 = m.at(i + 1, j + 1, channel),
                        v01 = m.at(i, j + 1, channel);
  // The cell's triangles (0,0)-(1,0)-(1,1) and (0,0)-(1,1)-(0,1), as the file's indices; linear in
  // the display inside each (the cell's corners are the display points of its vertices).
  return fx >= fy ? Eigen::Vector2d(v00 + fx * (v10 - v00) + fy * (v11 - v10))
                  : Eigen::Vector2d(v00 + fy * (v01 - v00) + fx * (v11 - v01));
}

}  // namespace

Eigen::Vector2d interpolate_mesh(const CorrectionMesh& m, const Eigen::Vector2d& display, int channel) {
  return value(m, mesh_read(m, display, false), channel);
}

Eigen::Vector2d interpolate_mesh_cubic(const CorrectionMesh& m, const Eigen::Vector2d& display, int channel) {
  return value(m, mesh_read(m, display, true), channel);
}

std::string encode_display_correction(const DisplayCorrection& c) {
  if (const std::string why = correction_problem(c); !why.empty())
    throw InputError("display correction: " + why);
  const CorrectionMesh& m = c.mesh;
  std::vector<double> vertices;
  vertices.reserve(8 * m.visible.size());
  for (int j = 0; j < m.rows; ++j)
    for (int i = 0; i < m.columns; ++i) {
      vertices.push_back(rounded(2.0 * m.xs[static_cast<size_t>(i)] - 1.0));
      vertices.push_back(rounded(1.0 - 2.0 * m.ys[static_cast<size_t>(j)]));
      for (int k = 0; k < 6; ++k) vertices.push_back(rounded(m.uv[6 * (static_cast<size_t>(j) * m.columns + i) + k]));
    }
  char hash[17];
  std::snprintf(hash, sizeof hash, "%016" PRIx64, c.headset_hash);
  const PanotoolsFit& p = c.panotools;
  nlohmann::json gaze = nlohmann::json::object();
  if (!c.gaze_meshes.empty()) {
    nlohmann::json meshes = nlohmann::json::array();
    for (const CorrectionMesh& g : c.gaze_meshes)
      meshes.push_back({{"uv_f32le_base64", base64_floats(g.uv)}, {"visible", g.visible}});
    gaze = {{"optical_axis_yaw_deg", c.gaze_yaw_deg}, {"optical_axis_pitch_deg", c.gaze_pitch_deg}, {"meshes", meshes}};
    if (const ForwardMaps& f = c.gaze_forward; f.nodes > 0) {
      nlohmann::json maps = nlohmann::json::array();
      for (const std::vector<double>& values : f.values) maps.push_back(base64_floats(values));
      gaze["forward"] = {{"nodes", f.nodes},
                         {"aim_range", f.aim_range},
                         {"layout", kForwardLayout},
                         {"maps_f32le_base64", maps}};
    }
  }
  const nlohmann::json doc = {
      {"format", kFormat},
      {"eye", c.eye},
      {"headset_hash", hash},
      {"display", {{"size_mm", c.display_mm}, {"resolution_px", c.display_px}}},
      {"wavelengths_nm", c.wavelengths_nm},
      {"fov_rad",
       {{"angle_left", c.fov.angle_left}, {"angle_right", c.fov.angle_right}, {"angle_up", c.fov.angle_up},
        {"angle_down", c.fov.angle_down}}},
      {"uv_convention", kUvConvention},
      {"mesh",
       {{"columns", m.columns},
        {"rows", m.rows},
        {"vertex_layout", "x_ndc, y_ndc (display, y up), u_red, v_red, u_green, v_green, u_blue, v_blue"},
        {"vertices", vertices},
        {"visible", m.visible},
        {"indices", triangle_indices(m.columns, m.rows)}}},
      {"panotools",
       {{"k", {p.a, p.b, p.c, p.d}},
        {"aberration", p.aberration},
        {"centre_mm", {p.centre_mm.x(), p.centre_mm.y()}},
        {"normalization_radius_mm", p.normalization_radius_mm},
        {"tangent_of_centre", {p.tangent_of_centre.x(), p.tangent_of_centre.y()}},
        {"tangent_scale", p.tangent_scale},
        {"rms_arcmin", p.rms_arcmin},
        {"max_arcmin", p.max_arcmin}}},
      {"gaze", gaze}};
  return doc.dump(1) + "\n";
}

DisplayCorrection decode_display_correction(const std::string& text, const std::string& source) {
  const core::JsonDocument doc = core::JsonDocument::from_text(text, source);
  core::ObjectReader r(doc, "");
  if (r.string("format") != kFormat) r.fail("format", std::string("expected \"") + kFormat + "\"");
  DisplayCorrection c;
  c.eye = r.string("eye");
  if (c.eye != "left" && c.eye != "right") r.fail("eye", "expected \"left\" or \"right\"");
  const std::string hash = r.string("headset_hash");
  c.headset_hash = std::strtoull(hash.c_str(), nullptr, 16);
  if (hash.size() != 16 || !std::all_of(hash.begin(), hash.end(), [](char ch) { return std::isxdigit(static_cast<unsigned char>(ch)) != 0; }))
    r.fail("headset_hash", "expected 16 hexadecimal digits");
  const auto fixed = [](core::ObjectReader& o, const std::string& key, size_t n) {
    const std::vector<double> v = o.numbers(key);
    if (v.size() != n) o.fail(key, "expected " + std::to_string(n) + " numbers");
    return v;
  };
  r.value("display");
  core::ObjectReader d(doc, r.child("display"));
  const std::vector<double> mm = fixed(d, "size_mm", 2), px = fixed(d, "resolution_px", 2);
  d.finish();
  for (int k = 0; k < 2; ++k) {
    c.display_mm[k] = mm[k];
    if (!(px[k] >= 1 && px[k] <= 65536 && px[k] == std::floor(px[k])))
      d.fail("resolution_px", "expected whole numbers within 1 … 65536");
    c.display_px[k] = static_cast<int>(px[k]);
  }
  const std::vector<double> w = fixed(r, "wavelengths_nm", 3);
  std::copy(w.begin(), w.end(), c.wavelengths_nm.begin());
  r.value("fov_rad");
  core::ObjectReader f(doc, r.child("fov_rad"));
  c.fov = {f.number("angle_left"), f.number("angle_right"), f.number("angle_up"), f.number("angle_down")};
  f.finish();
  r.string("uv_convention");
  r.value("mesh");
  core::ObjectReader m(doc, r.child("mesh"));
  const auto count = [](core::ObjectReader& o, const std::string& key, int lo, int hi) {
    const int v = o.integer_or(key, -1);
    if (v < lo || v > hi) o.fail(key, "expected a whole number within " + std::to_string(lo) + " … " + std::to_string(hi));
    return v;
  };
  c.mesh.columns = count(m, "columns", 2, kMaxGrid);
  c.mesh.rows = count(m, "rows", 2, kMaxGrid);
  m.string("vertex_layout");
  const size_t n = static_cast<size_t>(c.mesh.columns) * c.mesh.rows;
  const std::vector<double> vertices = fixed(m, "vertices", 8 * n);
  for (size_t v = 0; v < n; ++v)
    for (int k = 0; k < 6; ++k) c.mesh.uv.push_back(vertices[8 * v + 2 + k]);
  // The grid's coordinates: x by column, y by row (a tensor grid; mesh_problem checks the order).
  for (int i = 0; i < c.mesh.columns; ++i) c.mesh.xs.push_back(0.5 * (vertices[8 * static_cast<size_t>(i)] + 1.0));
  for (int j = 0; j < c.mesh.rows; ++j)
    c.mesh.ys.push_back(0.5 * (1.0 - vertices[8 * static_cast<size_t>(j) * c.mesh.columns + 1]));
  for (size_t v = 0; v < n; ++v)
    if (vertices[8 * v] != vertices[8 * (v % c.mesh.columns)] ||
        vertices[8 * v + 1] != vertices[8 * (v - v % c.mesh.columns) + 1])
      m.fail("vertices", "the vertices must form a grid: one x a column and one y a row");
  const auto flags = [&](core::ObjectReader& o, const std::string& key) {
    const std::vector<double> v = fixed(o, key, n);
    std::vector<std::uint8_t> out;
    for (double x : v) {
      if (x != 0.0 && x != 1.0) o.fail(key, "expected 0 or 1 for each vertex");
      out.push_back(static_cast<std::uint8_t>(x));
    }
    return out;
  };
  c.mesh.visible = flags(m, "visible");
  const std::vector<double> indices = m.numbers("indices");
  const std::vector<std::uint32_t> expected = triangle_indices(c.mesh.columns, c.mesh.rows);
  if (indices.size() != expected.size() || !std::equal(indices.begin(), indices.end(), expected.begin()))
    m.fail("indices", "expected the grid's two triangles a cell, split from top-left to bottom-right");
  m.finish();
  r.value("panotools");
  core::ObjectReader p(doc, r.child("panotools"));
  const std::vector<double> k = fixed(p, "k", 4), ab = fixed(p, "aberration", 3), centre = fixed(p, "centre_mm", 2),
                            t0 = fixed(p, "tangent_of_centre", 2);
  c.panotools.a = k[0];
  c.panotools.b = k[1];
  c.panotools.c = k[2];
  c.panotools.d = k[3];
  std::copy(ab.begin(), ab.end(), c.panotools.aberration.begin());
  c.panotools.centre_mm = {centre[0], centre[1]};
  c.panotools.normalization_radius_mm = p.number("normalization_radius_mm");
  if (!(c.panotools.normalization_radius_mm > 0)) p.fail("normalization_radius_mm", "expected a positive length");
  c.panotools.tangent_of_centre = {t0[0], t0[1]};
  c.panotools.tangent_scale = p.number("tangent_scale");
  c.panotools.rms_arcmin = p.number("rms_arcmin");
  c.panotools.max_arcmin = p.number("max_arcmin");
  p.finish();
  r.value("gaze");
  core::ObjectReader g(doc, r.child("gaze"));
  if (g.has("meshes")) {
    c.gaze_yaw_deg = g.numbers("optical_axis_yaw_deg");
    c.gaze_pitch_deg = g.numbers("optical_axis_pitch_deg");
    const nlohmann::json& meshes = g.value("meshes");
    if (!meshes.is_array() || meshes.size() != c.gaze_yaw_deg.size() * c.gaze_pitch_deg.size())
      g.fail("meshes", "expected an array of one mesh per (yaw, pitch) pair");
    for (size_t i = 0; i < meshes.size(); ++i) {
      core::ObjectReader e(doc, g.child("meshes") + "/" + std::to_string(i));
      CorrectionMesh gm;
      gm.columns = c.mesh.columns;
      gm.rows = c.mesh.rows;
      gm.xs = c.mesh.xs;
      gm.ys = c.mesh.ys;
      if (!floats_of_base64(e.string("uv_f32le_base64"), 6 * n, gm.uv))
        e.fail("uv_f32le_base64", "expected base64 of " + std::to_string(6 * n) + " little-endian float32 values");
      gm.visible = flags(e, "visible");
      e.finish();
      c.gaze_meshes.push_back(std::move(gm));
    }
    if (g.has("forward")) {
      g.value("forward");
      core::ObjectReader fr(doc, g.child("forward"));
      ForwardMaps& fw = c.gaze_forward;
      fw.nodes = count(fr, "nodes", 4, kMaxForwardNodes);
      const std::vector<double> range = fixed(fr, "aim_range", 4);
      std::copy(range.begin(), range.end(), fw.aim_range.begin());
      fr.string("layout");
      const nlohmann::json& maps = fr.value("maps_f32le_base64");
      if (!maps.is_array() || maps.size() != c.gaze_meshes.size())
        fr.fail("maps_f32le_base64", "expected an array of one map a gaze mesh");
      const size_t values = 12 * static_cast<size_t>(fw.nodes) * fw.nodes;
      for (const nlohmann::json& map : maps) {
        fw.values.emplace_back();
        if (!map.is_string() || !floats_of_base64(map.get<std::string>(), values, fw.values.back()))
          fr.fail("maps_f32le_base64",
                  "expected base64 of " + std::to_string(values) + " little-endian float32 values a map");
      }
      fr.finish();
    }
  }
  g.finish();
  r.finish();
  if (const std::string why = correction_problem(c); !why.empty()) throw InputError(source + ": " + why);
  return c;
}

DisplayCorrection read_display_correction(const std::string& path) {
  return decode_display_correction(core::read_file(path), path);
}

DisplayCorrectionQuery::DisplayCorrectionQuery(DisplayCorrection correction, MeshInterpolation interpolation)
    : c_(std::move(correction)), interpolation_(interpolation) {
  if (const std::string why = correction_problem(c_); !why.empty()) throw InputError("display correction: " + why);
  const ForwardMaps& f = c_.gaze_forward;
  for (int k = 0; k < f.nodes; ++k) {
    aim_xs_.push_back(f.aim_range[0] + (f.aim_range[1] - f.aim_range[0]) * k / (f.nodes - 1));
    aim_ys_.push_back(f.aim_range[2] + (f.aim_range[3] - f.aim_range[2]) * k / (f.nodes - 1));
  }
}

std::array<Eigen::Vector2d, 3> DisplayCorrectionQuery::uv(const Eigen::Vector2d& display) const {
  if (!display.allFinite()) throw InputError("display correction query: the display point is not finite");
  const MeshRead r = mesh_read(c_.mesh, display, interpolation_ == MeshInterpolation::kCubic);
  return {value(c_.mesh, r, 0), value(c_.mesh, r, 1), value(c_.mesh, r, 2)};
}

std::array<Eigen::Vector2d, 3> DisplayCorrectionQuery::uv(const Eigen::Vector2d& display, double yaw_deg,
                                                          double pitch_deg) const {
  if (!display.allFinite() || !std::isfinite(yaw_deg) || !std::isfinite(pitch_deg))
    throw InputError("display correction query: the display point or gaze is not finite");
  if (c_.gaze_meshes.empty())
    throw InputError("display correction query: the file has no gaze meshes (hmdsim distortion --gaze-samples)");
  // The gaze grid's nodes around the gaze (clamped to the grid) and their weights: the cell's two
  // a side, linearly; cubically, the 4 nearest whose meshes all see the display point. A mesh's
  // values where its pose does not see the point are only continued from the seen ones
  // (docs/distortion.md), and any weight on them would carry their error: where some of the 4 × 4
  // do not see it, the forward maps are inverted, and without them the blend takes fewer nodes
  // (3 or 2 a side, else one side's only, where the lens's fold has moved over the point).
  const size_t ny = c_.gaze_yaw_deg.size();
  Stencil sy = linear_stencil(c_.gaze_yaw_deg, yaw_deg), sp = linear_stencil(c_.gaze_pitch_deg, pitch_deg);
  bool whole = true;     // the 4 × 4 (or as many as the grid has) all see the point
  bool reached = false;  // a mesh of the gaze's own cell sees it
  const MeshRead r = mesh_read(c_.mesh, display, interpolation_ == MeshInterpolation::kCubic);
  const auto mesh_at = [&](int yaw, int pitch) -> const CorrectionMesh& {
    return c_.gaze_meshes[static_cast<size_t>(pitch) * ny + static_cast<size_t>(yaw)];
  };
  if (interpolation_ == MeshInterpolation::kCubic) {
    const std::vector<Stencil> yaws = stencils_around(c_.gaze_yaw_deg, yaw_deg),
                               pitches = stencils_around(c_.gaze_pitch_deg, pitch_deg);
    const auto all_seen = [&](const Stencil& y, const Stencil& p) {
      for (int b = 0; b < p.size; ++b)
        for (int a = 0; a < y.size; ++a)
          if (!read_seen(mesh_at(y.first + a, p.first + b), r)) return false;
      return true;
    };
    // Merit: holding the gaze on an axis outweighs any number of nodes; then the more nodes.
    const auto merit = [](const Stencil& y, const Stencil& p) {
      return 8 * (y.holds + p.holds) + y.size + p.size;
    };
    whole = all_seen(yaws.front(), pitches.front());
    if (whole) {
      sy = yaws.front();
      sp = pitches.front();
    } else {
      const MeshCell cell = locate_cell(c_.mesh, display);
      for (int b = 0; b < 2; ++b)  // sy, sp: still the gaze's cell
        for (int a = 0; a < 2; ++a)
          reached = reached || corner_seen(mesh_at(sy.first + a, sp.first + b), cell);
      int best = 0;
      for (const Stencil& y : yaws)
        for (const Stencil& p : pitches)
          if (merit(y, p) > best && all_seen(y, p)) {
            best = merit(y, p);
            sy = y;
            sp = p;
          }
    }
  }
  std::array<Eigen::Vector2d, 3> out{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  for (int b = 0; b < sp.size; ++b)
    for (int a = 0; a < sy.size; ++a) {
      const CorrectionMesh& m = mesh_at(sy.first + a, sp.first + b);
      const double w = sp.weight[static_cast<size_t>(b)] * sy.weight[static_cast<size_t>(a)];
      for (int ch = 0; ch < 3; ++ch) out[static_cast<size_t>(ch)] += w * value(m, r, ch);
    }
  // Inverted only where the gaze's own cell reaches the point: elsewhere it is past the lens's
  // reach for this gaze too (no chief ray to invert for), and the blend is only a continuation.
  if (!whole && reached && c_.gaze_forward.nodes > 0) invert(display, yaw_deg, pitch_deg, out);
  return out;
}

void DisplayCorrectionQuery::invert(const Eigen::Vector2d& display, double yaw_deg, double pitch_deg,
                                    std::array<Eigen::Vector2d, 3>& uv) const {
  const ForwardMaps& f = c_.gaze_forward;
  const size_t ny = c_.gaze_yaw_deg.size(), nodes = static_cast<size_t>(f.nodes);
  const Stencil gy = lagrange_stencil(c_.gaze_yaw_deg, yaw_deg),
                gp = lagrange_stencil(c_.gaze_pitch_deg, pitch_deg);
  // The forward maps blended for the gaze and read cubically at an aim, one colour's: (display x,
  // y, tangent x, y) and its derivatives along the aim's x and y (0 beyond the maps' range, where
  // the read is clamped to their edge).
  struct Read {
    Eigen::Vector4d value = Eigen::Vector4d::Zero(), dx = Eigen::Vector4d::Zero(),
                    dy = Eigen::Vector4d::Zero();
  };
  const auto at = [&](const Eigen::Vector2d& aim, int channel) {
    const Stencil ax = lagrange_stencil(aim_xs_, aim.x()), ay = lagrange_stencil(aim_ys_, aim.y());
    const std::array<double, 4> sx = lagrange_slopes(aim_xs_, ax, aim.x()),
                                sy = lagrange_slopes(aim_ys_, ay, aim.y());
    Read r;
    for (int b = 0; b < gp.size; ++b)
      for (int a = 0; a < gy.size; ++a) {
        const double* m =
            f.values[static_cast<size_t>(gp.first + b) * ny + static_cast<size_t>(gy.first + a)].data();
        const double w = gp.weight[static_cast<size_t>(b)] * gy.weight[static_cast<size_t>(a)];
        for (int q = 0; q < ay.size; ++q)
          for (int k = 0; k < ax.size; ++k) {
            const size_t node = static_cast<size_t>(ay.first + q) * nodes + static_cast<size_t>(ax.first + k);
            const Eigen::Map<const Eigen::Vector4d> v(m + 12 * node + 4 * static_cast<size_t>(channel));
            const size_t uk = static_cast<size_t>(k), uq = static_cast<size_t>(q);
            r.value += (w * ax.weight[uk] * ay.weight[uq]) * v;
            r.dx += (w * sx[uk] * ay.weight[uq]) * v;
            r.dy += (w * ax.weight[uk] * sy[uq]) * v;
          }
      }
    return r;
  };
  // Damped Newton's method for the aim where `part` (0: the display point, 2: the view tangent) of
  // a colour's read is `target`. The display map folds at the lens's edge: its steps are at most a
  // node long (a long step from a far start could cross the fold to its other branch), and a
  // search that stops halving its residual after 3 steps fails (the point is past the fold).
  const double reach = std::max(aim_xs_[1] - aim_xs_[0], aim_ys_[1] - aim_ys_[0]);
  const auto newton = [&](int channel, int part, const Eigen::Vector2d& target, Eigen::Vector2d aim,
                          double tolerance) -> std::optional<Eigen::Vector2d> {
    Read now = at(aim, channel);
    double last = 0.0;
    Eigen::Vector2d r = now.value.segment<2>(part) - target;
    for (int it = 0; it < 30; ++it) {
      if (r.norm() <= tolerance) return aim;
      if (part == 0 && it >= 3 && r.norm() > 0.5 * last) return std::nullopt;
      last = r.norm();
      Eigen::Matrix2d j;
      j << now.dx.segment<2>(part), now.dy.segment<2>(part);
      if (!(std::abs(j.determinant()) > 1e-12)) return std::nullopt;
      Eigen::Vector2d step = j.inverse() * r;
      if (part == 0 && step.norm() > reach) step *= reach / step.norm();
      double s = 1.0;
      for (; s > 1e-3; s *= 0.5) {
        const Read next = at(aim - s * step, channel);
        const Eigen::Vector2d rn = next.value.segment<2>(part) - target;
        if (rn.norm() < r.norm()) {
          aim -= s * step;
          now = next;
          r = rn;
          break;
        }
      }
      if (!(s > 1e-3)) return std::nullopt;
    }
    return std::nullopt;
  };
  // The start: green's aim whose view tangent is the blend's guess (that map is nearly affine), to
  // 1e-6; then each colour's aim that lands on the display point, to 1e-10 of the display (a few
  // nm), red and blue from green's.
  const Eigen::Vector2d centre(0.5 * (f.aim_range[0] + f.aim_range[1]),
                               0.5 * (f.aim_range[2] + f.aim_range[3]));
  const Eigen::Vector2d start = newton(1, 2, c_.fov.tangent_of_uv(uv[1]), centre, 1e-6).value_or(centre);
  const std::optional<Eigen::Vector2d> green = newton(1, 0, display, start, 1e-10);
  if (!green) return;  // past the fold for this gaze: no chief ray reaches the point
  for (int ch : {1, 0, 2})
    if (const auto aim = ch == 1 ? green : newton(ch, 0, display, *green, 1e-10))
      uv[static_cast<size_t>(ch)] = c_.fov.uv_of_tangent(at(*aim, ch).value.tail<2>());
}

}  // namespace hmd::gaze_lut
