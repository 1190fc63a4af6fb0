#include "hmd/sim/labels.hpp"

#include <cmath>
#include <numbers>

#include "hmd/optics/specular_path.hpp"
#include "hmd/sim/render_geometry.hpp"

namespace hmd::sim {
namespace {

using optics::Chain;
using optics::ChainSurface;
using optics::Vec2;

constexpr double kDeg = 180.0 / std::numbers::pi;

/// Mirror image of a point in the hot mirror's coated plane: unfolds the reflection for initial guesses.
Vec3 unfold(const Scene& scene, const Vec3& p) {
  if (!scene.mirror.present) return p;
  const Vec3 n = scene.mirror.hmd_from_mirror.linear().col(2);
  const Vec3 o = scene.mirror.hmd_from_mirror.translation();
  return p - 2.0 * (p - o).dot(n) * n;
}

std::optional<Vec2> pixel_of(const Scene& scene, const Vec3& direction_in_hmd) {
  const Vec3 d = scene.camera.hmd_from_camera.linear().transpose() * direction_in_hmd;
  return scene.camera.intrinsics.project(d);
}

Pose hmd_from_eye_system(const Scene& scene) {
  return scene.eye.hmd_from_eye() * scene.eye.eye_from_system();
}

optics::PathSolverOptions solver_options() {
  optics::PathSolverOptions o;
  o.tolerance_mm = 1e-9;
  o.search_half_angle_rad = 0.15;
  o.search_rings = 6;
  return o;
}

/// The chain surface as a mirror: it reflects, staying in the medium the light arrives in.
ChainSurface reflecting(ChainSurface c) {
  c.interaction = optics::Interaction::kReflect;
  c.n_after = c.n_before;
  c.medium_after = c.medium_before;
  return c;
}

/// The render primitive a chain surface is (camera_to_eye_chain's names), or −1.
int primitive_of(const RenderGeometry& geometry, const std::string& chain_name) {
  if (chain_name == "hot_mirror") return geometry.mirror_front();
  const int direct = geometry.find(chain_name);
  return direct >= 0 ? direct : geometry.find("eye_" + chain_name);
}

/// The name of the first surface that blocks the traced path camera → chain → target (a surface
/// met on a segment before the segment's own end), or empty when the path is clear.
std::string path_blocker(const RenderGeometry& geometry, const Chain& chain, const Vec3& camera,
                         const Vec3& direction, const Vec3& target, int target_primitive) {
  std::vector<optics::TraceEvent> events;
  optics::trace_chain(chain, optics::Ray{camera, direction}, &events);
  std::vector<Vec3> points{camera};
  std::vector<int> primitives{-1};
  for (size_t k = 0; k < events.size(); ++k) {
    points.push_back(events[k].point);
    primitives.push_back(primitive_of(geometry, chain[k].name));
  }
  points.push_back(target);
  primitives.push_back(target_primitive);
  for (size_t k = 0; k + 1 < points.size(); ++k) {
    const Vec3 d = points[k + 1] - points[k];
    const double length = d.norm();
    const auto hit = geometry.intersect(optics::Ray{points[k], d / length}, primitives[k], length - 1e-6);
    if (hit && hit->primitive != primitives[k + 1]) return geometry.primitives()[hit->primitive].name;
  }
  return {};
}

nlohmann::json vec(const Vec3& v) {
  return {v.x(), v.y(), v.z()};
}
nlohmann::json vec(const Vec2& v) {
  return {v.x(), v.y()};
}

nlohmann::json pose(const Pose& p) {
  const Eigen::Matrix3d& r = p.linear();
  return {{"position_mm", vec(Vec3(p.translation()))},
          {"rotation", {vec(Vec3(r.row(0))), vec(Vec3(r.row(1))), vec(Vec3(r.row(2)))}}};
}

nlohmann::json led_profile(const LedProfile& p) {
  return {{"radiant_intensity_mw_sr", 1e3 * p.radiant_intensity_w_sr},
          {"emission_half_angle_deg", p.half_angle * kDeg},
          {"cos_exponent", p.exponent()},
          {"led_diameter_mm", 2.0 * p.radius}};
}

nlohmann::json surfaces(const optics::System& s, double wavelength_nm) {
  nlohmann::json out = nlohmann::json::array();
  const optics::Chain chain = s.chain(wavelength_nm);
  for (size_t i = 0; i < s.surfaces.size(); ++i) {
    const double c = optics::vertex_curvature(s.surfaces[i].surface.shape);
    const auto* conic = std::get_if<optics::Conic>(&s.surfaces[i].surface.shape);
    out.push_back({{"name", s.surfaces[i].name},
                   {"radius_mm", c != 0.0 ? nlohmann::json(1.0 / c) : nlohmann::json()},
                   {"conic", conic ? conic->conic : 0.0},
                   {"thickness_mm", s.surfaces[i].thickness},
                   {"aperture_radius_mm", optics::aperture_outer_radius(s.surfaces[i].surface.aperture)},
                   {"medium", s.surfaces[i].medium_after.name},
                   {"n", chain[i].n_after}});
  }
  return out;
}

/// The resolved scene: every parameter the render used, after defaults and overrides.
nlohmann::json scene_parameters(const Scene& s) {
  const Eye& e = s.eye;
  const optics::Camera& k = s.camera.intrinsics;
  const Sensor& sensor = s.camera.sensor;
  nlohmann::json leds = nlohmann::json::array();
  for (int i = 0; i < s.leds.count; ++i) leds.push_back(vec(s.leds.led_position_in_hmd(i)));
  nlohmann::json ring_lights = nlohmann::json::array();
  for (const Vec3& p : s.ring_lights.positions_in_hmd) ring_lights.push_back(vec(p));
  nlohmann::json meshes = nlohmann::json::array();
  for (const ExtraMesh& m : s.meshes)
    meshes.push_back({{"file", m.file}, {"mesh", m.mesh.name}, {"class", m.mask_class}});
  nlohmann::json out = {{"wavelength_nm", s.wavelength_nm},
          {"eye",
           {{"system_file", e.system_file},
            {"side", e.side},
            {"hmd_from_eye", pose(e.hmd_from_eye())},
            {"apex_distance_mm", e.apex_distance},
            {"eyeball_radius_mm", e.eyeball_radius},
            {"kappa_horizontal_deg", e.kappa_horizontal * kDeg},
            {"kappa_vertical_deg", e.kappa_vertical * kDeg},
            {"pupil_diameter_mm", 2.0 * e.pupil_radius},
            {"iris_radius_mm", e.iris_radius},
            {"iris_root_radius_mm", e.iris_root_radius()},
            {"iris_albedo", e.iris_albedo},
            {"iris_texture_contrast", e.iris_texture_contrast},
            {"iris_pattern_seed", e.iris_pattern_seed},
            {"sclera_albedo", e.sclera_albedo},
            {"retina_retroreflectance", e.retina_retroreflectance},
            {"retro_lobe_deg", e.retro_lobe * kDeg},
            {"eyelids_file", e.eyelids_file},
            {"eyelid_openness", e.eyelid_openness},
            {"surfaces", surfaces(e.optics, s.wavelength_nm)}}},
          {"lens",
           {{"system_file", s.lens.system_file},
            {"hmd_from_lens", pose(s.lens.hmd_from_lens)},
            {"surfaces", surfaces(s.lens.optics, s.wavelength_nm)}}},
          {"led_ring",
           {{"on", s.leds.on},
            {"wavelength_nm", s.leds.wavelength_nm},
            {"axis", vec(s.leds.axis_in_hmd())},
            {"positions_mm", leds},
            {"profile", led_profile(s.leds.profile)}}},
          {"lens_holder",
           {{"inner_radius_mm", s.holder.inner_radius},
            {"outer_radius_mm", s.holder.outer_radius},
            {"eye_face_mm", s.holder.eye_face_z},
            {"display_face_mm", s.holder.display_face_z},
            {"albedo", s.holder.albedo},
            {"ring_inner_radius_mm", s.holder.ring_inner_radius},
            {"ring_outer_radius_mm", s.holder.ring_outer_radius},
            {"ring_albedo", s.holder.ring_albedo}}},
          {"ring_lights",
           {{"on", s.ring_lights.on},
            {"positions_mm", ring_lights},
            {"aim_mm", vec(s.ring_lights.aim_in_hmd)},
            {"profile", led_profile(s.ring_lights.profile)}}},
          {"hot_mirror",
           {{"present", s.mirror.present},
            {"hmd_from_mirror", pose(s.mirror.hmd_from_mirror)},
            {"width_mm", s.mirror.width},
            {"height_mm", s.mirror.height},
            {"thickness_mm", s.mirror.thickness},
            {"glass", s.mirror.glass.name},
            {"coating",
             {{"edge_nm", s.mirror.coating.edge_nm},
              {"edge_width_nm", s.mirror.coating.edge_width_nm},
              {"effective_index", s.mirror.coating.effective_index},
              {"max_reflectance", s.mirror.coating.max_reflectance},
              {"max_transmittance", s.mirror.coating.max_transmittance}}}}},
          {"camera",
           {{"hmd_from_camera", pose(s.camera.hmd_from_camera)},
            {"resolution_px", {k.width, k.height}},
            {"fx", k.fx},
            {"fy", k.fy},
            {"cx", k.cx},
            {"cy", k.cy},
            {"distortion",
             {{"k1", k.distortion.k1},
              {"k2", k.distortion.k2},
              {"k3", k.distortion.k3},
              {"p1", k.distortion.p1},
              {"p2", k.distortion.p2}}},
            {"focus_distance_mm", sensor.focus_distance_mm}}},
          {"display",
           {{"hmd_from_display", pose(s.display.hmd_from_display)},
            {"size_mm", {s.display.width, s.display.height}},
            {"resolution_px", {s.display.width_px, s.display.height_px}},
            {"on", s.display.on},
            {"pattern", s.display.pattern},
            {"radiance_w_m2_sr", s.display.radiance_w_m2_sr}}},
          {"meshes", meshes}};
  // The appearance features, when on (a render without them keeps the document it had).
  if (e.iris_texture().has_features())
    out["eye"]["iris_features"] = {
        {"crypts", e.iris_crypts}, {"furrows", e.iris_furrows}, {"spots", e.iris_spots}};
  if (e.sclera_vessels > 0.0) out["eye"]["sclera_vessels"] = e.sclera_vessels;
  if (e.tear_meniscus_mm > 0.0) out["eye"]["tear_meniscus_mm"] = e.tear_meniscus_mm;
  if (e.caruncle)
    out["eye"]["caruncle"] = {{"width_mm", e.caruncle->width_mm},
                              {"height_mm", e.caruncle->height_mm},
                              {"elevation_mm", e.caruncle->elevation_mm},
                              {"albedo", e.caruncle->albedo},
                              {"plica_width_mm", e.caruncle->plica_width_mm},
                              {"plica_albedo", e.caruncle->plica_albedo},
                              {"seed", e.caruncle->seed}};
  if (s.dust.on())
    out["dust"] = {{"lens", s.dust.lens}, {"hot_mirror", s.dust.hot_mirror}, {"seed", s.dust.seed}};
  if (s.haze.on())
    out["haze"] = {{"lens", s.haze.lens},
                   {"hot_mirror", s.haze.hot_mirror},
                   {"smears", s.haze.smears},
                   {"seed", s.haze.seed}};
  if (e.skin_texture.on())
    out["eye"]["skin_texture"] = {{"contrast", e.skin_texture.contrast},
                                  {"relief", e.skin_texture.relief},
                                  {"seed", e.skin_texture.seed}};
  if (e.lashes) {
    const LashOptions& l = *e.lashes;
    out["eye"]["lashes"] = {{"upper", l.count(true)},           {"lower", l.count(false)},
                            {"upper_length_mm", l.upper_length_mm}, {"lower_length_mm", l.lower_length_mm},
                            {"canthal_length", l.canthal_length}, {"length_spread", l.length_spread},
                            {"curl_deg", l.curl_deg},           {"angle_spread_deg", l.angle_spread_deg},
                            {"root_jitter", l.root_jitter},     {"clumping", l.clumping},
                            {"thickness_mm", l.thickness_mm},   {"reflectance", l.reflectance},
                            {"mascara", l.mascara}, {"gloss", l.gloss},             {"seed", l.seed}};
  }
  if (const std::optional<SpectacleLens> lens = s.spectacle_lens()) {
    const Spectacles& g = *e.spectacles;
    nlohmann::json layers = nlohmann::json::array();
    for (const optics::ThinFilmLayer& l : g.coating.layers)
      layers.push_back({{"index", l.index}, {"thickness_nm", l.thickness_nm}});
    out["eye"]["spectacles"] = {{"sphere_d", g.sphere_d},
                                {"cylinder_d", g.cylinder_d},
                                {"axis_deg", g.axis * kDeg},
                                {"index_d", g.index_d},
                                {"abbe", g.abbe},
                                {"index", lens->n},
                                {"base_curve_d", lens->base_curve_d},
                                {"center_thickness_mm", lens->center_thickness_mm},
                                {"diameter_mm", g.diameter_mm},
                                {"vertex_distance_mm", g.vertex_distance_mm},
                                {"pantoscopic_tilt_deg", g.pantoscopic_tilt * kDeg},
                                {"decentre_mm", {g.decentre_x_mm, g.decentre_y_mm}},
                                {"coating", g.coating_name},
                                {"coating_layers", layers},
                                {"back_curvatures_per_mm",
                                 {std::get<optics::AnamorphicQuadric>(lens->back.shape).curvature_x,
                                  std::get<optics::AnamorphicQuadric>(lens->back.shape).curvature_y}},
                                {"front_curvature_per_mm", optics::vertex_curvature(lens->front.shape)},
                                {"hmd_from_back", pose(lens->hmd_from_back)}};
  }
  return out;
}

}  // namespace

std::string LabelOptions::validate() const {
  if (pupil_points < 5 || pupil_points > 100000) return "pupil_points must lie within 5..100000";
  return {};
}

Chain camera_to_eye_chain(const Scene& scene, bool glint) {
  const double w = scene.wavelength_nm;
  Chain chain;
  if (scene.mirror.present) {
    ChainSurface mirror;
    mirror.name = "hot_mirror";
    mirror.surface = optics::Surface{
        optics::Plane{}, optics::RectangularAperture{0.5 * scene.mirror.width, 0.5 * scene.mirror.height}};
    mirror.frame_from_surface = scene.mirror.hmd_from_mirror;
    mirror.interaction = optics::Interaction::kReflect;
    mirror.medium_before = mirror.medium_after = "air";
    chain.push_back(mirror);
  }
  // The lens file runs eye side first; the camera's rays meet the display side first.
  const Chain lens = scene.lens.optics.chain(w);
  for (auto it = lens.rbegin(); it != lens.rend(); ++it) {
    ChainSurface c = *it;
    std::swap(c.n_before, c.n_after);
    std::swap(c.medium_before, c.medium_after);
    c.name = "lens_" + c.name;
    c.frame_from_surface = scene.lens.hmd_from_lens * c.frame_from_surface;
    chain.push_back(c);
  }
  const std::optional<SpectacleLens> glasses = scene.spectacle_lens();
  if (glasses)
    for (const ChainSurface& c : spectacle_chain(*glasses, true)) chain.push_back(c);
  const Chain eye = scene.eye.optics.chain(w);
  const Pose hmd_from_system = hmd_from_eye_system(scene);
  for (int i = 0; i < (glint ? 1 : 2); ++i) {
    ChainSurface c = eye[i];
    // The cornea as the renderer draws it: clear out to the limbus, the posterior to the iris root.
    c.surface.aperture =
        optics::CircularAperture{i == 0 ? scene.eye.clear_cornea_radius() : scene.eye.iris_root_radius()};
    c.frame_from_surface = hmd_from_system * c.frame_from_surface;
    chain.push_back(glint ? reflecting(c) : c);
  }
  if (glint && glasses)  // back out to the LED
    for (const ChainSurface& c : spectacle_chain(*glasses, false)) chain.push_back(c);
  return chain;
}

Labels compute_labels(const Scene& scene, const LabelOptions& options, const RenderGeometry* geometry) {
  Labels out;
  const Eye& eye = scene.eye;
  const Pose hmd_from_system = hmd_from_eye_system(scene);
  const Vec3 camera = scene.camera.hmd_from_camera.translation();
  out.eye_center_in_hmd = eye.center_in_hmd;
  out.optical_axis = eye.optical_axis_in_hmd();
  out.visual_axis = eye.visual_axis_in_hmd();
  out.pupil_radius_mm = eye.pupil_radius;
  const double z_pupil = eye.pupil_plane_z();
  out.pupil_center_in_hmd = hmd_from_system * Vec3(0.0, 0.0, z_pupil);

  // The pupil centre first, from the unfolded straight line (the lens bends it: search around it);
  // then each edge point from the centre's solution plus the unfolded offset (continuation).
  const Chain chain = camera_to_eye_chain(scene, false);
  const optics::PathSolverOptions solver = solver_options();
  const auto unfolded_dir = [&](const Vec3& p) { return (unfold(scene, p) - camera).normalized(); };
  const optics::PathSolution centre = optics::solve_specular_path(
      chain, camera, out.pupil_center_in_hmd, unfolded_dir(out.pupil_center_in_hmd), solver);
  Vec3 anchor = unfolded_dir(out.pupil_center_in_hmd);
  Vec3 anchor_solution = anchor;
  if (centre.status == optics::PathStatus::kConverged) {
    out.pupil_center_px = pixel_of(scene, centre.direction);
    anchor_solution = centre.direction;
  }
  // The same chain with the headset lens widened to 1.5× its aperture: an edge point whose path
  // misses the real lens (cut off by its rim at extreme gaze) is solved through the lens surfaces'
  // continuation, so the label keeps the whole pupil's ellipse and that point counts as hidden.
  Chain widened = chain;
  for (ChainSurface& c : widened)
    if (c.name.starts_with("lens_"))
      c.surface.aperture = optics::CircularAperture{1.5 * optics::aperture_outer_radius(c.surface.aperture)};
  std::vector<Vec2> edge;
  out.pupil_in_image = true;
  for (int k = 0; k < options.pupil_points; ++k) {
    const double phi = 2.0 * std::numbers::pi * k / options.pupil_points;
    const Vec3 p =
        hmd_from_system * Vec3(eye.pupil_radius * std::cos(phi), eye.pupil_radius * std::sin(phi), z_pupil);
    const Vec3 guess = anchor_solution + (unfolded_dir(p) - anchor);
    optics::PathSolution s = optics::solve_specular_path(chain, camera, p, guess, solver);
    bool beyond_rim = false;
    if (s.status != optics::PathStatus::kConverged) {
      s = optics::solve_specular_path(widened, camera, p, guess, solver);
      beyond_rim = true;
    }
    const bool solved = s.status == optics::PathStatus::kConverged;
    const auto px = solved ? pixel_of(scene, s.direction) : std::nullopt;
    out.pupil_edge_px.push_back(px);
    const bool blocked =
        px &&
        (beyond_rim || (geometry && !path_blocker(*geometry, chain, camera, s.direction, p, -1).empty()));
    out.pupil_edge_occluded.push_back(blocked);
    if (px) {
      edge.push_back(*px);
      out.pupil_in_image = out.pupil_in_image && scene.camera.intrinsics.contains(*px);
      if (blocked) ++out.pupil_edge_hidden;
    } else {
      ++out.pupil_edge_unsolved;
      out.pupil_in_image = false;
    }
  }
  if (out.pupil_edge_unsolved == 0) out.pupil_ellipse = optics::fit_ellipse(edge);

  // Glints: the anterior cornea as a mirror; start from the mirror-law point on its vertex sphere
  // as seen by the camera's image in the hot mirror.
  const Chain glint_chain = camera_to_eye_chain(scene, true);
  const size_t cornea_event = glint_chain.size() - (scene.eye.spectacles ? 3 : 1);  // the reflection
  const double r_cornea = 1.0 / optics::vertex_curvature(eye.optics.surfaces[0].surface.shape);
  const Vec3 cornea_centre = hmd_from_system * Vec3(0.0, 0.0, r_cornea);
  out.cornea_center_in_hmd = cornea_centre;
  const Vec3 virtual_camera = unfold(scene, camera);
  const Vec3 led_axis = scene.leds.axis_in_hmd();
  // One LED's reflection along `chain` (the reflection at event `reflect_event`), solved from `guess`.
  const auto solve_glint = [&](const Chain& glint_path, size_t reflect_event, int led_index,
                               const Vec3& guess) {
    GlintLabel g;
    g.led = led_index;
    const Vec3 led = scene.leds.led_position_in_hmd(led_index);
    const optics::PathSolution s = optics::solve_specular_path(glint_path, camera, led, guess, solver);
    if (s.status != optics::PathStatus::kConverged) {
      g.status = "no reflection path through the lens and on the " +
                 std::string(reflect_event == cornea_event ? "cornea" : "spectacle lens");
      return g;
    }
    std::vector<optics::TraceEvent> events;
    optics::trace_chain(glint_path, optics::Ray{camera, s.direction}, &events);
    g.point_in_hmd = events[reflect_event].point;
    g.position_px = pixel_of(scene, s.direction);
    const double cos_emission = (events.back().point - led).normalized().dot(led_axis);
    g.relative_intensity =
        scene.leds.profile.intensity(cos_emission) / scene.leds.profile.radiant_intensity_w_sr;
    if (!g.position_px) {
      g.status = "behind the camera";
    } else if (!scene.camera.intrinsics.contains(*g.position_px)) {
      g.status = "outside the image";
    } else if (!scene.leds.on) {
      g.status = "LED off";
    } else if (cos_emission <= 0.0) {
      g.status = "outside the LED's emission cone";
    } else if (const std::string blocker =
                   geometry ? path_blocker(*geometry, glint_path, camera, s.direction, led,
                                           geometry->find("led_" + std::to_string(led_index)))
                            : std::string();
               !blocker.empty()) {
      g.status = "occluded by " + blocker;
    } else {
      g.status = "visible";
      g.occluded = false;
    }
    return g;
  };
  for (int i = 0; i < (options.glints ? scene.leds.count : 0); ++i) {
    const Vec3 led = scene.leds.led_position_in_hmd(i);
    const Vec3 on_sphere =
        cornea_centre +
        std::abs(r_cornea) *
            ((virtual_camera - cornea_centre).normalized() + (led - cornea_centre).normalized()).normalized();
    out.glints.push_back(solve_glint(glint_chain, cornea_event, i, unfold(scene, on_sphere) - camera));
  }
  // The LEDs' reflections in the spectacle lens's front face and (through it) its back face, from
  // the mirror image of each LED in the plane through the face's vertex across the lens's axis.
  const std::optional<SpectacleLens> glasses = scene.spectacle_lens();
  if (options.glints && glasses) {
    const Chain to_eye = camera_to_eye_chain(scene, false);
    Chain front(to_eye.begin(), std::find_if(to_eye.begin(), to_eye.end(), [](const ChainSurface& c) {
                  return c.name == "spectacle_front";
                }));
    const Chain towards = spectacle_chain(*glasses, true), away = spectacle_chain(*glasses, false);
    Chain back = front;
    back.push_back(towards[0]);
    back.push_back(reflecting(towards[1]));  // the back face from inside the glass
    back.push_back(away[1]);
    front.push_back(reflecting(towards[0]));
    const Vec3 axis = glasses->hmd_from_back.linear().col(2);
    for (const bool on_front : {true, false}) {
      const Chain& path = on_front ? front : back;
      const size_t reflect_event = on_front ? path.size() - 1 : path.size() - 2;
      const Vec3 vertex = (on_front ? glasses->hmd_from_front : glasses->hmd_from_back).translation();
      for (int i = 0; i < (scene.leds.count); ++i) {
        const Vec3 led = scene.leds.led_position_in_hmd(i);
        const Vec3 image = led - 2.0 * (led - vertex).dot(axis) * axis;
        GlintLabel g = solve_glint(path, reflect_event, i, unfold(scene, image) - camera);
        g.surface = on_front ? "front" : "back";
        out.spectacle_glints.push_back(g);
      }
    }
  }
  return out;
}

nlohmann::json labels_to_json(const Scene& scene, const Labels& labels) {
  nlohmann::json pupil;
  if (labels.pupil_ellipse) {
    const optics::Ellipse& e = *labels.pupil_ellipse;
    pupil["ellipse"] = {{"center_px", vec(e.center)},
                        {"semi_axes_px", {e.semi_major, e.semi_minor}},
                        {"angle_deg", e.angle * kDeg}};
  } else {
    pupil["ellipse"] = nullptr;
  }
  pupil["center_px"] = labels.pupil_center_px ? vec(*labels.pupil_center_px) : nlohmann::json();
  nlohmann::json edge = nlohmann::json::array();
  for (const auto& p : labels.pupil_edge_px) edge.push_back(p ? vec(*p) : nlohmann::json());
  pupil["edge_px"] = edge;
  pupil["edge_unsolved"] = labels.pupil_edge_unsolved;
  pupil["edge_occluded"] = labels.pupil_edge_occluded;
  pupil["edge_hidden"] = labels.pupil_edge_hidden;
  pupil["in_image"] = labels.pupil_in_image;
  const auto glint_list = [](const std::vector<GlintLabel>& list) {
    nlohmann::json out = nlohmann::json::array();
    for (const GlintLabel& g : list) {
      out.push_back({{"led", g.led},
                     {"position_px", g.position_px ? vec(*g.position_px) : nlohmann::json()},
                     {"occluded", g.occluded},
                     {"status", g.status},
                     {"relative_intensity", g.relative_intensity},
                     {"point_mm", g.position_px ? vec(g.point_in_hmd) : nlohmann::json()}});
      if (!g.surface.empty()) out.back()["surface"] = g.surface;
    }
    return out;
  };
  const nlohmann::json glints = glint_list(labels.glints);
  const Eye& eye = scene.eye;
  nlohmann::json doc = {
      {"format", "hmdsim.labels/1"},
      {"scene", scene.name},
      {"scene_file", scene.file},
      {"wavelength_nm", scene.wavelength_nm},
      {"image", {{"width_px", scene.camera.intrinsics.width}, {"height_px", scene.camera.intrinsics.height}}},
      {"gaze",
       {{"yaw_deg", eye.yaw * kDeg},
        {"pitch_deg", eye.pitch * kDeg},
        {"torsion_deg", eye.torsion * kDeg},
        {"optical_axis", vec(labels.optical_axis)},
        {"visual_axis", vec(labels.visual_axis)}}},
      {"eye",
       {{"center_mm", vec(labels.eye_center_in_hmd)},
        {"pupil_center_mm", vec(labels.pupil_center_in_hmd)},
        {"pupil_radius_mm", labels.pupil_radius_mm}}},
      {"pupil", pupil},
      {"glints", glints},
      {"scene_parameters", scene_parameters(scene)}};
  if (scene.eye.spectacles) doc["spectacle_glints"] = glint_list(labels.spectacle_glints);
  return doc;
}

}  // namespace hmd::sim
