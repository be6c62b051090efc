// Writers for the outputs of `flexvo run`.
#include "tools/run_outputs.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>

#include "runtime/error.h"
#include "tools/bench_util.h"
#include "vo/pfm.h"
#include "vo/trajectory_io.h"

namespace flexvo::cli {
namespace {

std::string frame_name(int index) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%06d", index);
  return buf;
}

// Colour preview of an inverse depth map: near = warm, far = cool, no estimate = black.
cv::Mat preview(const cv::Mat& idepth) {
  std::vector<float> vals;
  for (int y = 0; y < idepth.rows; ++y)
    for (int x = 0; x < idepth.cols; ++x) {
      const float v = idepth.at<float>(y, x);
      if (std::isfinite(v) && v > 0) vals.push_back(v);
    }
  float hi = 1.0f;
  if (!vals.empty()) {
    std::nth_element(vals.begin(), vals.begin() + vals.size() * 98 / 100, vals.end());
    hi = vals[vals.size() * 98 / 100];
  }
  cv::Mat grey(idepth.size(), CV_8UC1, cv::Scalar(0)), mask(idepth.size(), CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < idepth.rows; ++y)
    for (int x = 0; x < idepth.cols; ++x) {
      const float v = idepth.at<float>(y, x);
      if (std::isfinite(v) && v > 0) {
        grey.at<uint8_t>(y, x) = uint8_t(std::clamp(v / hi, 0.0f, 1.0f) * 255.0f);
        mask.at<uint8_t>(y, x) = 255;
      }
    }
  cv::Mat colour;
  cv::applyColorMap(grey, colour, cv::COLORMAP_TURBO);
  cv::Mat out(idepth.size(), CV_8UC3, cv::Scalar(0, 0, 0));
  colour.copyTo(out, mask);
  return out;
}

}  // namespace

RunWriter::RunWriter(const std::filesystem::path& dir, const Rig& rig) : dir_(dir), rig_(rig) {
  std::error_code ec;
  std::filesystem::create_directories(dir / "keyframes", ec);
  if (ec) throw Error(dir.string() + ": cannot create the output folder: " + ec.message());
  // Keyframe maps of an earlier run into the same folder would be evaluated with this run's:
  // remove them (only the files this writer makes).
  size_t stale = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir / "keyframes", ec)) {
    const std::string name = entry.path().filename().string();
    const bool ours = name.ends_with("_invdepth.pfm") || name.ends_with("_invdepth.png");
    if (ours && std::filesystem::remove(entry.path(), ec)) ++stale;
  }
  if (stale > 0)
    std::cerr << "note: removed " << stale << " keyframe files of an earlier run from "
              << (dir / "keyframes").string() << "\n";
  frames_jsonl_.open(dir / "frames.jsonl");
  if (!frames_jsonl_)
    throw Error((dir / "frames.jsonl").string() + ": cannot open for writing (is the folder writable?)");
}

void RunWriter::add_frame(int index, const OdometryResult& r) {
  rows_.push_back({index, r});
  nlohmann::json j;
  j["frame"] = index;
  j["timestamp"] = double(r.timestamp_ns) * 1e-9;
  j["status"] = odometry_status_name(r.status);
  j["keyframe"] = r.is_keyframe;
  j["keyframe_id"] = r.keyframe_id;
  j["iterations"] = r.iterations;
  j["residual_rms"] = r.residual_rms;
  j["valid_share"] = r.valid_share;
  j["ms"] = r.times.ms;
  j["ms"]["total"] = r.total_ms;
  frames_jsonl_ << j.dump() << "\n";
  frames_jsonl_.flush();
}

void RunWriter::on_keyframe(const KeyframeEvent& e) {
  const Eigen::Isometry3d world_from_rig = world_from_start_ * e.world_from_rig;
  for (int c = 0; c < rig_.num_cameras(); ++c) {
    const std::string stem = frame_name(e.frame_index) + "_cam" + std::to_string(c);
    write_pfm(dir_ / "keyframes" / (stem + "_invdepth.pfm"), e.inverse_depth[c]);
    if (!cv::imwrite((dir_ / "keyframes" / (stem + "_invdepth.png")).string(), preview(e.inverse_depth[c])))
      throw Error((dir_ / "keyframes" / (stem + "_invdepth.png")).string() + ": cannot write");
    const auto& cam = rig_.cameras[c];
    const Eigen::Isometry3d world_from_cam = world_from_rig * e.cam_from_rig[c].inverse();
    const cv::Mat& d = e.inverse_depth[c];
    for (int y = 0; y < d.rows; ++y)
      for (int x = 0; x < d.cols; ++x) {
        const float v = d.at<float>(y, x);
        if (!(std::isfinite(v) && v > 0)) continue;
        const double z = 1.0 / v;
        const Eigen::Vector3d p = world_from_cam * Eigen::Vector3d((x - cam.cx) / cam.fx * z,
                                                                   (y - cam.cy) / cam.fy * z, z);
        cloud_.push_back({float(p.x()), float(p.y()), float(p.z()),
                          float(e.images[c].at<uint8_t>(y, x))});
      }
  }
  ++keyframes_written_;
}

void RunWriter::finish(bool complete, size_t frames_done) {
  if (finished_) return;
  finished_ = true;
  std::vector<StampedPose> tum;
  std::vector<Eigen::Isometry3d> kitti;
  for (const auto& row : rows_) {
    const Eigen::Isometry3d T = world_from_start_ * row.r.world_from_rig;
    tum.push_back({row.r.timestamp_ns, T});
    kitti.push_back(T);
  }
  write_tum_trajectory(dir_ / "trajectory_tum.txt", tum);
  write_kitti_poses(dir_ / "trajectory_kitti.txt", kitti);

  {
    std::ofstream csv(dir_ / "rig_params.csv");
    if (!csv) throw Error((dir_ / "rig_params.csv").string() + ": cannot open for writing");
    csv << "timestamp";
    for (const auto& n : param_names_) csv << "," << n;
    csv << "\n";
    char buf[64];
    for (const auto& row : rows_) {
      csv << format_seconds(row.r.timestamp_ns);
      for (int i = 0; i < row.r.rig_params.size(); ++i) {
        std::snprintf(buf, sizeof(buf), ",%.9g", row.r.rig_params[i] * 180.0 / M_PI);
        csv << buf;
      }
      csv << "\n";
    }
  }

  {
    std::ofstream ply(dir_ / "cloud.ply", std::ios::binary);
    if (!ply) throw Error((dir_ / "cloud.ply").string() + ": cannot open for writing");
    ply << "ply\nformat binary_little_endian 1.0\ncomment flexvo semi-dense keyframe points (world frame)\n"
        << "element vertex " << cloud_.size()
        << "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar intensity\nend_header\n";
    for (const auto& p : cloud_) {
      ply.write(reinterpret_cast<const char*>(p.data()), 3 * sizeof(float));
      const uint8_t i = uint8_t(std::clamp(p[3], 0.0f, 255.0f));
      ply.write(reinterpret_cast<const char*>(&i), 1);
    }
  }

  nlohmann::json s;
  s["complete"] = complete;
  s["frames"] = frames_done;
  int keyframes = 0, lost = 0, reinit = 0, weak = 0;
  std::map<std::string, std::vector<double>> stage;
  std::vector<double> total;
  for (const auto& row : rows_) {
    keyframes += row.r.is_keyframe;
    lost += row.r.status == OdometryStatus::kLost;
    reinit += row.r.status == OdometryStatus::kReinitialised;
    weak += row.r.status == OdometryStatus::kWeak;
    total.push_back(row.r.total_ms);
    for (const auto& [k, v] : row.r.times.ms) stage[k].push_back(v);
  }
  s["keyframes"] = keyframes;
  s["keyframes_written"] = keyframes_written_;
  s["lost"] = lost + reinit;
  s["reinitialised"] = reinit;
  s["weak"] = weak;
  s["device"] = device_;
  s["rig_model"] = rig_model_;
  s["rig_params"] = param_names_;
  const auto t = stats_of(total);
  s["ms_per_frame"] = {{"median", t.median}, {"p95", t.p95}};
  for (const auto& [k, v] : stage) {
    const auto st = stats_of(v);
    s["ms_per_stage"][k] = {{"median", st.median}, {"p95", st.p95}};
  }
  std::ofstream f(dir_ / "summary.json");
  if (!f) throw Error((dir_ / "summary.json").string() + ": cannot open for writing");
  f << s.dump(2) << "\n";
}

Progress::Progress(size_t total, bool terminal, bool quiet)
    : total_(total), terminal_(terminal), quiet_(quiet), start_ms_(now_ms()) {}

void Progress::update(size_t done, const char* status) {
  ++statuses_[status];
  if (quiet_) return;
  const double t = now_ms();
  const bool last = done == total_;
  if (!terminal_ && !last && t - last_ms_ < 5000) return;
  if (terminal_ && !last && t - last_ms_ < 100) return;
  last_ms_ = t;
  const double fps = done / std::max(1e-3, (t - start_ms_) / 1000.0);
  const double eta = fps > 0 ? (total_ - done) / fps : 0;
  if (terminal_) {
    const int width = 30;
    const int filled = int(width * double(done) / std::max<size_t>(1, total_));
    std::fprintf(stderr, "\r[%.*s%*s] %zu/%zu  %.1f fps  ETA %.0f s  %-14s", filled,
                 "##############################", width - filled, "", done, total_, fps, eta,
                 status);
  } else {
    std::fprintf(stderr, "frame %zu/%zu  %.1f fps  ETA %.0f s  status %s\n", done, total_, fps, eta,
                 status);
  }
  std::fflush(stderr);
}

void Progress::done() {
  if (quiet_) return;
  if (terminal_) std::fprintf(stderr, "\n");
  std::string line;
  for (const auto& [k, v] : statuses_) line += (line.empty() ? "" : ", ") + k + " " + std::to_string(v);
  std::fprintf(stderr, "statuses: %s\n", line.c_str());
}

}  // namespace flexvo::cli
