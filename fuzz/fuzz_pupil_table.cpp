// Real-frame ground-truth tables (gt.csv, docs/tracking.md "Real frames") with the tracker output
// scored against them. Input: results.jsonl, "----", gt.csv.
#include "fuzz_support.hpp"
#include "hmd/calib/pupil_eval.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto [results, table] = hmd::fuzz::split_input(hmd::fuzz::bytes(data, size));
  const std::string results_file = hmd::fuzz::write_input("in/table/results.jsonl", results);
  const std::string table_file = hmd::fuzz::write_input("in/table/gt.csv", table);
  return hmd::fuzz::run([&] { hmd::calib::evaluate_pupil_results_against_table(results_file, table_file); });
}
