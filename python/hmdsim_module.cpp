// `import hmdsim`: the simulator, the trackers, the LUT reader, datasets and the calibration
// workflows from Python (docs/python.md). A front end like apps/: it converts and delegates; the
// GIL is released during every long call (render, track, calibrate, pipeline).
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <numbers>
#include <sstream>

#include "hmd/core/error.hpp"
#include "hmd/core/image_io.hpp"
#include "hmd/core/json_reader.hpp"
#include "hmd/core/output.hpp"
#include "hmd/gaze_lut/gaze_lut.hpp"
#include "hmd/sim/render_job.hpp"
#include "hmd/sim/scene_file.hpp"
#include "hmd/tracking/pupil.hpp"
#include "hmd/workflow/calibrate_all.hpp"
#include "hmd/workflow/pipeline.hpp"

namespace py = pybind11;
namespace fs = std::filesystem;

namespace hmd::python {
namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;

py::object to_python(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

template <class T>
py::array_t<T> image_array(int height, int width, const T* data) {
  py::array_t<T> a({height, width});
  std::memcpy(a.mutable_data(), data, sizeof(T) * static_cast<size_t>(width) * static_cast<size_t>(height));
  return a;
}

/// A scene file with its overrides; the typed attributes set overrides (as `--set` does) and reload,
/// so an attribute means exactly what the scene format documents.
class Scene {
 public:
  Scene(std::string file, std::vector<std::string> overrides)
      : file_(std::move(file)), overrides_(std::move(overrides)), scene_(sim::load_scene_file(file_, overrides_)) {}
  /// Replaces an earlier override of the same key, so a sampler setting the gaze per frame does
  /// not grow the list (and the reload's cost) without end.
  void set(const std::string& key, const std::string& value) {
    std::vector<std::string> next;
    for (const std::string& o : overrides_)
      if (o.rfind(key + "=", 0) != 0) next.push_back(o);
    next.push_back(key + "=" + value);
    scene_ = sim::load_scene_file(file_, next);  // throws, leaving the scene as it was, on a bad value
    overrides_ = std::move(next);
  }
  void set_number(const std::string& key, double value) { set(key, core::format_number(value)); }
  const sim::Scene& scene() const { return scene_; }
  const std::string& file() const { return file_; }
  const std::vector<std::string>& overrides() const { return overrides_; }

 private:
  std::string file_;
  std::vector<std::string> overrides_;
  sim::Scene scene_;
};

/// scene.eye: the eye's pose and state as typed attributes (degrees, millimetres).
struct EyeView {
  Scene* scene;
};

py::dict render(const Scene& s, int spp, std::uint64_t seed, int threads) {
  sim::RenderOptions options;
  options.spp = spp;
  options.seed = seed;
  options.threads = threads;
  sim::RenderOutputs out;
  {
    py::gil_scoped_release release;
    out = sim::render_frame(s.scene(), options);
  }
  const int w = out.render.width, h = out.render.height;
  py::dict d;
  d["image"] = image_array<std::uint16_t>(h, w, out.sensor.dn.data());
  d["radiance"] = image_array<float>(h, w, out.render.radiance.data());
  d["mask"] = image_array<std::uint8_t>(h, w, out.render.mask.data());
  d["bits"] = out.sensor.bits;
  d["labels"] = to_python(out.document);
  return d;
}

/// A frame as the trackers take it (CV_32FC1 in [0, 1]): float arrays as they are, integer ones
/// over their type's full scale (or `full_scale`).
cv::Mat frame_of(const py::array& image, double full_scale) {
  if (image.ndim() != 2) throw ParameterError("image", "expected a 2-D (grey) array, got " + std::to_string(image.ndim()) + "-D");
  const int h = static_cast<int>(image.shape(0)), w = static_cast<int>(image.shape(1));
  cv::Mat f(h, w, CV_32FC1);
  const py::array_t<double, py::array::c_style | py::array::forcecast> v(image);
  double scale = full_scale;
  if (scale <= 0.0) {
    const char kind = image.dtype().kind();
    scale = kind == 'f' ? 1.0 : std::pow(2.0, 8.0 * static_cast<double>(image.dtype().itemsize())) - 1.0;
  }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double p = v.at(y, x) / scale;
      if (!std::isfinite(p)) throw ParameterError("image", "a pixel is not a finite number");
      f.at<float>(y, x) = static_cast<float>(p);
    }
  return f;
}

py::object track(const py::array& image, const std::optional<py::array>& lens_mask, const std::string& method,
                 double full_scale) {
  const cv::Mat frame = frame_of(image, full_scale);
  cv::Mat mask(frame.size(), CV_8UC1, cv::Scalar(255));
  if (lens_mask) {
    const cv::Mat m = frame_of(*lens_mask, 1.0);
    if (m.size() != frame.size()) throw ParameterError("lens_mask", "not the frame's size");
    mask = m > 0.0f;
  }
  tracking::TrackerOptions options;
  const std::optional<tracking::TrackMethod> m = tracking::parse_track_method(method);
  if (!m) throw ParameterError("method", "expected hybrid, stengel, starburst or threshold, got \"" + method + "\"");
  options.method = *m;
  tracking::PupilResult r;
  {
    py::gil_scoped_release release;
    r = tracking::track_pupil(frame, mask, options);
  }
  return to_python(tracking::to_json(r, "", options.method));
}

/// A dataset folder (hmdsim dataset): its manifests' samples, in index order.
class Dataset {
 public:
  explicit Dataset(const std::string& dir) : dir_(dir) {
    std::vector<fs::path> manifests;
    for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
      const std::string name = e.path().filename().string();
      if (name == "manifest.jsonl" || (name.rfind("manifest-", 0) == 0 && e.path().extension() == ".jsonl"))
        manifests.push_back(e.path());
    }
    if (manifests.empty()) throw InputError(dir + ": no manifest.jsonl (not an hmdsim dataset folder)");
    for (const fs::path& m : manifests) {
      std::istringstream in(core::read_file(m.string()));
      int line = 0;
      for (std::string text; std::getline(in, text);) {
        ++line;
        if (text.empty()) continue;
        nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
        if (j.is_discarded() || !j.contains("index"))
          throw InputError(m.string() + ":" + std::to_string(line) + ": not a manifest line");
        samples_.push_back(std::move(j));
      }
    }
    std::sort(samples_.begin(), samples_.end(),
              [](const nlohmann::json& a, const nlohmann::json& b) { return a["index"] < b["index"]; });
  }
  size_t size() const { return samples_.size(); }
  py::dict at(long k) const {
    if (k < 0) k += static_cast<long>(samples_.size());
    if (k < 0 || k >= static_cast<long>(samples_.size())) throw py::index_error("dataset index out of range");
    const nlohmann::json& s = samples_[static_cast<size_t>(k)];
    py::dict d;
    d["index"] = s["index"].get<long>();
    if (s.contains("files")) {
      for (const char* kind : {"image", "mask"}) {
        if (!s["files"].contains(kind)) continue;
        const core::GreyImage g = core::read_grey_image((fs::path(dir_) / s["files"][kind].get<std::string>()).string());
        d[kind] = image_array<float>(g.height, g.width, g.pixels.data());
      }
    }
    if (s.contains("labels")) d["labels"] = to_python(s["labels"]);
    if (s.contains("error")) d["error"] = to_python(s["error"]);
    return d;
  }

 private:
  std::string dir_;
  std::vector<nlohmann::json> samples_;
};

/// A Python callable as a workflow::Log, called with the GIL held.
workflow::Log log_of(const std::optional<py::function>& log) {
  if (!log) return {};
  return [f = *log](const std::string& line) {
    py::gil_scoped_acquire acquire;
    f(line);
  };
}

py::object calibrate_all(const std::string& captures, const std::string& nominal, const std::string& output,
                         const std::optional<py::function>& log, int glint_render_spp) {
  workflow::CalibrateAllOptions o;
  o.captures = captures;
  o.nominal = nominal;
  o.output = output;
  if (glint_render_spp >= 0) o.glint_render_spp = glint_render_spp;
  workflow::CalibrationReport r;
  {
    py::gil_scoped_release release;
    r = workflow::calibrate_all(o, log_of(log));
  }
  return to_python(r.document);
}

py::list run_pipeline(const std::vector<std::string>& headsets, const std::string& output, std::uint64_t seed,
                      int targets, const std::string& tolerances, const std::optional<py::function>& log) {
  workflow::PipelineOptions o;
  o.headsets = headsets;
  o.output = output;
  o.seed = seed;
  o.targets = targets;
  o.tolerances = tolerances;
  workflow::PipelineResult r;
  {
    py::gil_scoped_release release;
    r = workflow::run_pipeline(o, log_of(log));
  }
  py::list eyes;
  for (const workflow::PipelineEye& e : r.eyes) {
    py::dict d;
    d["side"] = e.side;
    d["calibrated"] = e.calibrated;
    d["lut"] = e.lut;
    d["median_deg"] = e.median_deg;
    d["p95_deg"] = e.p95_deg;
    d["max_deg"] = e.max_deg;
    d["nominal_median_deg"] = e.nominal_median_deg;
    d["nominal_max_deg"] = e.nominal_max_deg;
    eyes.append(d);
  }
  return eyes;
}

}  // namespace
}  // namespace hmd::python

PYBIND11_MODULE(hmdsim, m) {
  using namespace hmd::python;
  m.doc() = "hmdsim: the optics of an eye-tracking VR headset, simulated and calibrated (docs/python.md)";
  py::register_exception<hmd::InputError>(m, "InputError", PyExc_ValueError);

  py::class_<Scene>(m, "Scene", "A scene file (hmdsim.scene/1) with its --set overrides")
      .def(py::init<std::string, std::vector<std::string>>(), py::arg("file"),
           py::arg("overrides") = std::vector<std::string>{})
      .def("set", &Scene::set, py::arg("key"), py::arg("value"),
           "Override a field as `--set key=value` does (the scene format's keys, e.g. eye.yaw_deg)")
      .def_property_readonly("file", &Scene::file)
      .def_property_readonly("overrides", &Scene::overrides)
      .def_property_readonly("wavelength_nm", [](const Scene& s) { return s.scene().wavelength_nm; })
      .def_property_readonly("width", [](const Scene& s) { return s.scene().camera.intrinsics.width; })
      .def_property_readonly("height", [](const Scene& s) { return s.scene().camera.intrinsics.height; })
      .def_property_readonly("eye", [](Scene& s) { return EyeView{&s}; }, py::keep_alive<0, 1>())
      .def("render", &render, py::arg("spp") = 1, py::arg("seed") = 1, py::arg("threads") = 0,
           "Render, expose and label: {image (uint16 DN), radiance (float32), mask (uint8), bits, labels}");

  py::class_<EyeView>(m, "Eye", "The scene's eye: setting an attribute overrides its scene key")
      .def_property(
          "yaw_deg", [](const EyeView& e) { return e.scene->scene().eye.yaw * kDeg; },
          [](EyeView& e, double v) { e.scene->set_number("eye.yaw_deg", v); })
      .def_property(
          "pitch_deg", [](const EyeView& e) { return e.scene->scene().eye.pitch * kDeg; },
          [](EyeView& e, double v) { e.scene->set_number("eye.pitch_deg", v); })
      .def_property(
          "pupil_diameter_mm", [](const EyeView& e) { return 2.0 * e.scene->scene().eye.pupil_radius; },
          [](EyeView& e, double v) { e.scene->set_number("eye.pupil_diameter_mm", v); })
      .def_property(
          "eyelid_openness", [](const EyeView& e) { return e.scene->scene().eye.eyelid_openness; },
          [](EyeView& e, double v) { e.scene->set_number("eye.eyelid_openness", v); })
      .def_property_readonly("side", [](const EyeView& e) { return e.scene->scene().eye.side; })
      .def_property_readonly("center_mm", [](const EyeView& e) {
        const hmd::optics::Vec3& c = e.scene->scene().eye.center_in_hmd;
        return std::vector<double>{c.x(), c.y(), c.z()};
      });

  m.def(
      "read_image",
      [](const std::string& path) {
        const hmd::core::GreyImage g = hmd::core::read_grey_image(path, hmd::core::ColourInput::kToLuma);
        return image_array<float>(g.height, g.width, g.pixels.data());
      },
      py::arg("path"), "A grey (or colour, as its Rec. 601 luma) image file as float32 values as stored");
  m.def("track", &track, py::arg("image"), py::arg("lens_mask") = std::nullopt, py::arg("method") = "hybrid",
        py::arg("full_scale") = 0.0,
        "Track the pupil in a grey frame (float in [0, 1], or integers over full_scale, default the type's): "
        "hmdsim track's JSON line as a dict");

  py::class_<hmd::gaze_lut::GazeLutIndex>(m, "GazeLut", "A gaze LUT file (docs/lut-format.md), indexed")
      .def(py::init([](const std::string& path, const std::optional<std::string>& headset) {
             std::optional<std::uint64_t> hash;
             if (headset) hash = hmd::gaze_lut::headset_file_hash(*headset);
             return hmd::gaze_lut::GazeLutIndex(hmd::gaze_lut::read_gaze_lut(path, hash));
           }),
           py::arg("path"), py::arg("headset") = std::nullopt)
      .def(
          "query",
          [](const hmd::gaze_lut::GazeLutIndex& lut, double x, double y) {
            const hmd::gaze_lut::GazeLutIndex::Result r = lut.query(Eigen::Vector2d(x, y));
            py::dict d;
            d["screen_px"] = std::vector<double>{r.screen_px.x(), r.screen_px.y()};
            d["view"] = std::vector<double>{r.view.x(), r.view.y(), r.view.z()};
            d["inside"] = r.inside;
            return d;
          },
          py::arg("x"), py::arg("y"), "The screen point and view vector of a pupil centre (px)");

  py::class_<Dataset>(m, "Dataset", "A dataset folder (hmdsim dataset): samples as dicts of arrays and labels")
      .def(py::init<const std::string&>(), py::arg("dir"))
      .def("__len__", &Dataset::size)
      .def("__getitem__", &Dataset::at);

  m.def("calibrate_all", &calibrate_all, py::arg("captures"), py::arg("nominal"), py::arg("output"),
        py::arg("log") = std::nullopt, py::arg("glint_render_spp") = -1,
        "Every calibration step (hmdsim calibrate all); each line to log(line); the report as a dict");
  m.def("run_pipeline", &run_pipeline, py::arg("headsets"), py::arg("output"), py::arg("seed") = 1,
        py::arg("targets") = hmd::calib::GazeEvalOptions{}.targets, py::arg("tolerances") = "",
        py::arg("log") = std::nullopt, "The main job (hmdsim pipeline); each eye's result");
}
