// Outputs of `flexvo run`: trajectories (TUM, KITTI), rig_params.csv, frames.jsonl, keyframe
// depth maps (PFM + colour preview), cloud.ply, run_rig.yaml, summary.json; the progress display; and the
// --frames parser.
//
// Crash safety: every per-frame file gets its line as the frame finishes (flushed; a provisional
// frame's trajectory and rig_params lines as the later frame that revises or confirms it
// finishes, at most OdometryResult::kMaxProvisionalFrames frames later), keyframe
// maps and cloud points as each keyframe's writing on the writer's thread finishes (during the
// frames after it), and summary.json is replaced atomically (temporary file, fsync, rename)
// with "complete": false from the start. So after a kill -9 the folder holds valid files for
// every frame finished before it and every keyframe whose writing finished. Every write is
// checked: a failure throws flexvo::Error naming the file and the system's reason.
#pragma once

#include <Eigen/Geometry>

#include <condition_variable>
#include <cstdio>
#include <deque>
#include <exception>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "rigs/rig.h"
#include "vo/odometry.h"

namespace flexvo::cli {

// A file written in pieces; every write, flush and close is checked and a failure throws
// flexvo::Error "<path>: write failed: <strerror>".
class OutputFile {
 public:
  OutputFile() = default;
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;
  ~OutputFile();

  // Creates (truncates) the file; "wb" or "w+b" (read back / seek).
  void open(const std::filesystem::path& path, const char* mode = "wb");
  bool is_open() const { return f_ != nullptr; }
  void write(std::string_view bytes);
  // Writes `bytes` at `offset` and returns to the end of the file.
  void write_at(long offset, std::string_view bytes);
  long tell() const;
  void flush();
  // flush + fsync: on disk even after a power cut.
  void sync();
  void close();
  const std::filesystem::path& path() const { return path_; }

 private:
  [[noreturn]] void fail(const char* what) const;
  std::FILE* f_ = nullptr;
  std::filesystem::path path_;
};

// Writes `text` to `path` atomically: `path`.tmp, fsync, rename over `path`.
void write_file_atomic(const std::filesystem::path& path, std::string_view text);

// Every file name RunWriter makes (and `flexvo eval --run` adds to a run folder), relative to
// the run folder; the keyframe maps are matched by pattern (see is_keyframe_output).
const std::vector<std::string>& run_output_files();
// True for a file name in keyframes/ that a run writes (NNNNNN_camK_invdepth.pfm/.png and
// their temporaries).
bool is_keyframe_output(const std::string& name);

// --frames A:B[:S] over a dataset of n frames: every S-th frame of [A, B); A and B may be
// empty (0 and the end), "" is every frame. Throws flexvo::Error "--frames: ..." otherwise.
std::vector<size_t> parse_frames(const std::string& spec, size_t n);

// Applies each "key=value" of --set (repeatable) to `options`; throws naming --set.
void apply_set_options(OdometryOptions& options, const std::vector<std::string>& sets);

class RunWriter : public OdometryObserver {
 public:
  // Touches nothing: start() does, once every option, the device and the dataset are checked.
  explicit RunWriter(const std::filesystem::path& dir);
  RunWriter(const RunWriter&) = delete;
  RunWriter& operator=(const RunWriter&) = delete;
  // Waits for the keyframes still queued (written; a failure is dropped).
  ~RunWriter();

  void set_device(const std::string& name) { device_ = name; }
  // The (pinhole) rig the keyframe maps refer to; distorted inputs are undistorted first.
  void set_rig(const Rig& rig) { rig_ = rig; }
  void set_rig_model(const std::string& name) { rig_model_ = name; }
  void set_param_names(const std::vector<std::string>& names) { param_names_ = names; }
  void set_world_from_start(const Eigen::Isometry3d& T) { world_from_start_ = T; }
  void set_frames_planned(size_t n) { frames_planned_ = n; }
  // cloud.ply takes every step-th pixel of every step-th row of each keyframe map (1: every
  // pixel; the maps in keyframes/ stay whole). Throws flexvo::Error naming --cloud-step for 0.
  void set_cloud_step(int step);
  // With the validation layer on: how many messages it has reported so far (summary.json's
  // "validation_messages"; null when validation is off).
  void set_validation_counter(std::function<size_t()> count) { validation_count_ = std::move(count); }

  // A live run (cameras): each line of frames.jsonl gets "dropped", the frames dropped since the
  // previous line by reason (set_frame_drops before add_frame), and summary.json gets "dropped",
  // the run's totals, and "cameras", per camera the frames captured and dropped (set_drop_totals
  // at the end; until then the totals of the lines).
  void set_live() { live_ = true; }
  void set_frame_drops(int64_t queue_full, int64_t unpaired) {
    frame_queue_full_ = queue_full;
    frame_unpaired_ = unpaired;
  }
  void set_drop_totals(const std::vector<int64_t>& queue_full, const std::vector<int64_t>& unpaired,
                       const std::vector<int64_t>& captured);

  // Creates the folder, removes every file an earlier run (or its evaluation) left there,
  // opens the per-frame files and writes summary.json with "complete": false.
  void start();
  // Appends the frame to every per-frame file (flushed); rewrites summary.json at keyframes
  // and every kSummaryEveryFrames frames. Throws the first write failure (also one of a
  // keyframe written from inside Odometry::track).
  void add_frame(int index, const OdometryResult& r);
  // Writes the keyframe's maps, previews and cloud points (on llvmpipe, KITTI 06: about 75 ms
  // of a keyframe frame, fsyncs included). In the background (set_background(true)) it queues
  // the keyframe for the writer's thread and returns: at most kKeyframesQueued wait besides the
  // one being written, and a further one waits for room (a disk slower than the run slows the
  // run down, it loses nothing). A failure is thrown by the next add_frame, flush or finish.
  void on_keyframe(const KeyframeEvent& e) override;
  // Keyframes written on a thread of the writer's own (before start()). flexvo run takes it on
  // a GPU, whose run leaves the CPU idle while it computes; on a CPU device (lavapipe) the
  // thread would take a core from the device's own threads (docs/decisions.md, "Keyframe
  // files in the background").
  void set_background(bool on) { background_ = on; }
  // Returns once every queued keyframe is written; throws the first failure.
  void flush();
  // Called on the writer's thread after a keyframe's files are written, with the cloud's points
  // [from, to) it added (in the background without its variance maps). Set before start().
  using KeyframeWritten = std::function<void(const KeyframeEvent&, size_t from, size_t to)>;
  void set_on_keyframe_written(KeyframeWritten f) { on_written_ = std::move(f); }
  static constexpr size_t kKeyframesQueued = 1;
  // The run stopped normally ("finished", "interrupted (SIGINT)", "terminated (SIGTERM)"):
  // final summary.json; throws on a write failure.
  void finish(const std::string& stopped);
  // The run stopped on an error: a best-effort summary.json with "stopped": "error: ...";
  // never throws (the first failure is the one reported).
  void abandon(const std::string& message) noexcept;

  size_t frames_written() const { return frames_; }
  // Points in cloud.ply so far (the keyframes written; any thread).
  size_t cloud_points() const;
  static constexpr size_t kSummaryEveryFrames = 20;

 private:
  void rethrow_pending();
  void write_loop();
  // Writes one keyframe and counts it, or keeps its failure; `lock` (of mutex_) is held on
  // entry and on return, and released while writing.
  void write_counted(std::unique_lock<std::mutex>& lock, const KeyframeEvent& e);
  void stop_writing() noexcept;
  // Writes one keyframe's files and cloud points; returns the cloud's new point count.
  size_t write_keyframe(const KeyframeEvent& e);
  void write_summary(bool complete, const std::string* stopped);
  void write_param_header(const OdometryResult& first);

  std::filesystem::path dir_;
  Rig rig_;
  std::string device_, rig_model_;
  std::vector<std::string> param_names_;
  Eigen::Isometry3d world_from_start_ = Eigen::Isometry3d::Identity();
  size_t frames_planned_ = 0;
  std::function<size_t()> validation_count_;
  bool started_ = false, finished_ = false, failed_ = false;
  KeyframeWritten on_written_;

  // The keyframe writer's thread and what it shares with the run's (under mutex_): the queue,
  // whether it is writing one, its first failure (thrown by the next add_frame, flush or
  // finish), the counts of what it wrote. After start() only that thread touches cloud_.
  std::thread writer_thread_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<KeyframeEvent> queue_;
  bool background_ = false, writing_ = false, stop_ = false;
  std::exception_ptr pending_;

  OutputFile tum_, kitti_, params_, frames_jsonl_, cloud_;
  bool param_header_ = false, with_sigma_ = false;
  // Provisional frames' poses (OdometryResult::provisional) not written yet, oldest first;
  // final once a later result has listed them in its `revised`.
  struct HeldPose {
    RevisedEstimate estimate;
    bool final = false;
  };
  std::deque<HeldPose> held_;
  void write_pose(const RevisedEstimate& e);
  void write_held();
  long cloud_count_offset_ = 0;
  int cloud_step_ = 1;
  size_t cloud_points_ = 0;

  bool live_ = false;
  int64_t frame_queue_full_ = 0, frame_unpaired_ = 0, queue_full_ = 0, unpaired_ = 0;
  std::vector<int64_t> cam_queue_full_, cam_unpaired_, cam_captured_;

  // Run totals for summary.json (no per-frame results are kept).
  size_t frames_ = 0, since_summary_ = 0;
  int keyframes_ = 0, keyframes_written_ = 0, lost_ = 0, reinit_ = 0, weak_ = 0;
  std::vector<double> total_ms_;
  std::map<std::string, std::vector<double>> stage_ms_;
  std::map<std::string, double> counters_total_;
};

// A progress bar on a terminal (frames, fps, ETA, status); plain lines every few seconds
// otherwise. total 0: a live run of unknown length (frames and fps, no bar or ETA).
class Progress {
 public:
  Progress(size_t total, bool terminal, bool quiet);
  void update(size_t done, const char* status);
  void done();
  // Shown after the status from the next update on (a live run's drop counts).
  void set_note(std::string note) { note_ = std::move(note); }

 private:
  size_t total_;
  bool terminal_, quiet_;
  std::string note_;
  double start_ms_, last_ms_ = -1e18;
  std::map<std::string, int> statuses_;
};

}  // namespace flexvo::cli
