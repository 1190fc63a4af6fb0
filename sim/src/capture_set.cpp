#include "hmd/sim/capture_set.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "hmd/core/error.hpp"
#include "hmd/core/image_io.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/core/output.hpp"
#include "hmd/sim/renderer.hpp"
#include "hmd/sim/sensor.hpp"
#include "hmd/sim/system_file.hpp"

namespace hmd::sim {

namespace fs = std::filesystem;

nlohmann::json target_json(const PlanarTarget& t) {
  nlohmann::json j = {{"pattern", t.kind_name()}, {"grid", {t.columns, t.rows}}, {"pitch_mm", t.pitch}};
  if (t.kind == PlanarTarget::Kind::circles) j["circle_radius_mm"] = t.circle_radius;
  return j;
}

namespace {

/// The target (and for the placed steps its placement) of a manifest.
void read_target(const core::JsonDocument& doc, core::ObjectReader& r, CaptureManifest& m) {
  r.value("target");
  core::ObjectReader t(doc, r.child("target"));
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
}

}  // namespace

CaptureManifest read_capture_manifest(const std::string& dir_or_file) {
  std::error_code ec;
  const fs::path file =
      fs::is_directory(dir_or_file, ec) ? fs::path(dir_or_file) / "capture.json" : fs::path(dir_or_file);
  if (!fs::exists(file, ec))
    throw InputError(file.string() +
                     ": no capture manifest (a capture set is a directory with capture.json)");
  const core::JsonDocument doc = core::JsonDocument::from_file(file.string());
  core::ObjectReader r(doc, "");
  if (r.string("format") != kCaptureFormat)
    r.fail("format", std::string("expected \"") + kCaptureFormat + "\"");
  CaptureManifest m;
  m.file = file.string();
  m.step = r.string("step");
  if (m.step != "camera" && m.step != "camera-pose" && m.step != "mirror" && m.step != "ior" &&
      m.step != "lens-holder" && m.step != "eye" && m.step != "gaze")
    r.fail("step",
           "unknown step \"" + m.step + "\" (known: camera, camera-pose, mirror, ior, lens-holder, eye, gaze)");
  if (m.step == "eye") {
    // Optional for real sets: their loop may not record its steps.
    m.registration = r.has("registration") ? r.value("registration") : nlohmann::json::array();
    if (!m.registration.is_array()) r.fail("registration", "expected an array of steps");
    if (r.has("converged")) {
      const nlohmann::json& converged = r.value("converged");
      if (!converged.is_boolean()) r.fail("converged", "expected true or false");
      m.converged = converged.get<bool>();
    }
  }
  if (m.step == "ior") {
    r.value("bench");
    core::ObjectReader b(doc, r.child("bench"));
    m.wavelength_nm = b.number("wavelength_nm");
    m.camera_distance = b.number("camera_distance_mm");
    m.ring_radii = b.numbers("ring_radii_mm");
    m.pattern_distances = b.numbers("pattern_distances_mm");
    b.finish();
    IorBench check;
    check.camera_distance = m.camera_distance;
    check.ring_radii = m.ring_radii;
    check.camera = optics::Camera::from_diagonal_fov(640, 480, 1.0);
    for (const double d : m.pattern_distances) {
      check.pattern_distance = d;
      if (const std::string why = check.validate(); !why.empty()) b.fail("ring_radii_mm", why);
    }
    if (!(m.wavelength_nm > 0.0)) b.fail("wavelength_nm", "must be > 0");
  }
  if (m.step == "camera-pose" || m.step == "mirror") {
    r.value("target_placement");
    core::ObjectReader placement(doc, r.child("target_placement"));
    const std::string frame = placement.string("frame");
    const std::string want = m.step == "mirror" ? "mirror" : "hmd";
    if (frame != want)
      placement.fail("frame", "a " + m.step + " set places its target in the " + want + " frame");
    m.target_placement = read_pose(doc, r.child("target_placement"));
    for (const char* key : {"rotation", "translation_mm"}) placement.value(key);
    placement.finish();
  }
  if (m.step == "gaze") {
    const nlohmann::json& targets = r.value("fixations_px");
    if (!targets.is_array()) r.fail("fixations_px", "expected an array of [x, y] display points");
    for (std::size_t i = 0; i < targets.size() && i <= kMaxCaptureImages; ++i) {
      const nlohmann::json& t = targets[i];
      if (!t.is_array() || t.size() != 2 || !t[0].is_number() || !t[1].is_number())
        r.fail("fixations_px", "entry " + std::to_string(i) + " is not an [x, y] pair of numbers");
      m.fixations_px.emplace_back(t[0].get<double>(), t[1].get<double>());
      if (!m.fixations_px.back().allFinite())
        r.fail("fixations_px", "entry " + std::to_string(i) + " is not finite");
    }
  }
  if (m.step != "ior" && m.step != "lens-holder" && m.step != "eye" && m.step != "gaze") read_target(doc, r, m);
  const nlohmann::json& images = r.value("images");
  if (!images.is_array() || images.empty()) r.fail("images", "expected a non-empty array of file names");
  if (images.size() > kMaxCaptureImages)
    r.fail("images", std::to_string(images.size()) + " images, more than the " + std::to_string(kMaxCaptureImages) +
                         " a capture set may name");
  for (size_t i = 0; i < images.size(); ++i) {
    if (!images[i].is_string()) r.fail("images", "entry " + std::to_string(i) + " is not a file name");
    m.images.push_back((file.parent_path() / images[i].get<std::string>()).string());
    if (const std::string why = core::outside_folder_reason(m.images.back(), m.file); !why.empty())
      r.fail("images", "entry " + std::to_string(i) + ": " + why);
  }
  if (m.step == "ior" && m.pattern_distances.size() != m.images.size())
    r.fail("images", "expected one image per entry of /bench/pattern_distances_mm");
  if (m.step == "gaze" && m.fixations_px.size() != m.images.size())
    r.fail("images", "expected one image per entry of /fixations_px");
  if (r.has("truth")) m.truth = r.value("truth");
  for (const std::string key : {"headset", "overrides", "seed", "exposure_ms"})
    if (r.has(key)) r.value(key);
  r.finish();
  return m;
}

namespace {

/// Writes a sensor image as an 8-bit PNG, or 16-bit with the value scaled to full range.
void write_sensor_png(const std::string& path, const SensorImage& img) {
  if (img.bits == 8) {
    core::write_png8(path, img.width, img.height, std::vector<std::uint8_t>(img.dn.begin(), img.dn.end()));
  } else {
    std::vector<std::uint16_t> scaled(img.dn);
    for (std::uint16_t& x : scaled) x = static_cast<std::uint16_t>(x << (16 - img.bits));
    core::write_png16(path, img.width, img.height, scaled);
  }
}

void make_directory(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw InputError(dir + ": cannot create the capture directory (" + ec.message() + ")");
}

}  // namespace

CaptureManifest write_camera_captures(const Scene& scene, const PlanarTarget& target, int views,
                                      std::uint64_t seed, const std::string& dir,
                                      const std::function<void(int, int)>& progress) {
  if (const std::string why = target.validate(); !why.empty()) throw InputError("capture camera: " + why);
  if (views < 3 || views > 1000) throw ParameterError("views", "expected 3 to 1000 views");
  make_directory(dir);
  const std::vector<Pose> poses = calibration_views(scene.camera.intrinsics, target, views, seed);
  CaptureManifest m;
  m.file = (fs::path(dir) / "capture.json").string();
  m.step = "camera";
  m.target = target;
  nlohmann::json names = nlohmann::json::array(), truth_poses = nlohmann::json::array();
  for (int v = 0; v < views; ++v) {
    char name[32];
    std::snprintf(name, sizeof name, "view_%02d.png", v);
    const SensorImage img = capture_target(scene.camera, scene.wavelength_nm, target, poses[v],
                                           seed * 7919u + static_cast<std::uint64_t>(v));
    const std::string path = (fs::path(dir) / name).string();
    write_sensor_png(path, img);
    m.images.push_back(path);
    names.push_back(name);
    truth_poses.push_back(pose_json(poses[v]));
    if (progress) progress(v + 1, views);
  }
  m.truth = {{"camera", camera_json(scene.camera.intrinsics)}, {"camera_from_target", truth_poses}};
  const nlohmann::json doc = {
      {"format", kCaptureFormat},      {"step", "camera"}, {"headset", core::path_from_file(scene.file, m.file)}, {"seed", seed},
      {"target", target_json(target)}, {"images", names},  {"truth", m.truth}};
  core::write_file_atomically(m.file, doc.dump(2) + "\n");
  return m;
}

CaptureManifest write_placed_target_captures(const Scene& scene, PlanarTarget target, const std::string& step,
                                             int frames, std::uint64_t seed, const std::string& dir) {
  if (step != "camera-pose" && step != "mirror")
    throw InputError("unknown placed-target step " + core::quoted(step));
  if (frames < 1 || frames > 100) throw ParameterError("frames", "expected 1 to 100 frames");
  // The surface the target is fixed to, and the target's frame on it: x along the surface's x, z into
  // the surface (the camera sees the printed side from −z), so y = z × x.
  const Pose hmd_from_surface =
      step == "mirror" ? scene.mirror.hmd_from_mirror : scene.display.hmd_from_display;
  const Pose& hmd_from_camera = scene.camera.hmd_from_camera;
  const Vec3 n = hmd_from_surface.linear().col(2), origin = hmd_from_camera.translation();
  const Vec3 axis = hmd_from_camera.linear().col(2);
  const double along = (hmd_from_surface.translation() - origin).dot(n) / axis.dot(n);
  if (!(along > 0.0))
    throw InputError("capture " + step + ": the camera does not look at the " +
                     (step == "mirror" ? "mirror" : "display"));
  const Vec3 hit = origin + along * axis;
  const optics::Camera& cam = scene.camera.intrinsics;
  // The board's width in pitches (PlanarTarget::extent): squares and border round the corners.
  const int pitches = target.columns + (target.kind == PlanarTarget::Kind::checkerboard ? 3 : 1);
  if (target.pitch <= 0.0)
    target.pitch = std::max(0.05, std::round(0.5 * cam.width * along / (cam.fx * pitches) / 0.05) * 0.05);
  if (target.circle_radius <= 0.0) target.circle_radius = 0.28 * target.pitch;
  if (const std::string why = target.validate(); !why.empty())
    throw InputError("capture " + step + ": " + why);
  Pose hmd_from_target = Pose::Identity();
  const Vec3 x = hmd_from_surface.linear().col(0), z = -n;
  hmd_from_target.linear() << x, z.cross(x), z;
  const std::array<double, 4> e = target.extent();
  hmd_from_target.translation() =
      hit - hmd_from_target.linear() * Vec3(0.5 * (e[0] + e[1]), 0.5 * (e[2] + e[3]), 0.0);
  const Pose camera_from_target = hmd_from_camera.inverse() * hmd_from_target;
  for (const double px : {e[0], e[1]})
    for (const double py : {e[2], e[3]}) {
      const std::optional<optics::Vec2> q = cam.project(camera_from_target * Vec3(px, py, 0.0));
      if (!q || !cam.contains(*q))
        throw InputError("capture " + step + ": the " + target.describe() + " at " +
                         core::format_number(target.pitch) +
                         " mm pitch does not fit in the camera's view (use a smaller --pitch-mm or --grid)");
    }
  make_directory(dir);
  CaptureManifest m;
  m.file = (fs::path(dir) / "capture.json").string();
  m.step = step;
  m.target = target;
  m.target_placement = step == "mirror" ? hmd_from_surface.inverse() * hmd_from_target : hmd_from_target;
  nlohmann::json names = nlohmann::json::array();
  for (int f = 0; f < frames; ++f) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%02d.png", f);
    const std::string path = (fs::path(dir) / name).string();
    write_sensor_png(path, capture_target(scene.camera, scene.wavelength_nm, target, camera_from_target,
                                          seed * 7919u + static_cast<std::uint64_t>(f)));
    m.images.push_back(path);
    names.push_back(name);
  }
  m.truth = {{"camera", camera_json(cam)}, {"hmd_from_camera", pose_json(hmd_from_camera)}};
  if (step == "mirror") m.truth["hmd_from_mirror"] = pose_json(scene.mirror.hmd_from_mirror);
  nlohmann::json placement = pose_json(m.target_placement);
  placement["frame"] = step == "mirror" ? "mirror" : "hmd";
  const nlohmann::json doc = {{"format", kCaptureFormat},
                              {"step", step},
                              {"headset", core::path_from_file(scene.file, m.file)},
                              {"seed", seed},
                              {"target", target_json(target)},
                              {"target_placement", placement},
                              {"images", names},
                              {"truth", m.truth}};
  core::write_file_atomically(m.file, doc.dump(2) + "\n");
  return m;
}

CaptureManifest write_lens_holder_captures(const Scene& scene, int frames, int spp, std::uint64_t seed,
                                           const std::string& dir,
                                           const std::function<void(int, int)>& progress) {
  if (frames < 1 || frames > 100) throw ParameterError("frames", "expected 1 to 100 frames");
  if (scene.ring_lights.positions_in_hmd.empty())
    throw InputError(scene.file +
                     ": headset.ring_lights: the headset has no LEDs to light the reflective ring");
  Scene lit = scene;
  lit.ring_lights.on = true;
  lit.leds.on = false;
  lit.display.on = false;
  RenderOptions options;
  options.spp = spp;
  options.seed = seed;
  if (const std::string why = options.validate(); !why.empty()) throw ParameterError("spp", why);
  make_directory(dir);
  const RenderResult r = render(lit, options, progress);
  std::vector<float> sorted(r.radiance);
  const size_t at = static_cast<size_t>(0.995 * static_cast<double>(sorted.size() - 1));
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(at), sorted.end());
  const double full_scale_e = lit.camera.sensor.full_well_e / lit.camera.sensor.gain;
  const double e_now = sorted[at] * electrons_per_radiance(lit.camera.sensor, lit.wavelength_nm);
  if (!(e_now > 0.0)) throw InputError("capture lens-holder: the ring lights light nothing the camera sees");
  lit.camera.sensor.exposure_ms *= 0.75 * full_scale_e / e_now;
  CaptureManifest m;
  m.file = (fs::path(dir) / "capture.json").string();
  m.step = "lens-holder";
  nlohmann::json names = nlohmann::json::array();
  for (int f = 0; f < frames; ++f) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%02d.png", f);
    const std::string path = (fs::path(dir) / name).string();
    write_sensor_png(path, expose(lit, r.radiance, seed * 7919u + static_cast<std::uint64_t>(f)));
    m.images.push_back(path);
    names.push_back(name);
  }
  m.truth = {{"hmd_from_lens", pose_json(scene.lens.hmd_from_lens)},
             {"camera", camera_json(scene.camera.intrinsics)}};
  const nlohmann::json doc = {{"format", kCaptureFormat},
                              {"step", "lens-holder"},
                              {"headset", core::path_from_file(scene.file, m.file)},
                              {"seed", seed},
                              {"exposure_ms", lit.camera.sensor.exposure_ms},
                              {"images", names},
                              {"truth", m.truth}};
  core::write_file_atomically(m.file, doc.dump(2) + "\n");
  return m;
}

namespace {

/// Writes frame k as DIR/<prefix>_NN.png into `m` (its paths) and returns their names.
nlohmann::json write_frames(const std::vector<SensorImage>& frames, const std::string& prefix, const std::string& dir,
                            CaptureManifest& m) {
  nlohmann::json names = nlohmann::json::array();
  for (size_t k = 0; k < frames.size(); ++k) {
    char number[16];
    std::snprintf(number, sizeof number, "_%02d.png", static_cast<int>(k));
    const std::string name = prefix + number;
    const std::string path = (fs::path(dir) / name).string();
    write_sensor_png(path, frames[k]);
    m.images.push_back(path);
    names.push_back(name);
  }
  return names;
}

}  // namespace

CaptureManifest write_eye_captures(const Scene& scene, const std::vector<SensorImage>& frames,
                                   const nlohmann::json& registration, bool converged,
                                   const nlohmann::json& truth, std::uint64_t seed, const std::string& dir) {
  if (frames.empty()) throw InputError("capture eye: the registration produced no frame");
  make_directory(dir);
  CaptureManifest m;
  m.file = (fs::path(dir) / "capture.json").string();
  m.step = "eye";
  m.registration = registration;
  m.converged = converged;
  m.truth = truth;
  const nlohmann::json names = write_frames(frames, "step", dir, m);
  const nlohmann::json doc = {{"format", kCaptureFormat}, {"step", "eye"},
                              {"headset", core::path_from_file(scene.file, m.file)},    {"seed", seed},
                              {"images", names},          {"registration", registration},
                              {"converged", converged},   {"truth", truth}};
  core::write_file_atomically(m.file, doc.dump(2) + "\n");
  return m;
}

CaptureManifest write_gaze_captures(const Scene& scene, const std::vector<SensorImage>& frames,
                                    const std::vector<optics::Vec2>& targets_px, const nlohmann::json& truth,
                                    std::uint64_t seed, const std::string& dir) {
  if (frames.empty() || frames.size() != targets_px.size())
    throw InputError("capture gaze: expected one frame per fixation target");
  make_directory(dir);
  CaptureManifest m;
  m.file = (fs::path(dir) / "capture.json").string();
  m.step = "gaze";
  m.fixations_px = targets_px;
  m.truth = truth;
  const nlohmann::json names = write_frames(frames, "fixation", dir, m);
  nlohmann::json targets = nlohmann::json::array();
  for (const optics::Vec2& t : targets_px) targets.push_back({t.x(), t.y()});
  const nlohmann::json doc = {{"format", kCaptureFormat},
                              {"step", "gaze"},
                              {"headset", core::path_from_file(scene.file, m.file)},
                              {"seed", seed},
                              {"images", names},
                              {"fixations_px", targets},
                              {"truth", truth}};
  core::write_file_atomically(m.file, doc.dump(2) + "\n");
  return m;
}

CaptureManifest write_ior_captures(const Scene& scene, double wavelength_nm,
                                   const std::vector<double>& distances, double camera_distance,
                                   std::uint64_t seed, const std::string& dir) {
  if (distances.empty()) throw ParameterError("distances_mm", "give at least one pattern distance");
  if (distances.size() > kMaxCaptureImages)
    throw ParameterError("distances_mm", "at most " + std::to_string(kMaxCaptureImages) +
                                             " pattern distances (an image each)");
  if (const std::string why = wavelength_problem(scene.lens.optics, wavelength_nm); !why.empty())
    throw ParameterError("wavelength_nm", why);
  CaptureManifest m;
  m.step = "ior";
  m.wavelength_nm = wavelength_nm;
  m.camera_distance = camera_distance;
  m.pattern_distances = distances;
  IorBench bench;
  bench.camera = scene.camera.intrinsics;
  bench.camera_distance = camera_distance;
  m.ring_radii = bench.ring_radii;
  for (const double d : distances) {
    bench.pattern_distance = d;
    if (const std::string why = bench.validate(); !why.empty()) throw InputError("capture ior: " + why);
  }
  make_directory(dir);
  m.file = (fs::path(dir) / "capture.json").string();
  const optics::Chain chain = bench_lens(scene.lens.optics, wavelength_nm);
  nlohmann::json names = nlohmann::json::array();
  for (size_t k = 0; k < distances.size(); ++k) {
    bench.pattern_distance = distances[k];
    char name[32];
    std::snprintf(name, sizeof name, "distance_%02d.png", static_cast<int>(k));
    const std::string path = (fs::path(dir) / name).string();
    write_sensor_png(path, capture_ior_view(bench, scene.lens.optics, chain, scene.camera.sensor,
                                            wavelength_nm, seed * 7919u + k));
    m.images.push_back(path);
    names.push_back(name);
  }
  const double truth_n = scene.lens.optics.surfaces[0].medium_after.index(wavelength_nm);
  m.truth = {{"lens_ior", truth_n}, {"camera", camera_json(scene.camera.intrinsics)}};
  const nlohmann::json doc = {{"format", kCaptureFormat},
                              {"step", "ior"},
                              {"headset", core::path_from_file(scene.file, m.file)},
                              {"seed", seed},
                              {"bench",
                               {{"wavelength_nm", wavelength_nm},
                                {"camera_distance_mm", camera_distance},
                                {"ring_radii_mm", m.ring_radii},
                                {"pattern_distances_mm", distances}}},
                              {"images", names},
                              {"truth", m.truth}};
  core::write_file_atomically(m.file, doc.dump(2) + "\n");
  return m;
}

}  // namespace hmd::sim
