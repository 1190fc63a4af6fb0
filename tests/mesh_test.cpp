// Meshes: the generated eyelids round-trip through glTF, the committed asset is what the generator
// makes, the lids close and follow gaze, and a closed eye hides pupil and glints in labels and pixels.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <sys/stat.h>

#include <nlohmann/json.hpp>

#include "hmd/core/error.hpp"
#include "hmd/core/output.hpp"
#include "hmd/sim/labels.hpp"
#include "hmd/sim/mesh.hpp"
#include "hmd/sim/render_geometry.hpp"
#include "hmd/sim/renderer.hpp"
#include "hmd/sim/scene_file.hpp"
#include "test_support.hpp"

namespace hmd::sim {
namespace {

const std::string kScene = test::source_path("scenes/stengel2015.json");

/// glTF stores float32 metres: 14 mm is held to 14 mm × 2⁻²⁴ ≈ 1e-6 mm.
constexpr double kFloatMm = 2e-6;

void expect_same_positions(const std::vector<Vec3>& a, const std::vector<Vec3>& b, double tolerance) {
  ASSERT_EQ(a.size(), b.size());
  double worst = 0.0;
  for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, (a[i] - b[i]).norm());
  EXPECT_LT(worst, tolerance);
}

TEST(Mesh, EyelidsRoundTripThroughGltfWithTheirMorphTargets) {
  const MorphMesh mesh = generate_eyelids();
  const std::string path = test::private_temp_dir() + "lids.gltf";
  write_gltf({mesh, generate_lashes()}, path);
  const std::vector<TriangleMesh> open = load_gltf(path);
  ASSERT_EQ(open.size(), 2u);
  EXPECT_EQ(open[1].material, "lashes");
  EXPECT_EQ(open[1].triangles, generate_lashes().triangles);
  EXPECT_EQ(open[0].triangles, mesh.triangles);
  EXPECT_EQ(open[0].material, "skin");
  EXPECT_NEAR(open[0].albedo, 0.5, 1e-12);
  expect_same_positions(open[0].positions, mesh.positions, kFloatMm);
  std::vector<Vec3> half = mesh.positions;
  for (size_t i = 0; i < half.size(); ++i) half[i] += 0.5 * mesh.targets[0][i] - 0.25 * mesh.targets[1][i];
  expect_same_positions(load_gltf(path, {{"closed", 0.5}, {"gaze_up_30", -0.25}})[0].positions, half,
                        2 * kFloatMm);
}

TEST(Mesh, TheCommittedAssetIsWhatTheGeneratorMakes) {
  // assets/eyelids.gltf is `hmdsim assets eyelids -o assets/eyelids.gltf`: regenerate it if this fails.
  const std::vector<TriangleMesh> committed = load_gltf(test::source_path("assets/eyelids.gltf"));
  const MorphMesh mesh = generate_eyelids(), lashes = generate_lashes();
  ASSERT_EQ(committed.size(), 2u);
  EXPECT_EQ(committed[0].triangles, mesh.triangles);
  expect_same_positions(committed[0].positions, mesh.positions, kFloatMm);
  EXPECT_EQ(committed[1].triangles, lashes.triangles);
  expect_same_positions(committed[1].positions, lashes.positions, kFloatMm);
}

TEST(Mesh, TrianglesFaceOutwardsAndLieOnTheLidSphere) {
  const EyelidOptions o;
  const MorphMesh mesh = generate_eyelids(o);
  int sheet = 0;
  for (const auto& t : mesh.triangles) {
    const Vec3 &a = mesh.positions[t[0]], &b = mesh.positions[t[1]], &c = mesh.positions[t[2]];
    const Vec3 n = (b - a).cross(c - a);
    const Vec3 centre = (a + b + c) / 3.0;
    if (std::abs(a.norm() - o.lid_radius) < 1e-9 && std::abs(b.norm() - o.lid_radius) < 1e-9 &&
        std::abs(c.norm() - o.lid_radius) < 1e-9) {
      ++sheet;
      if (n.norm() > 1e-12) {
        EXPECT_GT(n.dot(centre), 0.0);
      }
    }
  }
  EXPECT_GT(sheet, static_cast<int>(mesh.triangles.size()) / 2);
}

TEST(Mesh, LidsCloseAndFollowTheGazeUpwards) {
  // The upper lid's mid-fissure margin: highest open, lower closed, higher again looking up.
  const auto margin_height = [](const std::vector<std::string>& overrides) {
    const Scene s = load_scene_file(kScene, overrides);
    double highest_low = 1e9;  // the lowest point of the upper lid near the middle
    for (const Vec3& v : s.eye.eyelids[0].positions)
      if (std::abs(v.x()) < 0.5 && v.y() > -3.0 && v.z() > 0) highest_low = std::min(highest_low, v.y());
    return highest_low;
  };
  const double open = margin_height({});
  EXPECT_LT(margin_height({"eye.eyelid_openness=0.3"}), open - 2.0);
  EXPECT_GT(margin_height({"eye.pitch_deg=20"}), open + 1.5);
}

TEST(Mesh, BlendedLidsStayOnTheirSphere) {
  // Linear morph blending would pull the half-closed lids inside their sphere (and into the
  // cornea); every vertex keeps its rest distance from the eye centre.
  const Scene rest = load_scene_file(kScene);
  const Scene blend = load_scene_file(kScene, {"eye.eyelid_openness=0.5", "eye.pitch_deg=25"});
  ASSERT_EQ(rest.eye.eyelids.size(), blend.eye.eyelids.size());
  double moved = 0.0;
  for (size_t m = 0; m < rest.eye.eyelids.size(); ++m)
    for (size_t i = 0; i < rest.eye.eyelids[m].positions.size(); ++i) {
      const Vec3& a = rest.eye.eyelids[m].positions[i];
      const Vec3& b = blend.eye.eyelids[m].positions[i];
      EXPECT_NEAR(a.norm(), b.norm(), 1e-9);
      moved = std::max(moved, (a - b).norm());
    }
  EXPECT_GT(moved, 2.0);  // the blend did move the lids
}

TEST(Mesh, SetGazeMovesTheLidsAsLoadingAtThatGazeDoes) {
  // sim::set_gaze on a loaded scene gives the lids (and albedos) that loading with the gaze gives.
  Scene turned = load_scene_file(kScene, {"eye.eyelid_openness=0.7", "eye.skin_albedo=0.4"});
  set_gaze(turned, 0.2, -0.3);
  const Scene loaded = load_scene_file(
      kScene, {"eye.eyelid_openness=0.7", "eye.skin_albedo=0.4", "eye.yaw_deg=11.459155902616465",
               "eye.pitch_deg=-17.188733853924695"});  // 0.2 and −0.3 rad
  EXPECT_NEAR(turned.eye.yaw, loaded.eye.yaw, 1e-15);
  EXPECT_NEAR(turned.eye.pitch, loaded.eye.pitch, 1e-15);
  ASSERT_EQ(turned.eye.eyelids.size(), loaded.eye.eyelids.size());
  double moved = 0.0;
  const Scene rest = load_scene_file(kScene, {"eye.eyelid_openness=0.7"});
  for (size_t m = 0; m < loaded.eye.eyelids.size(); ++m) {
    EXPECT_EQ(turned.eye.eyelids[m].albedo, loaded.eye.eyelids[m].albedo);
    for (size_t i = 0; i < loaded.eye.eyelids[m].positions.size(); ++i) {
      EXPECT_LT((turned.eye.eyelids[m].positions[i] - loaded.eye.eyelids[m].positions[i]).norm(), 1e-12);
      moved = std::max(moved, (turned.eye.eyelids[m].positions[i] - rest.eye.eyelids[m].positions[i]).norm());
    }
  }
  EXPECT_GT(moved, 1.0);  // the lids did follow the gaze down
}

TEST(Mesh, AClosedEyeHidesThePupilAndEveryGlint) {
  const Scene s = load_scene_file(kScene, {"eye.eyelid_openness=0"});
  const RenderGeometry geometry(s);
  const Labels labels = compute_labels(s, {}, &geometry);
  // The pupil is still there behind the lids: its ellipse is labelled, every edge point hidden.
  EXPECT_TRUE(labels.pupil_ellipse);
  EXPECT_EQ(labels.pupil_edge_unsolved, 0);
  EXPECT_EQ(labels.pupil_edge_hidden, 64);
  for (const GlintLabel& g : labels.glints) {
    EXPECT_TRUE(g.occluded);
    EXPECT_EQ(g.status.rfind("occluded by eyelids_", 0), 0u) << g.status;  // the lids or the lashes
  }
  RenderOptions o;
  o.spp = 1;
  o.window = {260, 160, 160, 160};
  const RenderResult r = render(s, o);
  int skin = 0;
  for (int y = 160; y < 320; ++y)
    for (int x = 260; x < 420; ++x) {
      const auto m = static_cast<MaskClass>(r.mask[y * r.width + x]);
      EXPECT_NE(m, MaskClass::kPupil);
      EXPECT_NE(m, MaskClass::kIris);
      skin += m == MaskClass::kSkin;
    }
  EXPECT_GT(skin, 160 * 160 / 2);
  // Looking up with the lids closed: the lids stay shut (they follow gaze only as far as they are
  // open), so no eye pixel shows through the seam.
  const Scene up = load_scene_file(kScene, {"eye.eyelid_openness=0", "eye.pitch_deg=30"});
  const RenderResult ru = render(up, o);
  for (int y = 160; y < 320; ++y)
    for (int x = 260; x < 420; ++x) {
      const auto m = static_cast<MaskClass>(ru.mask[y * ru.width + x]);
      ASSERT_TRUE(m != MaskClass::kPupil && m != MaskClass::kIris && m != MaskClass::kSclera)
          << x << "," << y;
    }
  // Half open: part of the pupil edge is hidden, and the ellipse is the whole pupil's, the same as
  // without lids.
  const Scene half = load_scene_file(kScene, {"eye.eyelid_openness=0.35"});
  const RenderGeometry half_geometry(half);
  const Labels partial = compute_labels(half, {}, &half_geometry);
  EXPECT_EQ(partial.pupil_edge_unsolved, 0);
  EXPECT_GT(partial.pupil_edge_hidden, 0);
  EXPECT_LT(partial.pupil_edge_hidden, 64);
  ASSERT_TRUE(partial.pupil_ellipse);
  const Labels bare = compute_labels(half);
  ASSERT_TRUE(bare.pupil_ellipse);
  EXPECT_LT((partial.pupil_ellipse->center - bare.pupil_ellipse->center).norm(), 1e-9);
  EXPECT_EQ(bare.pupil_edge_hidden, 0);
}

TEST(Mesh, ExtraSceneMeshesArePlacedRenderedAndOccludeLabels) {
  // A 5 mm square plate (glTF, metres) placed by the scene between the lens and the cornea, 4×
  // scaled and turned 90° about x so that it faces the lens: it hides the pupil in the mask and
  // every glint in the labels.
  MorphMesh plate;
  plate.name = "plate";
  plate.material = "plastic";
  plate.positions = {Vec3(-2.5, -2.5, 0), Vec3(2.5, -2.5, 0), Vec3(2.5, 2.5, 0), Vec3(-2.5, 2.5, 0)};
  for (Vec3& p : plate.positions) p = Vec3(p.x(), 0.0, p.y());  // in the xz plane: faces ±y
  plate.triangles = {{0, 1, 2}, {0, 2, 3}};
  const std::string dir = test::private_temp_dir();
  write_gltf({plate}, dir + "/plate.gltf");
  const std::string scene = test::write_temp(
      "plate_scene.json",
      std::string(R"({"format": "hmdsim.scene/1", "name": "plate", "eye": {"system": ")") +
          test::source_path("scenes/eyes/navarro1985.json") + R"(", "center_mm": [32, 0, 78.5]},
       "headset": {"lens": {"system": ")" +
          test::source_path("scenes/lenses/dk1.json") +
          R"(", "eye_side_vertex_mm": [32, 0, 52]},
         "led_ring": {"center_mm": [32, 0, 49]}, "hot_mirror": {"center_mm": [40, 0, 20]},
         "camera": {"resolution_px": [640, 480], "diagonal_fov_deg": 56, "position_mm": [70.225, 0, 46.2],
                    "look_at_mm": [40, 0, 20]}},
       "meshes": [{"file": ")" +
          dir + R"(/plate.gltf", "position_mm": [32, 0, 60], "pitch_deg": 90, "scale": 4,
                   "class": "skin", "albedo": 0.3}]})");
  const Scene s = load_scene_file(scene);
  ASSERT_EQ(s.meshes.size(), 1u);
  double zmin = 1e9, zmax = -1e9;
  for (const Vec3& v : s.meshes[0].mesh.positions) {
    EXPECT_NEAR(v.z(), 60.0, 1e-4);  // turned into the plane z = 60
    zmin = std::min(zmin, v.x());
    zmax = std::max(zmax, v.x());
  }
  EXPECT_NEAR(zmax - zmin, 20.0, 1e-4);  // 5 mm × scale 4
  const RenderGeometry geometry(s);
  const Labels labels = compute_labels(s, {}, &geometry);
  EXPECT_EQ(labels.pupil_edge_hidden, 64);
  int hidden = 0;
  for (const GlintLabel& g : labels.glints) {
    EXPECT_TRUE(g.occluded);
    hidden += g.status == "occluded by mesh_plate";
  }
  EXPECT_GT(hidden, 0);
  RenderOptions o;
  o.spp = 1;
  o.window = {335, 235, 10, 10};
  const RenderResult r = render(s, o);
  EXPECT_EQ(r.mask[240 * r.width + 340], static_cast<std::uint8_t>(MaskClass::kSkin));
  // A bad class is an error naming the field.
  try {
    load_scene_file(scene, {"meshes.0.class=\"eyebrow\""});
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    test::expect_contains_all(e.what(), {"/meshes/0/class", "skin"});
  }
}

TEST(Mesh, BadGltfFilesAreErrorsNamingTheFile) {
  const auto error = [](const std::string& path) {
    try {
      load_gltf(path);
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
      return std::string(e.what());
    }
    return std::string();
  };
  test::expect_contains_all(error("/nonexistent/lids.gltf"), {"/nonexistent/lids.gltf", "no such glTF file"});
  const std::string garbage = test::write_temp("garbage.gltf", "{\"asset\": 7, ");
  test::expect_contains_all(error(garbage), {garbage.c_str()});
  const std::string empty =
      test::write_temp("empty.gltf", "{\"asset\": {\"version\": \"2.0\"}, \"scenes\": [{}]}");
  test::expect_contains_all(error(empty), {empty.c_str(), "no triangle mesh"});
  // Damaged references inside a valid file: each its own message, never a crash.
  MorphMesh tri;
  tri.name = "tri";
  tri.positions = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)};
  tri.triangles = {{0, 1, 2}};
  const std::string good = test::private_temp_dir() + "tri.gltf";
  write_gltf({tri}, good);
  std::ifstream in(good);
  const nlohmann::json doc = nlohmann::json::parse(in);
  const auto damaged = [&](const std::string& name, const auto& edit) {
    nlohmann::json d = doc;
    edit(d);
    return test::write_temp(name, d.dump());
  };
  const std::string huge = damaged("huge.gltf", [](nlohmann::json& d) {
    d["accessors"][d["meshes"][0]["primitives"][0]["indices"].get<int>()]["count"] = 4611686018427387905ull;
  });
  test::expect_contains_all(error(huge), {huge.c_str(), "indices", "runs past the end"});
  const std::string material =
      damaged("material.gltf", [](nlohmann::json& d) { d["meshes"][0]["primitives"][0]["material"] = 7; });
  test::expect_contains_all(error(material), {material.c_str(), "material"});
  const std::string index = damaged("index.gltf", [](nlohmann::json& d) {
    d["buffers"][0]["uri"] = "data:application/octet-stream;base64,AAAA";
    d["buffers"][0]["byteLength"] = 3;
  });
  test::expect_contains_all(error(index), {index.c_str()});
  // tinygltf itself throws std::out_of_range on this GLB (found by fuzzing): an InputError instead.
  const std::string glb = test::source_path("fuzz/corpus/gltf/glb-no-buffer-views.glb");
  test::expect_contains_all(error(glb), {glb.c_str(), "tinygltf failed"});
  try {
    load_scene_file(kScene, {"eye.eyelids=\"missing.gltf\""});
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    test::expect_contains_all(e.what(), {"/eye/eyelids", "missing.gltf", "does not exist"});
  }
}

// Confined inputs (issue 20): the files a glTF names lie in its folder and are regular files; its
// images are never decoded (hmdsim renders no textures).
TEST(Mesh, GltfReferencesStayInTheFolderAndImagesAreNotDecoded) {
  const std::string dir = test::private_temp_dir() + "confined/";
  std::filesystem::create_directories(dir + "sub");
  const float xyz[9] = {0, 0, 0, 0.01f, 0, 0, 0, 0.01f, 0};
  const std::string buffer(reinterpret_cast<const char*>(xyz), sizeof xyz);
  test::write_temp("confined/sub/tri.bin", buffer);
  test::write_temp("confined/outside.bin", buffer);
  // A PNG signature and header that claim 20000 × 20000 px: decoding it would allocate 1.6 GB.
  std::string png("\x89PNG\r\n\x1a\n\0\0\0\rIHDR\0\0N \0\0N \x08\x02\0\0\0", 29);
  test::write_temp("confined/sub/huge.png", png + std::string(4, '\0'));
  const auto gltf = [&](const std::string& uri) {
    return test::write_temp(
        "confined/sub/mesh.gltf",
        R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],)"
        R"("meshes": [{"name": "tri", "primitives": [{"attributes": {"POSITION": 0}}]}],)"
        R"("accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}],)"
        R"("bufferViews": [{"buffer": 0, "byteLength": 36}], "images": [{"uri": "huge.png"}],)"
        R"("buffers": [{"uri": ")" + uri + R"(", "byteLength": 36}]})");
  };
  const auto error = [](const std::string& path) { return test::error_of([&] { load_gltf(path); }); };
  EXPECT_EQ(load_gltf(gltf("tri.bin")).at(0).triangles.size(), 1u);
  const std::string outside = gltf("../outside.bin");
  test::expect_contains_all(error(outside), {outside.c_str(), "a buffer or image uri", "outside.bin\" lies outside"});
  core::allow_outside_references(true);
  EXPECT_EQ(load_gltf(outside).at(0).triangles.size(), 1u);
  // tinygltf takes every uri as relative to the glTF's folder: an absolute one is not found there.
  test::expect_contains_all(error(gltf("/etc/passwd")), {"/etc/passwd", "not found"});
  core::allow_outside_references(false);
  ASSERT_EQ(::mkfifo((dir + "sub/fifo.bin").c_str(), 0600), 0);
  test::expect_contains_all(error(gltf("fifo.bin")), {"fifo.bin", "not a regular file"});
}

// Small files that would place huge meshes (issue 20): nodes reached twice (a cycle, two parents,
// a root listed twice) are refused before their copies multiply, and instancing is bounded.
TEST(Mesh, GltfNodesFormTreesAndInstancesAreBounded) {
  // One mesh of 65536 degenerate triangles: its uint8 indices, all 0, are 196608 bytes.
  constexpr int kTriangles = 1 << 16;
  std::filesystem::create_directories(test::private_temp_dir() + "instances");
  test::write_temp("instances/mesh.bin", std::string(12, '\0') + std::string(3 * kTriangles, '\0'));
  const auto gltf = [&](const std::string& name, const std::string& roots, const std::string& nodes) {
    return test::write_temp(
        "instances/" + name,
        R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": )" + roots + "}], \"nodes\": " + nodes +
            R"(, "meshes": [{"name": "m", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],)"
            R"("accessors": [{"bufferView": 0, "componentType": 5126, "count": 1, "type": "VEC3"},)"
            R"({"bufferView": 1, "componentType": 5121, "count": )" +
            std::to_string(3 * kTriangles) + R"(, "type": "SCALAR"}],)"
            R"("bufferViews": [{"buffer": 0, "byteLength": 12}, {"buffer": 0, "byteOffset": 12, "byteLength": )" +
            std::to_string(3 * kTriangles) + R"(}], "buffers": [{"uri": "mesh.bin", "byteLength": )" +
            std::to_string(12 + 3 * kTriangles) + "}]}");
  };
  const auto error = [](const std::string& path) { return test::error_of([&] { load_gltf(path); }); };
  const std::vector<TriangleMesh> two = load_gltf(gltf("two.gltf", "[0, 1]", R"([{"mesh": 0}, {"mesh": 0}])"));
  ASSERT_EQ(two.size(), 2u);  // two nodes may share a mesh (instancing)
  EXPECT_EQ(two[1].triangles.size(), std::size_t{kTriangles});
  // A cycle: today's 64-level depth bound alone would visit 2^64 nodes.
  const std::string cycle = gltf("cycle.gltf", "[0]", R"([{"mesh": 0, "children": [0, 0]}])");
  test::expect_contains_all(error(cycle), {cycle.c_str(), "node 0 is reached twice", "must form trees"});
  const std::string diamond = gltf("diamond.gltf", "[0]", R"([{"children": [1, 1]}, {"mesh": 0}])");
  test::expect_contains_all(error(diamond), {diamond.c_str(), "node 1 is reached twice"});
  test::expect_contains_all(error(gltf("roots.gltf", "[0, 0]", R"([{"mesh": 0}])")), {"node 0 is reached twice"});
  // 65 instances of 64 Ki triangles are over the 4 Mi bound; 64 are not.
  std::string roots = "[0", nodes = R"([{"mesh": 0})";
  for (int i = 1; i < 65; ++i) {
    roots += ", " + std::to_string(i);
    nodes += R"(, {"mesh": 0})";
  }
  const std::string many = gltf("many.gltf", roots + "]", nodes + "]");
  test::expect_contains_all(error(many), {many.c_str(), "over 4 Mi triangles", "every node's copy"});
  const std::size_t at = roots.rfind(", ");
  EXPECT_EQ(load_gltf(gltf("64.gltf", roots.substr(0, at) + "]", nodes.substr(0, nodes.rfind(", ")) + "]")).size(), 64u);
}

}  // namespace
}  // namespace hmd::sim
