// System files: the bundled files load; each kind of malformed or non-physical file gives its own
// one-line error naming file, line:column and the JSON pointer.
#include <gtest/gtest.h>

#include "hmd/sim/system_file.hpp"
#include "test_support.hpp"

namespace hmd::sim {
namespace {

const std::string kValid = R"({
  "format": "hmdsim.system/1",
  "name": "test doublet",
  "design_wavelength_nm": 587.56,
  "media": {"my_glass": {"model": "constant", "n": 1.6}},
  "surfaces": [
    {"name": "front", "type": "sphere", "radius_mm": 20.0,
     "aperture": {"type": "circular", "radius_mm": 8.0}, "thickness_mm": 4.0, "medium": "bk7"},
    {"name": "middle", "type": "even_asphere", "radius_mm": -30.0, "conic": -1.0, "coefficients": {"A4": 1e-6},
     "aperture": {"type": "circular", "radius_mm": 8.0}, "thickness_mm": 2.0, "medium": "my_glass"},
    {"name": "back", "type": "plane", "stop": true,
     "aperture": {"type": "circular", "radius_mm": 8.0}, "medium": "air"}
  ]
})";

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "test bug: no '" << from << "' in the template";
  return text.replace(at, from.size(), to);
}

/// Loads `text` as a file and returns the error message ("" if it loaded). Every error in a file
/// must name it with line:column.
std::string load_error(const std::string& text, const std::string& name = "bad.json") {
  try {
    load_system_file(test::write_temp(name, text));
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.find('\n'), std::string::npos) << "errors are one line";
    EXPECT_TRUE(e.where().line > 0 && e.where().column > 0) << "no line:column in: " << what;
    EXPECT_NE(what.find(name + ":" + std::to_string(e.where().line) + ":" + std::to_string(e.where().column) +
                        ": "),
              std::string::npos)
        << what;
    return what;
  }
  return "";
}

#define EXPECT_ERROR(text, ...) test::expect_contains_all(load_error(text), {__VA_ARGS__})

TEST(SystemFile, BundledFilesLoad) {
  for (const char* f :
       {"scenes/eyes/gullstrand-legrand.json", "scenes/eyes/navarro1985.json", "scenes/lenses/dk1.json"}) {
    const optics::System s = load_system_file(test::source_path(f));
    EXPECT_FALSE(s.surfaces.empty()) << f;
  }
  const optics::System eye = load_system_file(test::source_path("scenes/eyes/gullstrand-legrand.json"));
  EXPECT_DOUBLE_EQ(std::get<optics::Sphere>(eye.surfaces[0].surface.shape).curvature, 1.0 / 7.8);
  EXPECT_EQ(eye.stop_index(), 2);
  EXPECT_DOUBLE_EQ(eye.vertex_z(3), 3.6);
}

TEST(SystemFile, ValidTemplateLoadsWithEveryFeature) {
  ASSERT_EQ(load_error(kValid), "");
  const optics::System s = load_system_file(test::write_temp("valid.json", kValid));
  const auto& a = std::get<optics::EvenAsphere>(s.surfaces[1].surface.shape);
  EXPECT_DOUBLE_EQ(a.coefficient(4), 1e-6);
  EXPECT_DOUBLE_EQ(s.surfaces[1].medium_after.index(500.0), 1.6);
  EXPECT_EQ(s.stop_index(), 2);
}

TEST(SystemFile, SyntaxErrorGivesLineAndColumn) {
  EXPECT_ERROR(replaced(kValid, "\"name\": \"test doublet\",", "\"name\": \"test doublet\""),
               "bad.json:4:", "invalid JSON");
}

TEST(SystemFile, UnknownKeyIsNamedWithItsPosition) {
  // The key "radius" starts on line 7, column 60 of the file.
  EXPECT_ERROR(replaced(kValid, "\"radius_mm\": 20.0,", "\"radius_mm\": 20.0, \"radius\": 1,"),
               "bad.json:7:", "/surfaces/0/radius", "unknown key \"radius\"");
  const std::string m =
      load_error(replaced(kValid, "\"radius_mm\": 20.0,", "\"radius_mm\": 20.0, \"radius\": 1,"));
  EXPECT_NE(m.find("bad.json:7:60:"), std::string::npos) << m;
}

TEST(SystemFile, MissingFieldWrongTypeAndDuplicates) {
  EXPECT_ERROR(replaced(kValid, "\"thickness_mm\": 4.0,", ""), "/surfaces/0",
               "missing required field \"thickness_mm\"");
  EXPECT_ERROR(replaced(kValid, "\"radius_mm\": 20.0", "\"radius_mm\": \"20\""), "/surfaces/0/radius_mm",
               "expected a number, found a string");
  EXPECT_ERROR(replaced(kValid, "\"name\": \"front\",", "\"name\": \"front\", \"name\": \"again\","),
               "/surfaces/0/name", "duplicate key");
  EXPECT_ERROR(replaced(kValid, "\"stop\": true", "\"stop\": 1"), "/surfaces/2/stop",
               "expected true or false");
  EXPECT_ERROR(replaced(kValid, "\"surfaces\": [", "\"surfaces\": [], \"x\": ["), "/surfaces",
               "non-empty array");
}

TEST(SystemFile, WrongFormatVersion) {
  EXPECT_ERROR(replaced(kValid, "hmdsim.system/1", "hmdsim.system/2"), "/format", "unsupported format");
}

TEST(SystemFile, NonPhysicalValues) {
  EXPECT_ERROR(replaced(kValid, "\"n\": 1.6", "\"n\": 0.9"), "/media/my_glass", "must be >= 1");
  EXPECT_ERROR(replaced(kValid, "\"radius_mm\": 8.0}, \"thickness_mm\": 4.0",
                        "\"radius_mm\": 21.0}, \"thickness_mm\": 4.0"),
               "/surfaces/0/aperture", "beyond the sphere's radius 20 mm");
  EXPECT_ERROR(replaced(kValid, "\"thickness_mm\": 2.0", "\"thickness_mm\": -2.0"),
               "/surfaces/1/thickness_mm", "must be >= 0");
  EXPECT_ERROR(replaced(kValid, "\"radius_mm\": 20.0", "\"radius_mm\": 0"), "/surfaces/0/radius_mm",
               "non-zero");
  EXPECT_ERROR(replaced(kValid, "\"radius_mm\": 8.0}, \"thickness_mm\": 4.0",
                        "\"radius_mm\": 0}, \"thickness_mm\": 4.0"),
               "/surfaces/0/aperture/radius_mm", "must be > 0");
  // Surfaces that cross inside the aperture: the front sphere's sag at r = 8 mm is 1.67 mm, more
  // than a 1 mm centre thickness to the concave asphere behind it allows.
  EXPECT_ERROR(replaced(kValid, "\"thickness_mm\": 4.0", "\"thickness_mm\": 0.5"), "/surfaces/0/thickness_mm",
               "surfaces 0 and 1 cross");
  // A Sellmeier pole inside the validity range makes the index undefined there.
  EXPECT_ERROR(replaced(kValid, "{\"model\": \"constant\", \"n\": 1.6}",
                        "{\"model\": \"sellmeier\", \"B\": [1.0], \"C_um2\": [0.36]}"),
               "/media/my_glass", "below 1 or undefined");
}

TEST(SystemFile, UnknownNamesAndModels) {
  EXPECT_ERROR(replaced(kValid, "\"medium\": \"bk7\"", "\"medium\": \"bk8\""), "/surfaces/0/medium",
               "unknown medium \"bk8\"", "pmma");
  EXPECT_ERROR(replaced(kValid, "\"type\": \"sphere\"", "\"type\": \"toroid\""), "/surfaces/0/type",
               "unknown surface type");
  EXPECT_ERROR(replaced(kValid, "\"A4\"", "\"A5\""), "/surfaces/1/coefficients/A5", "unknown coefficient");
  EXPECT_ERROR(replaced(kValid, "\"model\": \"constant\"", "\"model\": \"magic\""), "/media/my_glass/model",
               "unknown medium model");
  EXPECT_ERROR(replaced(kValid, "\"type\": \"circular\", \"radius_mm\": 8.0}, \"thickness_mm\": 4.0",
                        "\"type\": \"hexagonal\", \"radius_mm\": 8.0}, \"thickness_mm\": 4.0"),
               "/surfaces/0/aperture/type", "unknown aperture type");
  EXPECT_ERROR(replaced(kValid, "\"my_glass\": {", "\"pmma\": {"), "/media/pmma",
               "shadows a catalogue medium");
}

TEST(SystemFile, ApertureRules) {
  // A sphere without an aperture is the hemisphere around its vertex: allowed.
  EXPECT_EQ(load_error(replaced(
                kValid, "\"aperture\": {\"type\": \"circular\", \"radius_mm\": 8.0}, \"thickness_mm\": 4.0",
                "\"thickness_mm\": 4.0")),
            "");
  // An even asphere's polynomial is defined over its clear aperture only.
  EXPECT_ERROR(
      replaced(kValid, "\"aperture\": {\"type\": \"circular\", \"radius_mm\": 8.0}, \"thickness_mm\": 2.0",
               "\"thickness_mm\": 2.0"),
      "/surfaces/1", "needs an \"aperture\"");
  EXPECT_ERROR(replaced(kValid, "\"radius_mm\": 20.0", "\"radius_mm\": 1e-320"), "/surfaces/0/radius_mm",
               "at least 0.001");
}

TEST(SystemFile, StopRules) {
  EXPECT_ERROR(replaced(kValid, "\"name\": \"front\",", "\"name\": \"front\", \"stop\": true,"),
               "/surfaces/2/stop", "only one surface");
}

TEST(SystemFile, WavelengthOutsideTheMediaData) {
  EXPECT_ERROR(replaced(kValid, "\"design_wavelength_nm\": 587.56", "\"design_wavelength_nm\": 250"),
               "design_wavelength_nm", "outside medium");
}

TEST(SystemFile, MissingFile) {
  try {
    load_system_file("/nonexistent/dir/lens.json");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "/nonexistent/dir/lens.json: cannot open file");
  }
}

}  // namespace
}  // namespace hmd::sim
