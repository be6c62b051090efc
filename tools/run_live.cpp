// `flexvo run --camera` / `--gstreamer`: options and checks of the live source (the source itself
// is vo/io/dataset_live.cpp).
#include "tools/run_live.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "runtime/error.h"

namespace flexvo::cli {

std::string LiveArgs::source_text() const {
  if (!cameras.empty()) return "cameras " + cameras;
  return std::to_string(pipelines.size()) + " GStreamer pipeline(s)";
}

void add_live_options(CLI::App* cmd, LiveArgs* a) {
  cmd->add_option("--camera", a->cameras,
                  "Live V4L2 cameras instead of a dataset, one per camera in rig order, "
                  "comma-separated: device indices (0,1 for /dev/video0,1) or paths; with --rig");
  cmd->add_option("--gstreamer", a->pipelines,
                  "Live camera as a GStreamer pipeline ending in appsink, given once per camera "
                  "in rig order; with --rig")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  cmd->add_option("--sync-tolerance-ms", a->sync_tolerance_ms,
                  "Live cameras: frames of different cameras pair when their timestamps differ by "
                  "at most this (default: half the frame period of the slowest camera)");
  cmd->add_option("--queue", a->queue,
                  "Live cameras: frames held per camera; when the odometry is slower, the oldest "
                  "is dropped")
      ->capture_default_str();
  cmd->add_flag("--no-drop", a->no_drop,
                "Live cameras: wait for the odometry instead of dropping frames (a recorded source "
                "replayed through GStreamer)");
}

void note_given(CLI::App* cmd, LiveArgs* a) {
  for (const char* name : {"--sync-tolerance-ms", "--queue", "--no-drop"})
    if (cmd->get_option(name)->count() > 0) a->given.emplace_back(name);
}

void refuse_live_only_options(const LiveArgs& a) {
  if (!a.given.empty()) throw Error(a.given.front() + ": only with --camera or --gstreamer");
}

namespace {

std::vector<std::string> split_cameras(const std::string& list) {
  std::vector<std::string> items;
  for (size_t begin = 0;;) {
    const size_t end = list.find(',', begin);
    items.push_back(list.substr(begin, end == std::string::npos ? end : end - begin));
    if (items.back().empty())
      throw Error("--camera: expected comma-separated device indices or paths, found an "
                  "empty one in '" + list + "'");
    if (end == std::string::npos) return items;
    begin = end + 1;
  }
}

}  // namespace

std::unique_ptr<Dataset> open_live(const LiveArgs& a, const OtherInputs& other) {
  const std::string opt = a.cameras.empty() ? "--gstreamer" : "--camera";
  if (!a.cameras.empty() && !a.pipelines.empty())
    throw Error("--camera: excludes --gstreamer (give every camera the same way, in rig order)");
  if (!other.dataset.empty())
    throw Error(opt + ": excludes a dataset folder or bag ('" + other.dataset +
                "'); give one or the other");
  if (!other.video.empty()) throw Error(opt + ": excludes --video; give one or the other");
  if (!other.topics.empty())
    throw Error("--topics: only with a ROS bag (a file ending in .bag), not with " + opt);
  if (!other.gt.empty())
    throw Error("--gt: only with a ROS bag, not with " + opt +
                " (score a live run afterwards: flexvo eval --gt FILE)");
  if (other.format != "auto") throw Error("--format: only for a dataset folder, not with " + opt);
  if (other.rig.empty())
    throw Error(opt + ": needs --rig FILE (the calibration of the cameras, one " + opt +
                " entry per camera)");
  if (other.fps_given && !(other.fps > 0 && std::isfinite(other.fps))) {
    std::ostringstream found;
    found << other.fps;
    throw Error("--fps: expected frames per second > 0, found " + found.str());
  }
  if (a.queue < 1) throw Error("--queue: expected at least 1 frame, found 0");
  const bool tolerance_given =
      std::find(a.given.begin(), a.given.end(), "--sync-tolerance-ms") != a.given.end();
  if (tolerance_given && !(a.sync_tolerance_ms >= 0 && std::isfinite(a.sync_tolerance_ms))) {
    std::ostringstream found;
    found << a.sync_tolerance_ms;
    throw Error("--sync-tolerance-ms: expected milliseconds >= 0, found " + found.str());
  }
  std::vector<CameraSource> sources;
  if (!a.cameras.empty()) {
    for (const auto& spec : split_cameras(a.cameras))
      sources.push_back({CameraSource::Kind::kV4l2, spec, "--camera " + spec});
  } else {
    for (size_t i = 0; i < a.pipelines.size(); ++i) {
      if (a.pipelines[i].empty())
        throw Error("--gstreamer #" + std::to_string(i + 1) + ": empty pipeline");
      sources.push_back({CameraSource::Kind::kGstreamer, a.pipelines[i],
                         "--gstreamer #" + std::to_string(i + 1)});
    }
  }
  // The backend before the rig: a build without it cannot run any live command.
  const auto kind = sources.front().kind;
  if (!camera_backend_available(kind)) {
    throw Error(opt + ": this OpenCV has no " + camera_backend_name(kind) +
                " video backend (cv::videoio_registry does not list it)");
  }
  std::vector<std::filesystem::path> rigs;
  {
    std::stringstream in(other.rig);
    for (std::string item; std::getline(in, item, ',');) rigs.emplace_back(item);
  }
  const Rig rig = load_rig(rigs);
  LiveOptions lo;
  lo.queue_frames = a.queue;
  lo.drop_when_full = !a.no_drop;
  if (tolerance_given) lo.sync_tolerance_ns = std::llround(a.sync_tolerance_ms * 1e6);
  lo.fps = other.fps_given ? other.fps : 0;
  lo.rig_source = other.rig;
  return open_cameras(sources, rig, lo);
}

size_t parse_live_frames(const std::string& spec) {
  if (spec.empty()) return 0;
  if (spec.size() > 12 || spec.find_first_not_of("0123456789") != std::string::npos ||
      std::stoull(spec) == 0)
    throw Error("--frames: with live cameras, expected a frame count N >= 1, found '" + spec + "'");
  return static_cast<size_t>(std::stoull(spec));
}

std::string drops_text(const FrameDrops& total) {
  const int64_t q = total.total_queue_full(), u = total.total_unpaired();
  return "dropped " + std::to_string(q + u) + " (queue " + std::to_string(q) + ", unpaired " +
         std::to_string(u) + ")";
}

}  // namespace flexvo::cli
