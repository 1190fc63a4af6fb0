// The procedural iris: a NIR reflectance factor over the iris in normalised polar coordinates
// (ρ = 0 at the pupil edge, 1 at the iris root; φ the angle round the optical axis, rad). Radial
// fibres with a darker collarette and limbal band (the base pattern), and three families of surface
// features that iris-grading studies score (Edwards et al. 2016), each with a weight 0–1 drawn per
// sample: Fuchs' crypts (dark lacunae clustered round the collarette),
// contraction furrows (dark concentric arcs in the ciliary zone) and pigment spots (small dark
// naevi and freckles). docs/rendering.md gives the ranges and their sources.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace hmd::sim {

struct IrisTexture {
  double contrast = 0.3;  ///< the fibres, collarette and limbal band (0: none)
  double crypts = 0.0;    ///< 0–1: up to 36 crypts
  double furrows = 0.0;   ///< 0–1: up to 6 furrows
  double spots = 0.0;     ///< 0–1: up to 10 spots
  std::uint64_t seed = 1;
  bool has_features() const { return crypts > 0.0 || furrows > 0.0 || spots > 0.0; }
};

/// The factor (≥ 0) of a texture, its features drawn once from the seed. Its mean over the iris's
/// area is 1 (within 1 %), so that the eye's iris_albedo stays the iris's mean reflectance.
class IrisPattern {
 public:
  explicit IrisPattern(const IrisTexture& texture);
  double operator()(double rho, double phi) const;

 private:
  struct Fibre {
    int cycles = 0;
    double phase = 0.0, drift = 0.0;
  };
  /// A dark feature: a crypt or spot (an ellipse round (rho, phi)) or a furrow (an arc at rho from
  /// phi to phi + span).
  struct Feature {
    double rho = 0.0, phi = 0.0;
    double half_rho = 0.0, half_phi = 0.0;  ///< ellipses: half-axes; arcs: half_rho the line's width
    double span = 0.0;                      ///< > 0 for an arc, rad
    double depth = 0.0;                     ///< the darkening at its centre (factor 1 − depth)
  };
  IrisTexture texture_;
  std::array<Fibre, 4> fibres_;
  std::vector<Feature> features_;
  double scale_ = 1.0;  ///< 1 / the features' area mean
  double base(double rho, double phi) const;
  double darkening(double rho, double phi) const;  ///< the features' product of (1 − depth · shape)
};

}  // namespace hmd::sim
