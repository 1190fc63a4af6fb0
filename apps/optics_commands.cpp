#include "optics_commands.hpp"

#include <memory>
#include <optional>

#include "cli_util.hpp"
#include "hmd/workflow/optics_jobs.hpp"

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

void run_solve(const OpticsFlags& f) {
  workflow::PathQuery q;
  q.system_file = f.file;
  q.wavelength_nm = f.wavelength_nm;
  q.from_mm = parse_vec3(f.origin, "--from-mm");
  q.to_mm = parse_vec3(f.target, "--to-mm");
  q.reflect_at = f.reflect_at;
  q.surfaces = f.surface_count;
  if (!f.guess.empty()) q.guess = parse_vec3(f.guess, "--guess-dir");
  print_report(workflow::solve_path(q), f.json);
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
  ior->callback([flags] { print_report(workflow::material_index(flags->material, *flags->wavelength_nm), flags->json); });

  CLI::App* par = optics->add_subcommand("paraxial", "First-order properties of a system file");
  par->add_option("FILE", flags->file, "System file (hmdsim.system/1)")->required();
  par->add_option("--wavelength-nm", flags->wavelength_nm,
                  "Wavelength in nm (default: the design wavelength)");
  par->add_flag("--json", flags->json, "Print one JSON document");
  par->callback([flags] { print_report(workflow::paraxial_data(flags->file, flags->wavelength_nm), flags->json); });

  CLI::App* trace = optics->add_subcommand("trace", "Trace one ray through a system file");
  trace->add_option("FILE", flags->file, "System file (hmdsim.system/1)")->required();
  trace->add_option("--origin-mm", flags->origin, "Ray origin x,y,z in the system frame (mm)")
      ->capture_default_str();
  trace->add_option("--dir", flags->direction, "Ray direction x,y,z (normalised for you)")
      ->capture_default_str();
  trace->add_option("--wavelength-nm", flags->wavelength_nm,
                    "Wavelength in nm (default: the design wavelength)");
  trace->add_flag("--json", flags->json, "Print one JSON document");
  trace->callback([flags] {
    print_report(workflow::trace_ray(flags->file, flags->wavelength_nm, parse_vec3(flags->origin, "--origin-mm"),
                                     parse_vec3(flags->direction, "--dir")),
                 flags->json);
  });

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
                    "Refract through this many leading surfaces (default: those before the target's z)")
      ->check(CLI::NonNegativeNumber);
  solve->add_option("--guess-dir", flags->guess,
                    "Initial launch direction x,y,z (default: a geometric guess)");
  solve->add_option("--wavelength-nm", flags->wavelength_nm,
                    "Wavelength in nm (default: the design wavelength)");
  solve->add_flag("--json", flags->json, "Print one JSON document");
  solve->callback([flags] { run_solve(*flags); });
}

}  // namespace hmd::app
