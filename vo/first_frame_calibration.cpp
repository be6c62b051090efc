// First-frame calibration: ZNCC matches of the static pairs near their rest epipolar lines
// (shaders/stereo_match.comp), and the rig parameters (pan excepted) fitted to the matches'
// epipolar distance.
#include "vo/first_frame_calibration.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "runtime/error.h"
#include "vo/packed_pose.h"

namespace flexvo {

static_assert(sizeof(gpu::StereoMatchCell) == 32);
static_assert(sizeof(gpu::StereoMatchParams) == 116);

int stereo_match_cells(int size, int cell) {
  int n = 0;
  for (int c = STEREO_MATCH_RADIUS + 1; c + cell < size - STEREO_MATCH_RADIUS - 1; c += cell) ++n;
  return n;
}

int stereo_match_cell(int width, int height) {
  int cell = STEREO_MATCH_CELL;
  while (cell > 4 && stereo_match_cells(width, cell) * stereo_match_cells(height, cell) < 128)
    cell /= 2;
  return cell;
}

StaticPairMatcher::StaticPairMatcher(vk::Context& ctx)
    : ctx_(ctx),
      kernel_(ctx, {"stereo_match", STEREO_MATCH_BINDINGS, sizeof(gpu::StereoMatchParams),
                    {32, 1, 1}, {}}),
      stream_(ctx) {}

std::vector<StereoMatch> StaticPairMatcher::match(const GpuFrame& frame, const RigModel& model,
                                                  const std::vector<CameraPair>& pairs,
                                                  const Eigen::VectorXd& theta0,
                                                  std::vector<gpu::StereoMatchCell>* cells) {
  struct Dispatched {
    int i, j;
    size_t first;
    uint32_t count;
  };
  std::vector<Dispatched> jobs;
  std::vector<gpu::StereoMatchParams> params;
  size_t total = 0;
  for (const auto& pr : pairs) {
    const int i = pr.key_cam, j = pr.frame_cam;
    if (i == j) continue;
    const PinholeLevel &ki = frame.intrinsics(i)[0], &kj = frame.intrinsics(j)[0];
    if (frame.pyramid(i).offsets.at(0) != 0 || frame.pyramid(j).offsets.at(0) != 0)
      throw Error("StaticPairMatcher: level 0 must start its pyramid buffer");
    gpu::StereoMatchParams prm{};
    prm.other_from_key =
        pack_pose(model.cam_from_rig(j, theta0) * model.cam_from_rig(i, theta0).inverse());
    prm.key_fx = float(ki.fx), prm.key_fy = float(ki.fy);
    prm.key_cx = float(ki.cx), prm.key_cy = float(ki.cy);
    prm.other_fx = float(kj.fx), prm.other_fy = float(kj.fy);
    prm.other_cx = float(kj.cx), prm.other_cy = float(kj.cy);
    prm.key_width = ki.width, prm.key_height = ki.height;
    prm.other_width = kj.width, prm.other_height = kj.height;
    prm.cell = uint32_t(stereo_match_cell(int(ki.width), int(ki.height)));
    prm.cells_x = uint32_t(stereo_match_cells(int(ki.width), int(prm.cell)));
    prm.cells_y = uint32_t(stereo_match_cells(int(ki.height), int(prm.cell)));
    prm.max_along = std::max(8, int(kj.width) / 3);
    const uint32_t n = prm.cells_x * prm.cells_y;
    if (n == 0) continue;
    prm.out_offset = uint32_t(total);
    jobs.push_back({i, j, total, n});
    params.push_back(prm);
    total += n;
  }
  std::vector<StereoMatch> matches;
  if (cells) cells->clear();
  if (total == 0) return matches;
  if (out_.size() < total * sizeof(gpu::StereoMatchCell))
    out_ = vk::Buffer(ctx_, total * sizeof(gpu::StereoMatchCell));
  stream_.begin_stage("stereo_match");
  for (size_t k = 0; k < jobs.size(); ++k) {
    // Each pair writes its own range of the output: the dispatches are independent.
    stream_.dispatch_concurrent(
        kernel_,
        {{STEREO_MATCH_KEY, &frame.pyramid(jobs[k].i).intensity},
         {STEREO_MATCH_OTHER, &frame.pyramid(jobs[k].j).intensity},
         {STEREO_MATCH_OUT, &out_}},
        params[k], kernel_.groups_for(jobs[k].count));
  }
  stream_.end_stage();
  stream_.submit_and_wait();
  const auto all = out_.download_vector<gpu::StereoMatchCell>(total);
  for (const auto& job : jobs) {
    const PinholeLevel &ki = frame.intrinsics(job.i)[0], &kj = frame.intrinsics(job.j)[0];
    for (uint32_t c = 0; c < job.count; ++c) {
      const auto& m = all[job.first + c];
      if (cells) cells->push_back(m);
      if (!m.valid) continue;
      matches.push_back({job.i, job.j,
                         Eigen::Vector3d((m.key_x - ki.cx) / ki.fx, (m.key_y - ki.cy) / ki.fy, 1.0),
                         Eigen::Vector3d((m.other_x - kj.cx) / kj.fx,
                                         (m.other_y - kj.cy) / kj.fy, 1.0)});
    }
  }
  return matches;
}

Eigen::VectorXd fit_static_params(const std::vector<StereoMatch>& matches, const RigModel& model,
                                  const std::vector<double>& fx, const Eigen::VectorXd& theta0) {
  const int k = model.num_params();
  if (k == 0 || matches.size() < 30) return theta0;
  auto residuals = [&](const Eigen::VectorXd& th) {
    Eigen::VectorXd r(matches.size());
    std::vector<Eigen::Isometry3d> cfr;
    for (int c = 0; c < int(fx.size()); ++c) cfr.push_back(model.cam_from_rig(c, th));
    for (size_t m = 0; m < matches.size(); ++m) {
      const auto& mt = matches[m];
      const Eigen::Isometry3d T = cfr[mt.j] * cfr[mt.i].inverse();
      const Eigen::Vector3d t = T.translation();
      Eigen::Matrix3d tx;
      tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
      const Eigen::Vector3d l = tx * T.linear() * mt.xi;
      r[m] = mt.xj.dot(l) / std::max(1e-12, l.head<2>().norm()) * fx[mt.j];
    }
    return r;
  };
  const double prior_sigma = 1.0 * M_PI / 180.0, px_sigma = 0.5, huber = 1.0;
  const std::vector<std::string> names = model.param_names();
  // The pan direction needs a hold of its own only where it is not a parameter held by name.
  const Eigen::VectorXd pan = model.pan_direction();
  bool hold_direction = pan.size() == k;
  for (int p = 0; hold_direction && p < k; ++p)
    if (pan[p] != 0.0 && names[p].find("pan") != std::string::npos) hold_direction = false;
  Eigen::VectorXd th = theta0;
  for (int it = 0; it < 15; ++it) {
    const Eigen::VectorXd r = residuals(th);
    Eigen::MatrixXd J(r.size(), k);
    for (int p = 0; p < k; ++p) {
      Eigen::VectorXd a = th, b = th;
      a[p] += 1e-6, b[p] -= 1e-6;
      J.col(p) = (residuals(a) - residuals(b)) / 2e-6;
    }
    Eigen::MatrixXd H = Eigen::MatrixXd::Identity(k, k) / (prior_sigma * prior_sigma);
    Eigen::VectorXd g = (th - theta0) / (prior_sigma * prior_sigma);
    for (int m = 0; m < r.size(); ++m) {
      const double w = (std::abs(r[m]) <= huber ? 1.0 : huber / std::abs(r[m])) / (px_sigma * px_sigma);
      H += w * J.row(m).transpose() * J.row(m);
      g += w * J.row(m).transpose() * r[m];
    }
    // Pan (rotation about the axis orthogonal to the baseline and the viewing direction) moves
    // matches along the epipolar lines, i.e. it trades against the absolute depth scale; static
    // stereo cannot tell it apart (fitted freely it came out 0.07 deg off on paper-720p, a 4.5%
    // depth scale error), so it stays at theta0, the calibration.
    // The model's pan direction (free_rotation: a combination of camera 1's rotations) is
    // held the same way, by solving for the step orthogonal to it.
    for (int p = 0; p < k; ++p)
      if (names[p].find("pan") != std::string::npos) {
        H.row(p).setZero(), H.col(p).setZero(), H(p, p) = 1.0, g[p] = 0.0;
      }
    if (hold_direction) {
      const Eigen::MatrixXd along = pan * pan.transpose() / pan.squaredNorm();
      const Eigen::MatrixXd P = Eigen::MatrixXd::Identity(k, k) - along;
      H = P * H * P + along;
      g = P * g;
    }
    const Eigen::VectorXd d = H.ldlt().solve(-g);
    if (!d.allFinite()) return theta0;
    th += d;
    if (d.lpNorm<Eigen::Infinity>() < 1e-7) break;
  }
  return th.allFinite() ? th : theta0;
}

}  // namespace flexvo
