#include "optics_commands.hpp"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>

#include "cli_util.hpp"
#include "hmd/core/error.hpp"
#include "hmd/optics/medium.hpp"
#include "hmd/optics/specular_path.hpp"
#include "hmd/optics/system.hpp"
#include "hmd/sim/system_file.hpp"

namespace hmd::app {
namespace {

struct OpticsFlags {
  std::string material;
  std::string file;
  std::optional<double> wavelength_nm;
  std::string origin = "0,0,-10";
  std::string direction = "0,0,1";
  std::string target;
  std::string guess;
  int reflect_at = -1;
  int surface_count = -1;
  bool json = false;
};

double wavelength_or_design(const OpticsFlags& f, const optics::System& system) {
  const double w = f.wavelength_nm.value_or(system.design_wavelength_nm);
  if (const std::string problem = sim::wavelength_problem(system, w); !problem.empty())
    throw InputError("--wavelength-nm: " + problem);
  return w;
}

void run_ior(const OpticsFlags& f) {
  const optics::Medium* m = optics::find_material(f.material);
  if (!m) {
    std::string names;
    for (const auto& known : optics::material_catalogue()) names += (names.empty() ? "" : ", ") + known.name;
    throw InputError("unknown material " + core::quoted(f.material) + " (catalogue: " + names + ")");
  }
  const double w = *f.wavelength_nm;  // a required flag
  if (!std::isfinite(w) || !m->valid_at(w))
    throw InputError("--wavelength-nm: " + std::to_string(w) + " is outside " + m->name + "'s data range " +
                     std::to_string(m->min_wavelength_nm) + "-" + std::to_string(m->max_wavelength_nm) +
                     " nm");
  const double n = m->index(w);
  if (f.json) {
    print_json({{"material", m->name}, {"wavelength_nm", w}, {"n", n}});
  } else {
    std::printf("%s at %.2f nm: n = %.6f\n", m->name.c_str(), w, n);
  }
}

nlohmann::json optional_json(const std::optional<double>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json();
}

void run_paraxial(const OpticsFlags& f) {
  const optics::System system = sim::load_system_file(f.file);
  const double w = wavelength_or_design(f, system);
  const auto p = optics::paraxial(system, w);
  if (!p) throw InputError(f.file + ": the system has no optical power; paraxial focal data are undefined");
  if (f.json) {
    print_json({{"system", system.name},
                {"wavelength_nm", w},
                {"power_D", p->power_D},
                {"efl_mm", p->efl_mm},
                {"bfl_mm", p->bfl_mm},
                {"ffl_mm", p->ffl_mm},
                {"front_principal_mm", p->front_principal_mm},
                {"rear_principal_mm", p->rear_principal_mm},
                {"n_object", p->n_object},
                {"n_image", p->n_image},
                {"last_powered_surface", p->last_powered_surface},
                {"entrance_pupil_mm", optional_json(p->entrance_pupil_mm)},
                {"entrance_pupil_at_infinity", p->entrance_pupil_at_infinity},
                {"pupil_magnification", optional_json(p->pupil_magnification)}});
    return;
  }
  std::printf("%s at %.2f nm (positions along +z in mm)\n", system.name.c_str(), w);
  std::printf("  power                 %10.4f D\n", p->power_D);
  std::printf("  effective focal len.  %10.4f mm\n", p->efl_mm);
  std::printf("  front focal point     %10.4f mm from the first vertex\n", p->ffl_mm);
  std::printf("  back focal point      %10.4f mm from surface %d\n", p->bfl_mm, p->last_powered_surface);
  std::printf("  front principal plane %10.4f mm from the first vertex\n", p->front_principal_mm);
  std::printf("  rear principal plane  %10.4f mm from surface %d\n", p->rear_principal_mm,
              p->last_powered_surface);
  if (p->entrance_pupil_mm) {
    std::printf("  entrance pupil        %10.4f mm from the first vertex\n", *p->entrance_pupil_mm);
    std::printf("  pupil magnification   %10.4f\n", *p->pupil_magnification);
  } else if (p->entrance_pupil_at_infinity) {
    std::printf("  entrance pupil        at infinity (telecentric in object space)\n");
  } else {
    std::printf("  entrance pupil        (no surface is marked \"stop\")\n");
  }
}

/// The ray at every surface of a chain, as JSON rows (shared by `trace` and `solve`).
nlohmann::json path_rows(const optics::Chain& chain, const std::vector<optics::TraceEvent>& events,
                         const optics::ChainTrace& trace) {
  nlohmann::json rows = nlohmann::json::array();
  for (size_t i = 0; i < events.size(); ++i) {
    const bool failed = static_cast<int>(i) == trace.failed_surface;
    const bool located = !failed || trace.status == optics::TraceStatus::kOutsideAperture ||
                         trace.status == optics::TraceStatus::kTotalInternalReflection;
    rows.push_back(
        {{"index", i},
         {"name", chain[i].name},
         {"interaction", chain[i].interaction == optics::Interaction::kReflect ? "reflect" : "refract"},
         {"point_mm", located ? to_json(events[i].point) : nlohmann::json()},
         {"direction", to_json(events[i].direction_after)},
         {"medium", failed ? chain[i].medium_before : chain[i].medium_after},
         {"n", events[i].n_after},
         {"status", failed ? optics::to_string(trace.status) : "ok"}});
  }
  return rows;
}

void print_path_rows(const nlohmann::json& rows) {
  std::printf("  %-3s %-22s %-34s %-30s %-18s %s\n", "#", "surface", "point (mm)", "direction after",
              "medium", "n");
  for (const auto& row : rows) {
    const auto& p = row["point_mm"];
    const auto& d = row["direction"];
    char point[64] = "-", direction[64];
    if (!p.is_null())
      std::snprintf(point, sizeof point, "(%.5f, %.5f, %.5f)", p[0].get<double>(), p[1].get<double>(),
                    p[2].get<double>());
    std::snprintf(direction, sizeof direction, "(%.6f, %.6f, %.6f)", d[0].get<double>(), d[1].get<double>(),
                  d[2].get<double>());
    const std::string status = row["status"].get<std::string>();
    std::printf("  %-3d %-22s %-34s %-30s %-18s %.6f  %s\n", row["index"].get<int>(),
                row["name"].get<std::string>().c_str(), point, direction,
                row["medium"].get<std::string>().c_str(), row["n"].get<double>(),
                status == "ok" ? "" : status.c_str());
  }
}

Eigen::Vector3d unit_direction(const std::string& text, const std::string& flag) {
  const Eigen::Vector3d d = parse_vec3(text, flag);
  if (d.stableNorm() == 0.0) throw InputError(flag + ": the direction must be non-zero");
  return d.stableNormalized();
}

void run_trace(const OpticsFlags& f) {
  const optics::System system = sim::load_system_file(f.file);
  const double w = wavelength_or_design(f, system);
  const Eigen::Vector3d origin = parse_vec3(f.origin, "--origin-mm");
  const Eigen::Vector3d dir = unit_direction(f.direction, "--dir");
  const optics::Chain chain = system.chain(w);
  std::vector<optics::TraceEvent> events;
  const optics::ChainTrace trace = optics::trace_chain(chain, optics::Ray{origin, dir}, &events);
  const nlohmann::json rows = path_rows(chain, events, trace);
  const bool ok = trace.status == optics::TraceStatus::kOk;
  if (f.json) {
    print_json({{"system", system.name},
                {"wavelength_nm", w},
                {"origin_mm", to_json(origin)},
                {"direction", to_json(dir)},
                {"status", optics::to_string(trace.status)},
                {"stopped_at", ok ? nlohmann::json() : nlohmann::json(trace.failed_surface)},
                {"surfaces", rows}});
    return;
  }
  std::printf("%s at %.2f nm, ray from (%g, %g, %g) mm\n", system.name.c_str(), w, origin.x(), origin.y(),
              origin.z());
  print_path_rows(rows);
  if (!ok)
    std::printf("  stopped at surface %d (%s): %s\n", trace.failed_surface,
                chain[trace.failed_surface].name.c_str(), optics::to_string(trace.status));
}

void run_solve(const OpticsFlags& f) {
  const optics::System system = sim::load_system_file(f.file);
  const double w = wavelength_or_design(f, system);
  const Eigen::Vector3d from = parse_vec3(f.origin, "--from-mm");
  const Eigen::Vector3d to = parse_vec3(f.target, "--to-mm");
  const int count = static_cast<int>(system.surfaces.size());
  optics::Chain chain;
  Eigen::Vector3d guess = to - from;
  if (f.reflect_at >= 0) {
    if (f.reflect_at >= count)
      throw InputError("--reflect-at: surface " + std::to_string(f.reflect_at) +
                       " does not exist (the system has " + std::to_string(count) + ")");
    chain = system.reflection_chain(f.reflect_at, w);
    guess = system.reflection_guess(f.reflect_at, from, to);
  } else {
    const int k = f.surface_count >= 0 ? f.surface_count : system.surfaces_before(to.z());
    if (k > count) throw InputError("--surfaces: the system has only " + std::to_string(count) + " surfaces");
    chain = system.chain(w);
    chain.resize(k);
  }
  if (!f.guess.empty()) guess = unit_direction(f.guess, "--guess-dir");
  optics::PathSolverOptions options;
  options.search_half_angle_rad = 0.3;
  const optics::PathSolution s = optics::solve_specular_path(chain, from, to, guess, options);
  std::vector<optics::TraceEvent> events;
  const optics::ChainTrace trace = optics::trace_chain(chain, optics::Ray{from, s.direction}, &events);
  const bool ok = s.status == optics::PathStatus::kConverged;
  const nlohmann::json rows = ok ? path_rows(chain, events, trace) : nlohmann::json::array();
  if (f.json) {
    print_json({{"system", system.name},
                {"wavelength_nm", w},
                {"from_mm", to_json(from)},
                {"to_mm", to_json(to)},
                {"status", optics::to_string(s.status)},
                {"converged", ok},
                {"direction", ok ? to_json(s.direction) : nlohmann::json()},
                {"miss_distance_mm", s.miss_distance_mm},
                {"iterations", s.iterations},
                {"surfaces", rows}});
    return;
  }
  std::printf("%s at %.2f nm: path from (%g, %g, %g) to (%g, %g, %g) mm through %zu surfaces\n",
              system.name.c_str(), w, from.x(), from.y(), from.z(), to.x(), to.y(), to.z(), chain.size());
  if (!ok) {
    std::printf("  no path: %s\n", optics::to_string(s.status));
    return;
  }
  std::printf("  launch direction (%.9f, %.9f, %.9f), target missed by %.2e mm after %d iterations\n",
              s.direction.x(), s.direction.y(), s.direction.z(), s.miss_distance_mm, s.iterations);
  print_path_rows(rows);
}

}  // namespace

void add_optics_commands(CLI::App& app) {
  auto flags = std::make_shared<OpticsFlags>();
  CLI::App* optics =
      app.add_subcommand("optics", "Materials, paraxial analysis and ray traces of system files");
  optics->require_subcommand(1);

  CLI::App* ior = optics->add_subcommand("ior", "Refractive index of a catalogue material");
  ior->add_option("MATERIAL", flags->material, "Catalogue name (air, pmma, bk7, navarro_cornea, ...)")
      ->required();
  ior->add_option("--wavelength-nm", flags->wavelength_nm, "Wavelength in nm")->required();
  ior->add_flag("--json", flags->json, "Print one JSON document");
  ior->callback([flags] { run_ior(*flags); });

  CLI::App* par = optics->add_subcommand("paraxial", "First-order properties of a system file");
  par->add_option("FILE", flags->file, "System file (hmdsim.system/1)")->required();
  par->add_option("--wavelength-nm", flags->wavelength_nm,
                  "Wavelength in nm (default: the design wavelength)");
  par->add_flag("--json", flags->json, "Print one JSON document");
  par->callback([flags] { run_paraxial(*flags); });

  CLI::App* trace = optics->add_subcommand("trace", "Trace one ray through a system file");
  trace->add_option("FILE", flags->file, "System file (hmdsim.system/1)")->required();
  trace->add_option("--origin-mm", flags->origin, "Ray origin x,y,z in the system frame (mm)")
      ->capture_default_str();
  trace->add_option("--dir", flags->direction, "Ray direction x,y,z (normalised for you)")
      ->capture_default_str();
  trace->add_option("--wavelength-nm", flags->wavelength_nm,
                    "Wavelength in nm (default: the design wavelength)");
  trace->add_flag("--json", flags->json, "Print one JSON document");
  trace->callback([flags] { run_trace(*flags); });

  CLI::App* solve = optics->add_subcommand(
      "solve", "Find the ray from one point through the system to another (specular-path solver)");
  solve->add_option("FILE", flags->file, "System file (hmdsim.system/1)")->required();
  solve->add_option("--from-mm", flags->origin, "Start point x,y,z in the system frame (mm), e.g. a camera")
      ->required();
  solve->add_option("--to-mm", flags->target, "Target point x,y,z (mm): a pupil-edge point, an LED")
      ->required();
  solve->add_option("--reflect-at", flags->reflect_at,
                    "Reflect at this surface index and come back out (0: corneal glint, Purkinje I)");
  solve->add_option("--surfaces", flags->surface_count,
                    "Refract through this many leading surfaces (default: those before the target's z)");
  solve->add_option("--guess-dir", flags->guess,
                    "Initial launch direction x,y,z (default: a geometric guess)");
  solve->add_option("--wavelength-nm", flags->wavelength_nm,
                    "Wavelength in nm (default: the design wavelength)");
  solve->add_flag("--json", flags->json, "Print one JSON document");
  solve->callback([flags] { run_solve(*flags); });
}

}  // namespace hmd::app
