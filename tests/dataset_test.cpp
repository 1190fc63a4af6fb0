// Dataset SPECs and per-sample parameters (docs/dataset.md); the rendering, sharding, resume and
// merge are tested end to end by dataset_test.sh.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "hmd/sim/dataset.hpp"
#include "test_support.hpp"

namespace hmd {
namespace {

using test::error_of;
using test::private_temp_dir;
using test::source_path;

/// A SPEC file naming the bundled headset by its absolute path.
std::string spec_file(const std::string& name, const std::string& body) {
  const std::string path = private_temp_dir() + name;
  std::ofstream(path) << "{\"format\": \"hmdsim.dataset/1\", \"name\": \"t\", \"headset\": \"" +
                             source_path("scenes/stengel2015.json") + "\", \"samples\": 20" + body + "}";
  return path;
}

TEST(DatasetSpec, TheExampleLoads) {
  const sim::DatasetSpec s = sim::load_dataset_spec(source_path("scenes/datasets/stengel2015-tracking.json"));
  EXPECT_EQ(s.samples, 1000);
  EXPECT_EQ(s.fields.size(), 11u);
  EXPECT_TRUE(s.tolerances.has_value());
  EXPECT_DOUBLE_EQ(s.blink_probability, 0.08);
}

// Every bundled SPEC loads (each distribution's extremes checked against the headset); the
// every-feature set and its held-out copy have another seed and size but the same fields.
TEST(DatasetSpec, EveryBundledSpecLoads) {
  for (const char* name :
       {"stengel2015-tracking", "stengel2015-tracking-heldout", "stengel2015-tracking-appearance",
        "stengel2015-tracking-appearance-heldout", "stengel2015-tracking-every-feature",
        "stengel2015-tracking-every-feature-heldout", "stengel2015-spectacles"})
    EXPECT_NO_THROW(sim::load_dataset_spec(source_path(std::string("scenes/datasets/") + name + ".json")))
        << name;
  const sim::DatasetSpec train =
      sim::load_dataset_spec(source_path("scenes/datasets/stengel2015-tracking-every-feature.json"));
  const sim::DatasetSpec held =
      sim::load_dataset_spec(source_path("scenes/datasets/stengel2015-tracking-every-feature-heldout.json"));
  EXPECT_EQ(train.samples, 1000);
  EXPECT_EQ(held.samples, 200);
  EXPECT_NE(train.seed, held.seed);
  EXPECT_EQ(train.fields.size(), held.fields.size());
  EXPECT_EQ(train.seeded, held.seeded);
  EXPECT_DOUBLE_EQ(train.spectacles_probability, 0.2);
}

TEST(DatasetSpec, BadSpecsNameTheFileAndField) {
  const auto error = [](const std::string& name, const std::string& body) {
    return error_of([&] { sim::load_dataset_spec(spec_file(name, body)); });
  };
  EXPECT_NE(error("key.json", ", \"eye\": {\"pupil_diamter_mm\": 3}").find("key.json:1:"), std::string::npos);
  EXPECT_NE(error("key.json", ", \"eye\": {\"pupil_diamter_mm\": 3}").find("/eye/pupil_diamter_mm"),
            std::string::npos);
  EXPECT_NE(error("u.json", ", \"gaze\": {\"yaw_deg\": {\"uniform\": [5, 1]}}")
                .find("/gaze/yaw_deg/uniform: uniform: low must be below high"),
            std::string::npos);
  EXPECT_NE(error("n.json", ", \"gaze\": {\"yaw_deg\": {\"normal\": [0, -1]}}")
                .find("the standard deviation must be > 0"),
            std::string::npos);
  EXPECT_NE(error("both.json", ", \"gaze\": {\"yaw_deg\": {\"normal\": [0, 1], \"uniform\": [0, 1]}}")
                .find("/gaze/yaw_deg: expected a number or a distribution"),
            std::string::npos);
  EXPECT_NE(error("str.json", ", \"gaze\": {\"yaw_deg\": \"10\"}").find("found a string"), std::string::npos);
  // A value the scene refuses, reported against the SPEC field with the scene's reason.
  const std::string pupil = error("pupil.json", ", \"eye\": {\"pupil_diameter_mm\": {\"uniform\": [2, 14]}}");
  EXPECT_NE(pupil.find("/eye/pupil_diameter_mm: its highest value 14 is not a valid scene value"),
            std::string::npos);
  EXPECT_NE(error("far.json", ", \"gaze\": {\"yaw_deg\": {\"normal\": [0, 1], \"min\": 3, \"max\": 9}}")
                .find("/gaze/yaw_deg/min: [min, max] holds less than 1 % of the normal's probability"),
            std::string::npos);
  EXPECT_NE(error("thin.json", ", \"gaze\": {\"yaw_deg\": {\"normal\": [0, 1], \"min\": 0, \"max\": 1e-12}}")
                .find("holds less than 1 %"),
            std::string::npos);
  EXPECT_NE(
      error("blink.json", ", \"eyelids\": {\"blink_probability\": 1.5}").find("/eyelids/blink_probability"),
      std::string::npos);
  EXPECT_NE(
      error("tol.json", ", \"headset_tolerances\": {\"lens_ior\": -1}").find("/headset_tolerances/lens_ior"),
      std::string::npos);
  const std::string path = private_temp_dir() + "zero.json";
  std::ofstream(path) << "{\"format\": \"hmdsim.dataset/1\", \"name\": \"t\", \"headset\": \"" +
                             source_path("scenes/stengel2015.json") + "\", \"samples\": 0}";
  EXPECT_NE(error_of([&] { sim::load_dataset_spec(path); }).find("/samples: samples must be a whole number"),
            std::string::npos);
}

// Sample k's values are a function of (seed, k): the same in any order, different for another k
// or seed, and unchanged by adding another quantity to the SPEC.
TEST(DatasetSpec, SampleParametersDependOnSeedAndIndexAlone) {
  const sim::DatasetSpec one =
      sim::load_dataset_spec(spec_file("one.json", ", \"gaze\": {\"yaw_deg\": {\"uniform\": [-20, 20]}}"));
  const sim::DatasetSpec two = sim::load_dataset_spec(
      spec_file("two.json",
                ", \"eye\": {\"pupil_diameter_mm\": {\"uniform\": [2, 7]}}, \"gaze\": {\"yaw_deg\": "
                "{\"uniform\": [-20, 20]}}"));
  const std::optional<sim::HeadsetBuilder> none;
  const nlohmann::json a7 = sim::sample_parameters(one, none, 7).values;
  sim::sample_parameters(one, none, 3);
  EXPECT_EQ(sim::sample_parameters(one, none, 7).values, a7);
  EXPECT_NE(sim::sample_parameters(one, none, 8).values["gaze.yaw_deg"], a7["gaze.yaw_deg"]);
  EXPECT_EQ(sim::sample_parameters(two, none, 7).values["gaze.yaw_deg"], a7["gaze.yaw_deg"]);
  EXPECT_EQ(sim::sample_parameters(two, none, 7).render_seed,
            sim::sample_parameters(one, none, 7).render_seed);
  sim::DatasetSpec other = one;
  other.seed = 2;
  EXPECT_NE(sim::sample_parameters(other, none, 7).values["gaze.yaw_deg"], a7["gaze.yaw_deg"]);
}

// The seeded objects (lashes, caruncle, dust, haze): a SPEC section turns one on (created empty when the
// headset has none), every sample then draws its own seed; without the section none is drawn.
// A value the scene refuses names the SPEC field.
TEST(DatasetSpec, SeededObjectsAreCreatedAndDrawTheirSeedPerSample) {
  const sim::DatasetSpec s = sim::load_dataset_spec(spec_file(
      "seeded.json",
      ", \"dust\": {\"lens\": 0.5}, \"haze\": {\"lens\": {\"uniform\": [0, 0.01]}, \"smears\": 0.5}"));
  const std::vector<std::string> base = {"headset.dust={}", "headset.haze={}"};
  EXPECT_EQ(s.base_overrides, base);
  const std::optional<sim::HeadsetBuilder> none;
  const nlohmann::json a = sim::sample_parameters(s, none, 1).values,
                       b = sim::sample_parameters(s, none, 2).values;
  for (const char* key : {"headset.dust.seed", "headset.haze.seed", "haze.lens", "haze.smears"})
    EXPECT_TRUE(a.contains(key)) << key;
  EXPECT_NE(a["headset.haze.seed"], b["headset.haze.seed"]);
  EXPECT_NE(a["headset.haze.seed"], a["headset.dust.seed"]);
  EXPECT_LE(a["haze.lens"].get<double>(), 0.01);
  const sim::DatasetSpec plain = sim::load_dataset_spec(spec_file("plain.json", ""));
  EXPECT_FALSE(sim::sample_parameters(plain, none, 1).values.contains("headset.haze.seed"));
  EXPECT_NE(
      error_of([&] {
        sim::load_dataset_spec(spec_file("hazy.json", ", \"haze\": {\"lens\": {\"uniform\": [0, 0.5]}}"));
      }).find("/haze/lens: its highest value 0.5 is not a valid scene value"),
      std::string::npos);
  // The caruncle likewise (its lobules' seed per sample).
  const sim::DatasetSpec c = sim::load_dataset_spec(
      spec_file("caruncle.json", ", \"caruncle\": {\"width_mm\": {\"uniform\": [1.8, 3]}, \"albedo\": 0.4}"));
  EXPECT_EQ(c.base_overrides, std::vector<std::string>{"eye.caruncle={}"});
  const nlohmann::json c1 = sim::sample_parameters(c, none, 1).values,
                       c2 = sim::sample_parameters(c, none, 2).values;
  EXPECT_NE(c1["eye.caruncle.seed"], c2["eye.caruncle.seed"]);
  EXPECT_GE(c1["caruncle.width_mm"].get<double>(), 1.8);
  EXPECT_NE(error_of([&] {
              sim::load_dataset_spec(
                  spec_file("big.json", ", \"caruncle\": {\"height_mm\": {\"uniform\": [2, 9]}}"));
            }).find("/caruncle/height_mm: its highest value 9 is not a valid scene value"),
            std::string::npos);
}

// The spectacles section: a sample wears them with its probability (over 400 samples 0.5 ± 0.075,
// 3 binomial sd), its eye then set back and its prescription and coating drawn; without them no
// spectacle field is set. A bad value names the SPEC field and the scene's reason.
TEST(DatasetSpec, SpectaclesAreWornByTheirShareOfSamplesWithTheEyeSetBack) {
  const sim::DatasetSpec s = sim::load_dataset_spec(
      spec_file("glasses.json",
                ", \"spectacles\": {\"probability\": 0.5, \"sphere_d\": {\"uniform\": [-6, 3]}, "
                "\"cylinder_d\": {\"uniform\": [-2, 0]}, \"axis_deg\": {\"uniform\": [0, 180]}, "
                "\"coatings\": [\"none\", \"broadband_visible\"]}"));
  const std::vector<std::string> wear = {"eye.spectacles={}", "eye.center_mm=[32.0,0.0,88.5]"};
  EXPECT_EQ(s.spectacle_overrides, wear);
  const std::optional<sim::HeadsetBuilder> none;
  int worn = 0;
  for (int i = 0; i < 400; ++i) {
    const sim::SampleParameters p = sim::sample_parameters(s, none, i);
    const bool on = p.values["spectacles.worn"].get<bool>();
    worn += on;
    EXPECT_EQ(p.values.contains("spectacles.sphere_d"), on);
    EXPECT_EQ(std::find(p.overrides.begin(), p.overrides.end(), wear[1]) != p.overrides.end(), on);
    if (on) {
      const double sphere = p.values["spectacles.sphere_d"].get<double>();
      EXPECT_GE(sphere, -6.0);
      EXPECT_LE(sphere, 3.0);
      EXPECT_TRUE(p.values["spectacles.coating"] == "none" ||
                  p.values["spectacles.coating"] == "broadband_visible");
    }
  }
  std::printf("spectacles worn by %d of 400 samples at probability 0.5\n", worn);
  const sim::DatasetSpec example =
      sim::load_dataset_spec(source_path("scenes/datasets/stengel2015-spectacles.json"));
  EXPECT_DOUBLE_EQ(example.spectacles_probability, 0.35);
  EXPECT_EQ(example.spectacle_coatings.size(), 3u);
  EXPECT_NEAR(worn / 400.0, 0.5, 0.075);
  EXPECT_NE(error_of([&] {
              sim::load_dataset_spec(
                  spec_file("steep.json", ", \"spectacles\": {\"sphere_d\": {\"uniform\": [-30, 0]}}"));
            }).find("/spectacles/sphere_d: its lowest value -30 is not a valid scene value"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              sim::load_dataset_spec(spec_file("near.json", ", \"spectacles\": {\"eye_setback_mm\": 0}"));
            }).find("/spectacles: the headset with spectacles (the eye set back 0 mm) is not a valid scene"),
            std::string::npos);
}

// Over 4000 samples: a uniform's mean and range, a truncated normal inside its bounds, and the
// blink fraction (binomial sd 0.0043 at p = 0.1; tolerance 0.015).
TEST(DatasetSpec, DrawsFollowTheirDistributions) {
  const sim::DatasetSpec s = sim::load_dataset_spec(
      spec_file("dist.json",
                ", \"gaze\": {\"yaw_deg\": {\"uniform\": [-20, 10]}, \"pitch_deg\": {\"normal\": [2, 3], "
                "\"min\": 0, \"max\": 4}}, \"eyelids\": {\"openness\": 0.9, \"blink_probability\": 0.1}"));
  const std::optional<sim::HeadsetBuilder> none;
  double sum = 0.0, lo = 1e9, hi = -1e9, plo = 1e9, phi = -1e9;
  int blinks = 0;
  constexpr int kN = 4000;
  for (int i = 0; i < kN; ++i) {
    const nlohmann::json v = sim::sample_parameters(s, none, i).values;
    const double yaw = v["gaze.yaw_deg"].get<double>(), pitch = v["gaze.pitch_deg"].get<double>();
    sum += yaw;
    lo = std::min(lo, yaw);
    hi = std::max(hi, yaw);
    plo = std::min(plo, pitch);
    phi = std::max(phi, pitch);
    if (v["eyelids.blink"].get<bool>()) {
      ++blinks;
      EXPECT_LE(v["eyelids.openness"].get<double>(), 0.2);
    } else {
      EXPECT_EQ(v["eyelids.openness"].get<double>(), 0.9);
    }
  }
  EXPECT_NEAR(sum / kN, -5.0, 0.4);  // sd of the mean: 30/sqrt(12·4000) = 0.14
  EXPECT_GE(lo, -20.0);
  EXPECT_LT(hi, 10.0);
  EXPECT_GE(plo, 0.0);
  EXPECT_LE(phi, 4.0);
  EXPECT_NEAR(static_cast<double>(blinks) / kN, 0.1, 0.015);
}

TEST(DatasetSpec, Shards) {
  EXPECT_EQ(sim::parse_shard("3/8").index, 3);
  EXPECT_EQ(sim::parse_shard("3/8").count, 8);
  // The library names its parameter (`shard`); the CLI reports it as --shard (cli tests).
  for (const char* bad : {"8/8", "-1/4", "1", "a/b", "1/0", "1/2x", "1/ 2"}) {
    try {
      sim::parse_shard(bad);
      ADD_FAILURE() << bad << " was accepted";
    } catch (const ParameterError& e) {
      EXPECT_EQ(e.parameter(), "shard") << bad;
      EXPECT_EQ(std::string(e.what()).rfind("shard: ", 0), 0u) << e.what();
    }
  }
}

}  // namespace
}  // namespace hmd
