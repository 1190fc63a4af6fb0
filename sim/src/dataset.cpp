#include "hmd/sim/dataset.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "hmd/core/error.hpp"
#include "hmd/core/hash.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/core/output.hpp"
#include "hmd/core/random.hpp"
#include "hmd/sim/render_job.hpp"
#include "hmd/sim/scene_file.hpp"

namespace hmd::sim {
namespace {

namespace fs = std::filesystem;
constexpr int kMaxSamples = 10'000'000;

/// The random stream of quantity `name` of sample `index`; the name's hash is the stream key, so
/// adding a quantity leaves the others' streams.
core::Rng stream(std::uint64_t seed, int index, const std::string& name) {
  return core::Rng(seed ^ core::mix64(static_cast<std::uint64_t>(index)), core::fnv1a(name));
}

double draw(const Distribution& d, core::Rng& rng) {
  switch (d.kind) {
    case Distribution::Kind::fixed:
      return d.a;
    case Distribution::Kind::uniform:
      return d.a + (d.b - d.a) * rng.uniform();
    case Distribution::Kind::normal:
      for (;;) {
        const double x = d.a + d.b * rng.normal();
        if (x >= d.lo && x <= d.hi) return x;
      }
  }
  return d.a;
}

const char* const kUsage =
    "expected a number or a distribution: {\"uniform\": [low, high]} or {\"normal\": [mean, sd], \"min\": "
    "low, "
    "\"max\": high}";

Distribution read_distribution(const core::JsonDocument& doc, const std::string& pointer) {
  const nlohmann::json& v = doc.root().at(nlohmann::json::json_pointer(pointer));
  Distribution d;
  if (v.is_number()) {
    d.a = d.b = v.get<double>();
    return d;
  }
  if (!v.is_object()) doc.fail(pointer, std::string(kUsage) + ", found " + core::describe_type(v));
  core::ObjectReader r(doc, pointer);
  const bool uniform = r.has("uniform"), normal = r.has("normal");
  if (uniform == normal) doc.fail(pointer, kUsage);
  const char* key = uniform ? "uniform" : "normal";
  const std::vector<double> p = r.numbers(key);
  if (p.size() != 2)
    r.fail(key, std::string("expected two numbers: ") + (uniform ? "[low, high]" : "[mean, sd]"));
  d.a = p[0];
  d.b = p[1];
  if (uniform) {
    d.kind = Distribution::Kind::uniform;
    if (!(d.a < d.b)) r.fail(key, "uniform: low must be below high");
  } else {
    d.kind = Distribution::Kind::normal;
    if (!(d.b > 0.0)) r.fail(key, "normal: the standard deviation must be > 0");
    d.lo = r.number_or("min", d.lo);
    d.hi = r.number_or("max", d.hi);
    const char* bound = r.has("min") ? "min" : "max";
    if (!(d.lo < d.hi)) r.fail(bound, "min must be below max");
    // Rejection sampling keeps the draws inside [min, max]: that interval must hold at least 1 % of
    // the normal's probability, or drawing would take too long.
    const auto cdf = [&](double x) { return 0.5 * std::erfc(-(x - d.a) / (d.b * std::sqrt(2.0))); };
    if (cdf(d.hi) - cdf(d.lo) < 0.01)
      r.fail(bound,
             "[min, max] holds less than 1 % of the normal's probability: almost no draw would be kept");
  }
  r.finish();
  return d;
}

/// The scene objects a sample draws its own seed for (in this order), the SPEC section that turns
/// each on, and whether a headset already has it.
struct SeededObject {
  std::string object, section;
  bool (*in)(const Scene&);
};
const std::vector<SeededObject>& seeded_objects() {
  static const std::vector<SeededObject> s = {
      {"eye.lashes", "lashes", [](const Scene& h) { return h.eye.lashes.has_value(); }},
      {"eye.caruncle", "caruncle", [](const Scene& h) { return h.eye.caruncle.has_value(); }},
      {"headset.dust", "dust", [](const Scene& h) { return h.dust.on(); }},
      {"headset.haze", "haze", [](const Scene& h) { return h.haze.on(); }}};
  return s;
}

/// The SPEC's sections and the scene fields their keys set ("" = the same name under `prefix`).
struct Section {
  const char* name;
  const char* prefix;
  std::vector<std::pair<const char*, const char*>> keys;
};
const std::vector<Section>& sections() {
  static const std::vector<Section> s = {
      {"eye",
       "eye.",
       {{"eyeball_radius_mm", ""},
        {"apex_distance_mm", ""},
        {"cornea_anterior_radius_mm", ""},
        {"cornea_conic", ""},
        {"cornea_posterior_radius_mm", ""},
        {"cornea_thickness_mm", ""},
        {"kappa_horizontal_deg", ""},
        {"kappa_vertical_deg", ""},
        {"torsion_deg", ""},
        {"iris_radius_mm", ""},
        {"iris_albedo", ""},
        {"sclera_albedo", ""},
        {"sclera_vessels", ""},
        {"skin_albedo", ""},
        {"skin_texture_contrast", ""},
        {"skin_relief", ""},
        {"skin_bounce_rays", ""},
        {"tear_meniscus_mm", ""},
        {"iris_texture_contrast", ""},
        {"iris_crypts", ""},
        {"iris_furrows", ""},
        {"iris_spots", ""},
        {"pupil_diameter_mm", ""},
        {"retina_retroreflectance", ""}}},
      {"gaze",
       "eye.",
       {{"yaw_deg", ""}, {"pitch_deg", ""}, {"yaw_velocity_deg_s", ""}, {"pitch_velocity_deg_s", ""}}},
      {"eyelids", "eye.", {{"openness", "eyelid_openness"}}},
      {"lashes",
       "eye.lashes.",
       {{"density", ""},
        {"upper_length_mm", ""},
        {"lower_length_mm", ""},
        {"length_spread", ""},
        {"curl_deg", ""},
        {"clumping", ""},
        {"thickness_mm", ""},
        {"reflectance", ""},
        {"mascara", ""},
        {"gloss", ""}}},
      {"caruncle",
       "eye.caruncle.",
       {{"width_mm", ""},
        {"height_mm", ""},
        {"elevation_mm", ""},
        {"albedo", ""},
        {"plica_width_mm", ""},
        {"plica_albedo", ""}}},
      {"dust", "headset.dust.", {{"lens", ""}, {"hot_mirror", ""}}},
      {"haze", "headset.haze.", {{"lens", ""}, {"hot_mirror", ""}, {"smears", ""}}},
      {"spectacles",
       "eye.spectacles.",
       {{"sphere_d", ""},
        {"cylinder_d", ""},
        {"axis_deg", ""},
        {"vertex_distance_mm", ""},
        {"pantoscopic_tilt_deg", ""},
        {"diameter_mm", ""}}},
      {"camera",
       "headset.camera.sensor.",
       {{"exposure_ms", ""},
        {"read_noise_e", ""},
        {"gain", ""},
        {"quantum_efficiency", ""},
        {"full_well_e", ""}}}};
  return s;
}

std::string override_of(const std::string& path, double value) {
  return path + "=" + nlohmann::json(value).dump();
}

/// Loads the headset with one override; a scene error becomes an error of the SPEC field.
void check_value(const DatasetSpec& spec, const core::JsonDocument& doc, const SampledField& f, double value,
                 const char* which) {
  try {
    std::vector<std::string> overrides = spec.base_overrides;
    if (f.path.starts_with("eye.spectacles."))
      overrides.insert(overrides.end(), spec.spectacle_overrides.begin(), spec.spectacle_overrides.end());
    overrides.push_back(override_of(f.path, value));
    load_scene_file(spec.headset, overrides);
  } catch (const InputError& e) {
    doc.fail(f.pointer, std::string("its ") + which + " value " + core::format_number(value) +
                            " is not a valid scene value: " + e.what());
  }
}

std::string sample_id(int index) {
  char id[16];
  std::snprintf(id, sizeof id, "%07d", index);
  return id;
}

/// The samples are kept in folders of a thousand: samples/BBBB/NNNNNNN (BBBB = index / 1000).
std::string bucket_name(int index) {
  char name[16];
  std::snprintf(name, sizeof name, "%04d", index / 1000);
  return name;
}
fs::path bucket(const fs::path& dir, int index) {
  return dir / "samples" / bucket_name(index);
}

std::string manifest_name(const Shard& s) {
  if (s.count == 1) return "manifest.jsonl";
  char name[64];
  std::snprintf(name, sizeof name, "manifest-%05d-of-%05d.jsonl", s.index, s.count);
  return name;
}

/// The dataset folder's identity: the SPEC as read. Two folders with equal dataset.json hold
/// samples of one dataset.
std::string info_text(const DatasetSpec& spec) {
  return nlohmann::json({{"format", "hmdsim.dataset-folder/1"},
                         {"spec", spec.document},
                         {"headset_files_fnv1a", spec.headset_digest}})
             .dump(2) +
         "\n";
}

/// A JSON file the dataset wrote; a damaged one (edited, truncated) is an InputError naming it.
nlohmann::json read_json(const fs::path& path) {
  const core::JsonDocument doc = core::JsonDocument::from_file(path.string());
  return doc.root();
}

/// One manifest line of a finished sample (labels.json or NNNNNN.failed.json) and, for a failed
/// one, its reason.
std::string manifest_line(const fs::path& dir, int index, std::string* reason) {
  const std::string id = sample_id(index);
  const fs::path failed = bucket(dir, index) / (id + ".failed.json");
  try {
    if (fs::exists(failed)) {
      *reason = read_json(failed).at("reason").get<std::string>();
      return nlohmann::json({{"index", index}, {"id", id}, {"status", "failed"}, {"reason", *reason}}).dump();
    }
    const std::string prefix = "samples/" + bucket_name(index) + "/" + id + "/";
    const nlohmann::json labels = read_json(bucket(dir, index) / id / "labels.json");
    nlohmann::json files = nlohmann::json::object();
    for (const auto& [key, name] : labels.at("files").items()) files[key] = prefix + name.get<std::string>();
    files["labels"] = prefix + "labels.json";
    return nlohmann::json(
               {{"index", index}, {"id", id}, {"status", "ok"}, {"files", files}, {"labels", labels}})
        .dump();
  } catch (const nlohmann::json::exception& e) {
    throw InputError((bucket(dir, index) / id).string() + ": a damaged sample (" + e.what() +
                     "): delete it and run with --resume");
  }
}

/// The file names a sample's labels give (the scene and the files it names), relative to the
/// headset's folder: the same labels whatever the SPEC's path or the working directory.
void name_files_from(Scene& scene, const fs::path& folder) {
  const auto relative = [&](std::string& name) {
    if (!name.empty()) name = fs::relative(fs::absolute(name), folder).generic_string();
  };
  relative(scene.file);
  relative(scene.eye.system_file);
  relative(scene.eye.eyelids_file);
  relative(scene.lens.system_file);
  for (ExtraMesh& m : scene.meshes) relative(m.file);
}

/// One process a shard and folder: an exclusive advisory lock (flock) on DIR/.shard-I-of-N.lock,
/// held while the shard renders and released by the kernel when the process ends, however it ends.
/// The file is removed when the run finishes (a killed run leaves it; the next run takes it over).
class ShardLock {
 public:
  ShardLock(const fs::path& dir, const Shard& shard)
      : path_((dir / (".shard-" + std::to_string(shard.index) + "-of-" + std::to_string(shard.count) + ".lock")).string()) {
    fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw InputError(path_ + ": cannot create the shard's lock file: " + std::strerror(errno));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd_);
      throw InputError(dir.string() + ": another process is rendering shard " + std::to_string(shard.index) + "/" +
                       std::to_string(shard.count) + " into this folder (it holds " + path_ +
                       "); wait for it, or give another shard or folder");
    }
  }
  ~ShardLock() {
    ::unlink(path_.c_str());  // while still held: a process waiting for it then takes a fresh file
    ::close(fd_);
  }
  ShardLock(const ShardLock&) = delete;
  ShardLock& operator=(const ShardLock&) = delete;

 private:
  std::string path_;
  int fd_ = -1;
};

}  // namespace

double Distribution::lowest() const {
  if (kind == Kind::normal) return std::max(lo, a - 5.0 * b);
  return a;
}

double Distribution::highest() const {
  if (kind == Kind::normal) return std::min(hi, a + 5.0 * b);
  return kind == Kind::uniform ? b : a;
}

DatasetSpec load_dataset_spec(const std::string& path) {
  const core::JsonDocument doc = core::JsonDocument::from_file(path);
  core::ObjectReader r(doc, "");
  if (const std::string format = r.string("format"); format != kDatasetFormat)
    r.fail("format", "unsupported format " + core::quoted(format) + " (this build reads " +
                         core::quoted(kDatasetFormat) + ")");
  DatasetSpec spec;
  spec.document = doc.root();
  spec.name = r.string("name");
  r.string_or("description", "");
  const std::string headset = r.string("headset");
  const fs::path headset_path = fs::path(path).parent_path() / headset;
  if (!fs::is_regular_file(headset_path))
    r.fail("headset", "no headset scene file " + core::quoted(headset_path.lexically_normal().string()) +
                          " (the path is relative to the SPEC)");
  // One spelling of the file (absolute, links resolved): error messages and the labels then do not
  // depend on how the SPEC was named.
  spec.headset = core::resolved_path(headset_path.string());
  const double samples = r.number("samples");
  if (!(samples >= 1 && samples <= kMaxSamples && samples == std::floor(samples)))
    r.fail("samples", "samples must be a whole number from 1 to " + std::to_string(kMaxSamples));
  spec.samples = static_cast<int>(samples);
  const double seed = r.number_or("seed", 1.0);
  if (!(seed >= 0 && seed <= 9007199254740992.0 && seed == std::floor(seed)))
    r.fail("seed", "seed must be a whole number from 0 to 2^53");
  spec.seed = static_cast<std::uint64_t>(seed);
  if (r.has("render")) {
    r.value("render");
    core::ObjectReader rr(doc, r.child("render"));
    spec.spp = rr.integer_or("spp", 1);
    if (spec.spp < 1 || spec.spp > 4096) rr.fail("spp", "spp must lie within [1, 4096]");
    spec.exr = rr.boolean_or("exr", false);
    rr.finish();
  }
  double setback = 10.0;  // mm: a wearer of spectacles sits this much farther from the headset lens
  for (const Section& s : sections()) {
    if (!r.has(s.name)) continue;
    r.value(s.name);
    core::ObjectReader sr(doc, r.child(s.name));
    for (const auto& [key, target] : s.keys) {
      if (!sr.has(key)) continue;
      sr.value(key);
      SampledField f;
      f.name = std::string(s.name) + "." + key;
      f.path = std::string(s.prefix) + (*target ? target : key);
      f.pointer = sr.child(key);
      f.distribution = read_distribution(doc, f.pointer);
      spec.fields.push_back(f);
    }
    if (std::string(s.name) == "eyelids") {
      spec.blink_probability = sr.number_or("blink_probability", 0.0);
      if (!(spec.blink_probability >= 0.0 && spec.blink_probability <= 1.0))
        sr.fail("blink_probability", "blink_probability must lie within [0, 1]");
      spec.blink_openness.kind = Distribution::Kind::uniform;
      spec.blink_openness.a = 0.0;
      spec.blink_openness.b = 0.2;
      if (sr.has("blink_openness")) {
        sr.value("blink_openness");
        spec.blink_openness = read_distribution(doc, sr.child("blink_openness"));
      }
    }
    if (std::string(s.name) == "spectacles") {
      spec.spectacles_probability = sr.number_or("probability", 1.0);
      if (!(spec.spectacles_probability >= 0.0 && spec.spectacles_probability <= 1.0))
        sr.fail("probability", "probability must lie within [0, 1]");
      setback = sr.number_or("eye_setback_mm", setback);
      if (!(setback >= 0.0 && setback <= 30.0))
        sr.fail("eye_setback_mm", "eye_setback_mm must lie within [0, 30]");
      if (sr.has("coatings")) {
        const nlohmann::json& list = sr.value("coatings");
        const std::string usage = std::string("coatings must be a non-empty list of ") + kCoatingNames;
        if (!list.is_array() || list.empty()) sr.fail("coatings", usage);
        for (const nlohmann::json& c : list) {
          if (!c.is_string() || !named_coating(c.get<std::string>())) sr.fail("coatings", usage);
          spec.spectacle_coatings.push_back(c.get<std::string>());
        }
      }
    }
    sr.finish();
    for (const SeededObject& o : seeded_objects())
      if (o.section == s.name) spec.seeded.push_back(o.object);
  }
  if (r.has("headset_tolerances")) {
    r.value("headset_tolerances");
    spec.tolerances = read_headset_tolerances(doc, r.child("headset_tolerances"));
  }
  r.finish();
  // The headset (and a digest of its files: a shard or resume against edited files is refused),
  // then each field's extremes, as the scene checks them.
  const Scene headset_scene = load_scene_file(spec.headset);
  std::string files;
  for (const std::string& f : {headset_scene.file, headset_scene.eye.system_file,
                               headset_scene.eye.eyelids_file, headset_scene.lens.system_file})
    if (!f.empty()) files += core::read_file(f);
  for (const ExtraMesh& m : headset_scene.meshes) files += core::read_file(m.file);
  char digest[20];
  std::snprintf(digest, sizeof digest, "%016llx", static_cast<unsigned long long>(core::fnv1a(files)));
  spec.headset_digest = digest;
  for (const SeededObject& o : seeded_objects()) {
    const bool asked = std::find(spec.seeded.begin(), spec.seeded.end(), o.object) != spec.seeded.end();
    if (asked && !o.in(headset_scene)) spec.base_overrides.push_back(o.object + "={}");
    if (!asked && o.in(headset_scene)) spec.seeded.push_back(o.object);
  }
  if (spec.spectacles_probability > 0.0) {
    if (!headset_scene.eye.spectacles) spec.spectacle_overrides.push_back("eye.spectacles={}");
    const Vec3 c = headset_scene.eye.center_in_hmd + Vec3(0.0, 0.0, setback);
    spec.spectacle_overrides.push_back("eye.center_mm=" + nlohmann::json({c.x(), c.y(), c.z()}).dump());
    try {
      std::vector<std::string> overrides = spec.base_overrides;
      overrides.insert(overrides.end(), spec.spectacle_overrides.begin(), spec.spectacle_overrides.end());
      load_scene_file(spec.headset, overrides);
    } catch (const InputError& e) {
      doc.fail("/spectacles", std::string("the headset with spectacles (the eye set back ") +
                                  core::format_number(setback) + " mm) is not a valid scene: " + e.what());
    }
  }
  for (const SampledField& f : spec.fields) {
    check_value(spec, doc, f, f.distribution.lowest(), "lowest");
    check_value(spec, doc, f, f.distribution.highest(), "highest");
  }
  if (spec.blink_probability > 0.0) {
    const SampledField blink{"eyelids.blink_openness", "eye.eyelid_openness", "/eyelids/blink_openness",
                             spec.blink_openness};
    check_value(spec, doc, blink, blink.distribution.lowest(), "lowest");
    check_value(spec, doc, blink, blink.distribution.highest(), "highest");
  }
  return spec;
}

SampleParameters sample_parameters(const DatasetSpec& spec, const std::optional<HeadsetBuilder>& builder,
                                   int index) {
  SampleParameters p;
  p.values = nlohmann::json::object();
  p.overrides = spec.base_overrides;
  if (builder) {
    const BuiltHeadset built = builder->build(stream(spec.seed, index, "headset").next());
    p.overrides.insert(p.overrides.end(), built.overrides.begin(), built.overrides.end());
    p.values["headset_deviations"] = built.deviations;
  }
  std::optional<double> blink_openness;
  if (spec.blink_probability > 0.0) {
    core::Rng rng = stream(spec.seed, index, "eyelids.blink");
    const bool blink = rng.uniform() < spec.blink_probability;
    p.values["eyelids.blink"] = blink;
    if (blink) blink_openness = draw(spec.blink_openness, rng);
  }
  bool spectacles = false;
  if (spec.spectacles_probability > 0.0) {
    core::Rng rng = stream(spec.seed, index, "spectacles.worn");
    spectacles = rng.uniform() < spec.spectacles_probability;
    p.values["spectacles.worn"] = spectacles;
    if (spectacles) {
      p.overrides.insert(p.overrides.end(), spec.spectacle_overrides.begin(), spec.spectacle_overrides.end());
      if (!spec.spectacle_coatings.empty()) {
        const std::string& coating = spec.spectacle_coatings[rng.next() % spec.spectacle_coatings.size()];
        p.overrides.push_back("eye.spectacles.coating=" + nlohmann::json(coating).dump());
        p.values["spectacles.coating"] = coating;
      }
    }
  }
  for (const SampledField& f : spec.fields) {
    if (f.path.starts_with("eye.spectacles.") && !spectacles) continue;
    core::Rng rng = stream(spec.seed, index, f.name);
    double v = draw(f.distribution, rng);
    if (f.path == "eye.eyelid_openness" && blink_openness) v = *blink_openness;
    p.overrides.push_back(override_of(f.path, v));
    p.values[f.name] = v;
  }
  if (blink_openness && std::none_of(spec.fields.begin(), spec.fields.end(),
                                     [](const SampledField& f) { return f.path == "eye.eyelid_openness"; })) {
    p.overrides.push_back(override_of("eye.eyelid_openness", *blink_openness));
    p.values["eyelids.openness"] = *blink_openness;
  }
  // Every sample its own iris (the procedural texture's seed).
  const auto iris = static_cast<int>(stream(spec.seed, index, "eye.iris_pattern_seed").next() % 1000000000u);
  p.overrides.push_back("eye.iris_pattern_seed=" + std::to_string(iris));
  p.values["eye.iris_pattern_seed"] = iris;
  // … its own skin (used when the SPEC or the headset turns the skin texture on) and lashes.
  const auto skin = static_cast<int>(stream(spec.seed, index, "eye.skin_texture_seed").next() % 1000000000u);
  p.overrides.push_back("eye.skin_texture_seed=" + std::to_string(skin));
  p.values["eye.skin_texture_seed"] = skin;
  for (const SeededObject& o : seeded_objects()) {
    if (std::find(spec.seeded.begin(), spec.seeded.end(), o.object) == spec.seeded.end()) continue;
    const std::string key = o.object + ".seed";
    const auto seed = static_cast<int>(stream(spec.seed, index, key).next() % 1000000000u);
    p.overrides.push_back(key + "=" + std::to_string(seed));
    p.values[key] = seed;
  }
  p.render_seed = stream(spec.seed, index, "render").next();
  return p;
}

Shard parse_shard(const std::string& text) {
  const std::size_t slash = text.find('/');
  const auto digits = [](const std::string& t) {
    return !t.empty() && t.size() <= 7 &&
           std::all_of(t.begin(), t.end(), [](char c) { return c >= '0' && c <= '9'; });
  };
  if (slash == std::string::npos || !digits(text.substr(0, slash)) || !digits(text.substr(slash + 1)))
    throw ParameterError("shard", "expected i/N (e.g. 3/8), got " + core::quoted(text));
  Shard s;
  s.index = std::stoi(text.substr(0, slash));
  s.count = std::stoi(text.substr(slash + 1));
  if (s.count < 1 || s.index >= s.count)
    throw ParameterError("shard", core::quoted(text) + " needs 0 <= i < N");
  return s;
}

DatasetSummary generate_dataset(const DatasetSpec& spec, const std::string& dir_name,
                                const DatasetRunOptions& o, const std::function<void(int, int)>& progress) {
  const fs::path dir = dir_name, samples = dir / "samples";
  RenderOptions render;
  render.spp = spec.spp;
  render.threads = o.threads;
  if (const std::string why = render.validate(); !why.empty()) throw InputError("dataset: " + why);
  std::vector<int> indices;
  for (int i = o.shard.index; i < spec.samples; i += o.shard.count) indices.push_back(i);
  const auto done = [&](int i) {
    const std::string id = sample_id(i);
    return fs::exists(bucket(dir, i) / id / "labels.json") ||
           fs::exists(bucket(dir, i) / (id + ".failed.json"));
  };
  // The folder: new, or this dataset's (the same SPEC and headset files); finished samples only
  // with --resume. dataset.json is written once: shards sharing the folder then only read it.
  core::create_output_directory(dir_name);
  const ShardLock lock(dir, o.shard);
  const std::string info = info_text(spec);
  if (fs::exists(dir / "dataset.json") && core::read_file((dir / "dataset.json").string()) != info)
    throw InputError(
        dir_name +
        ": holds another dataset (its dataset.json has another SPEC or headset); give a new folder");
  const int finished = static_cast<int>(std::count_if(indices.begin(), indices.end(), done));
  if (finished > 0 && !o.resume)
    throw InputError(
        dir_name + ": " + std::to_string(finished) +
        " samples of this shard exist already; give --resume to complete the set, or a new folder");
  std::optional<HeadsetBuilder> builder;
  if (spec.tolerances) builder.emplace(spec.headset, *spec.tolerances);
  fs::create_directories(samples);
  if (!fs::exists(dir / "dataset.json")) core::write_file_atomically((dir / "dataset.json").string(), info);
  // Partial folders of this shard's samples are left by a killed run (one process per shard).
  for (const fs::directory_entry& b : fs::directory_iterator(samples)) {
    if (!b.is_directory()) continue;
    for (const fs::directory_entry& e : fs::directory_iterator(b.path())) {
      const std::string name = e.path().filename().string();
      int index = -1;
      if (name.size() > 9 && name[0] == '.' && name.find(".partial") == 8 &&
          std::sscanf(name.c_str() + 1, "%7d", &index) == 1 && index % o.shard.count == o.shard.index)
        fs::remove_all(e.path());
    }
  }
  const fs::path headset_folder = fs::path(spec.headset).parent_path();

  DatasetSummary summary;
  summary.planned = static_cast<int>(indices.size());
  summary.skipped = finished;
  const auto t0 = std::chrono::steady_clock::now();
  for (const int i : indices) {
    if (done(i)) continue;
    const std::string id = sample_id(i);
    const SampleParameters p = sample_parameters(spec, builder, i);
    const nlohmann::json sample = {{"index", i}, {"seed", spec.seed}, {"values", p.values}};
    std::optional<Scene> scene;
    try {
      scene = load_scene_file(spec.headset, p.overrides);
    } catch (const InputError& e) {
      // When the headset itself still loads, the drawn values are at fault (an impossible
      // combination): the sample fails, with its reason, and the run goes on. Otherwise a file has
      // gone or changed (the error stops the run; --resume continues it).
      load_scene_file(spec.headset);
      fs::create_directories(bucket(dir, i));
      core::write_file_atomically((bucket(dir, i) / (id + ".failed.json")).string(),
                            nlohmann::json({{"sample", sample}, {"reason", e.what()}}).dump(2) + "\n");
      if (progress)
        progress(finished + summary.rendered + static_cast<int>(++summary.failed_now), summary.planned);
      continue;
    }
    name_files_from(*scene, headset_folder);
    // Rendered into a partial folder of its own, renamed when every file is complete.
    const fs::path partial = bucket(dir, i) / ("." + id + ".partial" + core::unique_suffix());
    fs::create_directories(partial);
    RenderJob job;
    job.paths_from_labels = false;  // named relative to the headset's folder above
    job.output_dir = partial.string();
    job.options = render;
    job.options.seed = p.render_seed;
    job.write_exr = spec.exr;
    job.annotations = {{"sample", sample}};
    run_render_job(*scene, job);
    fs::remove_all(bucket(dir, i) / id);  // without labels.json: an interrupted copy, never a sample
    fs::rename(partial, bucket(dir, i) / id);
    ++summary.rendered;
    if (progress)
      progress(finished + summary.rendered + static_cast<int>(summary.failed_now), summary.planned);
  }
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  summary.manifest = (dir / manifest_name(o.shard)).string();
  core::AtomicFile manifest(summary.manifest);
  for (const int i : indices) {
    std::string reason;
    manifest.stream() << manifest_line(dir, i, &reason) << '\n';
    if (!reason.empty()) summary.failures.emplace_back(i, reason);
  }
  manifest.commit();
  return summary;
}

namespace {

/// Where a sample's manifest line is: its file and byte offset.
struct LineAt {
  std::size_t file = 0;
  std::streamoff offset = 0;
  bool failed = false;
};

/// A folder's manifests: its shard manifests (all of one shard count), else manifest.jsonl.
std::vector<fs::path> manifests_of(const std::string& in) {
  std::vector<fs::path> shards;
  std::set<std::string> counts;
  for (const fs::directory_entry& e : fs::directory_iterator(in)) {
    const std::string name = e.path().filename().string();
    int i = 0, n = 0;
    if (std::sscanf(name.c_str(), "manifest-%d-of-%d.jsonl", &i, &n) == 2) {
      shards.push_back(e.path());
      counts.insert(name.substr(name.find("-of-")));
    }
  }
  if (counts.size() > 1)
    throw InputError(in + ": holds manifests of different shard counts (" + *counts.begin() + ", " +
                     *counts.rbegin() + "): remove the stale ones");
  if (shards.empty() && fs::exists(fs::path(in) / "manifest.jsonl"))
    shards.push_back(fs::path(in) / "manifest.jsonl");
  if (shards.empty()) throw InputError(in + ": no manifest (the shard has not finished)");
  std::sort(shards.begin(), shards.end());
  return shards;
}

void link_or_copy(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  fs::create_hard_link(from, to, ec);
  if (ec) fs::copy_file(from, to, fs::copy_options::overwrite_existing);
}

}  // namespace

MergeSummary merge_datasets(const std::vector<std::string>& inputs, const std::string& output) {
  if (inputs.empty()) throw InputError("dataset merge: give the shard folders");
  std::string info;
  int planned = 0;
  std::vector<std::pair<std::string, fs::path>> files;  // (folder, manifest)
  std::vector<std::optional<LineAt>> where;
  for (const std::string& in : inputs) {
    const fs::path dir = in;
    if (!fs::exists(dir / "dataset.json")) throw InputError(in + ": no dataset.json (not a dataset folder)");
    const std::string text = core::read_file((dir / "dataset.json").string());
    if (info.empty()) {
      info = text;
      const core::JsonDocument d = core::JsonDocument::from_text(text, (dir / "dataset.json").string());
      const nlohmann::json& n =
          d.root().contains("spec") ? d.root()["spec"].value("samples", nlohmann::json()) : nlohmann::json();
      if (!n.is_number_integer() || n.get<int>() < 1 || n.get<int>() > kMaxSamples)
        d.fail("/spec/samples", "not a dataset folder's dataset.json (no sample count)");
      planned = n.get<int>();
      where.assign(static_cast<std::size_t>(planned), std::nullopt);
    } else if (text != info) {
      throw InputError(in + ": holds another dataset than " + inputs.front() +
                       " (their dataset.json differ)");
    }
    for (const fs::path& m : manifests_of(in)) {
      files.emplace_back(in, m);
      std::ifstream lines(m, std::ios::binary);
      std::string line;
      for (int n = 1;; ++n) {
        const std::streamoff offset = lines.tellg();
        if (!std::getline(lines, line)) break;
        const std::string origin = m.string() + " line " + std::to_string(n);
        const core::JsonDocument d = core::JsonDocument::from_text(line, origin);
        const nlohmann::json& root = d.root();
        const nlohmann::json index =
            root.is_object() ? root.value("index", nlohmann::json()) : nlohmann::json();
        if (!index.is_number_integer() || index.get<long long>() < 0 || index.get<long long>() >= planned)
          d.fail("/index", "expected a sample index from 0 to " + std::to_string(planned - 1));
        std::optional<LineAt>& slot = where[index.get<std::size_t>()];
        if (slot)
          throw InputError("sample " + std::to_string(index.get<long long>()) + " is in both " +
                           files[slot->file].first + " and " + in +
                           " (overlapping shards: was one --shard given twice?)");
        slot = LineAt{files.size() - 1, offset, root.value("status", std::string()) == "failed"};
      }
    }
  }
  std::vector<int> missing;
  for (int i = 0; i < planned; ++i)
    if (!where[static_cast<std::size_t>(i)]) missing.push_back(i);
  if (!missing.empty()) {
    std::string list;
    for (std::size_t k = 0; k < missing.size() && k < 5; ++k)
      list += (k ? ", " : "") + std::to_string(missing[k]);
    if (missing.size() > 5) list += " and " + std::to_string(missing.size() - 5) + " more";
    throw InputError("dataset merge: " + std::to_string(missing.size()) + " of " + std::to_string(planned) +
                     " samples are missing (" + list + "): run their shards (again, with --resume)");
  }
  const fs::path out = output;
  if (fs::exists(out / "dataset.json") && core::read_file((out / "dataset.json").string()) != info)
    throw InputError(output + ": holds another dataset (its dataset.json differs); give a new folder");
  fs::create_directories(out / "samples");
  if (!fs::exists(out / "dataset.json")) core::write_file_atomically((out / "dataset.json").string(), info);
  MergeSummary summary;
  summary.manifest = (out / "manifest.jsonl").string();
  core::AtomicFile manifest(summary.manifest);
  std::vector<std::ifstream> streams;
  for (const auto& f : files) streams.emplace_back(f.second, std::ios::binary);
  for (int index = 0; index < planned; ++index) {
    const LineAt& at = *where[static_cast<std::size_t>(index)];
    const std::string id = sample_id(index);
    const fs::path from = bucket(files[at.file].first, index), to = bucket(out, index);
    summary.failed += at.failed ? 1 : 0;
    if (!fs::equivalent(fs::path(files[at.file].first), out)) {
      // Each file linked when the folders share a file system, else copied; atomically per sample.
      fs::create_directories(to);
      const fs::path partial = to / ("." + id + ".partial" + core::unique_suffix());
      if (at.failed) {
        link_or_copy(from / (id + ".failed.json"), partial);
        fs::rename(partial, to / (id + ".failed.json"));
      } else {
        if (!fs::is_directory(from / id))
          throw InputError((from / id).string() + ": the sample's folder is missing");
        fs::create_directories(partial);
        for (const fs::directory_entry& e : fs::directory_iterator(from / id))
          link_or_copy(e.path(), partial / e.path().filename());
        fs::remove_all(to / id);
        fs::rename(partial, to / id);
      }
    }
    std::ifstream& in = streams[at.file];
    in.clear();
    in.seekg(at.offset);
    std::string line;
    std::getline(in, line);
    manifest.stream() << line << '\n';
    ++summary.samples;
  }
  manifest.commit();
  return summary;
}

}  // namespace hmd::sim
