// Trajectory evaluation: Umeyama alignment, ATE, RPE, KITTI segment errors, drift, loop gap and
// rig parameter errors (definitions in vo/eval/eval.h).
#include "vo/eval/eval.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>
#include <tuple>

#include "rigs/rig_model.h"
#include "runtime/error.h"
#include "runtime/excerpt.h"

namespace flexvo {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

double rotation_angle(const Eigen::Matrix3d& r) {
  // The devkit's and TUM's acos of the clamped trace; fine at the error sizes of interest and
  // identical to the reference tools' numbers.
  const double c = std::clamp(0.5 * (r.trace() - 1.0), -1.0, 1.0);
  return std::acos(c);
}

// a^-1 b with b's translation and a's scaled by `scale` (the estimate's scale correction).
Eigen::Isometry3d relative(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double scale) {
  Eigen::Isometry3d as = a, bs = b;
  as.translation() *= scale;
  bs.translation() *= scale;
  return as.inverse() * bs;
}

// Smallest index j >= i with dist[j] - dist[i] >= delta (strictly greater when `strict`, as the
// devkit's lastFrameFromSegmentLength); -1 when the path ends first.
long first_beyond(const std::vector<double>& dist, size_t i, double delta, bool strict) {
  for (size_t j = i; j < dist.size(); ++j) {
    const double d = dist[j] - dist[i];
    if (strict ? d > delta : d >= delta) return static_cast<long>(j);
  }
  return -1;
}

// Largest value of the 1-2-5 series (from 0.01) that is at most `limit`; 0 when none.
double largest_125_at_most(double limit) {
  double best = 0;
  for (double decade = 0.01; decade <= limit; decade *= 10) {
    for (double m : {1.0, 2.0, 5.0}) {
      if (m * decade <= limit * (1 + 1e-12)) best = m * decade;
    }
  }
  return best;
}

std::string trim(const std::string& s) {
  const size_t b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const size_t e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::istringstream in(line);
  for (std::string tok; std::getline(in, tok, ',');) out.push_back(trim(tok));
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

}  // namespace

Alignment parse_alignment(const std::string& name, const std::string& field) {
  if (name == "none") return Alignment::kNone;
  if (name == "se3") return Alignment::kSe3;
  if (name == "sim3") return Alignment::kSim3;
  throw Error(field + ": unknown alignment '" + name + "' (expected se3, sim3 or none)");
}

const char* alignment_name(Alignment alignment) {
  switch (alignment) {
    case Alignment::kNone: return "none";
    case Alignment::kSe3: return "se3";
    case Alignment::kSim3: return "sim3";
  }
  return "?";
}

Eigen::Isometry3d Similarity3::apply(const Eigen::Isometry3d& world_est_from_body) const {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = rotation * world_est_from_body.linear();
  out.translation() = apply(Eigen::Vector3d(world_est_from_body.translation()));
  return out;
}

Similarity3 umeyama_alignment(const std::vector<Eigen::Vector3d>& est,
                              const std::vector<Eigen::Vector3d>& gt, Alignment alignment) {
  if (est.size() != gt.size()) {
    throw Error("alignment: " + std::to_string(est.size()) + " estimated positions but " +
                std::to_string(gt.size()) + " ground-truth positions (expected the same count)");
  }
  if (est.empty()) throw Error("alignment: no positions to align (expected at least one pair)");
  Similarity3 s;
  if (alignment == Alignment::kNone) return s;

  const double n = static_cast<double>(est.size());
  Eigen::Vector3d mean_est = Eigen::Vector3d::Zero(), mean_gt = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < est.size(); ++i) {
    mean_est += est[i];
    mean_gt += gt[i];
  }
  mean_est /= n;
  mean_gt /= n;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();  // (1/n) sum (gt - mean)(est - mean)^T
  double var_est = 0;
  for (size_t i = 0; i < est.size(); ++i) {
    const Eigen::Vector3d de = est[i] - mean_est;
    cov += (gt[i] - mean_gt) * de.transpose();
    var_est += de.squaredNorm();
  }
  cov /= n;
  var_est /= n;

  Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d sign(1, 1, 1);
  // A reflection is the best orthogonal fit for some point sets; Umeyama's S flips the
  // weakest axis to keep a rotation.
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) sign(2) = -1;
  s.rotation = svd.matrixU() * sign.asDiagonal() * svd.matrixV().transpose();
  if (alignment == Alignment::kSim3 && var_est > 1e-300) {
    s.scale = svd.singularValues().dot(sign) / var_est;
  }
  s.translation = mean_gt - s.scale * s.rotation * mean_est;
  return s;
}

AssociatedPoses associate_by_index(const std::vector<StampedPose>& gt,
                                   const std::vector<StampedPose>& est, const std::string& gt_name,
                                   const std::string& est_name) {
  if (gt.size() != est.size()) {
    throw Error(est_name + ": " + std::to_string(est.size()) + " poses, but " + gt_name +
                " has " + std::to_string(gt.size()) +
                " (expected the same count: poses without timestamps pair by index)");
  }
  if (gt.size() < 2) {
    throw Error(est_name + ": " + std::to_string(est.size()) +
                " poses (expected at least 2 to evaluate)");
  }
  AssociatedPoses out;
  out.gt_count = gt.size();
  out.est_count = est.size();
  for (size_t i = 0; i < gt.size(); ++i) {
    out.timestamps_ns.push_back(gt[i].timestamp_ns);
    out.gt.push_back(gt[i].pose);
    out.est.push_back(est[i].pose);
  }
  return out;
}

AssociatedPoses associate_by_time(const std::vector<StampedPose>& gt,
                                  const std::vector<StampedPose>& est, int64_t max_diff_ns,
                                  const std::string& gt_name, const std::string& est_name) {
  // Candidate pairs within the tolerance, closest first, each pose used once (associate.py).
  std::vector<std::tuple<int64_t, size_t, size_t>> candidates;
  for (size_t e = 0; e < est.size(); ++e) {
    const int64_t t = est[e].timestamp_ns;
    auto it = std::lower_bound(gt.begin(), gt.end(), t - max_diff_ns,
                               [](const StampedPose& p, int64_t v) { return p.timestamp_ns < v; });
    for (; it != gt.end() && it->timestamp_ns <= t + max_diff_ns; ++it) {
      candidates.emplace_back(std::llabs(it->timestamp_ns - t),
                              static_cast<size_t>(it - gt.begin()), e);
    }
  }
  std::sort(candidates.begin(), candidates.end());
  std::vector<long> est_of_gt(gt.size(), -1);
  std::vector<bool> est_used(est.size(), false);
  for (const auto& [diff, g, e] : candidates) {
    if (est_of_gt[g] >= 0 || est_used[e]) continue;
    est_of_gt[g] = static_cast<long>(e);
    est_used[e] = true;
  }
  AssociatedPoses out;
  out.gt_count = gt.size();
  out.est_count = est.size();
  for (size_t g = 0; g < gt.size(); ++g) {
    if (est_of_gt[g] < 0) continue;
    out.timestamps_ns.push_back(gt[g].timestamp_ns);
    out.gt.push_back(gt[g].pose);
    out.est.push_back(est[est_of_gt[g]].pose);
  }
  if (out.gt.size() < 2) {
    std::ostringstream s;
    s << est_name << ": only " << out.gt.size() << " of " << est.size()
      << " poses have a ground-truth pose in " << gt_name << " within " << max_diff_ns * 1e-9
      << " s (expected at least 2 matching timestamps)";
    throw Error(s.str());
  }
  return out;
}

std::vector<double> path_distances(const std::vector<Eigen::Isometry3d>& poses) {
  std::vector<double> d(poses.size(), 0.0);
  for (size_t i = 1; i < poses.size(); ++i)
    d[i] = d[i - 1] + (poses[i].translation() - poses[i - 1].translation()).norm();
  return d;
}

ErrorStats error_stats(const std::vector<double>& errors) {
  ErrorStats s;
  s.count = errors.size();
  if (errors.empty()) return s;
  double sum = 0, sq = 0;
  for (double e : errors) {
    sum += e;
    sq += e * e;
    s.max = std::max(s.max, e);
  }
  const double n = static_cast<double>(errors.size());
  s.mean = sum / n;
  s.rmse = std::sqrt(sq / n);
  std::vector<double> sorted = errors;
  std::sort(sorted.begin(), sorted.end());
  const size_t m = sorted.size() / 2;
  s.median = sorted.size() % 2 ? sorted[m] : 0.5 * (sorted[m - 1] + sorted[m]);
  return s;
}

RpeResult relative_pose_error(const std::vector<Eigen::Isometry3d>& gt,
                              const std::vector<Eigen::Isometry3d>& est, double delta_m,
                              double est_scale) {
  RpeResult r;
  const std::vector<double> dist = path_distances(gt);
  std::vector<double> rot;
  for (size_t i = 0; i + 1 < gt.size(); ++i) {
    const long j = delta_m > 0 ? first_beyond(dist, i, delta_m, false) : static_cast<long>(i + 1);
    if (j < 0) break;  // later starts cannot reach delta either
    const Eigen::Isometry3d error =
        relative(gt[i], gt[j], 1.0).inverse() * relative(est[i], est[j], est_scale);
    r.translation_errors_m.push_back(error.translation().norm());
    rot.push_back(rotation_angle(error.linear()) * kRadToDeg);
  }
  r.translation_m = error_stats(r.translation_errors_m);
  r.rotation_deg = error_stats(rot);
  return r;
}

std::vector<double> kitti_segment_lengths(double path_length_m) {
  std::vector<double> lengths;
  const double base = path_length_m >= 800 ? 100.0 : largest_125_at_most(path_length_m / 8);
  if (base <= 0) return lengths;
  // Rounded so that 3 x 0.1 reads 0.3 in reports.
  for (int k = 1; k <= 8; ++k) lengths.push_back(std::round(base * k * 1e9) / 1e9);
  return lengths;
}

KittiErrors kitti_segment_errors(const std::vector<Eigen::Isometry3d>& gt,
                                 const std::vector<Eigen::Isometry3d>& est,
                                 const std::vector<double>& lengths_m, int step_frames,
                                 double est_scale) {
  KittiErrors k;
  k.step_frames = std::max(1, step_frames);
  const std::vector<double> dist = path_distances(gt);
  double t_sum = 0, r_sum = 0;
  for (double len : lengths_m) {
    SegmentErrors seg;
    seg.length_m = len;
    double t_len = 0, r_len = 0;
    for (size_t first = 0; first < gt.size(); first += k.step_frames) {
      const long last = first_beyond(dist, first, len, true);
      if (last < 0) continue;
      const Eigen::Isometry3d error =
          relative(est[first], est[last], est_scale).inverse() * relative(gt[first], gt[last], 1.0);
      t_len += error.translation().norm() / len;
      r_len += rotation_angle(error.linear()) / len;
      ++seg.count;
    }
    if (seg.count == 0) continue;
    seg.t_err_percent = 100.0 * t_len / seg.count;
    seg.r_err_deg_per_m = kRadToDeg * r_len / seg.count;
    t_sum += t_len;
    r_sum += r_len;
    k.count += seg.count;
    k.per_length.push_back(seg);
  }
  if (k.count) {
    k.t_err_percent = 100.0 * t_sum / k.count;
    k.r_err_deg_per_m = kRadToDeg * r_sum / k.count;
  }
  return k;
}

TrajectoryEval evaluate_trajectory(const AssociatedPoses& poses, const EvalOptions& options) {
  if (poses.gt.size() != poses.est.size() || poses.gt.size() < 2) {
    throw Error("evaluation: " + std::to_string(poses.est.size()) + " estimated and " +
                std::to_string(poses.gt.size()) +
                " ground-truth poses (expected the same count, at least 2)");
  }
  TrajectoryEval ev;
  ev.alignment = options.alignment;
  ev.frames = poses.gt.size();
  std::vector<Eigen::Vector3d> est_pos, gt_pos;
  for (size_t i = 0; i < ev.frames; ++i) {
    est_pos.push_back(poses.est[i].translation());
    gt_pos.push_back(poses.gt[i].translation());
  }
  ev.gt_from_est = umeyama_alignment(est_pos, gt_pos, options.alignment);
  const double scale = ev.gt_from_est.scale;
  for (size_t i = 0; i < ev.frames; ++i) {
    ev.est_aligned.push_back(ev.gt_from_est.apply(est_pos[i]));
    ev.ate_errors_m.push_back((ev.est_aligned.back() - gt_pos[i]).norm());
  }
  ev.ate_m = error_stats(ev.ate_errors_m);

  const std::vector<double> dist = path_distances(poses.gt);
  ev.path_length_m = dist.back();

  ev.rpe_frame = relative_pose_error(poses.gt, poses.est, 0.0, scale);
  ev.rpe_delta_m = options.rpe_delta_m > 0 ? options.rpe_delta_m
                                           : largest_125_at_most(0.1 * ev.path_length_m);
  if (ev.rpe_delta_m > 0)
    ev.rpe_distance = relative_pose_error(poses.gt, poses.est, ev.rpe_delta_m, scale);

  const std::vector<double> lengths = options.kitti_lengths_m.empty()
                                          ? kitti_segment_lengths(ev.path_length_m)
                                          : options.kitti_lengths_m;
  const int step = ev.frames < 200 ? 1 : options.kitti_step_frames;
  ev.kitti = kitti_segment_errors(poses.gt, poses.est, lengths, step, scale);

  if (ev.path_length_m > 0) {
    const Eigen::Isometry3d est_end =
        poses.gt.front() * relative(poses.est.front(), poses.est.back(), scale);
    ev.drift_percent =
        100.0 * (est_end.translation() - poses.gt.back().translation()).norm() / ev.path_length_m;
    const double gt_gap = (poses.gt.back().translation() - poses.gt.front().translation()).norm();
    ev.is_loop = gt_gap <= 0.01 * ev.path_length_m;
    if (ev.is_loop) {
      const double est_gap =
          scale * (poses.est.back().translation() - poses.est.front().translation()).norm();
      ev.loop_gap_percent = 100.0 * est_gap / ev.path_length_m;
    }
  }
  return ev;
}

ParamTable read_param_table(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(path.string() + ": cannot open rig parameter table (missing or unreadable)");
  ParamTable table;
  std::vector<size_t> sigma_of;  // per sigma column: the index of its parameter in names
  std::string line;
  int n = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++n;
    const std::string at = path.string() + ":" + std::to_string(n);
    if (trim(line).empty() || trim(line)[0] == '#') continue;
    const std::vector<std::string> cols = split_csv(line);
    if (!header) {
      if (cols.empty() || cols[0] != "timestamp") {
        throw Error(at + ": expected the header 'timestamp,<name>,...', found '" + trim(line) +
                    "'");
      }
      for (size_t c = 1; c < cols.size(); ++c) {
        if (cols[c].empty()) throw Error(at + ": column " + std::to_string(c + 1) + " has no name");
        const std::string& name = cols[c];
        const auto value = name.ends_with("_sigma")
                               ? std::find(table.names.begin(), table.names.end(),
                                           name.substr(0, name.size() - 6))
                               : table.names.end();
        if (value != table.names.end()) {
          sigma_of.push_back(static_cast<size_t>(value - table.names.begin()));
        } else {
          if (!sigma_of.empty())
            throw Error(at + ": column " + name + ": expected only <name>_sigma columns after "
                        "the first sigma column");
          table.names.push_back(name);
        }
      }
      header = true;
      continue;
    }
    const size_t expected = table.names.size() + sigma_of.size() + 1;
    if (cols.size() != expected) {
      throw Error(at + ": expected " + std::to_string(expected) +
                  " comma-separated values (timestamp and one per parameter" +
                  (sigma_of.empty() ? "" : " and sigma") + "), found " +
                  std::to_string(cols.size()));
    }
    table.timestamps_ns.push_back(parse_seconds_ns(cols[0], at + " column timestamp"));
    if (table.timestamps_ns.size() >= 2 &&
        table.timestamps_ns.back() <= table.timestamps_ns[table.timestamps_ns.size() - 2]) {
      throw Error(at + ": timestamp goes backwards or repeats (expected increasing timestamps)");
    }
    std::vector<double> row;
    for (size_t c = 1; c <= table.names.size(); ++c) {
      char* end = nullptr;
      const double v = std::strtod(cols[c].c_str(), &end);
      if (cols[c].empty() || end != cols[c].c_str() + cols[c].size() || !std::isfinite(v)) {
        throw Error(at + " column " + table.names[c - 1] + ": expected a number (degrees), found '" +
                    printable_excerpt(cols[c]) + "'");
      }
      row.push_back(v);
    }
    table.rows.push_back(std::move(row));
    if (sigma_of.empty()) continue;
    std::vector<double> sigma(table.names.size(), std::numeric_limits<double>::quiet_NaN());
    for (size_t k = 0; k < sigma_of.size(); ++k) {
      const std::string& t = cols[1 + table.names.size() + k];
      if (t.empty()) continue;
      char* end = nullptr;
      const double v = std::strtod(t.c_str(), &end);
      if (end != t.c_str() + t.size() || !std::isfinite(v) || v < 0) {
        throw Error(at + " column " + table.names[sigma_of[k]] +
                    "_sigma: expected a non-negative number (degrees) or nothing, found '" +
                    printable_excerpt(t) + "'");
      }
      sigma[sigma_of[k]] = v;
    }
    table.sigma_rows.push_back(std::move(sigma));
  }
  if (!header) throw Error(path.string() + ": empty (expected the header 'timestamp,<name>,...')");
  return table;
}

void write_param_table(const std::filesystem::path& path, const ParamTable& table) {
  std::ofstream out(path);
  if (!out) throw Error(path.string() + ": cannot create rig parameter table");
  const bool sigma = !table.sigma_rows.empty();
  out << "timestamp";
  for (const auto& name : table.names) out << "," << name;
  if (sigma)
    for (const auto& name : table.names) out << "," << name << "_sigma";
  out << "\n";
  char buf[64];
  for (size_t i = 0; i < table.rows.size(); ++i) {
    out << format_seconds(table.timestamps_ns[i]);
    for (double v : table.rows[i]) {
      std::snprintf(buf, sizeof(buf), ",%.9g", v);
      out << buf;
    }
    if (sigma)
      for (double v : table.sigma_rows.at(i)) {
        if (std::isfinite(v)) std::snprintf(buf, sizeof(buf), ",%.9g", v);
        else std::snprintf(buf, sizeof(buf), ",");
        out << buf;
      }
    out << "\n";
  }
  if (!out) throw Error(path.string() + ": write failed");
}

namespace {
// The estimated row nearest in time to t, within max_diff_ns; -1 if none.
long nearest_row(const ParamTable& est, int64_t t, int64_t max_diff_ns) {
  auto it = std::lower_bound(est.timestamps_ns.begin(), est.timestamps_ns.end(), t);
  long best = -1;
  int64_t best_diff = max_diff_ns + 1;
  for (auto c : {it, it == est.timestamps_ns.begin() ? it : it - 1}) {
    if (c == est.timestamps_ns.end()) continue;
    const int64_t d = std::llabs(*c - t);
    if (d < best_diff) {
      best_diff = d;
      best = static_cast<long>(c - est.timestamps_ns.begin());
    }
  }
  return best;
}

Eigen::VectorXd radians(const std::vector<double>& deg) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(deg.size()));
  for (size_t k = 0; k < deg.size(); ++k) v[static_cast<Eigen::Index>(k)] = deg[k] * M_PI / 180.0;
  return v;
}
}  // namespace

RelativeRotationEval evaluate_relative_rotations(const ParamTable& est, const ParamTable& gt,
                                                 const std::string& gt_model, const Rig& rig,
                                                 int64_t max_diff_ns) {
  RelativeRotationEval ev;
  if (rig.num_cameras() < 2) return ev;
  const auto truth = make_rig_model(gt_model, rig);
  std::unique_ptr<RigModel> model;
  for (const std::string& name : rig_model_names()) {
    try {
      auto m = make_rig_model(name, rig);
      if (m->param_names() == est.names) {
        model = std::move(m);
        ev.est_model = name;
        break;
      }
    } catch (const Error&) {  // a model that does not fit this rig
    }
  }
  if (!model) return ev;
  const auto relative = [&](const RigModel& m, const Eigen::VectorXd& th, int c) {
    return Eigen::Matrix3d((m.cam_from_rig(c, th) * m.cam_from_rig(0, th).inverse()).linear());
  };
  std::vector<double> sq(static_cast<size_t>(rig.num_cameras()), 0.0);
  for (size_t g = 0; g < gt.rows.size(); ++g) {
    const long best = nearest_row(est, gt.timestamps_ns[g], max_diff_ns);
    if (best < 0) continue;
    const Eigen::VectorXd th_gt = radians(gt.rows[g]), th_est = radians(est.rows[best]);
    for (int c = 1; c < rig.num_cameras(); ++c) {
      const Eigen::AngleAxisd d(relative(*model, th_est, c) *
                                relative(*truth, th_gt, c).transpose());
      sq[c] += d.angle() * d.angle();
    }
    ++ev.frames;
  }
  if (ev.frames == 0) return ev;
  for (int c = 1; c < rig.num_cameras(); ++c)
    ev.rmse_deg[rig.cameras[c].name] = std::sqrt(sq[c] / double(ev.frames)) * 180.0 / M_PI;
  return ev;
}

ParamEval evaluate_rig_params(const ParamTable& est, const ParamTable& gt, int64_t max_diff_ns) {
  ParamEval ev;
  std::vector<long> est_col(gt.names.size(), -1);
  for (size_t k = 0; k < gt.names.size(); ++k) {
    const auto it = std::find(est.names.begin(), est.names.end(), gt.names[k]);
    if (it == est.names.end()) {
      ev.assumed_rest.push_back(gt.names[k]);
    } else {
      est_col[k] = static_cast<long>(it - est.names.begin());
    }
  }
  std::vector<double> sq(gt.names.size(), 0.0);
  for (size_t g = 0; g < gt.rows.size(); ++g) {
    const long best = nearest_row(est, gt.timestamps_ns[g], max_diff_ns);
    if (best < 0) continue;
    for (size_t k = 0; k < gt.names.size(); ++k) {
      const double e = est_col[k] >= 0 ? est.rows[best][est_col[k]] : 0.0;
      sq[k] += (e - gt.rows[g][k]) * (e - gt.rows[g][k]);
    }
    ++ev.frames;
  }
  if (ev.frames == 0 && !gt.rows.empty()) {
    throw Error("rig parameters: no estimated row has a ground-truth row within " +
                std::to_string(max_diff_ns * 1e-9) + " s (expected matching timestamps)");
  }
  for (size_t k = 0; k < gt.names.size(); ++k)
    ev.rmse_deg[gt.names[k]] = ev.frames ? std::sqrt(sq[k] / ev.frames) : 0.0;
  return ev;
}

}  // namespace flexvo
