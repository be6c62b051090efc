// The Python module `flexvo` (pybind11): rig calibrations, the odometry with a keyframe
// callback, the dataset readers and trajectory evaluation, with poses and images as numpy arrays.
//
// Threading: track() releases the GIL while the odometry works and takes it back for the
// keyframe callback. Every Odometry of the process shares one Vulkan context, whose queue one
// thread at a time may use (vo/odometry.h), so track() calls of several Python threads run one
// after the other; a track() from inside a keyframe callback would wait for itself and raises.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cmath>
#include <exception>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "rigs/rig.h"
#include "runtime/context.h"
#include "runtime/error.h"
#include "vo/device_limits.h"
#include "vo/eval/eval.h"
#include "vo/io/dataset.h"
#include "vo/odometry.h"
#include "vo/version.h"

namespace py = pybind11;
namespace fs = std::filesystem;

namespace flexvo::python {
namespace {

// The process's one Vulkan context, made by the first Odometry (device start-up takes a while
// and a device is not worth opening twice) and never destroyed: Python may free Odometry
// objects after static destructors have run, and they must not outlive their context. This is
// the one exception to "no singletons": a Python process has no owner to pass a context in.
struct SharedContext {
  std::mutex queue;  // held by the thread whose Odometry uses the context
  std::unique_ptr<vk::Context> ctx;
};

SharedContext& shared() {
  static auto* s = new SharedContext;
  return *s;
}

vk::Context& context() {
  auto& s = shared();
  if (!s.ctx) s.ctx = std::make_unique<vk::Context>(vk::ContextOptions::from_env());
  return *s.ctx;
}

// Set while this thread is inside an Odometry call that holds the context.
thread_local bool t_in_odometry = false;

double seconds(int64_t ns) { return static_cast<double>(ns) * 1e-9; }

py::array_t<double> pose_array(const Eigen::Isometry3d& T) {
  py::array_t<double> a({4, 4});
  auto m = a.mutable_unchecked<2>();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = T.matrix()(r, c);
  return a;
}

py::array_t<double> vector_array(const Eigen::VectorXd& v) {
  py::array_t<double> a(static_cast<py::ssize_t>(v.size()));
  auto m = a.mutable_unchecked<1>();
  for (Eigen::Index i = 0; i < v.size(); ++i) m(i) = v[i];
  return a;
}

// A 4x4 world_from_body; `what` names the argument in the error.
Eigen::Isometry3d pose_from(const py::handle& h, const std::string& what) {
  const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(h);
  if (!a || a.ndim() != 2 || a.shape(0) != 4 || a.shape(1) != 4)
    throw py::value_error(what + ": expected a 4x4 pose matrix");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  auto m = a.unchecked<2>();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) T.matrix()(r, c) = m(r, c);
  return T;
}

// An image or map as a numpy array sharing the Mat's pixels (the capsule keeps them alive).
py::array mat_array(const cv::Mat& mat) {
  if (mat.empty()) return py::array_t<float>(std::vector<py::ssize_t>{0, 0});
  auto* owned = new cv::Mat(mat.isContinuous() ? mat : mat.clone());
  py::capsule keep(owned, [](void* p) { delete static_cast<cv::Mat*>(p); });
  const std::vector<py::ssize_t> shape{owned->rows, owned->cols};
  switch (owned->type()) {
    case CV_8UC1: return py::array_t<uint8_t>(shape, owned->ptr<uint8_t>(), keep);
    case CV_32FC1: return py::array_t<float>(shape, owned->ptr<float>(), keep);
    default:
      throw Error("internal: image type " + std::to_string(owned->type()) + " has no numpy form");
  }
}

py::list mat_list(const std::vector<cv::Mat>& mats) {
  py::list out;
  for (const auto& m : mats) out.append(mat_array(m));
  return out;
}

// An option value as `--set key=value` would give it: booleans as true/false, floats with
// every digit (repr), strings as they are.
std::string option_text(const py::handle& v) {
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::str>(v)) return v.cast<std::string>();
  if (py::isinstance<py::float_>(v)) return py::repr(v).cast<std::string>();
  return py::str(v).cast<std::string>();
}

// Calls the Python keyframe callback with the GIL taken back. An exception it raises cannot
// travel through the odometry's C++ frames safely, so it is kept and raised by track() or
// finish() once the odometry has returned; later keyframes of that call are not delivered.
class CallbackObserver : public OdometryObserver {
 public:
  explicit CallbackObserver(py::object on_keyframe) : on_keyframe_(std::move(on_keyframe)) {}

  void on_keyframe(const KeyframeEvent& e) override {
    if (on_keyframe_.is_none()) return;
    py::gil_scoped_acquire gil;
    if (pending_) return;
    try {
      // A copy: the callback may keep it after the odometry has moved on.
      on_keyframe_(py::cast(e, py::return_value_policy::copy));
    } catch (...) {
      pending_ = std::current_exception();
    }
  }

  // With the GIL held.
  void rethrow_pending() {
    if (!pending_) return;
    std::exception_ptr e = pending_;
    pending_ = nullptr;
    std::rethrow_exception(e);
  }

 private:
  py::object on_keyframe_;
  std::exception_ptr pending_;
};

class PyOdometry {
 public:
  PyOdometry(const Rig& rig, const py::dict& options, py::object on_keyframe,
             const std::optional<fs::path>& config)
      : rig_(rig), observer_(std::move(on_keyframe)) {
    OdometryOptions o = config ? OdometryOptions::from_yaml(*config) : OdometryOptions{};
    for (const auto& [key, value] : options) {
      if (!py::isinstance<py::str>(key))
        throw py::value_error("options: expected option names (strings) as keys, found " +
                              py::repr(key).cast<std::string>());
      o.set(key.cast<std::string>(), option_text(value), "options");
    }
    o.validate(config ? config->string() : "options");
    rig_.validate("rig");
    vk::Context& ctx = context();
    check_rig_fits_device(ctx, rig_, o.tracker, odometry_mapping_pairs(o, rig_.num_cameras()), "rig");
    odometry_ = std::make_unique<Odometry>(ctx, rig_, o, &observer_);
  }

  ~PyOdometry() {
    // The Odometry frees device memory: not while another thread's track() uses the context.
    py::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(shared().queue);
    odometry_.reset();
  }

  PyOdometry(const PyOdometry&) = delete;
  PyOdometry& operator=(const PyOdometry&) = delete;

  OdometryResult track(double timestamp_s, const py::sequence& images) {
    if (!std::isfinite(timestamp_s))
      throw py::value_error("frame " + std::to_string(frames_) +
                            ": timestamp must be a finite number of seconds");
    FrameBundle bundle;
    bundle.index = frames_;
    bundle.timestamp_ns = std::llround(timestamp_s * 1e9);
    const int n = static_cast<int>(py::len(images));
    if (n != rig_.num_cameras())
      throw py::value_error("frame " + std::to_string(frames_) + ": " + std::to_string(n) +
                            " image(s) for a rig of " + std::to_string(rig_.num_cameras()) +
                            " camera(s)");
    std::vector<py::array> keep;  // the arrays whose pixels the Mats below point at
    for (int c = 0; c < n; ++c) {
      const py::object item = images[c];
      const std::string where = "camera " + std::to_string(c) + ": ";
      if (!py::isinstance<py::array>(item))
        throw py::value_error(where + "expected a numpy array, found " +
                              py::str(py::type::of(item).attr("__name__")).cast<std::string>());
      auto a = item.cast<py::array>();
      if (a.dtype().kind() != 'u' || a.itemsize() != 1)
        throw py::value_error(where + "expected an 8-bit grey image (numpy uint8), found dtype " +
                              py::str(a.dtype()).cast<std::string>());
      if (a.ndim() != 2)
        throw py::value_error(where + "expected a 2-D array (height x width), found " +
                              std::to_string(a.ndim()) + " dimension(s)");
      const auto& cam = rig_.cameras[c];
      if (a.shape(0) != cam.height || a.shape(1) != cam.width)
        throw py::value_error(where + "image is " + std::to_string(a.shape(1)) + "x" +
                              std::to_string(a.shape(0)) + ", expected " +
                              std::to_string(cam.width) + "x" + std::to_string(cam.height) +
                              " as in the calibration");
      if (!(a.flags() & py::array::c_style))
        throw py::value_error(where +
                              "expected a C-contiguous array (numpy.ascontiguousarray(image))");
      bundle.images.emplace_back(cam.height, cam.width, CV_8UC1, const_cast<void*>(a.data()));
      keep.push_back(std::move(a));
    }
    OdometryResult r = call([&] { return odometry_->track(bundle); });
    ++frames_;
    return r;
  }

  void finish() {
    call([&] {
      odometry_->finish();
      return 0;
    });
  }

  const Rig& pinhole_rig() const { return odometry_->pinhole_rig(); }
  std::string rig_model() const { return odometry_->rig_model().name(); }
  std::vector<std::string> param_names() const { return odometry_->rig_model().param_names(); }
  int keyframe_count() const { return odometry_->keyframe_count(); }
  std::string options_text() const {
    std::ostringstream ss;
    odometry_->options().print(ss);
    return ss.str();
  }

 private:
  // Runs `f` on the odometry without the GIL, holding the context.
  template <typename F>
  std::invoke_result_t<F&> call(F&& f) {
    if (t_in_odometry)
      throw Error(
          "Odometry: called from inside a keyframe callback (the callback runs inside "
          "track() or finish(); keep what it receives and act on it afterwards)");
    if (busy_) throw Error("Odometry: already in use by another thread");
    busy_ = true;
    struct Busy {
      bool& flag;
      ~Busy() { flag = false; }
    } busy{busy_};
    auto result = [&] {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(shared().queue);
      t_in_odometry = true;
      struct Leave {
        ~Leave() { t_in_odometry = false; }
      } leave;
      return f();
    }();
    observer_.rethrow_pending();
    return result;
  }

  Rig rig_;
  CallbackObserver observer_;
  std::unique_ptr<Odometry> odometry_;
  int frames_ = 0;
  bool busy_ = false;  // read and written with the GIL held
};

// One pose list argument of evaluate(): a sequence of 4x4 matrices or an Nx4x4 array.
std::vector<Eigen::Isometry3d> poses_from(const py::handle& h, const std::string& what) {
  std::vector<Eigen::Isometry3d> out;
  size_t i = 0;
  for (const auto& item : py::iter(h)) {
    out.push_back(pose_from(item, what + "[" + std::to_string(i) + "]"));
    ++i;
  }
  return out;
}

py::dict evaluate(const py::object& gt_poses, const py::object& est_poses,
                  const py::object& timestamps, const std::string& alignment) {
  const auto gt = poses_from(gt_poses, "gt_poses");
  const auto est = poses_from(est_poses, "est_poses");
  std::vector<double> stamps;
  if (!timestamps.is_none()) stamps = timestamps.cast<std::vector<double>>();
  if (!stamps.empty() && stamps.size() != gt.size())
    throw py::value_error("timestamps: " + std::to_string(stamps.size()) + " for " +
                          std::to_string(gt.size()) + " ground-truth pose(s)");
  std::vector<StampedPose> g, e;
  for (size_t i = 0; i < gt.size(); ++i)
    g.push_back({stamps.empty() ? int64_t(i) : std::llround(stamps[i] * 1e9), gt[i]});
  for (size_t i = 0; i < est.size(); ++i)
    e.push_back({i < g.size() ? g[i].timestamp_ns : int64_t(i), est[i]});
  EvalOptions options;
  options.alignment = parse_alignment(alignment, "alignment");
  const TrajectoryEval ev =
      evaluate_trajectory(associate_by_index(g, e, "gt_poses", "est_poses"), options);
  py::dict d;
  d["frames"] = ev.frames;
  d["alignment"] = alignment_name(ev.alignment);
  d["scale"] = ev.gt_from_est.scale;
  d["path_length_m"] = ev.path_length_m;
  d["ate_rmse_m"] = ev.ate_m.rmse;
  d["ate_mean_m"] = ev.ate_m.mean;
  d["ate_median_m"] = ev.ate_m.median;
  d["ate_max_m"] = ev.ate_m.max;
  d["drift_percent"] = ev.drift_percent;
  d["rpe_frame_translation_rmse_m"] = ev.rpe_frame.translation_m.rmse;
  d["rpe_frame_rotation_rmse_deg"] = ev.rpe_frame.rotation_deg.rmse;
  d["kitti_t_err_percent"] = ev.kitti.t_err_percent;
  d["kitti_r_err_deg_per_m"] = ev.kitti.r_err_deg_per_m;
  d["is_loop"] = ev.is_loop;
  d["loop_gap_percent"] = ev.loop_gap_percent ? py::cast(*ev.loop_gap_percent) : py::none();
  return d;
}

size_t frame_index(const Dataset& d, py::ssize_t i) {
  if (i < 0 || static_cast<size_t>(i) >= d.size())
    throw py::index_error("frame " + std::to_string(i) + ": out of range (the dataset has " +
                          std::to_string(d.size()) + " frames)");
  return static_cast<size_t>(i);
}

}  // namespace
}  // namespace flexvo::python

PYBIND11_MODULE(flexvo, m) {
  using namespace flexvo;
  using namespace flexvo::python;
  m.doc() = "flexvo: direct visual odometry for flexible multi-camera rigs (Vulkan compute)";
  m.attr("__version__") = kVersion;
  // A user-caused problem (a missing file, a bad option, an unusable device): a RuntimeError.
  py::register_exception<Error>(m, "Error", PyExc_RuntimeError);

  py::class_<CameraCalibration>(m, "Camera")
      .def_readonly("name", &CameraCalibration::name)
      .def_property_readonly("model",
                             [](const CameraCalibration& c) { return camera_model_name(c.model); })
      .def_readonly("width", &CameraCalibration::width)
      .def_readonly("height", &CameraCalibration::height)
      .def_readonly("fx", &CameraCalibration::fx)
      .def_readonly("fy", &CameraCalibration::fy)
      .def_readonly("cx", &CameraCalibration::cx)
      .def_readonly("cy", &CameraCalibration::cy)
      .def_readonly("distortion", &CameraCalibration::distortion)
      .def_property_readonly("rig_from_cam",
                             [](const CameraCalibration& c) { return pose_array(c.rig_from_cam); })
      .def("__repr__", [](const CameraCalibration& c) {
        return "<flexvo.Camera " + c.name + " " + camera_model_name(c.model) + " " +
               std::to_string(c.width) + "x" + std::to_string(c.height) + ">";
      });

  py::class_<Rig>(m, "Rig")
      .def_property_readonly("num_cameras", &Rig::num_cameras)
      .def_readonly("rig_frame", &Rig::rig_frame)
      .def_readonly("cameras", &Rig::cameras)
      .def("cam_from_rig", [](const Rig& r, int cam) {
        if (cam < 0 || cam >= r.num_cameras())
          throw py::index_error("camera " + std::to_string(cam) + ": out of range (the rig has " +
                                std::to_string(r.num_cameras()) + " camera(s))");
        return pose_array(r.cam_from_rig(cam));
      })
      .def("save", [](const Rig& r, const fs::path& path) { save_rig(r, path); },
           py::arg("path"), "Writes the project's own YAML rig format.")
      .def("__repr__", [](const Rig& r) {
        return "<flexvo.Rig " + std::to_string(r.num_cameras()) + " camera(s), rig frame " +
               r.rig_frame + ">";
      });

  m.def("load_rig",
        [](const fs::path& path, const std::string& format) {
          return load_rig(path, parse_rig_format(format));
        },
        py::arg("path"), py::arg("format") = "auto",
        "Loads a calibration file (any format `flexvo rig show` reads).");
  m.def("load_rig",
        [](const std::vector<fs::path>& paths, const std::string& format) {
          return load_rig(paths, parse_rig_format(format));
        },
        py::arg("paths"), py::arg("format") = "auto",
        "Loads a calibration given as several files (EuRoC: one sensor.yaml per camera).");

  py::class_<RevisedEstimate>(m, "Revised")
      .def_readonly("timestamp_ns", &RevisedEstimate::timestamp_ns)
      .def_property_readonly("timestamp",
                             [](const RevisedEstimate& e) { return seconds(e.timestamp_ns); })
      .def_property_readonly("pose",
                             [](const RevisedEstimate& e) { return pose_array(e.world_from_rig); })
      .def_property_readonly("rig_params",
                             [](const RevisedEstimate& e) { return vector_array(e.rig_params); })
      .def_readonly("changed", &RevisedEstimate::changed)
      .def("__repr__", [](const RevisedEstimate& e) {
        return std::string("<flexvo.Revised ") + (e.changed ? "changed" : "confirmed") + ">";
      });

  py::class_<OdometryResult>(m, "Result")
      .def_property_readonly("status",
                             [](const OdometryResult& r) { return odometry_status_name(r.status); })
      .def_property_readonly("timestamp",
                             [](const OdometryResult& r) { return seconds(r.timestamp_ns); })
      .def_readonly("timestamp_ns", &OdometryResult::timestamp_ns)
      .def_property_readonly("pose",
                             [](const OdometryResult& r) { return pose_array(r.world_from_rig); })
      .def_property_readonly("rig_params",
                             [](const OdometryResult& r) { return vector_array(r.rig_params); })
      .def_property_readonly(
          "rig_params_sigma",
          [](const OdometryResult& r) { return vector_array(r.rig_params_sigma); })
      .def_property_readonly("brightness",
                             [](const OdometryResult& r) {
                               std::vector<std::pair<double, double>> ab;
                               for (const auto& v : r.brightness) ab.emplace_back(v[0], v[1]);
                               return ab;
                             })
      .def_readonly("is_keyframe", &OdometryResult::is_keyframe)
      .def_readonly("keyframe_id", &OdometryResult::keyframe_id)
      .def_readonly("iterations", &OdometryResult::iterations)
      .def_readonly("residual_rms", &OdometryResult::residual_rms)
      .def_readonly("valid_share", &OdometryResult::valid_share)
      .def_readonly("total_ms", &OdometryResult::total_ms)
      .def_property_readonly("times_ms", [](const OdometryResult& r) { return r.times.ms; })
      .def_readonly("counters", &OdometryResult::counters)
      .def_readonly("provisional", &OdometryResult::provisional)
      .def_readonly("revised", &OdometryResult::revised)
      .def("__repr__", [](const OdometryResult& r) {
        return std::string("<flexvo.Result ") + odometry_status_name(r.status) +
               (r.is_keyframe ? " keyframe" : "") + ">";
      });

  py::class_<KeyframeEvent>(m, "Keyframe")
      .def_readonly("id", &KeyframeEvent::id)
      .def_readonly("frame_index", &KeyframeEvent::frame_index)
      .def_property_readonly("timestamp",
                             [](const KeyframeEvent& e) { return seconds(e.timestamp_ns); })
      .def_readonly("timestamp_ns", &KeyframeEvent::timestamp_ns)
      .def_property_readonly("pose",
                             [](const KeyframeEvent& e) { return pose_array(e.world_from_rig); })
      .def_property_readonly("rig_params",
                             [](const KeyframeEvent& e) { return vector_array(e.rig_params); })
      .def_property_readonly("cam_from_rig",
                             [](const KeyframeEvent& e) {
                               py::list out;
                               for (const auto& T : e.cam_from_rig) out.append(pose_array(T));
                               return out;
                             })
      .def_property_readonly("images", [](const KeyframeEvent& e) { return mat_list(e.images); })
      .def_property_readonly("inverse_depth",
                             [](const KeyframeEvent& e) { return mat_list(e.inverse_depth); })
      .def_property_readonly("variance",
                             [](const KeyframeEvent& e) { return mat_list(e.variance); });

  py::class_<PyOdometry>(m, "Odometry")
      .def(py::init<const Rig&, const py::dict&, py::object, const std::optional<fs::path>&>(),
           py::arg("rig"), py::arg("options") = py::dict(), py::arg("on_keyframe") = py::none(),
           py::arg("config") = py::none(),
           "options: the --set keys (values converted to text); config: an options YAML applied "
           "first; on_keyframe(keyframe): called with each finished keyframe.")
      .def("track", &PyOdometry::track, py::arg("timestamp"), py::arg("images"),
           "Tracks one bundle: timestamp in seconds, one 2-D uint8 array per camera.")
      .def("finish", &PyOdometry::finish, "Hands the current keyframe to on_keyframe.")
      .def_property_readonly("rig", &PyOdometry::pinhole_rig, py::return_value_policy::copy)
      .def_property_readonly("rig_model", &PyOdometry::rig_model)
      .def_property_readonly("param_names", &PyOdometry::param_names)
      .def_property_readonly("keyframe_count", &PyOdometry::keyframe_count)
      .def_property_readonly("options", &PyOdometry::options_text);

  py::class_<Dataset, std::unique_ptr<Dataset>>(m, "Dataset")
      .def("__len__", &Dataset::size)
      .def_property_readonly("format",
                             [](const Dataset& d) { return dataset_format_name(d.format()); })
      .def_property_readonly("root", &Dataset::root)
      .def_property_readonly("rig", &Dataset::rig, py::return_value_policy::copy)
      .def("timestamp",
           [](const Dataset& d, py::ssize_t i) { return seconds(d.timestamp_ns(frame_index(d, i))); })
      .def("timestamp_ns",
           [](const Dataset& d, py::ssize_t i) { return d.timestamp_ns(frame_index(d, i)); })
      .def("frame",
           [](const Dataset& d, py::ssize_t i) { return mat_list(d.frame(frame_index(d, i)).images); })
      .def_property_readonly("has_gt_poses", &Dataset::has_gt_poses)
      .def("gt_pose",
           [](const Dataset& d, py::ssize_t i) {
             return pose_array(d.gt_world_from_rig(frame_index(d, i)));
           })
      .def_property_readonly("has_gt_rig_params", &Dataset::has_gt_rig_params)
      .def_property_readonly("gt_rig_model", &Dataset::gt_rig_model)
      .def("gt_rig_params",
           [](const Dataset& d, py::ssize_t i) {
             return vector_array(d.gt_rig_params(frame_index(d, i)));
           })
      .def_property_readonly("has_gt_depth", &Dataset::has_gt_depth)
      .def("gt_inverse_depth", [](const Dataset& d, py::ssize_t i, int cam) {
        return mat_array(d.gt_inverse_depth(frame_index(d, i), cam));
      });

  m.def("open_dataset",
        [](const fs::path& root, const std::string& format) {
          return open_dataset(root, parse_dataset_format(format));
        },
        py::arg("path"), py::arg("format") = "auto",
        "Opens a KITTI, EuRoC, synthetic or Middlebury folder.");

  const char* evaluate_doc =
      "ATE (after alignment), path length, end-point drift and more of two pose lists "
      "(world_from_body 4x4), associated by index; timestamps in seconds (optional).";
  m.def("evaluate", &evaluate, py::arg("gt_poses"), py::arg("est_poses"),
        py::arg("timestamps") = py::none(), py::arg("alignment") = "se3", evaluate_doc);
  auto eval = m.def_submodule("eval", "Trajectory evaluation (vo/eval/eval.h)");
  eval.def("evaluate", &evaluate, py::arg("gt_poses"), py::arg("est_poses"),
           py::arg("timestamps") = py::none(), py::arg("alignment") = "se3", evaluate_doc);

  m.def("context_info",
        [] {
          const vk::Context& ctx = context();
          py::dict d;
          d["device"] = ctx.info().name;
          d["validation"] = ctx.validation_enabled();
          d["validation_messages"] = ctx.validation_messages();
          d["validation_message_count"] = ctx.validation_message_count();
          return d;
        },
        "The process's Vulkan context (made on first use): device name and validation messages.");
}
