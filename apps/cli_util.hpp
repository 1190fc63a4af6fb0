// Helpers shared by the hmdsim subcommands: flag parsing and output. No physics here.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "hmd/calib/gaze_eval.hpp"

#include "hmd/workflow/report.hpp"

namespace hmd::app {

/// A command's typed options (a workflow job's) and its --json flag.
template <class Job>
struct WithJson {
  Job job;
  bool json = false;
};

/// Parses "x,y,z" given to `flag`; throws hmd::InputError naming the flag otherwise.
Eigen::Vector3d parse_vec3(const std::string& text, const std::string& flag);
/// Parses "a,b,c,…" (one or more numbers, each finite and > 0) the same way.
std::vector<double> parse_positive_list(const std::string& text, const std::string& flag);
/// Parses a headset slip, "dx,dy,dz" (mm) or "dx,dy,dz,yaw,pitch" (mm, deg), the same way.
calib::HeadsetSlip parse_slip(const std::string& text, const std::string& flag);
/// Adds --draw-user SEED (the frames' user drawn from the population, docs/calibration.md "Users")
/// to `c`; the returned function, called in the callback, sets `target` when the flag was given.
std::function<void()> add_draw_user(CLI::App* c, std::optional<std::uint64_t>& target);
/// Parses "x,y" the same way.
Eigen::Vector2d parse_vec2(const std::string& text, const std::string& flag);
/// Prints a JSON document (pretty, newline-terminated) on stdout.
void print_json(const nlohmann::json& doc);
/// A command's result document: written atomically to `output` when it is given (its paths then
/// relative to it), and printed with `json` or when `output` is "-" (stdout). True when printed (the
/// caller then prints no summary).
bool emit_document(nlohmann::json doc, const std::string& output, bool json);
/// A workflow step's result: its document with `json`, else its summary lines.
void print_report(const workflow::StepReport& report, bool json);
/// Prints each line on stdout as it comes (flushed, so a log shows the stages of a long job); on
/// stderr with `json`, where stdout holds only the JSON document.
workflow::Log stdout_log(bool json = false);
/// The --json flag: `what` is printed as one JSON document on stdout instead of the summary.
void add_json_flag(CLI::App* command, bool& json, const std::string& what = "the result");

}  // namespace hmd::app
