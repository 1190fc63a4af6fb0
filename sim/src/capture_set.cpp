#include "hmd/sim/capture_set.hpp"

#include <cstdio>
#include <filesystem>

#include "hmd/optics/error.hpp"
#include "hmd/sim/image_io.hpp"
#include "hmd/sim/json_reader.hpp"
#include "hmd/sim/output.hpp"

namespace hmd::sim {

namespace fs = std::filesystem;

nlohmann::json target_json(const PlanarTarget& t) {
  nlohmann::json j = {{"pattern", t.kind_name()}, {"grid", {t.columns, t.rows}}, {"pitch_mm", t.pitch}};
  if (t.kind == PlanarTarget::Kind::circles) j["circle_radius_mm"] = t.circle_radius;
  return j;
}

nlohmann::json camera_json(const optics::Camera& c) {
  const optics::Distortion& d = c.distortion;
  return {{"resolution_px", {c.width, c.height}},
          {"intrinsics", {{"fx", c.fx}, {"fy", c.fy}, {"cx", c.cx}, {"cy", c.cy}}},
          {"distortion", {{"k1", d.k1}, {"k2", d.k2}, {"k3", d.k3}, {"p1", d.p1}, {"p2", d.p2}}}};
}

nlohmann::json pose_json(const Pose& pose) {
  nlohmann::json rows = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) rows.push_back({pose.linear()(i, 0), pose.linear()(i, 1), pose.linear()(i, 2)});
  const optics::Vec3& t = pose.translation();
  return {{"rotation", rows}, {"translation_mm", {t.x(), t.y(), t.z()}}};
}

CaptureManifest read_capture_manifest(const std::string& dir_or_file) {
  const fs::path file =
      fs::is_directory(dir_or_file) ? fs::path(dir_or_file) / "capture.json" : fs::path(dir_or_file);
  if (!fs::exists(file))
    throw InputError(file.string() +
                     ": no capture manifest (a capture set is a directory with capture.json)");
  const JsonDocument doc = JsonDocument::from_file(file.string());
  ObjectReader r(doc, "");
  if (r.string("format") != kCaptureFormat)
    r.fail("format", std::string("expected \"") + kCaptureFormat + "\"");
  CaptureManifest m;
  m.file = file.string();
  m.step = r.string("step");
  if (m.step != "camera") r.fail("step", "unknown step \"" + m.step + "\" (known: camera)");
  r.value("target");
  ObjectReader t(doc, r.child("target"));
  const std::string pattern = t.string("pattern");
  if (pattern != "checkerboard" && pattern != "circles")
    t.fail("pattern", "expected \"checkerboard\" or \"circles\"");
  m.target.kind = PlanarTarget::parse_kind(pattern);
  const std::vector<double> grid = t.numbers("grid");
  if (grid.size() != 2 || grid[0] != std::floor(grid[0]) || grid[1] != std::floor(grid[1]))
    t.fail("grid", "expected [columns, rows], two whole numbers");
  m.target.columns = static_cast<int>(grid[0]);
  m.target.rows = static_cast<int>(grid[1]);
  m.target.pitch = t.number("pitch_mm");
  if (m.target.kind == PlanarTarget::Kind::circles) m.target.circle_radius = t.number("circle_radius_mm");
  if (const std::string why = m.target.validate(); !why.empty()) t.fail("grid", why);
  t.finish();
  const nlohmann::json& images = r.value("images");
  if (!images.is_array() || images.empty()) r.fail("images", "expected a non-empty array of file names");
  for (size_t i = 0; i < images.size(); ++i) {
    if (!images[i].is_string()) r.fail("images", "entry " + std::to_string(i) + " is not a file name");
    m.images.push_back((file.parent_path() / images[i].get<std::string>()).string());
  }
  if (r.has("truth")) m.truth = r.value("truth");
  for (const std::string key : {"headset", "overrides", "seed"})
    if (r.has(key)) r.value(key);
  r.finish();
  return m;
}

CaptureManifest write_camera_captures(const Scene& scene, const PlanarTarget& target, int views,
                                      std::uint64_t seed, const std::string& dir,
                                      const std::function<void(int, int)>& progress) {
  if (const std::string why = target.validate(); !why.empty()) throw InputError("capture camera: " + why);
  if (views < 3 || views > 1000) throw InputError("--views: expected 3 to 1000 views");
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw InputError(dir + ": cannot create the capture directory (" + ec.message() + ")");
  const std::vector<Pose> poses = calibration_views(scene.camera.intrinsics, target, views, seed);
  CaptureManifest m;
  m.file = (fs::path(dir) / "capture.json").string();
  m.step = "camera";
  m.target = target;
  nlohmann::json names = nlohmann::json::array(), truth_poses = nlohmann::json::array();
  const int bits = scene.camera.sensor.bits;
  for (int v = 0; v < views; ++v) {
    char name[32];
    std::snprintf(name, sizeof name, "view_%02d.png", v);
    const SensorImage img = capture_target(scene.camera, scene.wavelength_nm, target, poses[v],
                                           seed * 7919u + static_cast<std::uint64_t>(v));
    const std::string path = (fs::path(dir) / name).string();
    if (bits == 8) {
      write_png8(path, img.width, img.height, std::vector<std::uint8_t>(img.dn.begin(), img.dn.end()));
    } else {
      std::vector<std::uint16_t> scaled(img.dn);
      for (std::uint16_t& x : scaled) x = static_cast<std::uint16_t>(x << (16 - bits));
      write_png16(path, img.width, img.height, scaled);
    }
    m.images.push_back(path);
    names.push_back(name);
    truth_poses.push_back(pose_json(poses[v]));
    if (progress) progress(v + 1, views);
  }
  m.truth = {{"camera", camera_json(scene.camera.intrinsics)}, {"camera_from_target", truth_poses}};
  const nlohmann::json doc = {
      {"format", kCaptureFormat},      {"step", "camera"}, {"headset", scene.file}, {"seed", seed},
      {"target", target_json(target)}, {"images", names},  {"truth", m.truth}};
  write_file_atomically(m.file, doc.dump(2) + "\n");
  return m;
}

}  // namespace hmd::sim
