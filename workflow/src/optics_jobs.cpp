#include "hmd/workflow/optics_jobs.hpp"

#include <cmath>
#include <cstdio>
#include <vector>

#include "hmd/core/error.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/optics/medium.hpp"
#include "hmd/optics/specular_path.hpp"
#include "hmd/optics/system.hpp"
#include "hmd/sim/geometry_json.hpp"
#include "hmd/sim/system_file.hpp"

namespace hmd::workflow {
namespace {

double wavelength_or_design(std::optional<double> wavelength_nm, const optics::System& system) {
  const double w = wavelength_nm.value_or(system.design_wavelength_nm);
  if (const std::string problem = sim::wavelength_problem(system, w); !problem.empty())
    throw ParameterError("wavelength_nm", problem);
  return w;
}

nlohmann::json optional_json(const std::optional<double>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json();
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
         {"point_mm", located ? sim::vec3_json(events[i].point) : nlohmann::json()},
         {"direction", sim::vec3_json(events[i].direction_after)},
         {"medium", failed ? chain[i].medium_before : chain[i].medium_after},
         {"n", events[i].n_after},
         {"status", failed ? optics::to_string(trace.status) : "ok"}});
  }
  return rows;
}

void add_path_rows(StepReport& r, const nlohmann::json& rows) {
  r.add("  %-3s %-22s %-34s %-30s %-18s %s", "#", "surface", "point (mm)", "direction after", "medium", "n");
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
    r.add("  %-3d %-22s %-34s %-30s %-18s %.6f  %s", row["index"].get<int>(), row["name"].get<std::string>().c_str(),
          point, direction, row["medium"].get<std::string>().c_str(), row["n"].get<double>(),
          status == "ok" ? "" : status.c_str());
  }
}

Eigen::Vector3d unit(const Eigen::Vector3d& d, const std::string& parameter) {
  if (d.stableNorm() == 0.0) throw ParameterError(parameter, "the direction must be non-zero");
  return d.stableNormalized();
}

}  // namespace

StepReport material_index(const std::string& material, double w) {
  const optics::Medium* m = optics::find_material(material);
  if (!m) {
    std::string names;
    for (const auto& known : optics::material_catalogue()) names += (names.empty() ? "" : ", ") + known.name;
    throw InputError("unknown material " + core::quoted(material) + " (catalogue: " + names + ")");
  }
  if (!std::isfinite(w) || !m->valid_at(w))
    throw ParameterError("wavelength_nm", std::to_string(w) + " is outside " + m->name + "'s data range " +
                                              std::to_string(m->min_wavelength_nm) + "-" +
                                              std::to_string(m->max_wavelength_nm) + " nm");
  const double n = m->index(w);
  StepReport r;
  r.document = {{"material", m->name}, {"wavelength_nm", w}, {"n", n}};
  r.add("%s at %.2f nm: n = %.6f", m->name.c_str(), w, n);
  return r;
}

StepReport paraxial_data(const std::string& file, std::optional<double> wavelength_nm) {
  const optics::System system = sim::load_system_file(file);
  const double w = wavelength_or_design(wavelength_nm, system);
  const auto p = optics::paraxial(system, w);
  if (!p) throw InputError(file + ": the system has no optical power; paraxial focal data are undefined");
  StepReport r;
  r.document = {{"system", system.name},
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
                {"pupil_magnification", optional_json(p->pupil_magnification)}};
  r.add("%s at %.2f nm (positions along +z in mm)", system.name.c_str(), w);
  r.add("  power                 %10.4f D", p->power_D);
  r.add("  effective focal len.  %10.4f mm", p->efl_mm);
  r.add("  front focal point     %10.4f mm from the first vertex", p->ffl_mm);
  r.add("  back focal point      %10.4f mm from surface %d", p->bfl_mm, p->last_powered_surface);
  r.add("  front principal plane %10.4f mm from the first vertex", p->front_principal_mm);
  r.add("  rear principal plane  %10.4f mm from surface %d", p->rear_principal_mm, p->last_powered_surface);
  if (p->entrance_pupil_mm) {
    r.add("  entrance pupil        %10.4f mm from the first vertex", *p->entrance_pupil_mm);
    r.add("  pupil magnification   %10.4f", *p->pupil_magnification);
  } else if (p->entrance_pupil_at_infinity) {
    r.add("  entrance pupil        at infinity (telecentric in object space)");
  } else {
    r.add("  entrance pupil        (no surface is marked \"stop\")");
  }
  return r;
}

StepReport trace_ray(const std::string& file, std::optional<double> wavelength_nm, const Eigen::Vector3d& origin,
                     const Eigen::Vector3d& direction) {
  const optics::System system = sim::load_system_file(file);
  const double w = wavelength_or_design(wavelength_nm, system);
  const Eigen::Vector3d dir = unit(direction, "dir");
  const optics::Chain chain = system.chain(w);
  std::vector<optics::TraceEvent> events;
  const optics::ChainTrace trace = optics::trace_chain(chain, optics::Ray{origin, dir}, &events);
  const nlohmann::json rows = path_rows(chain, events, trace);
  const bool ok = trace.status == optics::TraceStatus::kOk;
  StepReport r;
  r.document = {{"system", system.name},
                {"wavelength_nm", w},
                {"origin_mm", sim::vec3_json(origin)},
                {"direction", sim::vec3_json(dir)},
                {"status", optics::to_string(trace.status)},
                {"stopped_at", ok ? nlohmann::json() : nlohmann::json(trace.failed_surface)},
                {"surfaces", rows}};
  r.add("%s at %.2f nm, ray from (%g, %g, %g) mm", system.name.c_str(), w, origin.x(), origin.y(), origin.z());
  add_path_rows(r, rows);
  if (!ok)
    r.add("  stopped at surface %d (%s): %s", trace.failed_surface, chain[trace.failed_surface].name.c_str(),
          optics::to_string(trace.status));
  return r;
}

StepReport solve_path(const PathQuery& q) {
  const optics::System system = sim::load_system_file(q.system_file);
  const double w = wavelength_or_design(q.wavelength_nm, system);
  const Eigen::Vector3d& from = q.from_mm;
  const Eigen::Vector3d& to = q.to_mm;
  const int count = static_cast<int>(system.surfaces.size());
  optics::Chain chain;
  Eigen::Vector3d guess = to - from;
  if (q.reflect_at >= 0) {
    if (q.reflect_at >= count)
      throw ParameterError("reflect_at", "surface " + std::to_string(q.reflect_at) + " does not exist (the system has " +
                                             std::to_string(count) + ")");
    chain = system.reflection_chain(q.reflect_at, w);
    guess = system.reflection_guess(q.reflect_at, from, to);
  } else {
    const int k = q.surfaces >= 0 ? q.surfaces : system.surfaces_before(to.z());
    if (k > count) throw ParameterError("surfaces", "the system has only " + std::to_string(count) + " surfaces");
    chain = system.chain(w);
    chain.resize(k);
  }
  if (q.guess) guess = unit(*q.guess, "guess_dir");
  optics::PathSolverOptions options;
  options.search_half_angle_rad = 0.3;
  const optics::PathSolution s = optics::solve_specular_path(chain, from, to, guess, options);
  std::vector<optics::TraceEvent> events;
  const optics::ChainTrace trace = optics::trace_chain(chain, optics::Ray{from, s.direction}, &events);
  const bool ok = s.status == optics::PathStatus::kConverged;
  const nlohmann::json rows = ok ? path_rows(chain, events, trace) : nlohmann::json::array();
  StepReport r;
  r.document = {{"system", system.name},
                {"wavelength_nm", w},
                {"from_mm", sim::vec3_json(from)},
                {"to_mm", sim::vec3_json(to)},
                {"status", optics::to_string(s.status)},
                {"converged", ok},
                {"direction", ok ? sim::vec3_json(s.direction) : nlohmann::json()},
                {"miss_distance_mm", s.miss_distance_mm},
                {"iterations", s.iterations},
                {"surfaces", rows}};
  r.add("%s at %.2f nm: path from (%g, %g, %g) to (%g, %g, %g) mm through %zu surfaces", system.name.c_str(), w,
        from.x(), from.y(), from.z(), to.x(), to.y(), to.z(), chain.size());
  if (!ok) {
    r.add("  no path: %s", optics::to_string(s.status));
    return r;
  }
  r.add("  launch direction (%.9f, %.9f, %.9f), target missed by %.2e mm after %d iterations", s.direction.x(),
        s.direction.y(), s.direction.z(), s.miss_distance_mm, s.iterations);
  add_path_rows(r, rows);
  return r;
}

}  // namespace hmd::workflow
