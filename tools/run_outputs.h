// Outputs of `flexvo run`: trajectories (TUM, KITTI), rig_params.csv, frames.jsonl, keyframe
// depth maps (PFM + colour preview), cloud.ply, summary.json; and the progress display.
#pragma once

#include <Eigen/Geometry>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "rigs/rig.h"
#include "vo/odometry.h"

namespace flexvo::cli {

class RunWriter : public OdometryObserver {
 public:
  // Creates `dir` (and keyframes/), failing with a clear error when it cannot be written.
  RunWriter(const std::filesystem::path& dir, const Rig& rig);

  void set_device(const std::string& name) { device_ = name; }
  // The (pinhole) rig the keyframe maps refer to; distorted inputs are undistorted first.
  void set_rig(const Rig& rig) { rig_ = rig; }
  void set_rig_model(const std::string& name) { rig_model_ = name; }
  void set_param_names(const std::vector<std::string>& names) { param_names_ = names; }
  void set_world_from_start(const Eigen::Isometry3d& T) { world_from_start_ = T; }

  void add_frame(int index, const OdometryResult& r);
  void on_keyframe(const KeyframeEvent& e) override;
  // Writes every file for the frames so far. complete=false marks summary.json as partial.
  void finish(bool complete, size_t frames_done);

 private:
  std::filesystem::path dir_;
  Rig rig_;
  std::string device_, rig_model_;
  std::vector<std::string> param_names_;
  Eigen::Isometry3d world_from_start_ = Eigen::Isometry3d::Identity();
  std::ofstream frames_jsonl_;
  struct Row {
    int index;
    OdometryResult r;
  };
  std::vector<Row> rows_;
  std::vector<std::array<float, 4>> cloud_;  // x y z intensity
  int keyframes_written_ = 0;
  bool finished_ = false;
};

// A progress bar on a terminal (frames, fps, ETA, status); plain lines every few seconds
// otherwise.
class Progress {
 public:
  Progress(size_t total, bool terminal, bool quiet);
  void update(size_t done, const char* status);
  void done();

 private:
  size_t total_;
  bool terminal_, quiet_;
  double start_ms_, last_ms_ = -1e18;
  std::map<std::string, int> statuses_;
};

}  // namespace flexvo::cli
