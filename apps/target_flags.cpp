#include "target_flags.hpp"

#include <cstdio>

#include "hmd/core/error.hpp"
#include "hmd/core/json_reader.hpp"

namespace hmd::app {

namespace {
constexpr const char* kFlags[] = {"--pattern", "--grid", "--pitch-mm", "--circle-radius-mm"};
}

void TargetFlags::add(CLI::App* c) {
  c->add_option("--pattern", pattern, "checkerboard or circles (a symmetric grid of dark dots)")->capture_default_str();
  c->add_option("--grid", grid, "COLUMNSxROWS: inner corners or circles along x and y")->capture_default_str();
  c->add_option("--pitch-mm", pitch_mm,
                "Spacing of corners or circle centres, mm (default: 3.5 for camera, fitted to the view for "
                "camera-pose and mirror)");
  c->add_option("--circle-radius-mm", circle_radius_mm,
                "Circle radius (circles only), mm (default: 1 for camera at 3.5 mm pitch, else 0.28 pitch)");
}

bool TargetFlags::given(const CLI::App* c) {
  for (const char* flag : kFlags)
    if (c->count(flag) > 0) return true;
  return false;
}

sim::PlanarTarget TargetFlags::target(bool placed) const {
  sim::PlanarTarget t;
  t.kind = sim::PlanarTarget::parse_kind(pattern);
  int columns = 0, rows = 0;
  char x = 0, extra = 0;
  if (std::sscanf(grid.c_str(), "%d%c%d%c", &columns, &x, &rows, &extra) != 3 || x != 'x')
    throw InputError("--grid: expected COLUMNSxROWS such as 9x6, got " + core::quoted(grid));
  if (pitch_mm < 0.0 || circle_radius_mm < 0.0) throw InputError("--pitch-mm/--circle-radius-mm: must be > 0");
  t.columns = columns;
  t.rows = rows;
  t.pitch = pitch_mm;
  t.circle_radius = circle_radius_mm;
  if (placed && t.pitch == 0.0) return t;
  if (t.pitch == 0.0) {
    t.pitch = 3.5;
    if (t.circle_radius == 0.0) t.circle_radius = 1.0;
  }
  if (t.circle_radius == 0.0) t.circle_radius = 0.28 * t.pitch;
  if (const std::string why = t.validate(); !why.empty()) throw InputError("--grid/--pitch-mm: " + why);
  return t;
}

}  // namespace hmd::app
