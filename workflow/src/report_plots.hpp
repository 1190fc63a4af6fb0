// The pipeline report's plots as inline SVG (text, axes and colour bars stay sharp at any zoom and
// need no image library): a value map over the display, a histogram, the LUT's coverage of the
// camera image. Internal to hmd::workflow.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace hmd::workflow::plots {

/// A point of a value map: where (in the plot's units), and its value (none: lost).
struct MapPoint {
  Eigen::Vector2d at;
  std::optional<double> value;
};

/// Points coloured by value (viridis, 0 … `scale_max`, with a colour bar labelled `value_label`)
/// over a `width` × `height` rectangle whose y axis points down (image and display pixels); lost
/// points as blue crosses. Axes in `axis_unit`.
std::string value_map(const std::vector<MapPoint>& points, double width, double height, double scale_max,
                      const std::string& axis_unit, const std::string& value_label);

/// A histogram of `values` in `bins` bins from 0, the x axis labelled `label`; a dashed red line at
/// `goal` when given.
std::string histogram(const std::vector<double>& values, int bins, const std::string& label,
                      std::optional<double> goal = std::nullopt);

/// The LUT's coverage of a `width` × `height` camera image: its triangles, its samples (apparent
/// pupil centres) and `tracked` (pupils tracked in evaluation frames), with a legend, zoomed to
/// where they lie (axes in image px) over `background_png` (a frame of the camera, the PNG's bytes;
/// none when empty).
std::string lut_coverage(const std::vector<Eigen::Vector2d>& samples,
                         const std::vector<std::array<std::uint32_t, 3>>& triangles,
                         const std::vector<Eigen::Vector2d>& tracked, double width, double height,
                         const std::string& background_png);

}  // namespace hmd::workflow::plots
