#include "dataset_commands.hpp"

#include <cstdio>
#include <filesystem>
#include <memory>

#include "cli_util.hpp"
#include "hmd/core/error.hpp"
#include "hmd/core/progress.hpp"
#include "hmd/core/text.hpp"
#include "hmd/sim/dataset.hpp"

namespace hmd::app {
namespace {

struct DatasetFlags {
  std::string spec, output, shard = "0/1";
  bool resume = false, quiet = false, json = false;
  int threads = 0;
};

void run_dataset(const DatasetFlags& f) {
  if (f.spec.empty()) throw InputError("dataset: give a SPEC file (or: hmdsim dataset merge)");
  if (!std::filesystem::exists(f.spec) && !nearest_name(f.spec, {"merge"}).empty())
    throw InputError("dataset: " + f.spec + " is neither a SPEC file nor a subcommand (did you mean merge?); see hmdsim dataset --help");
  if (f.output.empty()) throw InputError("dataset: -o DIR is required");
  sim::DatasetRunOptions options;
  options.shard = sim::parse_shard(f.shard);
  options.resume = f.resume;
  options.threads = f.threads;
  const sim::DatasetSpec spec = sim::load_dataset_spec(f.spec);
  core::Progress progress("dataset shard " + f.shard, "samples", f.quiet);
  const sim::DatasetSummary s = sim::generate_dataset(
      spec, f.output, options, [&](int done, int total) { progress.update(done, total); });
  const double rate = s.seconds > 0.0 ? s.rendered / s.seconds : 0.0;
  nlohmann::json failures = nlohmann::json::array();
  for (const auto& [index, reason] : s.failures) failures.push_back({{"index", index}, {"reason", reason}});
  if (f.json) {
    print_json({{"planned", s.planned},
                {"rendered", s.rendered},
                {"kept", s.skipped},
                {"failed", failures},
                {"seconds", s.seconds},
                {"images_per_s", rate},
                {"manifest", s.manifest}});
    return;
  }
  std::printf(
      "%s: %d samples of shard %s (%d rendered now, %d kept from before, %zu failed) in %.1f s: %.3f "
      "images/s; manifest %s\n",
      spec.name.c_str(), s.planned, f.shard.c_str(), s.rendered, s.skipped, s.failures.size(), s.seconds,
      rate, s.manifest.c_str());
  for (std::size_t k = 0; k < s.failures.size() && k < 10; ++k)
    std::printf("  sample %d failed: %s\n", s.failures[k].first, s.failures[k].second.c_str());
}

struct MergeFlags {
  std::vector<std::string> inputs;
  std::string output;
  bool json = false;
};

void run_merge(const MergeFlags& f) {
  const sim::MergeSummary s = sim::merge_datasets(f.inputs, f.output);
  if (f.json) {
    print_json({{"samples", s.samples}, {"failed", s.failed}, {"shards", f.inputs}, {"manifest", s.manifest}});
    return;
  }
  std::printf("merged %d samples (%d failed) from %zu folders into %s\n", s.samples, s.failed,
              f.inputs.size(), s.manifest.c_str());
}

}  // namespace

void add_dataset_commands(CLI::App& app) {
  auto flags = std::make_shared<DatasetFlags>();
  CLI::App* d = app.add_subcommand(
      "dataset",
      "Render a synthetic dataset from a SPEC (hmdsim.dataset/1), in shards if wanted (docs/dataset.md)");
  d->require_subcommand(0, 1);
  d->add_option("SPEC", flags->spec, "Dataset SPEC file (hmdsim.dataset/1)");
  d->add_option("-o,--output", flags->output, "Dataset folder (created; shards may share it)");
  d->add_option("--shard", flags->shard, "Render shard i of N: the samples whose index is i mod N")
      ->capture_default_str();
  d->add_flag("--resume", flags->resume,
              "Keep the finished samples and render the rest (after a crash or kill)");
  d->add_option("--threads", flags->threads, "Render threads (0: every core)")->capture_default_str();
  d->add_flag("-q,--quiet", flags->quiet, "No progress lines on stderr");
  add_json_flag(d, flags->json, "the summary");
  auto merge = std::make_shared<MergeFlags>();
  CLI::App* m =
      d->add_subcommand("merge", "Join shard folders into one dataset; refuses gaps and duplicates");
  m->add_option("SHARDS", merge->inputs, "Shard folders (hmdsim dataset … --shard i/N -o FOLDER)")
      ->required();
  m->add_option("-o,--output", merge->output, "The merged dataset folder (may be a shared shard folder)")
      ->required();
  add_json_flag(m, merge->json, "the summary");
  m->callback([merge] { run_merge(*merge); });
  d->callback([flags, d] {
    if (d->get_subcommands().empty()) run_dataset(*flags);
  });
}

}  // namespace hmd::app
