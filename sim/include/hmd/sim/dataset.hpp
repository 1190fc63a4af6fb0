// Synthetic datasets for training and testing trackers (docs/dataset.md): a versioned SPEC
// ("format": "hmdsim.dataset/1") gives distributions over the eye, gaze, eyelids, headset
// tolerances and camera noise; each sample's parameters come from (seed, index) alone, so shards
// and re-runs reproduce every sample byte for byte.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hmd/sim/built_headset.hpp"

namespace hmd::sim {

inline constexpr const char* kDatasetFormat = "hmdsim.dataset/1";

/// A scalar distribution: fixed, uniform on [a, b], or normal (mean a, sd b) truncated to
/// [lo, hi] by rejection (±infinity when not given).
struct Distribution {
  enum class Kind { fixed, uniform, normal } kind = Kind::fixed;
  double a = 0.0, b = 0.0;
  double lo = -1e300, hi = 1e300;
  /// The values it can give: [a, a], [a, b], or [lo, hi] narrowed to mean ± 5 sd.
  double lowest() const;
  double highest() const;
};

/// One drawn scene field: its `--set` path and where the SPEC gives its distribution.
struct SampledField {
  std::string name;     ///< the SPEC's name, e.g. "eye.pupil_diameter_mm"
  std::string path;     ///< the scene field it sets, e.g. "eye.pupil_diameter_mm"
  std::string pointer;  ///< the SPEC's JSON pointer (for errors)
  Distribution distribution;
};

struct DatasetSpec {
  std::string file;  ///< the SPEC file
  std::string name;
  std::string headset;  ///< the headset scene, resolved against the SPEC's folder (absolute, canonical)
  int samples = 0;
  std::uint64_t seed = 1;
  int spp = 1;
  bool exr = false;
  std::vector<SampledField> fields;
  double blink_probability = 0.0;               ///< a sample is mid-blink with this probability …
  Distribution blink_openness;                  ///< … and then takes its lid openness from this
  std::optional<HeadsetTolerances> tolerances;  ///< each sample's own built headset when given
  nlohmann::json document;                      ///< the SPEC as read (copied into the dataset)
  std::string headset_digest;  ///< FNV-1a of the headset's files (scene, systems, meshes), hexadecimal
  /// The seeded scene objects on (`eye.lashes`, `headset.dust`, `headset.haze`: by a SPEC section of
  /// that name, or in the headset): each sample draws the object's seed; `OBJECT={}` comes first
  /// when the headset has none.
  std::vector<std::string> seeded;
  std::vector<std::string> base_overrides;  ///< applied before every sample's own
  /// The `spectacles` section: a sample wears spectacles with this probability, its eye set back …
  double spectacles_probability = 0.0;
  std::vector<std::string> spectacle_overrides;  ///< … by these (`eye.spectacles={}`, `eye.center_mm`) …
  std::vector<std::string> spectacle_coatings;   ///< … with a coating drawn from these (empty: the default)
};

/// Reads and checks a SPEC: structure, types, units and ranges (InputError with file:line:column
/// and the JSON pointer), then the headset loads and each field's lowest and highest value is a
/// valid scene value (the scene's own error, attached to the SPEC field).
DatasetSpec load_dataset_spec(const std::string& path);

/// Sample `index`'s scene overrides and drawn values, from (seed, index) alone.
struct SampleParameters {
  std::vector<std::string> overrides;  ///< applied to the headset scene
  nlohmann::json values;               ///< every drawn value by SPEC name (and the headset's deviations)
  std::uint64_t render_seed = 0;
};
SampleParameters sample_parameters(const DatasetSpec& spec, const std::optional<HeadsetBuilder>& builder,
                                   int index);

/// Shard i of n holds the samples whose index ≡ i (mod n).
struct Shard {
  int index = 0, count = 1;
};
/// Parses "i/N" (0 ≤ i < N); throws InputError naming --shard.
Shard parse_shard(const std::string& text);

struct DatasetRunOptions {
  Shard shard;
  bool resume = false;  ///< keep finished samples (else a folder that holds some is refused)
  int threads = 0;      ///< render threads (0: every core)
};

struct DatasetSummary {
  int planned = 0;                                    ///< samples in this shard
  int rendered = 0;                                   ///< by this run
  int skipped = 0;                                    ///< finished before (--resume)
  std::vector<std::pair<int, std::string>> failures;  ///< index and reason: every failed sample of the shard
  int failed_now = 0;                                 ///< of them, by this run
  double seconds = 0.0;                               ///< rendering time of this run
  std::string manifest;                               ///< the manifest file written
};

/// Renders the shard's samples into `dir`/samples/BBBB/NNNNNNN/ (BBBB = index / 1000; image.png,
/// mask.png, labels.json with the sample's parameters; a failed sample: NNNNNNN.failed.json with
/// the reason), each atomically (a
/// partial folder renamed when complete), then writes the shard's manifest (JSON lines, one per
/// sample in index order, with every label) and dataset.json. `progress(done, total)` after each
/// sample this run renders or fails (done counts the kept ones too).
DatasetSummary generate_dataset(const DatasetSpec& spec, const std::string& dir,
                                const DatasetRunOptions& options,
                                const std::function<void(int, int)>& progress = {});

struct MergeSummary {
  int samples = 0, failed = 0;
  std::string manifest;
};
/// Joins shard folders into `output`: every index exactly once (a duplicate or a gap is refused,
/// naming the indices and folders), samples linked or copied in, one manifest.jsonl.
MergeSummary merge_datasets(const std::vector<std::string>& inputs, const std::string& output);

}  // namespace hmd::sim
