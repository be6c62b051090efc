// `flexvo run`: the odometry over a dataset folder, video files (one per camera), a ROS bag or live
// cameras (tools/run_live.cpp), with progress, Ctrl-C / SIGTERM handling and every output
// (trajectories, rig parameters, per-frame stats, keyframe depth, point cloud, summary). Every
// option, the device and the input are checked before --out is touched.
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "runtime/error.h"
#include "tools/commands.h"
#include "tools/run_live.h"
#include "tools/run_outputs.h"
#include "vo/device_limits.h"
#include "vo/io/dataset.h"
#include "vo/odometry.h"
#ifdef FLEXVO_HAVE_VIEWER
#include "tools/view/live_view.h"
#include "tools/view/view_server.h"
#endif

namespace flexvo::cli {
namespace {

namespace fs = std::filesystem;

// The one process-wide flag: a signal handler can reach nothing else. Holds the signal number.
volatile std::sig_atomic_t g_signal = 0;
void on_signal(int signo) { g_signal = signo; }

// SIGINT and SIGTERM stop the run after the current frame; the handlers reset themselves, so
// a second signal ends the process at once (the files stay valid: each frame is flushed).
class StopSignals {
 public:
  StopSignals() {
    g_signal = 0;
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESETHAND;
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~StopSignals() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  struct sigaction old_int_ {}, old_term_ {};
};

struct RunOptions {
  std::string dataset;
  std::string video;  // comma-separated, one file per camera
  std::string rig;    // with --video or a bag: calibration file(s), comma-separated
  std::string topics;  // with a bag: comma-separated, one image topic per camera
  std::string gt;      // with a bag: ground-truth poses (TUM, EuRoC CSV, KITTI)
  double fps = 0;     // with --video: frame i at i / fps s
  bool fps_given = false;  // otherwise the container's timestamps
  std::string out;
  std::string format = "auto";
  std::string config;
  std::string pairs;
  std::string rig_model;
  std::string frames;
  std::vector<std::string> sets;
  bool oracle_depth = false;
  bool oracle_poses = false;
  std::string rig_params = "true";
  bool quiet = false;
  int cloud_step = 1;  // cloud.ply: every N-th pixel of every N-th row
  LiveArgs live;  // --camera / --gstreamer and their options
  bool view = false;       // --view: serve the viewer during the run
  std::string view_port;   // its port; empty: kDefaultViewPort
};

constexpr const char* kDefaultViewPort = "8077";

// --out, checked without creating or changing anything: a folder (or a path whose nearest
// existing parent is a folder) this process may write.
void check_out_folder(const std::string& out) {
  if (out.empty()) throw Error("--out: must not be empty");
  std::error_code ec;
  fs::path p = fs::absolute(out, ec);
  if (ec) throw Error(out + ": cannot use as the output folder: " + ec.message());
  if (fs::exists(p, ec) && !fs::is_directory(p, ec))
    throw Error(out + ": expected an output folder, found a file");
  while (!fs::exists(p, ec) && p.has_parent_path() && p.parent_path() != p) p = p.parent_path();
  if (!fs::is_directory(p, ec))
    throw Error(out + ": cannot create the output folder: " + p.string() + " is not a folder");
  if (::access(p.c_str(), W_OK | X_OK) != 0)
    throw Error(out + ": cannot create the output folder: " + p.string() + ": " +
                std::strerror(errno));
}

// With the validation layer on, any message it reported is a flexvo bug worth a report: the
// count goes into summary.json, the first few to stderr.
void report_validation_messages(const vk::Context& ctx) {
  const auto messages = ctx.validation_messages();
  if (messages.empty()) return;
  std::cerr << "flexvo run: the Vulkan validation layer reported " << ctx.validation_message_count()
            << " message(s); the first:\n";
  for (size_t i = 0; i < messages.size() && i < 3; ++i) std::cerr << "  " << messages[i] << "\n";
}

// "a,b,c" -> {"a", "b", "c"}; an empty item is an error naming the option.
std::vector<std::filesystem::path> split_list(const std::string& list, const std::string& option,
                                              const std::string& what = "file names") {
  std::vector<std::filesystem::path> items;
  size_t begin = 0;
  while (true) {
    const size_t end = list.find(',', begin);
    const std::string item = list.substr(begin, end == std::string::npos ? end : end - begin);
    if (item.empty())
      throw Error(option + ": expected comma-separated " + what + ", found an empty one in '" +
                  list + "'");
    items.emplace_back(item);
    if (end == std::string::npos) return items;
    begin = end + 1;
  }
}

// A ROS bag is named by its extension: a dataset folder is never one.
bool is_bag(const std::string& input) {
  return input.size() > 4 && input.compare(input.size() - 4, 4, ".bag") == 0;
}

// A ROS bag with one --topics entry per camera of the --rig calibration.
std::unique_ptr<Dataset> open_bag(const RunOptions& o) {
  if (!rosbag_input_available())
    throw Error("flexvo was built without ROS bag input (librosbag-storage-dev not found)");
  if (o.format != "auto") throw Error("--format: only for a dataset folder, not with a ROS bag");
  if (o.fps_given) throw Error("--fps: only with --video (a ROS bag has header stamps)");
  if (o.rig.empty())
    throw Error(o.dataset + ": a ROS bag needs --rig FILE (the calibration of the cameras, one " +
                "--topics entry per camera)");
  const Rig rig = load_rig(split_list(o.rig, "--rig"));
  RosbagOptions bopt;
  if (!o.topics.empty()) {
    for (const auto& t : split_list(o.topics, "--topics", "topics"))
      bopt.topics.push_back(t.string());
  }
  bopt.rig_source = o.rig;
  bopt.dataset.gt_poses = o.gt;
  return open_rosbag(o.dataset, rig, bopt);
}

// The input: a dataset folder, with --video one video file per camera of the --rig
// calibration, or a ROS bag. Checked as a whole before any file is opened.
std::unique_ptr<Dataset> open_input(const RunOptions& o) {
  if (o.live.any_source())
    return open_live(o.live,
                     {o.dataset, o.video, o.topics, o.gt, o.format, o.rig, o.fps_given, o.fps});
  refuse_live_only_options(o.live);
  if (o.video.empty() && is_bag(o.dataset)) return open_bag(o);
  if (!o.topics.empty()) {
    throw Error("--topics: only with a ROS bag (a file ending in .bag), not with " +
                (o.video.empty()
                     ? o.dataset.empty() ? std::string("no input") : "'" + o.dataset + "'"
                     : std::string("--video")));
  }
  if (!o.gt.empty())
    throw Error("--gt: only with a ROS bag (a dataset folder brings its own ground truth)");
  if (o.video.empty()) {
    if (o.dataset.empty())
      throw Error("dataset: expected a dataset folder, or --video with one file per camera");
    if (!o.rig.empty())
      throw Error(
          "--rig: only with --video or a ROS bag (a dataset folder brings its own "
          "calibration)");
    if (o.fps_given) throw Error("--fps: only with --video (a dataset folder has its timestamps)");
    return open_dataset(o.dataset, parse_dataset_format(o.format), DatasetOptions{});
  }
  if (!o.dataset.empty())
    throw Error("--video: excludes a dataset folder ('" + o.dataset + "'); give one or the other");
  if (o.format != "auto") throw Error("--format: only for a dataset folder, not with --video");
  if (o.rig.empty())
    throw Error("--video: needs --rig FILE (the calibration of the cameras, one video per camera)");
  if (o.fps_given && !(o.fps > 0 && std::isfinite(o.fps))) {
    std::ostringstream found;
    found << o.fps;
    throw Error("--fps: expected frames per second > 0, found " + found.str());
  }
  if (!video_input_available())
    throw Error("flexvo was built without video input (OpenCV videoio not found)");
  const auto videos = split_list(o.video, "--video");
  const Rig rig = load_rig(split_list(o.rig, "--rig"));
  VideoOptions vopt;
  vopt.fps = o.fps_given ? o.fps : 0;
  vopt.rig_source = o.rig;
  return open_video(videos, rig, vopt);
}

void run(const RunOptions& o) {
  if (o.out.empty()) throw Error("--out: must not be empty");
  if (o.oracle_depth && o.oracle_poses)
    throw Error("--oracle-depth and --oracle-poses exclude each other");
  if (o.rig_params != "true" && o.rig_params != "rest")
    throw Error("--rig-params: expected true or rest, found '" + o.rig_params + "'");
  OdometryOptions options = o.config.empty() ? OdometryOptions{} : OdometryOptions::from_yaml(o.config);
  if (!o.pairs.empty()) {
    options.pairs = o.pairs;
    options.tracking_pairs.clear();
    options.mapping_pairs.clear();
  }
  if (!o.rig_model.empty()) options.set("rig_model", o.rig_model, "--rig-model");
  apply_set_options(options, o.sets);
  auto dataset = open_input(o);
  // What messages name the input by: the folder or bag, the video files as given, the cameras.
  const bool live = dataset->is_live();
  const std::string source = live ? o.live.source_text() : o.video.empty() ? o.dataset : o.video;
  const Rig& rig = dataset->rig();
  if ((o.oracle_depth || o.oracle_poses) && dataset->format() != DatasetFormat::kSynth &&
      !(o.oracle_poses && dataset->has_gt_poses()))
    throw Error(source + ": oracle runs need ground truth (a synthetic dataset from flexvo synth)");
  if (o.oracle_depth && !dataset->has_gt_depth())
    throw Error(source + ": --oracle-depth needs ground-truth depth");
  if (o.oracle_poses && !dataset->has_gt_poses())
    throw Error(source + ": --oracle-poses needs ground-truth poses");
  if (options.rig_model == "auto" && o.oracle_poses && o.rig_params == "true" &&
      dataset->has_gt_rig_params())
    options.rig_model = dataset->gt_rig_model();
  options.validate(o.config.empty() ? "options" : o.config);
  // A live run has no index: --frames N stops it after N frames (live_frames, 0: no limit).
  const size_t live_frames = live ? parse_live_frames(o.frames) : 0;
  const std::vector<size_t> frames =
      live ? std::vector<size_t>{} : parse_frames(o.frames, dataset->size());
  check_out_folder(o.out);
#ifdef FLEXVO_HAVE_VIEWER
  const int view_port =
      o.view ? view::parse_port(o.view_port.empty() ? kDefaultViewPort : o.view_port, "--view") : 0;
  if (o.view) view::check_port(view_port, "--view");
#else
  if (o.view) throw Error("--view: flexvo was built without the viewer (libcpp-httplib-dev or libjs-three not found)");
#endif

  vk::Context ctx(vk::ContextOptions::from_env());
  check_rig_fits_device(ctx, rig, options.tracker,
                        odometry_mapping_pairs(options, rig.num_cameras()), source);
  if (!o.quiet) {
    std::cerr << "flexvo run: " << dataset_format_name(dataset->format())
              << (live                ? " "
                  : !o.video.empty()  ? " files "
                  : is_bag(o.dataset) ? " bag "
                                      : " dataset ")
              << source << ", " << rig.num_cameras() << " camera(s), ";
    if (live)
      std::cerr << (live_frames ? std::to_string(live_frames) + " frames"
                                : "until Ctrl-C or a camera ends");
    else
      std::cerr << "frames " << frames.front() << ".." << frames.back();
    if (frames.size() > 1 && frames[1] - frames[0] > 1)
      std::cerr << " every " << frames[1] - frames[0] << " (" << frames.size() << " frames)";
    std::cerr << ", device " << ctx.info().name << "\n";
    std::cerr << "options as used:\n";
    std::ostringstream ss;
    options.print(ss);
    std::istringstream in(ss.str());
    for (std::string line; std::getline(in, line);) std::cerr << "  " << line << "\n";
  }
  RunWriter writer(o.out);
  writer.set_cloud_step(o.cloud_step);
  writer.set_device(ctx.info().name);
  // Keyframe files on a thread of their own where the device is not the CPU itself.
  writer.set_background(ctx.info().type != "cpu");
  if (ctx.validation_enabled()) writer.set_validation_counter([&ctx] { return ctx.validation_message_count(); });
#ifdef FLEXVO_HAVE_VIEWER
  // With --view the keyframes pass the viewer, which hands them to the writer; the writer
  // tells the viewer once a keyframe's files are written.
  view::LiveView viewer(o.out, &writer, [&writer] { return writer.cloud_points(); });
  if (o.view)
    writer.set_on_keyframe_written([&viewer](const KeyframeEvent& e, size_t from, size_t to) {
      viewer.keyframe_written(e, from, to);
    });
  Odometry odo(ctx, rig, options, o.view ? static_cast<OdometryObserver*>(&viewer) : &writer);
#else
  Odometry odo(ctx, rig, options, &writer);
#endif
  writer.set_rig(odo.pinhole_rig());
  writer.set_param_names(odo.rig_model().param_names());
  writer.set_rig_model(odo.rig_model().name());
  writer.set_frames_planned(live ? live_frames : frames.size());
  if (live) writer.set_live();
  // The estimate starts at the ground truth's first pose where there is one.
  const Eigen::Isometry3d world_from_start = dataset->has_gt_poses()
                                                 ? dataset->gt_world_from_rig(frames.front())
                                                 : Eigen::Isometry3d::Identity();
  writer.set_world_from_start(world_from_start);

  // Everything is checked: only now is --out touched.
  writer.start();
#ifdef FLEXVO_HAVE_VIEWER
  if (o.view) {
    viewer.set_rig(odo.pinhole_rig(), &odo.rig_model());
    viewer.set_world_from_start(world_from_start);
    try {
      const int port = viewer.start(view_port);
      std::cerr << "flexvo run: viewer at http://127.0.0.1:" << port << "/" << std::endl;
    } catch (const std::exception& e) {
      writer.abandon(e.what());
      throw;
    }
  }
#endif
  size_t done = 0;
  int stopped_by = 0;
  std::string live_note;  // a live run's drop counts, said at the end
  {
    StopSignals signals;
    Progress progress(live ? live_frames : frames.size(), isatty(STDERR_FILENO) && !o.quiet,
                      o.quiet);
    FrameDrops dropped;  // a live run's, so far
    try {
      for (size_t k = 0; live ? live_frames == 0 || k < live_frames : k < frames.size(); ++k) {
        if (g_signal) break;
        const size_t i = live ? k : frames[k];
        FrameBundle bundle;
        if (live) {
          FrameDrops since;
          auto next = dataset->next(&since, [] { return g_signal != 0; });
          dropped.add(since);
          progress.set_note(drops_text(dropped));
          writer.set_frame_drops(since.total_queue_full(), since.total_unpaired());
          if (!next) break;
          bundle = std::move(*next);
        } else {
          bundle = dataset->frame(i);
        }
        FrameOracle oracle;
        const FrameOracle* use = nullptr;
        if (o.oracle_depth) {
          for (int c = 0; c < rig.num_cameras(); ++c) oracle.inverse_depth.push_back(dataset->gt_inverse_depth(i, c));
          use = &oracle;
        }
        if (o.oracle_poses) {
          oracle.world_from_rig = world_from_start.inverse() * dataset->gt_world_from_rig(i);
          if (o.rig_params == "true" && dataset->has_gt_rig_params() &&
              dataset->gt_rig_model() == odo.rig_model().name())
            oracle.rig_params = dataset->gt_rig_params(i);
          else
            oracle.rig_params = odo.rig_model().rest_params();
          use = &oracle;
        }
        const auto r = odo.track(bundle, use);
        writer.add_frame(bundle.index, r);
#ifdef FLEXVO_HAVE_VIEWER
        viewer.frame(bundle.index, r);
#endif
        ++done;
        progress.update(done, odometry_status_name(r.status));
      }
      odo.finish();
      if (live) {
        dataset->close();  // final counts: what the queues still held is dropped
        const FrameDrops total = dataset->drops_total();
        writer.set_drop_totals(total.queue_full, total.unpaired, dataset->frames_captured());
        live_note = "flexvo run: " + drops_text(total) + " of the frames the cameras gave\n";
      }
      // A signal after the last frame changes nothing: the run is complete.
      if (live ? live_frames == 0 || done < live_frames : done < frames.size())
        stopped_by = g_signal;
      const std::string stopped = stopped_by == SIGINT    ? "interrupted (SIGINT)"
                                  : stopped_by == SIGTERM ? "terminated (SIGTERM)"
                                                          : "finished";
      writer.finish(stopped);
#ifdef FLEXVO_HAVE_VIEWER
      viewer.end(stopped);
#endif
    } catch (const std::exception& e) {
      writer.abandon(e.what());
      throw;
    }
    if (!stopped_by) progress.done();
  }
  report_validation_messages(ctx);
#ifdef FLEXVO_HAVE_VIEWER
  if (viewer.dropped() > 0)
    std::cerr << "flexvo run: the viewer dropped " << viewer.dropped()
              << " update(s) for a browser that did not keep up\n";
#endif
  if (stopped_by) {
    std::cerr << "\nflexvo run: "
              << (stopped_by == SIGINT ? "interrupted (SIGINT)" : "terminated (SIGTERM)")
              << " after " << done << " frame(s); the files in " << o.out
              << " are complete for those frames\n"
              << (o.quiet ? "" : live_note);
    throw ExitStatus{128 + stopped_by};
  }
  if (!o.quiet)
    std::cerr << live_note << "flexvo run: " << done << " frames, " << odo.keyframe_count()
              << " keyframes -> " << o.out << "\n";
}

}  // namespace

void register_run(CLI::App& app) {
  auto o = std::make_shared<RunOptions>();
  auto* cmd = app.add_subcommand(
      "run",
      "Run the odometry on a dataset (KITTI, EuRoC, synthetic), video files, a ROS bag or live "
      "cameras");
  cmd->add_option("dataset", o->dataset,
                  "Dataset folder, or a ROS 1 bag (FILE.bag, with --topics and --rig); or --video "
                  "instead");
  cmd->add_option("--video", o->video,
                  "Video files instead of a dataset folder, one per camera in rig order, "
                  "comma-separated (left.mkv,right.mkv); frames are paired in lockstep");
  cmd->add_option("--rig", o->rig,
                  "With --video, a bag or live cameras: the cameras' calibration, any format "
                  "`flexvo rig show` reads (EuRoC: sensor.yaml files, comma-separated)");
  cmd->add_option("--topics", o->topics,
                  "With a ROS bag: its image topics (sensor_msgs/Image or CompressedImage), one "
                  "per camera in rig order, comma-separated (/cam0/image_raw,/cam1/image_raw); "
                  "messages are paired by header stamp within 2 ms");
  cmd->add_option("--gt", o->gt,
                  "With a ROS bag: ground-truth poses (TUM, EuRoC CSV or KITTI), so the "
                  "trajectory starts at the ground truth's first pose (flexvo eval --gt)");
  auto* fps = cmd->add_option(
      "--fps", o->fps,
      "With --video or live cameras: frame i is at i / F seconds (default: the container's or "
      "the capture's timestamps)");
  add_live_options(cmd, &o->live);
  cmd->add_option("--out", o->out, "Output folder (created)")->required();
  cmd->add_option("--format", o->format, "Dataset layout: auto, kitti, euroc, synth, middlebury")
      ->capture_default_str();
  cmd->add_option("--config", o->config, "Options YAML (keys as printed at start-up)");
  cmd->add_option("--pairs", o->pairs, "Camera pairs: L2L, intra, all, each optionally +S, or a list like 0-0,0-1");
  cmd->add_option("--rig-model", o->rig_model, "rigid, stereo5, stereo3, free_rotation (default: stereo3 for stereo, rigid otherwise)");
  cmd->add_option("--frames", o->frames,
                  "Frames A:B (B exclusive) or A:B:S (every S-th); live cameras: a count N");
  cmd->add_option("--set", o->sets, "Override one option, key=value (repeatable), e.g. tracker.huber_k=2");
  cmd->add_flag("--oracle-depth", o->oracle_depth, "Synthetic data: keyframes take the true inverse depth (tracking only)");
  cmd->add_flag("--oracle-poses", o->oracle_poses, "Synthetic data: poses come from the truth (mapping only)");
  cmd->add_option("--rig-params", o->rig_params, "With --oracle-poses: true (GT rig parameters) or rest")
      ->capture_default_str();
  cmd->add_flag("--quiet", o->quiet, "No progress output");
  cmd->add_option("--cloud-step", o->cloud_step,
                  "cloud.ply takes every N-th pixel of every N-th row of each keyframe map (the "
                  "maps themselves stay whole); 2 writes a quarter of the points")
      ->capture_default_str();
  auto* view = cmd->add_option("--view", o->view_port,
                               std::string("Serve the viewer (flexvo view) during the run, on "
                                           "127.0.0.1:PORT (default ") +
                                   kDefaultViewPort + "; 0: any free port)")
                   ->expected(0, 1);
  cmd->callback([o, fps, cmd, view] {
    o->fps_given = fps->count() > 0;
    o->view = view->count() > 0;
    note_given(cmd, &o->live);
    run(*o);
  });
}

}  // namespace flexvo::cli
