// The scene as renderable primitives in the HMD frame, intersected exactly in double precision.
// Embree's float BVH only proposes candidates: every primitive is Embree user geometry whose
// callback solves the analytic surface in double (optics library) on the double ray kept in the
// query. Lengths mm.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "hmd/optics/coating.hpp"
#include "hmd/optics/surface.hpp"
#include "hmd/sim/scene.hpp"

namespace hmd::sim {

/// What a pixel of the segmentation mask shows (the first opaque surface on the pixel's main path).
enum class MaskClass : std::uint8_t {
  kBackground = 0,
  kPupil = 1,
  kIris = 2,
  kSclera = 3,
  kSkin = 4,
  kLensHolder = 5,
  kReflectiveRing = 6,
  kLed = 7,
  kLashes = 8,
  kDust = 9,             ///< dust on the lens or hot mirror stopping at least half the pixel centre's light
  kSpectacleFrame = 10,  ///< the spectacles' frame round their lens
  kCaruncle = 11,        ///< the caruncle and the plica semilunaris in the medial canthus
};
const char* to_string(MaskClass mask);
inline constexpr int kMaskClassCount = 12;
/// The class's colour in mask previews (docs/rendering.md): background black, pupil red, iris
/// green, sclera yellow, skin orange, lens holder blue, reflective ring magenta, LED white, lashes
/// purple, dust brown, spectacle frame teal, caruncle pink.
std::array<std::uint8_t, 3> mask_class_rgb(MaskClass mask);

enum class FaceKind {
  kAbsorber,    ///< black: ends the path
  kDiffuse,     ///< Lambertian, lit by next-event estimation to the lights
  kSkin,        ///< the eyelids' skin: kDiffuse with the scene's procedural texture and relief
  kWetDiffuse,  ///< Lambertian under a film (the sclera's tear film, mascara): `film` of the face
                ///< reflects specularly by Fresnel from the air into the film's index
  kIris,        ///< Lambertian, lit through the cornea (IrisLighting)
  kPupil,       ///< the pupil: rays pass on to the crystalline lens; entering, they pick up the
                ///< retina's retro-reflection (albedo = its reflectance)
  kDielectric,  ///< Fresnel reflection and Snell refraction between n_front and n_back
  kHotMirror,   ///< the dichroic coating: reflects / transmits as its curves say
  kEmitter,     ///< an LED's emitting disc
  kDisplay,     ///< the display: its emitted image (Display::emitted) plus a diffuse reflection
};

struct Face {
  FaceKind kind = FaceKind::kAbsorber;
  double albedo = 0.0;
  MaskClass mask = MaskClass::kBackground;
  double film_index = 1.0;  ///< kWetDiffuse: the film's refractive index
  double film = 1.0;        ///< kWetDiffuse: the share of the face the film covers (0–1)
};

/// A sag surface with its aperture (local frame: vertex at 0, axis +z, normal n_z > 0).
struct SagShape {
  optics::Surface surface;
  std::optional<optics::SagBand> band;
};
/// The sphere |p| = radius, only where local z ≤ z_max (the eyeball without its corneal cap).
struct BallShape {
  double radius = 12.0;
  double z_max = 0.0;
};
/// The cylinder x² + y² = radius², z_min ≤ z ≤ z_max (normal pointing outwards).
struct TubeShape {
  double radius = 1.0;
  double z_min = 0.0, z_max = 1.0;
};
/// Triangles with vertices already in the HMD frame (hmd_from_local is the identity); the normal of
/// triangle (a, b, c) is (b − a) × (c − a).
struct MeshShape {
  std::vector<Vec3> vertices;
  std::vector<std::array<int, 3>> triangles;
};
using PrimitiveShape = std::variant<SagShape, BallShape, TubeShape, MeshShape>;

class FilmTable;

struct Primitive {
  std::string name;
  PrimitiveShape shape;
  Pose hmd_from_local = Pose::Identity();
  Face front, back;                    ///< front: the side the normal points to
  double n_front = 1.0, n_back = 1.0;  ///< indices on either side (dielectrics and the mirror)
  const optics::HotMirrorCoating* coating = nullptr;
  /// Dielectrics: a thin-film coating on the interface's lower-index side (spectacles' AR), else bare.
  const FilmTable* film = nullptr;
  int light = -1;  ///< for emitters: the light index
  /// False for the eyelashes: shadow rays pass them (their thin shadows are left out, so the
  /// lighting caches stay smooth under them); camera rays and label paths still meet them.
  bool casts_shadows = true;
};

/// A thin-film coating's reflectance between two indices at one wavelength for the renderer's hot
/// path: tabulated over the ambient side's incidence cosine (linear interpolation between 1025 of
/// them; error in tests/spectacles_test.cpp). Light from the substrate reads it at the ambient-side
/// cosine of the same ray pair (a lossless stack reflects alike both ways), so the table never
/// meets the square-root edge at the critical angle.
class FilmTable {
 public:
  FilmTable(const optics::ThinFilmStack& stack, double n_ambient, double n_substrate, double wavelength_nm);
  double reflectance(double cos_incidence, bool from_ambient) const;

 private:
  static constexpr int kSteps = 1024;
  double ratio_ = 1.0;         ///< n_substrate / n_ambient
  std::vector<double> table_;  ///< at cos = i / kSteps on the ambient side
};

/// The reflectance of a dielectric primitive's interface for light going from index n1 into n2 at
/// incidence cosine `cos_incidence`: its film's (whose ambient side is the lower index), else bare
/// Fresnel; 1 under total internal reflection.
double interface_reflectance(const Primitive& p, double cos_incidence, double n1, double n2);

/// A light for next-event estimation: an LED treated as a point at its disc's centre (the disc is
/// ≤ 1 mm across and ≥ 10 mm from anything it lights: the point error is below (r/d)² = 0.25 %).
struct Light {
  std::string name;
  Vec3 position = Vec3::Zero();
  Vec3 axis = Vec3::UnitZ();
  LedProfile profile;
  int primitive = -1;  ///< its emitting disc
};

struct Hit {
  int primitive = -1;
  double t = 0.0;
  Vec3 point = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();  ///< unit, HMD frame, pointing to the front face
  int part = 0;                 ///< meshes: the triangle
  double u = 0.0, v = 0.0;      ///< meshes: barycentric weights of the triangle's 2nd and 3rd vertex
};

/// The scene's primitives and an Embree BVH over them. Thread-safe for queries after construction.
class RenderGeometry {
 public:
  /// Builds the eye (cornea, iris, pupil, eyeball), lens, lens holder with its reflective ring,
  /// LEDs, hot mirror, display and spectacles of `scene` at its wavelength. Throws InputError (naming the
  /// field) when the eye's cornea does not meet its eyeball sphere.
  explicit RenderGeometry(const Scene& scene);
  ~RenderGeometry();
  RenderGeometry(const RenderGeometry&) = delete;
  RenderGeometry& operator=(const RenderGeometry&) = delete;

  const std::vector<Primitive>& primitives() const { return primitives_; }
  const std::vector<Light>& lights() const { return lights_; }
  int mirror_front() const { return mirror_front_; }
  int lens_eye_side() const { return lens_eye_side_; }  ///< the lens's first surface, facing the eye
  /// The index of the primitive with this name, or −1.
  int find(const std::string& name) const;

  /// The first hit along the ray (unit direction) with t < t_max. A ray leaving primitive `from`
  /// ignores that primitive's crossings within 1e-6 mm of its origin (no self-intersection).
  std::optional<Hit> intersect(const optics::Ray& ray, int from = -1,
                               double t_max = std::numeric_limits<double>::infinity()) const;
  /// Whether anything lies strictly between `from_point` (on primitive `from`) and `to_point` (on
  /// primitive `to`, ignored).
  bool occluded(const Vec3& from_point, int from, const Vec3& to_point, int to) const;
  /// The share of light passing straight from `to_point` to `from_point` (arguments as occluded's): 0
  /// when occluded, else the product of (1 − R) over the see-through surfaces the segment crosses
  /// (the spectacle lens, which casts no shadow), their count in `crossings` when given. 1 exactly
  /// in a scene without spectacles.
  double transmission(const Vec3& from_point, int from, const Vec3& to_point, int to,
                      int* crossings = nullptr) const;

 private:
  struct Impl;
  std::vector<Primitive> primitives_;
  std::vector<Light> lights_;
  int mirror_front_ = -1;
  int lens_eye_side_ = -1;
  std::vector<int> see_through_;                   ///< the spectacle lens's surfaces
  std::vector<std::unique_ptr<FilmTable>> films_;  ///< their coating, tabulated
  std::unique_ptr<Impl> impl_;
  void add(Primitive p);
  // The constructor's parts, in order: each adds its primitives (and lights, the mirror's index).
  void add_eye(const Scene& scene);
  void add_skin(const Scene& scene);  ///< eyelids, lashes and the scene's extra meshes
  void add_lens_and_holder(const Scene& scene);
  void add_lights(const Scene& scene);  ///< the LED ring and the ring lights
  void add_mirror_and_display(const Scene& scene);
  void add_spectacles(const Scene& scene);  ///< the spectacle lens (see-through) and its frame
  void build_embree();  ///< one Embree user geometry per primitive
};

}  // namespace hmd::sim
