// `flexvo run --view` (see live_view.h).
#include "tools/view/live_view.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "tools/view/run_view.h"
#include "tools/view/view_server.h"

namespace flexvo::view {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {
constexpr double kRadToDeg = 180.0 / M_PI;

std::vector<double> degrees(const Eigen::VectorXd& v) {
  std::vector<double> out(size_t(v.size()));
  for (Eigen::Index i = 0; i < v.size(); ++i) out[size_t(i)] = v[i] * kRadToDeg;
  return out;
}
}  // namespace

LiveView::LiveView(std::filesystem::path out, OdometryObserver* next,
                   std::function<size_t()> cloud_points)
    : out_(std::move(out)), next_(next), cloud_points_(std::move(cloud_points)) {}

LiveView::~LiveView() = default;

int LiveView::start(int port) {
  const std::filesystem::path dir = out_;
  server_ = std::make_unique<ViewServer>(
      dir,
      [dir] {
        LoadOptions o;
        o.live = true;
        o.inline_data = false;
        return load_run(dir, o).dump();
      },
      true);
  // A keyframe's points and previews go with its event, read from the files as it is sent:
  // after the run's end the page needs nothing more from the server.
  server_->set_expand([dir](const std::string& event, const std::string& data) {
    if (event != "keyframe") return data;
    json k = json::parse(data);
    k["cloud"] = base64(read_cloud_range(dir / "cloud.ply", k["points"][0], k["points"][1]));
    for (auto& image : k["images"]) {
      std::ifstream in(dir / "keyframes" / fs::path(image.get<std::string>()).filename(),
                       std::ios::binary);
      std::ostringstream bytes;
      bytes << in.rdbuf();
      if (in) image = "data:image/png;base64," + base64(bytes.str());
    }
    return k.dump();
  });
  return server_->start(port, "--view");
}

void LiveView::on_keyframe(const KeyframeEvent& e) {
  if (next_) next_->on_keyframe(e);
}

void LiveView::keyframe_written(const KeyframeEvent& e, size_t from, size_t to) {
  if (!server_ || !model_) return;
  char stem[32];
  json images = json::array();
  for (int c = 0; c < rig_.num_cameras(); ++c) {
    std::snprintf(stem, sizeof(stem), "%06d_cam%d", e.frame_index, c);
    images.push_back(std::string("api/file/keyframes/") + stem + "_invdepth.png");
  }
  json k = {{"frame", e.frame_index},
            {"p", pose_json(world_from_start_ * e.world_from_rig)},
            {"cams", cameras_json(rig_, *model_, e.rig_params)},
            {"points", {from, to}},
            {"images", images}};
  server_->publish("keyframe", k.dump());
}

void LiveView::frame(int index, const OdometryResult& r) {
  ++frames_;
  if (!server_) return;
  // As the writer holds a provisional frame's trajectory line (the page's snapshot of the folder
  // and the events must agree), its event waits for the result that revises or confirms it and
  // then carries the revised pose and rig parameters; events go out in frame order.
  for (const auto& rv : r.revised)
    for (auto& h : held_)
      if (h.timestamp_ns == rv.timestamp_ns) {
        h.event["p"] = pose_json(world_from_start_ * rv.world_from_rig);
        h.event["params"] = degrees(rv.rig_params);
        h.final = true;
      }
  while (!held_.empty() && held_.front().final) {
    server_->publish("frame", held_.front().event.dump());
    held_.pop_front();
  }
  json f = {{"frame", index},
            {"t", double(r.timestamp_ns) * 1e-9},
            {"status", odometry_status_name(r.status)},
            {"keyframe", r.is_keyframe},
            {"ms", r.total_ms},
            {"iterations", r.iterations},
            {"residual_rms", r.residual_rms},
            {"valid_share", r.valid_share},
            {"p", pose_json(world_from_start_ * r.world_from_rig)},
            {"params", degrees(r.rig_params)},
            {"sigma", r.rig_params_sigma.size() == r.rig_params.size() && r.rig_params.size() > 0
                          ? json(degrees(r.rig_params_sigma))
                          : json(nullptr)}};
  if (r.provisional) {
    held_.push_back({r.timestamp_ns, std::move(f), false});
    return;
  }
  publish_held();  // (none: every provisional frame is listed before such a result)
  server_->publish("frame", f.dump());
}

void LiveView::publish_held() {
  for (const auto& h : held_) server_->publish("frame", h.event.dump());
  held_.clear();
}

void LiveView::end(const std::string& stopped) {
  if (!server_) return;
  publish_held();  // as the writer's finish writes them: as reported
  server_->publish("end", json{{"stopped", stopped}, {"frames", frames_},
                               {"points", cloud_points_()}, {"dropped", server_->dropped()}}
                              .dump());
  server_->stop();
}

size_t LiveView::dropped() const { return server_ ? server_->dropped() : 0; }

}  // namespace flexvo::view
