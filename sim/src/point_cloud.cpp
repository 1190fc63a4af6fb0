#include "hmd/sim/point_cloud.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include "hmd/core/error.hpp"
#include "hmd/core/output.hpp"
#include "hmd/core/random.hpp"

namespace hmd::sim {
namespace {

std::string extension_of(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

void check_finite(const std::string& path, const Vec3& p, size_t index) {
  if (!p.allFinite())
    throw InputError(path + ": point " + std::to_string(index) + " has a non-finite coordinate");
}

std::vector<Vec3> read_xyz(const std::string& path, std::istream& in) {
  std::vector<Vec3> out;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    if (line.find_first_not_of(" \t\r,") == std::string::npos) continue;
    for (char& c : line) c = c == ',' ? ' ' : c;
    std::istringstream fields(line);
    Vec3 p;
    if (!(fields >> p.x() >> p.y() >> p.z()))
      throw InputError(path + ":" + std::to_string(number) + ": expected three numbers x y z (mm)");
    check_finite(path, p, out.size());
    out.push_back(p);
  }
  return out;
}

/// Bytes of a PLY scalar type, 0 when unknown.
int ply_size(const std::string& type) {
  if (type == "char" || type == "uchar" || type == "int8" || type == "uint8") return 1;
  if (type == "short" || type == "ushort" || type == "int16" || type == "uint16") return 2;
  if (type == "int" || type == "uint" || type == "float" || type == "int32" || type == "uint32" ||
      type == "float32")
    return 4;
  if (type == "double" || type == "float64") return 8;
  return 0;
}

struct PlyProperty {
  std::string name, type;
};

/// Refuses, before the vertices are allocated, a vertex count the bytes after the header cannot hold
/// (a binary vertex takes the sum of its property sizes, an ASCII one at least a digit and a separator a
/// property), a binary body of another size when no other element follows, and a binary header over a
/// text body.
void check_body_size(const std::string& path, std::istream& in, const std::string& format,
                     const std::vector<PlyProperty>& props, size_t vertices, bool later_elements) {
  const std::streamoff start = in.tellg();
  in.seekg(0, std::ios::end);
  const std::streamoff end = in.tellg();
  in.seekg(start);
  if (start < 0 || end < start || !in) throw InputError(path + ": cannot measure the PLY body");
  const auto body = static_cast<size_t>(end - start);
  size_t per_vertex = 0;
  for (const PlyProperty& p : props) per_vertex += format == "ascii" ? 2 : static_cast<size_t>(ply_size(p.type));
  const std::string declared = "the header declares " + std::to_string(vertices) + " vertices (element vertex)";
  if (vertices > body / per_vertex)
    throw InputError(path + ": truncated: " + declared + ", more than the " + std::to_string(body) +
                     " bytes after the header can hold");
  if (format == "ascii") return;
  // A binary body of float or double values is all printable text with vanishing probability.
  std::string head(std::min<size_t>(body, 256), '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  in.seekg(start);
  const bool text = !head.empty() && head.find_first_not_of("0123456789+-.eE \t\r\n") == std::string::npos &&
                    head.find('\n') != std::string::npos;
  if (text) throw InputError(path + ": the header says binary_little_endian but the body is text (format ascii?)");
  if (!later_elements && body != vertices * per_vertex)
    throw InputError(path + ": " + declared + " of " + std::to_string(per_vertex) + " bytes, but " +
                     std::to_string(body) + " bytes follow the header");
}

std::vector<Vec3> read_ply(const std::string& path, std::istream& in) {
  std::string line;
  std::getline(in, line);
  if (line.rfind("ply", 0) != 0) throw InputError(path + ": not a PLY file (no \"ply\" magic line)");
  std::string format;
  size_t vertices = 0;
  bool in_vertex = false, vertex_seen = false;
  bool later_elements = false;  // a non-empty element (faces, say) after the vertices
  std::vector<PlyProperty> props;
  for (int number = 2;; ++number) {
    if (!std::getline(in, line)) throw InputError(path + ": the PLY header has no end_header");
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream words(line);
    std::string word;
    words >> word;
    const std::string where = path + ":" + std::to_string(number) + ": ";
    if (word == "format") {
      words >> format;
      if (format != "ascii" && format != "binary_little_endian")
        throw InputError(where + "PLY format " + format +
                         " is not supported (ascii or binary_little_endian)");
    } else if (word == "element") {
      std::string name, rest;
      long long count = -1;
      words >> name >> count;
      if (count < 0 || words.fail() || (words >> rest))
        throw InputError(where + "bad element line (expected: element NAME COUNT)");
      in_vertex = name == "vertex";
      if (in_vertex) {
        if (vertex_seen) throw InputError(where + "a second vertex element");
        vertices = static_cast<size_t>(count);
        vertex_seen = true;
      } else if (!vertex_seen) {
        throw InputError(where + "the vertex element must come first");
      } else {
        later_elements |= count > 0;
      }
    } else if (word == "property" && in_vertex) {
      PlyProperty p;
      words >> p.type >> p.name;
      if (p.type == "list") throw InputError(where + "a list property on vertices is not supported");
      if (ply_size(p.type) == 0) throw InputError(where + "unknown property type " + p.type);
      props.push_back(p);
    } else if (word == "end_header") {
      break;
    }
  }
  int ix = -1, iy = -1, iz = -1;
  for (size_t i = 0; i < props.size(); ++i) {
    if (props[i].name == "x") ix = static_cast<int>(i);
    if (props[i].name == "y") iy = static_cast<int>(i);
    if (props[i].name == "z") iz = static_cast<int>(i);
  }
  if (format.empty()) throw InputError(path + ": the PLY header has no format line");
  if (ix < 0 || iy < 0 || iz < 0)
    throw InputError(path + ": the vertex element has no x, y and z properties");
  for (const int i : {ix, iy, iz})
    if (ply_size(props[i].type) < 4 || props[i].type.find("int") != std::string::npos)
      throw InputError(path + ": vertex " + props[i].name + " must be float or double");
  check_body_size(path, in, format, props, vertices, later_elements);
  std::vector<Vec3> out(vertices);
  for (size_t v = 0; v < vertices; ++v) {
    std::array<double, 3> xyz{};
    if (format == "ascii") {
      if (!std::getline(in, line))
        throw InputError(path + ": truncated: " + std::to_string(v) + " of " + std::to_string(vertices) +
                         " vertices");
      std::istringstream values(line);
      for (size_t i = 0; i < props.size(); ++i) {
        double value = 0;
        if (!(values >> value))
          throw InputError(path + ": vertex " + std::to_string(v) + ": fewer values than the header's " +
                           std::to_string(props.size()) + " properties");
        if (static_cast<int>(i) == ix) xyz[0] = value;
        if (static_cast<int>(i) == iy) xyz[1] = value;
        if (static_cast<int>(i) == iz) xyz[2] = value;
      }
      std::string extra;
      if (values >> extra)
        throw InputError(path + ": vertex " + std::to_string(v) + ": more values than the header's " +
                         std::to_string(props.size()) + " properties");
    } else {
      for (size_t i = 0; i < props.size(); ++i) {
        char bytes[8];
        const int n = ply_size(props[i].type);
        if (!in.read(bytes, n))
          throw InputError(path + ": truncated: " + std::to_string(v) + " of " + std::to_string(vertices) +
                           " vertices");
        double value = 0;
        if (n == 4) {
          float f;
          std::memcpy(&f, bytes, 4);
          value = f;
        } else if (n == 8) {
          std::memcpy(&value, bytes, 8);
        }
        if (static_cast<int>(i) == ix) xyz[0] = value;
        if (static_cast<int>(i) == iy) xyz[1] = value;
        if (static_cast<int>(i) == iz) xyz[2] = value;
      }
    }
    out[v] = Vec3(xyz[0], xyz[1], xyz[2]);
    check_finite(path, out[v], v);
  }
  if (!later_elements && format == "ascii") {
    while (std::getline(in, line))
      if (line.find_first_not_of(" \t\r") != std::string::npos)
        throw InputError(path + ": more vertex lines than the header's " + std::to_string(vertices) +
                         " (element vertex)");
  }
  return out;
}

}  // namespace

std::vector<Vec3> read_point_cloud(const std::string& path) {
  const std::string ext = extension_of(path);
  core::require_regular_file(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open the point cloud");
  std::vector<Vec3> out;
  if (ext == ".ply")
    out = read_ply(path, in);
  else if (ext == ".xyz" || ext == ".txt")
    out = read_xyz(path, in);
  else
    throw InputError(path + ": unknown point-cloud extension (expected .ply, .xyz or .txt)");
  if (out.empty()) throw InputError(path + ": the point cloud has no points");
  return out;
}

void write_point_cloud(const std::string& path, const std::vector<Vec3>& points) {
  const std::string ext = extension_of(path);
  std::string text;
  if (ext == ".ply") {
    text = "ply\nformat ascii 1.0\ncomment hmdsim lens scan, mm\nelement vertex " +
           std::to_string(points.size()) +
           "\nproperty double x\nproperty double y\nproperty double z\nend_header\n";
  } else if (ext != ".xyz" && ext != ".txt") {
    throw InputError(path + ": unknown point-cloud extension (expected .ply, .xyz or .txt)");
  }
  char line[96];
  for (const Vec3& p : points) {
    std::snprintf(line, sizeof line, "%.9f %.9f %.9f\n", p.x(), p.y(), p.z());
    text += line;
  }
  core::write_file_atomically(path, text);
}

std::string LensScanOptions::validate() const {
  if (points < 100 || points > 10000000) return "points must lie within 100 … 10^7";
  if (!(noise_um >= 0.0 && noise_um <= 1000.0)) return "noise_um must lie within 0 … 1000";
  if (holes < 0 || holes > 100) return "holes must lie within 0 … 100";
  if (!(hole_radius_mm >= 0.0 && hole_radius_mm < 100.0)) return "hole_radius_mm must lie within 0 … 100";
  return "";
}

std::vector<Vec3> scan_lens(const Lens& lens, const LensScanOptions& o) {
  if (const std::string why = o.validate(); !why.empty()) throw InputError("lens scan: " + why);
  const optics::System& sys = lens.optics;
  const int n_surfaces = static_cast<int>(sys.surfaces.size());
  core::Rng holes_rng(o.seed, 0x401E5ull);
  // Hole centres: on a random surface at a random place of its aperture (lens frame x, y).
  std::vector<std::pair<int, optics::Vec2>> holes;
  for (int h = 0; h < o.holes; ++h) {
    const int s = static_cast<int>(holes_rng.uniform() * n_surfaces);
    const double ap = optics::aperture_outer_radius(sys.surfaces[s].surface.aperture);
    const double r = ap * std::sqrt(holes_rng.uniform()), phi = 2 * std::numbers::pi * holes_rng.uniform();
    holes.emplace_back(s, optics::Vec2(r * std::cos(phi), r * std::sin(phi)));
  }
  std::vector<Vec3> out;
  for (int i = 0; i < o.points; ++i) {
    core::Rng rng(o.seed, static_cast<std::uint64_t>(i));
    const int s = i % n_surfaces;
    const optics::Surface& surf = sys.surfaces[s].surface;
    const double ap = optics::aperture_outer_radius(surf.aperture);
    const double r = ap * std::sqrt(rng.uniform()), phi = 2 * std::numbers::pi * rng.uniform();
    const optics::Vec2 xy(r * std::cos(phi), r * std::sin(phi));
    bool in_hole = false;
    for (const auto& [hs, centre] : holes)
      in_hole = in_hole || (hs == s && (xy - centre).norm() < o.hole_radius_mm);
    if (in_hole) continue;
    const Vec3 p_in_lens(xy.x(), xy.y(), sys.vertex_z(s) + optics::sag(surf.shape, r * r));
    const Vec3 noise = 1e-3 * o.noise_um * Vec3(rng.normal(), rng.normal(), rng.normal());
    out.push_back(lens.hmd_from_lens * p_in_lens + noise);
  }
  return out;
}

}  // namespace hmd::sim
