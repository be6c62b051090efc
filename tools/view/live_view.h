// `flexvo run --view`: the viewer's server on the run's --out folder while the run writes it,
// with every frame and keyframe pushed to the browsers as it is made (ViewServer's events).
// The work on the run's thread is one short JSON line per frame and keyframe; the page
// fetches a keyframe's points and previews itself (the server's threads read the files).
#pragma once

#include <deque>
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>

#include "rigs/rig.h"
#include "rigs/rig_model.h"
#include "vo/odometry.h"

namespace flexvo::view {

class ViewServer;

class LiveView : public OdometryObserver {
 public:
  // Keyframes go to `next` (the run's writer); the browsers hear of each once its files are
  // written (keyframe_written, which the writer calls); `cloud_points` counts the cloud's
  // points for the last event.
  LiveView(std::filesystem::path out, OdometryObserver* next, std::function<size_t()> cloud_points);
  ~LiveView() override;

  void set_rig(const Rig& pinhole_rig, const RigModel* model) {
    rig_ = pinhole_rig;
    model_ = model;
  }
  void set_world_from_start(const Eigen::Isometry3d& T) { world_from_start_ = T; }
  // Serves --out on 127.0.0.1:port (0: any free one); returns the port. Throws flexvo::Error
  // naming --view when it cannot listen.
  int start(int port);
  void on_keyframe(const KeyframeEvent& e) override;
  // A keyframe's files are written, with the cloud's points [from, to) (any thread).
  void keyframe_written(const KeyframeEvent& e, size_t from, size_t to);
  // A frame as the writer wrote it (after RunWriter::add_frame).
  void frame(int index, const OdometryResult& r);
  // The run stopped ("finished", "interrupted (SIGINT)", ...): the last event, then the
  // server's threads end.
  void end(const std::string& stopped);
  size_t dropped() const;

 private:
  std::filesystem::path out_;
  OdometryObserver* next_;
  std::function<size_t()> cloud_points_;
  Rig rig_;
  const RigModel* model_ = nullptr;
  Eigen::Isometry3d world_from_start_ = Eigen::Isometry3d::Identity();
  size_t frames_ = 0;
  // Provisional frames' events (OdometryResult::provisional) not published yet, oldest first.
  struct HeldFrame {
    int64_t timestamp_ns = 0;
    nlohmann::json event;
    bool final = false;
  };
  std::deque<HeldFrame> held_;
  void publish_held();
  std::unique_ptr<ViewServer> server_;
};

}  // namespace flexvo::view
