// Python bindings of pivot::vision (no logic: argument conversion, image checks, GIL release).
// Images are numpy uint8 arrays (H, W) grey or (H, W, 3|4) RGB(A) whose pixels within a row are
// contiguous; a row stride is fine (a slice of a wider image). They are borrowed for the length of
// one call with the GIL released; VisionLoop.write_frames copies them, so the vision thread never
// holds Python memory. Quaternions are (x, y, z, w); the Python-facing helpers (layouts from
// pivotcpp.sim.FaceTag, cameras from pivotcpp.sim.Camera, the thread as a context manager) are
// in pivotcpp.vision.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <optional>
#include <string>
#include <vector>

#include "pivot/vision/box_pose.hpp"
#include "pivot/vision/tag_detector.hpp"
#include "pivot/vision/vision_loop.hpp"
#include "shape_checks.hpp"

namespace pivot::bindings {

namespace {

using vision::BoxEstimatorSettings;
using vision::BoxPoseEstimate;
using vision::BoxPoseEstimator;
using vision::BoxTag;
using vision::BoxTagLayout;
using vision::CameraIntrinsics;
using vision::CameraModel;
using vision::FusionSettings;
using vision::ImageView;
using vision::TagDetection;
using vision::TagDetector;
using vision::TagDetectorSettings;
using vision::TagObservation;
using vision::VisionLoop;
using vision::VisionLoopSettings;
using vision::VisionReading;
using vision::VisionStats;

std::string strides_string(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) {
    if (i > 0) s += ", ";
    s += std::to_string(a.strides(i));
  }
  return s + (a.ndim() == 1 ? ",)" : ")");
}

// A view over a numpy image, or TypeError / ValueError naming `name` and what is expected.
ImageView image_view(const py::handle& obj, const std::string& name) {
  if (!py::isinstance<py::array>(obj)) {
    throw py::type_error(name + ": expected a numpy uint8 array (H, W) or (H, W, 3), got " +
                         std::string(py::str(py::type::of(obj).attr("__name__"))));
  }
  const auto a = py::reinterpret_borrow<py::array>(obj);
  if (!a.dtype().is(py::dtype::of<std::uint8_t>())) {
    throw py::type_error(name + ": expected dtype uint8, got " + std::string(py::str(a.dtype())) +
                         " (convert with image.astype(np.uint8))");
  }
  const bool colour = a.ndim() == 3 && (a.shape(2) == 3 || a.shape(2) == 4);
  if (a.ndim() != 2 && !colour) {
    throw py::value_error(name + ": expected shape (H, W) grey or (H, W, 3) RGB (or (H, W, 4) "
                                 "RGBA), got " + shape_string(a));
  }
  if (a.shape(0) == 0 || a.shape(1) == 0) {
    throw py::value_error(name + ": expected a non-empty image, got shape " + shape_string(a));
  }
  const int channels = colour ? static_cast<int>(a.shape(2)) : 1;
  const bool pixels_contiguous =
      colour ? (a.strides(2) == 1 && a.strides(1) == channels) : a.strides(1) == 1;
  if (!pixels_contiguous || a.strides(0) < a.shape(1) * channels) {
    throw py::value_error(name + ": expected rows of contiguous pixels (strides (row, " +
                          std::string(colour ? std::to_string(channels) + ", 1" : "1") +
                          ") with row >= width * channels), got strides " + strides_string(a) +
                          "; pass np.ascontiguousarray(image)");
  }
  if (a.shape(0) > (1 << 20) || a.shape(1) > (1 << 20) || a.strides(0) > (1 << 30)) {
    throw py::value_error(name + ": image too large, shape " + shape_string(a));
  }
  return ImageView{static_cast<const std::uint8_t*>(a.data()), static_cast<int>(a.shape(1)),
                   static_cast<int>(a.shape(0)), channels, static_cast<int>(a.strides(0))};
}

std::vector<ImageView> image_views(const py::sequence& images) {
  if (py::isinstance<py::array>(images)) {  // one image is a sequence of rows: say so
    throw py::type_error("images: expected a list of images, one per camera, got one numpy "
                         "array; pass [image] for a single camera");
  }
  std::vector<ImageView> views;
  views.reserve(images.size());
  for (std::size_t i = 0; i < images.size(); ++i) {
    views.push_back(image_view(images[i], "images[" + std::to_string(i) + "]"));
  }
  return views;
}

// K (3, 3) or (fx, fy, cx, cy).
CameraIntrinsics intrinsics_of(const DoubleArray& a, const char* name) {
  a.require_numbers(name);
  CameraIntrinsics K;
  if (a.ndim() == 1 && a.shape(0) == 4) {
    K = {a.data()[0], a.data()[1], a.data()[2], a.data()[3]};
  } else if (a.ndim() == 2 && a.shape(0) == 3 && a.shape(1) == 3) {
    K = CameraIntrinsics::from_matrix(to_mat3(a, name));
  } else {
    throw py::value_error(std::string(name) + ": expected K (3, 3) or (fx, fy, cx, cy) (4,), got " +
                          shape_string(a));
  }
  K.validate();
  return K;
}

Eigen::Isometry3d isometry_of(const DoubleArray& a, const char* name) {
  Eigen::Isometry3d T;
  T.matrix() = to_matrix(a, name, 4, 4);
  return T;
}

// A BoxTag from a BoxTag or any object with its fields (pivotcpp.sim.FaceTag).
BoxTag box_tag_of(const py::handle& item, const std::string& name) {
  if (py::isinstance<BoxTag>(item)) return item.cast<BoxTag>();
  for (const char* field : {"tag_id", "center_body", "right_body", "up_body", "size_m"}) {
    if (!py::hasattr(item, field)) {
      throw py::type_error(name + ": expected a BoxTag or an object with tag_id, center_body, "
                                  "right_body, up_body, size_m (e.g. pivotcpp.sim.FaceTag); it has "
                                  "no '" + std::string(field) + "'");
    }
  }
  BoxTag t;
  t.tag_id = item.attr("tag_id").cast<int>();
  t.center_body = to_vec3(item.attr("center_body").cast<DoubleArray>(),
                          (name + ".center_body").c_str());
  t.right_body =
      to_vec3(item.attr("right_body").cast<DoubleArray>(), (name + ".right_body").c_str());
  t.up_body = to_vec3(item.attr("up_body").cast<DoubleArray>(), (name + ".up_body").c_str());
  t.size_m = item.attr("size_m").cast<double>();
  return t;
}

// A list of tags, or a dict whose values are tags (face_tags() returns face -> FaceTag).
BoxTagLayout layout_of(const py::object& layout) {
  if (py::isinstance<BoxTagLayout>(layout)) return layout.cast<BoxTagLayout>();
  py::object items = py::isinstance<py::dict>(layout) ? layout.attr("values")() : layout;
  if (!py::isinstance<py::iterable>(items) || py::isinstance<py::str>(items)) {
    throw py::type_error("layout: expected a list of BoxTag (or pivotcpp.sim.FaceTag), or a dict "
                         "of them");
  }
  std::vector<BoxTag> tags;
  for (const py::handle item : items) {
    tags.push_back(box_tag_of(item, "layout[" + std::to_string(tags.size()) + "]"));
  }
  return BoxTagLayout(std::move(tags));
}

std::vector<CameraModel> cameras_of(const py::sequence& cameras) {
  std::vector<CameraModel> out;
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    const py::object c = cameras[i];
    if (!py::isinstance<CameraModel>(c)) {
      throw py::type_error("cameras[" + std::to_string(i) +
                           "]: expected a vision.CameraModel (pivotcpp.vision.camera_model makes "
                           "one from a pivotcpp.sim.Camera)");
    }
    out.push_back(c.cast<CameraModel>());
  }
  return out;
}

Eigen::MatrixXd corners_array(const std::array<Eigen::Vector2d, 4>& corners) {
  Eigen::MatrixXd m(4, 2);
  for (int k = 0; k < 4; ++k) m.row(k) = corners[k].transpose();
  return m;
}

py::dict estimate_dict(const BoxPoseEstimate& e) {
  py::dict d;
  d["valid"] = e.valid;
  d["timestamp_s"] = e.timestamp_s;
  d["position"] = Eigen::Vector3d(e.position_world);
  d["quaternion"] = Eigen::Vector4d(e.quaternion_xyzw);
  d["euler"] = Eigen::Vector3d(e.euler_rpy);
  d["tags_used"] = e.tags_used;
  d["tags_rejected"] = e.tags_rejected;
  d["cameras_used"] = e.cameras_used;
  d["reprojection_rms_px"] = e.reprojection_rms_px;
  d["orientation_std_rad"] = e.orientation_std_rad;
  d["detect_time_s"] = e.detect_time_s;
  d["total_time_s"] = e.total_time_s;
  return d;
}

py::dict stats_dict(const VisionStats& s) {
  py::dict d;
  d["frames_written"] = s.frames_written;
  d["frames_processed"] = s.frames_processed;
  d["frames_dropped"] = s.frames_dropped;
  d["valid_estimates"] = s.valid_estimates;
  d["detect_p50_s"] = s.detect_p50_s;
  d["detect_p99_s"] = s.detect_p99_s;
  d["detect_max_s"] = s.detect_max_s;
  d["total_p50_s"] = s.total_p50_s;
  d["total_p99_s"] = s.total_p99_s;
  d["samples"] = s.samples;
  d["overruns"] = s.overruns;
  d["running"] = s.running;
  d["failed"] = s.failed;
  return d;
}

TagDetectorSettings detector_settings(double decimate, double sigma, bool refine_edges,
                                      int nthreads) {
  TagDetectorSettings s;
  s.decimate = decimate;
  s.sigma = sigma;
  s.refine_edges = refine_edges;
  s.nthreads = nthreads;
  s.validate();
  return s;
}

std::vector<TagDetection> detect_with(TagDetector& detector, const py::handle& image,
                                      const std::optional<DoubleArray>& intrinsics,
                                      std::optional<double> tag_size) {
  const ImageView view = image_view(image, "image");
  if (intrinsics.has_value() != tag_size.has_value()) {
    throw py::value_error("detect: the tag poses need both intrinsics and tag_size");
  }
  std::optional<CameraIntrinsics> K;
  if (intrinsics) K = intrinsics_of(*intrinsics, "intrinsics");
  if (tag_size && !(*tag_size > 0.0)) {
    throw py::value_error("tag_size: expected the black border's edge in metres (> 0), got " +
                          std::to_string(*tag_size));
  }
  std::vector<TagDetection> out;
  {
    py::gil_scoped_release release;
    detector.detect(view, out);
    if (K) {
      for (auto& d : out) vision::estimate_tag_pose(*K, *tag_size, d);
    }
  }
  return out;
}

constexpr const char* kDetectDoc =
    "Detects tag36h11 tags in a uint8 image (H, W) grey (used in place, row stride allowed) or "
    "(H, W, 3) RGB. With intrinsics (K (3, 3) or (fx, fy, cx, cy)) and tag_size (black border "
    "edge, m) each detection also has its pose in the OpenCV camera frame. Returns the detections "
    "sorted by id.";

/// TagDetectorSettings, FusionSettings, BoxEstimatorSettings.
void bind_vision_settings(py::module_& m) {
  py::class_<TagDetectorSettings>(m, "TagDetectorSettings", "apriltag detector settings")
      .def(py::init<>())
      .def_readwrite("decimate", &TagDetectorSettings::decimate,
                     "quad detection on the image decimated by this factor (>= 1)")
      .def_readwrite("sigma", &TagDetectorSettings::sigma, "Gaussian blur (px); 0 = none")
      .def_readwrite("refine_edges", &TagDetectorSettings::refine_edges)
      .def_readwrite("nthreads", &TagDetectorSettings::nthreads)
      .def_readwrite("max_hamming", &TagDetectorSettings::max_hamming)
      .def_readwrite("min_decision_margin", &TagDetectorSettings::min_decision_margin)
      .def("validate", &TagDetectorSettings::validate);

  py::class_<FusionSettings>(m, "FusionSettings", "How per-tag box poses are fused")
      .def(py::init<>())
      .def_readwrite("max_orientation_deviation_rad",
                     &FusionSettings::max_orientation_deviation_rad)
      .def_readwrite("max_position_deviation_m", &FusionSettings::max_position_deviation_m)
      .def_readwrite("min_view_cos", &FusionSettings::min_view_cos)
      .def_readwrite("refine", &FusionSettings::refine)
      .def_readwrite("refine_iterations", &FusionSettings::refine_iterations)
      .def_readwrite("refine_per_camera", &FusionSettings::refine_per_camera)
      .def_readwrite("max_reprojection_rms_px", &FusionSettings::max_reprojection_rms_px)
      .def_readwrite("corner_std_px", &FusionSettings::corner_std_px)
      .def_readwrite("max_orientation_std_rad", &FusionSettings::max_orientation_std_rad)
      .def("validate", &FusionSettings::validate);

  py::class_<BoxEstimatorSettings>(m, "BoxEstimatorSettings", "Detector and fusion settings")
      .def(py::init<>())
      .def_readwrite("detector", &BoxEstimatorSettings::detector)
      .def_readwrite("fusion", &BoxEstimatorSettings::fusion)
      .def("validate", &BoxEstimatorSettings::validate);
}

/// TagDetection, TagDetector and detect().
void bind_tag_detection(py::module_& m) {
  py::class_<TagDetection>(m, "TagDetection", "One tag in one image")
      .def_readonly("id", &TagDetection::id)
      .def_readonly("hamming", &TagDetection::hamming)
      .def_readonly("decision_margin", &TagDetection::decision_margin)
      .def_property_readonly("center",
                             [](const TagDetection& d) { return Eigen::Vector2d(d.center_px); })
      .def_property_readonly(
          "corners", [](const TagDetection& d) { return corners_array(d.corners_px); },
          "(4, 2) pixels (column, row), apriltag's order: tag points (-s, +s), (+s, +s), "
          "(+s, -s), (-s, -s) of the tag frame (x right, y down, z into the tag)")
      .def_readonly("area_px2", &TagDetection::area_px2)
      .def_readonly("has_pose", &TagDetection::has_pose)
      .def_property_readonly(
          "R_camera_tag", [](const TagDetection& d) { return Eigen::Matrix3d(d.R_camera_tag); })
      .def_property_readonly(
          "t_camera_tag", [](const TagDetection& d) { return Eigen::Vector3d(d.t_camera_tag); })
      .def_readonly("reprojection_rms_px", &TagDetection::reprojection_rms_px)
      .def("__repr__", [](const TagDetection& d) {
        return "TagDetection(id=" + std::to_string(d.id) + ", center=(" +
               std::to_string(d.center_px.x()) + ", " + std::to_string(d.center_px.y()) + "))";
      });

  py::class_<TagDetector>(m, "TagDetector", "A reusable tag36h11 detector (one per thread)")
      .def(py::init(
               [](std::optional<TagDetectorSettings> settings) {
                 return std::make_unique<TagDetector>(settings.value_or(TagDetectorSettings{}));
               }),
           py::arg("settings") = py::none())
      .def_property_readonly("settings", &TagDetector::settings, py::return_value_policy::copy)
      .def("detect", &detect_with, py::arg("image"), py::arg("intrinsics") = py::none(),
           py::arg("tag_size") = py::none(), kDetectDoc);

  m.def(
      "detect",
      [](const py::handle& image, double decimate, double sigma, bool refine_edges, int nthreads,
         const std::optional<DoubleArray>& intrinsics, std::optional<double> tag_size) {
        image_view(image, "image");  // argument errors before the detector is built
        TagDetector detector(detector_settings(decimate, sigma, refine_edges, nthreads));
        return detect_with(detector, image, intrinsics, tag_size);
      },
      py::arg("image"), py::kw_only(), py::arg("decimate") = TagDetectorSettings{}.decimate,
      py::arg("sigma") = 0.0, py::arg("refine_edges") = true, py::arg("nthreads") = 1,
      py::arg("intrinsics") = py::none(), py::arg("tag_size") = py::none(), kDetectDoc);
}

/// The box's tags and the cameras: BoxTag, BoxTagLayout, CameraModel.
void bind_box_model(py::module_& m) {
  py::class_<BoxTag>(m, "BoxTag", "One tag on the box (body frame, metres)")
      .def(py::init([](int tag_id, const DoubleArray& c, const DoubleArray& r,
                       const DoubleArray& u, double size_m) {
             return BoxTag{tag_id, to_vec3(c, "center_body"), to_vec3(r, "right_body"),
                           to_vec3(u, "up_body"), size_m};
           }),
           py::arg("tag_id"), py::arg("center_body"), py::arg("right_body"), py::arg("up_body"),
           py::arg("size_m"))
      .def_readonly("tag_id", &BoxTag::tag_id)
      .def_property_readonly("center_body",
                             [](const BoxTag& t) { return Eigen::Vector3d(t.center_body); })
      .def_property_readonly("right_body",
                             [](const BoxTag& t) { return Eigen::Vector3d(t.right_body); })
      .def_property_readonly("up_body", [](const BoxTag& t) { return Eigen::Vector3d(t.up_body); })
      .def_property_readonly("normal_body", &BoxTag::normal_body)
      .def_readonly("size_m", &BoxTag::size_m)
      .def(
          "corners_body",
          [](const BoxTag& t) {
            Eigen::MatrixXd m4(4, 3);
            const auto c = t.corners_body();
            for (int k = 0; k < 4; ++k) m4.row(k) = c[k].transpose();
            return m4;
          },
          "(4, 3) corners in detection order");

  py::class_<BoxTagLayout>(m, "BoxTagLayout", "The box's tags, validated once")
      .def(py::init([](const py::object& tags) { return layout_of(tags); }), py::arg("tags"),
           "From a list of BoxTag / pivotcpp.sim.FaceTag, or a dict of them (face_tags())")
      .def_property_readonly("tags", &BoxTagLayout::tags);

  py::class_<CameraModel>(m, "CameraModel",
                          "Intrinsics and the world -> OpenCV camera transform (4, 4)")
      .def(py::init([](const DoubleArray& K, const DoubleArray& T, int width, int height) {
             CameraModel c;
             c.intrinsics = intrinsics_of(K, "K");
             c.T_camera_world = isometry_of(T, "T_camera_world");
             c.width = width;
             c.height = height;
             c.validate();
             return c;
           }),
           py::arg("K"), py::arg("T_camera_world"), py::kw_only(), py::arg("width") = 0,
           py::arg("height") = 0,
           "width, height: the image size K is for (images of another size are refused); "
           "0, 0: not checked")
      .def_property_readonly("K", [](const CameraModel& c) { return c.intrinsics.matrix(); })
      .def_readonly("width", &CameraModel::width)
      .def_readonly("height", &CameraModel::height)
      .def_property_readonly(
          "T_camera_world",
          [](const CameraModel& c) { return Eigen::Matrix4d(c.T_camera_world.matrix()); });
}

/// BoxPoseEstimate, BoxPoseEstimator and estimate_box().
void bind_box_estimator(py::module_& m) {
  py::class_<BoxPoseEstimate>(m, "BoxPoseEstimate", "The box's pose from one frame set")
      .def_readonly("valid", &BoxPoseEstimate::valid)
      .def_readonly("timestamp_s", &BoxPoseEstimate::timestamp_s)
      .def_property_readonly(
          "position", [](const BoxPoseEstimate& e) { return Eigen::Vector3d(e.position_world); })
      .def_property_readonly(
          "quaternion", [](const BoxPoseEstimate& e) { return Eigen::Vector4d(e.quaternion_xyzw); },
          "(x, y, z, w)")
      .def_property_readonly(
          "euler", [](const BoxPoseEstimate& e) { return Eigen::Vector3d(e.euler_rpy); },
          "[roll, pitch, yaw], R = Rz(yaw) Ry(pitch) Rx(roll)")
      .def_readonly("tags_used", &BoxPoseEstimate::tags_used)
      .def_readonly("tags_rejected", &BoxPoseEstimate::tags_rejected)
      .def_readonly("cameras_used", &BoxPoseEstimate::cameras_used)
      .def_readonly("reprojection_rms_px", &BoxPoseEstimate::reprojection_rms_px)
      .def_readonly("orientation_std_rad", &BoxPoseEstimate::orientation_std_rad)
      .def_readonly("detect_time_s", &BoxPoseEstimate::detect_time_s)
      .def_readonly("total_time_s", &BoxPoseEstimate::total_time_s)
      .def("as_dict", &estimate_dict)
      .def("__repr__", [](const BoxPoseEstimate& e) {
        return "BoxPoseEstimate(valid=" + std::string(e.valid ? "True" : "False") +
               ", tags_used=" + std::to_string(e.tags_used) +
               ", cameras_used=" + std::to_string(e.cameras_used) + ")";
      });

  py::class_<BoxPoseEstimator>(m, "BoxPoseEstimator",
                               "Detection + fusion + refinement for fixed cameras and a layout")
      .def(py::init([](const py::object& layout, const py::sequence& cameras,
                       std::optional<BoxEstimatorSettings> settings) {
             return std::make_unique<BoxPoseEstimator>(layout_of(layout), cameras_of(cameras),
                                                       settings.value_or(BoxEstimatorSettings{}));
           }),
           py::arg("layout"), py::arg("cameras"), py::arg("settings") = py::none())
      .def(
          "estimate",
          [](BoxPoseEstimator& self, const py::sequence& images, double timestamp_s) {
            const std::vector<ImageView> views = image_views(images);
            if (views.size() != self.cameras().size()) {
              throw py::value_error("images: expected one image per camera (" +
                                    std::to_string(self.cameras().size()) + "), got " +
                                    std::to_string(views.size()));
            }
            BoxPoseEstimate e;
            py::gil_scoped_release release;
            self.estimate(views.data(), views.size(), timestamp_s, e);
            return e;
          },
          py::arg("images"), py::arg("timestamp_s") = 0.0,
          "One image per camera (in the cameras' order) -> BoxPoseEstimate")
      .def(
          "observations",
          [](const BoxPoseEstimator& self) {
            py::list out;
            for (const TagObservation& o : self.observations()) {
              py::dict d;
              d["camera"] = o.camera;
              d["tag_id"] = o.tag_id;
              d["corners"] = corners_array(o.corners_px);
              d["area_px2"] = o.area_px2;
              d["view_cos"] = o.view_cos;
              d["weight"] = o.weight;
              d["R_world_box"] = Eigen::Matrix3d(o.R_world_box);
              d["t_world_box"] = Eigen::Vector3d(o.t_world_box);
              d["inlier"] = o.inlier;
              d["used_alternative"] = o.used_alternative;
              out.append(d);
            }
            return out;
          },
          "The per-tag observations behind the last estimate (dicts)")
      .def_property_readonly("num_cameras",
                             [](const BoxPoseEstimator& self) { return self.cameras().size(); });

  m.def(
      "estimate_box",
      [](const py::sequence& images, const py::sequence& cameras, const py::object& layout,
         double timestamp_s, std::optional<BoxEstimatorSettings> settings) {
        const std::vector<ImageView> views = image_views(images);
        BoxPoseEstimator estimator(layout_of(layout), cameras_of(cameras),
                                   settings.value_or(BoxEstimatorSettings{}));
        if (views.size() != estimator.cameras().size()) {
          throw py::value_error("images: expected one image per camera (" +
                                std::to_string(estimator.cameras().size()) + "), got " +
                                std::to_string(views.size()));
        }
        BoxPoseEstimate e;
        py::gil_scoped_release release;
        estimator.estimate(views.data(), views.size(), timestamp_s, e);
        return e;
      },
      py::arg("images"), py::arg("cameras"), py::arg("layout"), py::arg("timestamp_s") = 0.0,
      py::arg("settings") = py::none(),
      "The box's pose from one image per camera (BoxPoseEstimator built for this one call)");
}

/// The estimator's thread: VisionLoopSettings, VisionReading, VisionLoop.
void bind_vision_loop(py::module_& m) {
  py::class_<VisionLoopSettings>(m, "VisionLoopSettings", "How the vision thread runs")
      .def(py::init<>())
      .def_readwrite("period_s", &VisionLoopSettings::period_s, "the camera rate's period")
      .def_readwrite("max_age_s", &VisionLoopSettings::max_age_s,
                     "an estimate older than this at read time is stale")
      .def_readwrite("width", &VisionLoopSettings::width)
      .def_readwrite("height", &VisionLoopSettings::height)
      .def_readwrite("max_channels", &VisionLoopSettings::max_channels)
      .def_readwrite("stats_window", &VisionLoopSettings::stats_window)
      .def_readwrite("realtime_priority", &VisionLoopSettings::realtime_priority)
      .def_readwrite("max_consecutive_overruns", &VisionLoopSettings::max_consecutive_overruns)
      .def("validate", &VisionLoopSettings::validate);

  py::class_<VisionReading>(m, "VisionReading", "The newest estimate as the reader sees it")
      .def_readonly("estimate", &VisionReading::estimate)
      .def_readonly("fresh", &VisionReading::fresh)
      .def_readonly("stale", &VisionReading::stale)
      .def_readonly("age_s", &VisionReading::age_s);

  py::class_<VisionLoop>(m, "VisionLoop",
                         "The box pose estimator in its own C++ thread "
                         "(pivotcpp.vision.VisionThread wraps it as a context manager)")
      .def(py::init([](const py::object& layout, const py::sequence& cameras,
                       std::optional<BoxEstimatorSettings> settings,
                       std::optional<VisionLoopSettings> loop) {
             return std::make_unique<VisionLoop>(layout_of(layout), cameras_of(cameras),
                                                 settings.value_or(BoxEstimatorSettings{}),
                                                 loop.value_or(VisionLoopSettings{}));
           }),
           py::arg("layout"), py::arg("cameras"), py::arg("settings") = py::none(),
           py::arg("loop") = py::none())
      .def("start", &VisionLoop::start)
      .def(
          "stop",
          [](VisionLoop& self) {
            py::gil_scoped_release release;
            self.stop();
          },
          "Stops and joins the thread; re-raises an error it parked")
      .def(
          "write_frames",
          [](VisionLoop& self, const py::sequence& images, double timestamp_s) {
            const std::vector<ImageView> views = image_views(images);
            py::gil_scoped_release release;
            self.write_frames(views, timestamp_s);
          },
          py::arg("images"), py::arg("timestamp_s"),
          "Copies one image per camera into the newest frame set (the thread keeps no reference)")
      .def(
          "read", [](VisionLoop& self, double now_s) { return self.read(now_s); },
          py::arg("now_s"),
          "The newest estimate; fresh: new since the last read; stale: none yet or older than "
          "max_age_s at now_s")
      .def("stats", [](const VisionLoop& self) { return stats_dict(self.stats()); })
      .def_property_readonly("running", &VisionLoop::running)
      .def_property_readonly("failed", &VisionLoop::failed)
      .def_property_readonly("num_cameras", &VisionLoop::num_cameras)
      .def_property_readonly("settings", &VisionLoop::settings, py::return_value_policy::copy);
}

}  // namespace

void bind_vision(py::module_& m) {
  bind_vision_settings(m);
  bind_tag_detection(m);
  bind_box_model(m);
  bind_box_estimator(m);
  bind_vision_loop(m);
}

}  // namespace pivot::bindings
