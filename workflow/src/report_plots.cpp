#include "report_plots.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "hmd/core/html_page.hpp"

namespace hmd::workflow::plots {
namespace {

/// Plot area inside the SVG: margins for the axes' labels (left, bottom) and a colour bar (right).
struct Frame {
  double left = 64, top = 16, right = 96, bottom = 48;
  double plot_w = 560, plot_h = 360;
  double width() const { return left + plot_w + right; }
  double height() const { return top + plot_h + bottom; }
};

std::string num(double v, int digits = 1) {
  if (std::abs(v) < 1e-9) v = 0.0;  // no "-0.00" from a tick at −0 or a rounding residue
  char text[48];
  std::snprintf(text, sizeof text, "%.*f", digits, v);
  return text;
}

/// Round steps (1, 2 or 5 × 10^k) about `count` to a span.
double tick_step(double span, int count = 5) {
  if (!(span > 0.0)) return 1.0;
  const double raw = span / count;
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  for (const double m : {1.0, 2.0, 5.0})
    if (raw <= m * power) return m * power;
  return 10.0 * power;
}

int digits_for(double step) {
  return step >= 1.0 ? 0 : static_cast<int>(std::ceil(-std::log10(step) - 1e-9));
}

std::string text(double x, double y, const std::string& s, const char* anchor = "middle", int size = 12,
                 const std::string& extra = "") {
  return "<text x=\"" + num(x) + "\" y=\"" + num(y) + "\" font-size=\"" + std::to_string(size) +
         "\" text-anchor=\"" + anchor + "\"" + extra + ">" + core::html_escape(s) + "</text>";
}

std::string line(double x0, double y0, double x1, double y1, const std::string& style) {
  return "<line x1=\"" + num(x0) + "\" y1=\"" + num(y0) + "\" x2=\"" + num(x1) + "\" y2=\"" + num(y1) + "\" " +
         style + "/>";
}

/// Viridis at t in [0, 1], from five of its published control colours, linearly between them.
std::string viridis(double t) {
  static constexpr double kStops[5][3] = {
      {68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}};
  t = std::clamp(t, 0.0, 1.0) * 4.0;
  const int i = std::min(3, static_cast<int>(t));
  const double f = t - i;
  char rgb[32];
  std::snprintf(rgb, sizeof rgb, "rgb(%d,%d,%d)", static_cast<int>(std::lround(kStops[i][0] + f * (kStops[i + 1][0] - kStops[i][0]))),
                static_cast<int>(std::lround(kStops[i][1] + f * (kStops[i + 1][1] - kStops[i][1]))),
                static_cast<int>(std::lround(kStops[i][2] + f * (kStops[i + 1][2] - kStops[i][2]))));
  return rgb;
}

/// A span of plot coordinates.
struct Range {
  double lo = 0.0, hi = 1.0;
  double span() const { return hi - lo; }
};

/// Axes with ticks for x in `xr` and y in `yr` (y down when `y_down`), and their labels.
std::string axes(const Frame& f, Range xr, Range yr, bool y_down, const std::string& x_label,
                 const std::string& y_label) {
  std::string s = "<rect x=\"" + num(f.left) + "\" y=\"" + num(f.top) + "\" width=\"" + num(f.plot_w) +
                  "\" height=\"" + num(f.plot_h) + "\" fill=\"none\" stroke=\"#333\"/>";
  const double xs = tick_step(xr.span()), ys = tick_step(yr.span());
  for (int k = static_cast<int>(std::ceil(xr.lo / xs - 1e-9)); k * xs <= xr.hi + 1e-9 * xr.span(); ++k) {
    const double v = k * xs;
    const double x = f.left + f.plot_w * (v - xr.lo) / xr.span();
    s += line(x, f.top + f.plot_h, x, f.top + f.plot_h + 5, "stroke=\"#333\"");
    s += text(x, f.top + f.plot_h + 18, num(v, digits_for(xs)));
  }
  for (int k = static_cast<int>(std::ceil(yr.lo / ys - 1e-9)); k * ys <= yr.hi + 1e-9 * yr.span(); ++k) {
    const double v = k * ys;
    const double t = (v - yr.lo) / yr.span();
    const double y = y_down ? f.top + f.plot_h * t : f.top + f.plot_h * (1.0 - t);
    s += line(f.left - 5, y, f.left, y, "stroke=\"#333\"");
    s += text(f.left - 8, y + 4, num(v, digits_for(ys)), "end");
  }
  s += text(f.left + f.plot_w / 2, f.top + f.plot_h + 38, x_label);
  const double cy = f.top + f.plot_h / 2;
  s += text(16, cy, y_label, "middle", 12, " transform=\"rotate(-90 16 " + num(cy) + ")\"");
  return s;
}

std::string svg_open(const Frame& f) {
  return "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 " + num(f.width(), 0) + " " + num(f.height(), 0) +
         "\" width=\"" + num(f.width(), 0) + "\" height=\"" + num(f.height(), 0) +
         "\" font-family=\"sans-serif\" role=\"img\">";
}

/// The frame's plot area for a w × h rectangle at the same scale on both axes (at most 560 × 400).
Frame fitted(double w, double h) {
  Frame f;
  const double scale = std::min(560.0 / w, 400.0 / h);
  f.plot_w = w * scale;
  f.plot_h = h * scale;
  return f;
}

}  // namespace

std::string value_map(const std::vector<MapPoint>& points, double width, double height, double scale_max,
                      const std::string& axis_unit, const std::string& value_label) {
  const Frame f = fitted(width, height);
  std::string s = svg_open(f) + axes(f, {0.0, width}, {0.0, height}, true, "x (" + axis_unit + ")", "y (" + axis_unit + ")");
  const auto px = [&](const Eigen::Vector2d& p) {
    return Eigen::Vector2d(f.left + f.plot_w * p.x() / width, f.top + f.plot_h * p.y() / height);
  };
  for (const MapPoint& p : points) {
    const Eigen::Vector2d q = px(p.at);
    if (p.value) {
      s += "<circle cx=\"" + num(q.x()) + "\" cy=\"" + num(q.y()) + "\" r=\"7\" fill=\"" + viridis(*p.value / scale_max) +
           "\" stroke=\"#222\" stroke-width=\"0.5\"><title>" + num(*p.value, 3) + "</title></circle>";
    } else {
      s += line(q.x() - 6, q.y() - 6, q.x() + 6, q.y() + 6, "stroke=\"#1f5fff\" stroke-width=\"2.5\"");
      s += line(q.x() - 6, q.y() + 6, q.x() + 6, q.y() - 6, "stroke=\"#1f5fff\" stroke-width=\"2.5\"");
    }
  }
  // The colour bar: 0 … scale_max bottom to top, values at or above the top in its colour.
  const double bx = f.left + f.plot_w + 24, bw = 16;
  for (int k = 0; k < 64; ++k) {
    const double y = f.top + f.plot_h * (1.0 - (k + 1) / 64.0);
    s += "<rect x=\"" + num(bx) + "\" y=\"" + num(y) + "\" width=\"" + num(bw) + "\" height=\"" +
         num(f.plot_h / 64.0 + 0.5) + "\" fill=\"" + viridis((k + 0.5) / 64.0) + "\"/>";
  }
  s += "<rect x=\"" + num(bx) + "\" y=\"" + num(f.top) + "\" width=\"" + num(bw) + "\" height=\"" + num(f.plot_h) +
       "\" fill=\"none\" stroke=\"#333\"/>";
  const double step = tick_step(scale_max, 4);
  for (int k = 0; k * step <= scale_max * (1 + 1e-9); ++k) {
    const double v = k * step;
    const double y = f.top + f.plot_h * (1.0 - v / scale_max);
    s += line(bx + bw, y, bx + bw + 4, y, "stroke=\"#333\"");
    s += text(bx + bw + 6, y + 4, num(v, digits_for(step) + 1), "start", 11);
  }
  const double cx = bx + bw + 44, cy = f.top + f.plot_h / 2;
  s += text(cx, cy, value_label, "middle", 12, " transform=\"rotate(-90 " + num(cx) + " " + num(cy) + ")\"");
  return s + "</svg>";
}

std::string histogram(const std::vector<double>& values, int bins, const std::string& label,
                      std::optional<double> goal) {
  Frame f;
  f.plot_h = 220;
  f.plot_w = 420;
  f.right = 24;
  double top = goal ? *goal : 0.0;
  for (double v : values) top = std::max(top, v);
  const double x_max = top > 0.0 ? tick_step(top * 1.05) * std::ceil(top * 1.05 / tick_step(top * 1.05)) : 1.0;
  const int n = std::max(1, bins);
  std::vector<int> counts(static_cast<size_t>(n), 0);
  for (double v : values) ++counts[static_cast<size_t>(std::clamp(static_cast<int>(v / x_max * n), 0, n - 1))];
  const int y_max = std::max(1, *std::max_element(counts.begin(), counts.end()));
  std::string s = svg_open(f) + axes(f, {0.0, x_max}, {0.0, static_cast<double>(y_max)}, false, label, "count");
  const double bar_w = f.plot_w / n;
  for (int k = 0; k < n; ++k) {
    if (counts[static_cast<size_t>(k)] == 0) continue;
    const int count = counts[static_cast<size_t>(k)];
    const double h = f.plot_h * count / y_max;
    s += "<rect x=\"" + num(f.left + k * bar_w + 1) + "\" y=\"" + num(f.top + f.plot_h - h) + "\" width=\"" +
         num(bar_w - 2) + "\" height=\"" + num(h) + "\" fill=\"#3b528b\"><title>" + std::to_string(count) +
         "</title></rect>";
  }
  if (goal) {
    const double x = f.left + f.plot_w * *goal / x_max;
    s += line(x, f.top, x, f.top + f.plot_h, "stroke=\"#d62728\" stroke-width=\"2\" stroke-dasharray=\"6 4\"");
    s += text(x - 4, f.top + 14, "goal", "end", 12, " fill=\"#d62728\"");
  }
  return s + "</svg>";
}

std::string lut_coverage(const std::vector<Eigen::Vector2d>& samples,
                         const std::vector<std::array<std::uint32_t, 3>>& triangles,
                         const std::vector<Eigen::Vector2d>& tracked, double width, double height,
                         const std::string& background_png) {
  // The view: the samples' and tracked pupils' bounding box with a margin, inside the image.
  Eigen::Vector2d lo(width, height), hi(0.0, 0.0);
  for (const std::vector<Eigen::Vector2d>* points : {&samples, &tracked})
    for (const Eigen::Vector2d& p : *points) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  if (!(hi.x() > lo.x() && hi.y() > lo.y())) {
    lo.setZero();
    hi = Eigen::Vector2d(width, height);
  }
  const Eigen::Vector2d pad = 0.25 * (hi - lo) + Eigen::Vector2d(8.0, 8.0);
  lo = (lo - pad).cwiseMax(Eigen::Vector2d::Zero());
  hi = (hi + pad).cwiseMin(Eigen::Vector2d(width, height));
  Frame f = fitted(hi.x() - lo.x(), hi.y() - lo.y());
  f.right = 24;
  f.bottom = 110;  // room for the legend
  const auto px = [&](const Eigen::Vector2d& p) {
    return Eigen::Vector2d(f.left + f.plot_w * (p.x() - lo.x()) / (hi.x() - lo.x()),
                           f.top + f.plot_h * (p.y() - lo.y()) / (hi.y() - lo.y()));
  };
  std::string s = svg_open(f) + "<defs><clipPath id=\"lut-view\"><rect x=\"" + num(f.left) + "\" y=\"" + num(f.top) +
                  "\" width=\"" + num(f.plot_w) + "\" height=\"" + num(f.plot_h) + "\"/></clipPath></defs>";
  if (!background_png.empty()) {
    // The whole frame (pixel centres at integers: it spans −0.5 … width − 0.5), clipped to the view.
    const Eigen::Vector2d a = px(Eigen::Vector2d(-0.5, -0.5)), b = px(Eigen::Vector2d(width - 0.5, height - 0.5));
    s += "<image clip-path=\"url(#lut-view)\" x=\"" + num(a.x()) + "\" y=\"" + num(a.y()) + "\" width=\"" +
         num(b.x() - a.x()) + "\" height=\"" + num(b.y() - a.y()) + "\" preserveAspectRatio=\"none\" opacity=\"0.8\" href=\"data:image/png;base64," +
         core::base64(background_png) + "\"/>";
  }
  std::string path;
  for (const auto& t : triangles) {
    const Eigen::Vector2d a = px(samples[t[0]]), b = px(samples[t[1]]), c = px(samples[t[2]]);
    path += "M" + num(a.x()) + " " + num(a.y()) + "L" + num(b.x()) + " " + num(b.y()) + "L" + num(c.x()) + " " +
            num(c.y()) + "Z";
  }
  s += "<path d=\"" + path + "\" fill=\"#9fb8f5\" fill-opacity=\"0.35\" stroke=\"#2b4fb3\" stroke-width=\"0.5\"/>";
  for (const Eigen::Vector2d& p : samples) {
    const Eigen::Vector2d q = px(p);
    s += "<circle cx=\"" + num(q.x()) + "\" cy=\"" + num(q.y()) + "\" r=\"1.6\" fill=\"#1f3c88\"/>";
  }
  for (const Eigen::Vector2d& p : tracked) {
    const Eigen::Vector2d q = px(p);
    s += "<circle cx=\"" + num(q.x()) + "\" cy=\"" + num(q.y()) + "\" r=\"4\" fill=\"none\" stroke=\"#d62728\" "
         "stroke-width=\"1.5\"/>";
  }
  s += axes(f, {lo.x(), hi.x()}, {lo.y(), hi.y()}, true, "camera image x (px)", "camera image y (px)");
  const double ly = f.top + f.plot_h + 62, lx = f.left;
  s += "<rect x=\"" + num(lx) + "\" y=\"" + num(ly - 9) + "\" width=\"18\" height=\"10\" fill=\"#9fb8f5\" "
       "fill-opacity=\"0.35\" stroke=\"#2b4fb3\"/>" + text(lx + 24, ly, "area the table covers (its Delaunay triangles)", "start");
  s += "<circle cx=\"" + num(lx + 9) + "\" cy=\"" + num(ly + 14) + "\" r=\"2\" fill=\"#1f3c88\"/>" +
       text(lx + 24, ly + 18, "sample: the apparent pupil centre of one eye rotation", "start");
  s += "<circle cx=\"" + num(lx + 9) + "\" cy=\"" + num(ly + 30) + "\" r=\"4\" fill=\"none\" stroke=\"#d62728\"/>" +
       text(lx + 24, ly + 34, "pupil tracked in an eval gaze frame", "start");
  return s + "</svg>";
}

}  // namespace hmd::workflow::plots
