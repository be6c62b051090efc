// Presets of `flexvo synth` and the sequence writer (render, photometric effects, files).
#include "vo/synth/synth.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <future>
#include <random>
#include <sstream>

#include "rigs/rig_model.h"
#include "runtime/error.h"
#include "vo/io/image_file.h"
#include "vo/io/pfm.h"
#include "vo/io/trajectory_io.h"
#include "vo/synth/synth_motion.h"
#include "vo/synth/synth_render.h"
#include "vo/synth/synth_scene.h"
#include "vo/version.h"

namespace flexvo::synth {
namespace {

constexpr double kPi = 3.141592653589793;
constexpr double kDeg = kPi / 180;

enum class SceneKind { kStreet, kRoom };

struct Preset {
  const char* name;
  const char* description;
  int width, height;
  double hfov_deg;
  int frames;
  double fps;
  SceneKind scene;
  PathSpec path;
  const char* model;
  double flex_deg, deg_per_g;
  int cameras;        // 1, 2 (stereo along x) or 6 (ladybug)
  double baseline_m;  // stereo; ladybug: radius of the camera centres
  bool kitti_calib;
};

const std::vector<Preset>& presets() {
  // paper-720p, kitti-like and mono drive at <= 0.3 m and <= 1.5 degrees per frame;
  // street-drive and city-turn at driving speed (about 1 m per frame at 10 Hz); loops close
  // exactly.
  static const std::vector<Preset> kPresets = {
      {"paper-720p",
       "stereo 1280x720, 90 deg HFOV, 0.4 m baseline, symmetric flex (stereo3: roll/pan/tilt "
       "sinusoids of 0.56 deg plus 0.56 deg per g of acceleration), 200 frames at 30 Hz of a "
       "5 m/s drive with lane weave through a textured city street (the paper's Fig. 1/8)",
       1280,
       720,
       90,
       200,
       30,
       SceneKind::kStreet,
       {PathKind::kStreetWeave, 30, 5.0, 0, 1.6},
       "stereo3",
       0.56,
       0.56,
       2,
       0.4,
       false},
      {"flex-3deg",
       "stereo 512x512, 110 deg HFOV, 0.25 m baseline, bending and twisting of about 3 deg "
       "(stereo3), a figure-eight through a room that returns exactly to its start after 300 "
       "frames at 30 Hz (the loop-gap experiment, Fig. 9)",
       512,
       512,
       110,
       301,
       30,
       SceneKind::kRoom,
       {PathKind::kRoomFigure8, 30, 0, 300, 1.4},
       "stereo3",
       3.0,
       3.0,
       2,
       0.25,
       false},
      {"kitti-like",
       "rigid stereo 1241x376 (fx 718.9), 0.54 m baseline, parallel pinholes (also writes KITTI "
       "calib.txt; rig frame = camera 0), 300 frames at 10 Hz of a 2.6 m/s city drive with "
       "90 degree turns",
       1241,
       376,
       81.64,
       300,
       10,
       SceneKind::kStreet,
       {PathKind::kCityTurns, 10, 2.6, 0, 1.65},
       "rigid",
       0,
       0,
       2,
       0.54,
       true},
      {"ladybug6",
       "six cameras 384x512 (80 deg HFOV) as a Ladybug 3: five around a vertical axis 72 deg "
       "apart with slightly overlapping views and one looking up, rigid, an ellipse through a "
       "room that closes after 360 frames at 15 Hz (Fig. 11/12)",
       384,
       512,
       80,
       361,
       15,
       SceneKind::kRoom,
       {PathKind::kRoomEllipse, 15, 0, 360, 1.4},
       "rigid",
       0,
       0,
       6,
       0.06,
       false},
      {"street-drive",
       "stereo 1280x720, 90 deg HFOV, 0.4 m baseline, symmetric flex as paper-720p (stereo3: "
       "0.56 deg sinusoids plus 0.56 deg per g), 100 frames at 10 Hz of a 9 m/s drive (about "
       "0.9 m per frame, as a car at 32 km/h) with lane weave and speed changes",
       1280,
       720,
       90,
       100,
       10,
       SceneKind::kStreet,
       {PathKind::kStreetWeave, 10, 9.0, 0, 1.6},
       "stereo3",
       0.56,
       0.56,
       2,
       0.4,
       false},
      {"city-turn",
       "rigid stereo 1241x376 (fx 718.9, as KITTI), 0.54 m baseline, 60 frames at 10 Hz of a "
       "10 m/s city drive that starts in a 90 degree left turn of 19 m radius (1 m and 3 deg "
       "per frame for 30 frames, then straight); also writes KITTI calib.txt",
       1241,
       376,
       81.64,
       60,
       10,
       SceneKind::kStreet,
       {PathKind::kCityTurns, 10, 10.0, 0, 1.65, 19.1, true},
       "rigid",
       0,
       0,
       2,
       0.54,
       true},
      {"mono",
       "one camera 640x480, 90 deg HFOV, 200 frames at 30 Hz of the paper-720p street drive",
       640,
       480,
       90,
       200,
       30,
       SceneKind::kStreet,
       {PathKind::kStreetWeave, 30, 5.0, 0, 1.6},
       "rigid",
       0,
       0,
       1,
       0,
       false},
  };
  return kPresets;
}

const Preset& find_preset(const std::string& name) {
  for (const auto& p : presets())
    if (name == p.name) return p;
  std::string names;
  for (const auto& p : presets()) names += std::string(names.empty() ? "" : ", ") + p.name;
  throw Error("--preset: unknown preset '" + name + "' (expected one of " + names + ")");
}

CameraCalibration pinhole(const std::string& name, int w, int h, double hfov_deg) {
  CameraCalibration c;
  c.name = name;
  c.model = CameraModel::kPinhole;
  c.width = w;
  c.height = h;
  c.fx = c.fy = 0.5 * w / std::tan(0.5 * hfov_deg * kDeg);
  c.cx = 0.5 * (w - 1);
  c.cy = 0.5 * (h - 1);
  return c;
}

Rig make_rig(const Preset& p, int w, int h, bool flexible) {
  Rig rig;
  rig.rig_frame = flexible || p.cameras == 6 ? "rig" : "cam0";
  if (p.cameras <= 2) {
    for (int i = 0; i < p.cameras; ++i) {
      CameraCalibration c = pinhole("cam" + std::to_string(i), w, h, p.hfov_deg);
      c.rig_from_cam.translation() = Eigen::Vector3d(i * p.baseline_m, 0, 0);
      rig.cameras.push_back(c);
    }
  } else {
    // Five cameras about the rig's vertical (y, pointing down) axis, one looking up (-y).
    for (int i = 0; i < 5; ++i) {
      CameraCalibration c = pinhole("cam" + std::to_string(i), w, h, p.hfov_deg);
      const Eigen::Matrix3d R =
          Eigen::AngleAxisd(-72.0 * i * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix();
      c.rig_from_cam.linear() = R;
      c.rig_from_cam.translation() = p.baseline_m * R.col(2);
      rig.cameras.push_back(c);
    }
    CameraCalibration up = pinhole("cam5", w, h, p.hfov_deg);
    up.rig_from_cam.linear() =
        Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
    up.rig_from_cam.translation() = Eigen::Vector3d(0, -0.05, 0);
    rig.cameras.push_back(up);
  }
  return rig;
}

struct Photometric {
  double gain = 1, offset = 0;
};

Photometric photometric(const SynthOptions& o, int cam, double t) {
  Photometric p;
  if (o.exposure > 0) {
    // Different slow rhythms per camera, as auto-exposure of separate sensors would give.
    p.gain = 1.0 + o.exposure * std::sin(2 * kPi * (0.13 + 0.07 * cam) * t + 1.3 * cam);
    p.offset = 20.0 * o.exposure * std::sin(2 * kPi * (0.09 + 0.05 * cam) * t + 0.7 * cam);
  }
  return p;
}

cv::Mat to_8bit(const cv::Mat& intensity, const SynthOptions& o, int frame, int cam, double t) {
  const Photometric ph = photometric(o, cam, t);
  std::mt19937_64 rng(o.seed * 1000003ULL + static_cast<uint64_t>(frame) * 131ULL +
                      static_cast<uint64_t>(cam));
  std::normal_distribution<double> noise(0.0, o.noise_sigma > 0 ? o.noise_sigma : 1.0);
  const double cx = 0.5 * (intensity.cols - 1), cy = 0.5 * (intensity.rows - 1);
  const double r2_max = cx * cx + cy * cy;
  cv::Mat out(intensity.rows, intensity.cols, CV_8UC1);
  for (int y = 0; y < intensity.rows; ++y) {
    const float* in = intensity.ptr<float>(y);
    uint8_t* px = out.ptr<uint8_t>(y);
    for (int x = 0; x < intensity.cols; ++x) {
      double v = in[x];
      if (o.vignette > 0)
        v *= 1.0 - o.vignette * ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / r2_max;
      v = ph.gain * v + ph.offset;
      if (o.noise_sigma > 0) v += noise(rng);
      px[x] = static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L));
    }
  }
  return out;
}

std::string frame_name(int k, const char* ext) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%06d.%s", k, ext);
  return buf;
}

void write_text(const std::filesystem::path& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
  if (!f) throw Error(path.string() + ": cannot write");
}

std::string pose_row(const Eigen::Isometry3d& T) {
  std::string s;
  char buf[40];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) {
      std::snprintf(buf, sizeof(buf), "%s%.12e", (r || c) ? " " : "", T.matrix()(r, c));
      s += buf;
    }
  return s + "\n";
}

}  // namespace

std::vector<PresetInfo> list_presets() {
  std::vector<PresetInfo> out;
  for (const auto& p : presets()) out.push_back({p.name, p.description});
  return out;
}

namespace {

// A number as a message quotes it: "0.5", "1e+30", "nan", "inf".
std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

}  // namespace

SynthPlan make_plan(const SynthOptions& o) {
  const Preset& p = find_preset(o.preset);
  SynthPlan plan;
  plan.preset = p.name;
  plan.frames = o.frames.value_or(p.frames);
  if (plan.frames < 1 || plan.frames > 100000)
    throw Error("--frames: expected 1 to 100000, found " + std::to_string(plan.frames));
  const int w = o.width.value_or(p.width), h = o.height.value_or(p.height);
  if (w < 16 || h < 16 || w > 8192 || h > 8192) {
    throw Error("--size: expected WxH with 16 <= W, H <= 8192, found " + std::to_string(w) + "x" +
                std::to_string(h));
  }
  // Written so that NaN fails every range check.
  if (!(o.noise_sigma >= 0 && o.noise_sigma <= 100))
    throw Error("--noise: expected a sigma in [0, 100], found " + number_text(o.noise_sigma));
  if (!(o.exposure >= 0 && o.exposure <= 0.5))
    throw Error("--exposure: expected a relative amplitude in [0, 0.5], found " +
                number_text(o.exposure));
  if (!(o.vignette >= 0 && o.vignette <= 0.9))
    throw Error("--vignette: expected a fraction in [0, 0.9], found " + number_text(o.vignette));
  plan.fps = o.fps.value_or(p.fps);
  if (!(plan.fps >= 1 && plan.fps <= 1000))
    throw Error("--fps: expected frames per second in [1, 1000], found " + number_text(plan.fps));
  const bool street = p.scene == SceneKind::kStreet;
  if (o.speed && !street)
    throw Error("--speed: preset '" + std::string(p.name) +
                "' is a closed loop through a room; its speed follows from --fps");
  plan.speed = street ? o.speed.value_or(p.path.speed) : 0.0;
  if (street && !(plan.speed > 0 && plan.speed <= 60))
    throw Error("--speed: expected metres per second in (0, 60], found " +
                number_text(plan.speed));
  plan.hfov_deg = p.hfov_deg;
  plan.flex_deg = o.flex_deg.value_or(p.flex_deg);
  if (!(plan.flex_deg >= 0 && plan.flex_deg <= 20))
    throw Error("--flex-deg: expected degrees in [0, 20], found " + number_text(plan.flex_deg));
  // Deflection per g scales with the flex override, so --flex-deg 0 means a rigid rig.
  plan.flex_deg_per_g = p.flex_deg > 0 ? p.deg_per_g * plan.flex_deg / p.flex_deg : plan.flex_deg;
  std::string model = p.model;
  if (o.flex_model) {
    if (*o.flex_model != "stereo3" && *o.flex_model != "free_rotation" &&
        *o.flex_model != "rigid") {
      throw Error(
          "--flex-model: expected stereo3 (symmetric), free_rotation (asymmetric) or "
          "rigid, found '" +
          *o.flex_model + "'");
    }
    model = *o.flex_model;
  } else if (plan.flex_deg > 0 && model == "rigid") {
    model = p.cameras == 2 ? "stereo3" : "free_rotation";
  }
  if (model != "rigid" && p.cameras == 1)
    throw Error("--flex-deg/--flex-model: preset '" + std::string(p.name) +
                "' has one camera, nothing can flex");
  if (model == "stereo3" && p.cameras != 2)
    throw Error("--flex-model stereo3: needs a stereo preset, '" + std::string(p.name) + "' has " +
                std::to_string(p.cameras) + " cameras");
  plan.rig_model = model;
  plan.rig = make_rig(p, w, h, model != "rigid");
  plan.kitti_calib = p.kitti_calib && model == "rigid";
  return plan;
}

SynthResult write_sequence(const SynthOptions& o, const std::filesystem::path& out) {
  const auto start = std::chrono::steady_clock::now();
  const SynthPlan plan = make_plan(o);
  const Preset& preset = find_preset(plan.preset);
  const Rig& rig = plan.rig;
  const int n_cam = rig.num_cameras();

  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec || !std::filesystem::is_directory(out))
    throw Error("--out: cannot create folder " + out.string() + ": " + ec.message());
  // A stale dataset.yaml would mark a half-rewritten folder as complete.
  std::filesystem::remove(out / "dataset.yaml", ec);
  for (int c = 0; c < n_cam; ++c) {
    std::filesystem::create_directories(out / ("image_" + std::to_string(c)));
    if (o.write_depth) std::filesystem::create_directories(out / ("depth_" + std::to_string(c)));
  }

  PathSpec path_spec = preset.path;
  path_spec.fps = plan.fps;
  if (plan.speed > 0) path_spec.speed = plan.speed;
  const Path path(path_spec);
  Scene scene;
  if (preset.scene == SceneKind::kStreet) {
    const Eigen::Vector4d e = path.extent(plan.frames);
    scene = make_street_scene(o.seed, e[0] - 80, e[2] + 120, e[1] - 40, e[3] + 40);
  } else {
    scene = make_room_scene(o.seed, 6.0, 5.0, 3.2, path.footprint(plan.frames));
  }

  const auto model = make_rig_model(plan.rig_model, rig);
  const Flex flex({plan.rig_model, plan.flex_deg, plan.flex_deg_per_g}, model->param_names(),
                  o.seed);
  const Eigen::Isometry3d rig0_from_scene = path.scene_from_rig(0).inverse();

  std::string times, poses, params, cam_poses;
  {
    params = "timestamp";
    for (const auto& n : model->param_names()) params += "," + n;
    params += "\n";
  }
  std::future<void> pending;
  double last_report = 0;
  for (int k = 0; k < plan.frames; ++k) {
    const int64_t t_ns = std::llround(k * 1e9 / plan.fps);
    const double t = k / plan.fps;
    const Eigen::Isometry3d scene_from_rig = path.scene_from_rig(k);
    const Eigen::VectorXd theta = flex.theta(t, path.rig_acceleration(k));
    times += format_seconds(t_ns) + "\n";
    poses += pose_row(rig0_from_scene * scene_from_rig);
    params += format_seconds(t_ns);
    for (int i = 0; i < theta.size(); ++i) {
      char buf[40];
      std::snprintf(buf, sizeof(buf), ",%.9f", theta[i] / kDeg);
      params += buf;
    }
    params += "\n";
    std::vector<cv::Mat> images(n_cam), depths(n_cam);
    for (int c = 0; c < n_cam; ++c) {
      const Eigen::Isometry3d cam_from_rig = model->cam_from_rig(c, theta);
      cam_poses += pose_row(cam_from_rig);
      const CameraCalibration& cal = rig.cameras[c];
      PinholeView view;
      view.width = cal.width;
      view.height = cal.height;
      view.fx = cal.fx;
      view.fy = cal.fy;
      view.cx = cal.cx;
      view.cy = cal.cy;
      view.world_from_cam = scene_from_rig * cam_from_rig.inverse();
      cv::Mat intensity;
      render_view(scene, view, intensity, depths[c], o.threads);
      images[c] = to_8bit(intensity, o, k, c, t);
    }
    // Files of frame k are written while frame k + 1 renders.
    if (pending.valid()) pending.get();
    pending = std::async(std::launch::async, [&out, &o, k, n_cam, images = std::move(images),
                                              depths = std::move(depths)]() {
      for (int c = 0; c < n_cam; ++c) {
        image_file::write_png(out / ("image_" + std::to_string(c)) / frame_name(k, "png"),
                              images[c], 1);
        if (o.write_depth)
          write_pfm(out / ("depth_" + std::to_string(c)) / frame_name(k, "pfm"), depths[c]);
      }
    });
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (o.progress && (elapsed - last_report >= 2.0 || k + 1 == plan.frames)) {
      o.progress(k + 1, plan.frames, elapsed);
      last_report = elapsed;
    }
  }
  if (pending.valid()) pending.get();

  write_text(out / "times.txt", times);
  write_text(out / "poses.txt", poses);
  write_text(out / "rig_params_gt.csv", params);
  write_text(out / "cam_from_rig_gt.txt", cam_poses);
  save_rig(rig, out / "rig.yaml");
  if (plan.kitti_calib) save_kitti_calib(rig, out / "calib.txt");

  YAML::Emitter y;
  y.SetDoublePrecision(12);
  y << YAML::BeginMap;
  y << YAML::Key << "format" << YAML::Value << "flexvo-synth";
  y << YAML::Key << "generator" << YAML::Value << std::string("flexvo ") + kVersion;
  y << YAML::Key << "preset" << YAML::Value << plan.preset;
  y << YAML::Key << "seed" << YAML::Value << o.seed;
  y << YAML::Key << "frames" << YAML::Value << plan.frames;
  y << YAML::Key << "fps" << YAML::Value << plan.fps;
  y << YAML::Key << "cameras" << YAML::Value << n_cam;
  y << YAML::Key << "width" << YAML::Value << rig.cameras[0].width;
  y << YAML::Key << "height" << YAML::Value << rig.cameras[0].height;
  y << YAML::Key << "hfov_deg" << YAML::Value << plan.hfov_deg;
  y << YAML::Key << "rig_model" << YAML::Value << plan.rig_model;
  y << YAML::Key << "rig_params" << YAML::Value << YAML::Flow << model->param_names();
  y << YAML::Key << "flex_deg" << YAML::Value << plan.flex_deg;
  y << YAML::Key << "flex_deg_per_g" << YAML::Value << plan.flex_deg_per_g;
  y << YAML::Key << "noise_sigma" << YAML::Value << o.noise_sigma;
  y << YAML::Key << "exposure" << YAML::Value << o.exposure;
  y << YAML::Key << "vignette" << YAML::Value << o.vignette;
  y << YAML::Key << "depth" << YAML::Value << o.write_depth;
  y << YAML::Key << "loop_frames" << YAML::Value << preset.path.loop_frames;
  y << YAML::EndMap;
  write_text(out / "dataset.yaml", std::string(y.c_str()) + "\n");

  SynthResult r;
  r.frames = plan.frames;
  r.cameras = n_cam;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

}  // namespace flexvo::synth
