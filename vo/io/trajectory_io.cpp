// Trajectory readers and writers (KITTI, TUM, EuRoC CSV).
#include "vo/io/trajectory_io.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "runtime/error.h"
#include "runtime/excerpt.h"

namespace flexvo {
namespace {

// The largest whole number of seconds int64 nanoseconds hold (with any fraction).
constexpr int64_t kMaxWholeSeconds = 9'223'372'035;

// KITTI pose files print 6-7 significant digits; a rotation is accepted within this of
// orthonormal (KITTI's ground truth: 3e-7).
constexpr double kPoseRotationTolerance = 1e-4;

std::string where(const std::filesystem::path& path, int line) {
  return path.string() + ":" + std::to_string(line);
}

std::vector<double> split_numbers(const std::string& line, char sep, const std::string& at) {
  std::vector<double> values;
  std::string token;
  std::istringstream in(line);
  auto push = [&](const std::string& t) {
    size_t b = t.find_first_not_of(" \t\r"), e = t.find_last_not_of(" \t\r");
    if (b == std::string::npos) return;
    const std::string s = t.substr(b, e - b + 1);
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (end != s.c_str() + s.size())
      throw Error(at + ": expected a number, found '" + printable_excerpt(s) + "'");
    if (!std::isfinite(v))
      throw Error(at + ": expected a finite number, found '" + printable_excerpt(s) + "'");
    values.push_back(v);
  };
  if (sep == ' ') {
    while (in >> token) push(token);
  } else {
    while (std::getline(in, token, sep)) push(token);
  }
  return values;
}

std::ifstream open(const std::filesystem::path& path, const char* what) {
  std::ifstream in(path);
  if (!in) throw Error(path.string() + ": cannot open " + what + " (missing or unreadable)");
  return in;
}

bool skip(const std::string& line) {
  size_t b = line.find_first_not_of(" \t\r");
  return b == std::string::npos || line[b] == '#';
}

Eigen::Isometry3d from_tq(double tx, double ty, double tz, double qw, double qx, double qy,
                          double qz, const std::string& at) {
  Eigen::Quaterniond q(qw, qx, qy, qz);
  if (std::abs(q.norm() - 1.0) > 1e-3) {
    std::ostringstream s;
    s << at << ": quaternion norm is " << q.norm() << " (expected 1)";
    throw Error(s.str());
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(tx, ty, tz);
  return T;
}

void check_increasing(const std::vector<StampedPose>& poses, const std::string& at) {
  if (poses.size() >= 2 && poses.back().timestamp_ns <= poses[poses.size() - 2].timestamp_ns)
    throw Error(at + ": timestamp goes backwards or repeats (expected increasing timestamps)");
}

}  // namespace

int64_t parse_seconds_ns(const std::string& text, const std::string& at) {
  const std::string s = text;
  size_t i = 0;
  bool neg = false;
  if (i < s.size() && (s[i] == '-' || s[i] == '+')) neg = s[i++] == '-';
  int64_t whole = 0, frac = 0;
  int frac_digits = 0;
  bool digits = false, overflow = false;
  while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i]))) {
    // int64 nanoseconds hold up to 9223372036.854775807 s.
    if (whole > kMaxWholeSeconds / 10) overflow = true;
    else whole = whole * 10 + (s[i] - '0');
    ++i;
    digits = true;
  }
  if (i < s.size() && s[i] == '.') {
    ++i;
    while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i]))) {
      if (frac_digits < 9) {
        frac = frac * 10 + (s[i] - '0');
        ++frac_digits;
      }
      ++i;
      digits = true;
    }
  }
  const std::string range_error = at + ": expected a time in seconds within +-" +
                                  std::to_string(kMaxWholeSeconds) +
                                  " s (int64 nanoseconds), found '" + printable_excerpt(text) + "'";
  if (digits && i == s.size()) {
    for (int k = frac_digits; k < 9; ++k) frac *= 10;
    if (overflow || whole > kMaxWholeSeconds) throw Error(range_error);
    const int64_t ns = whole * 1000000000LL + frac;
    return neg ? -ns : ns;
  }
  // Exponent notation ("1.000000e-01", as KITTI's times.txt): through a double.
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || end != s.c_str() + s.size() || !std::isfinite(v))
    throw Error(at + ": expected a time in seconds, found '" + printable_excerpt(text) + "'");
  if (std::abs(v) >= static_cast<double>(kMaxWholeSeconds)) throw Error(range_error);
  return std::llround(v * 1e9);
}

std::string format_seconds(int64_t ns) {
  char buf[64];
  const char* sign = ns < 0 ? "-" : "";
  const int64_t a = ns < 0 ? -ns : ns;
  std::snprintf(buf, sizeof(buf), "%s%lld.%09lld", sign, static_cast<long long>(a / 1000000000LL),
                static_cast<long long>(a % 1000000000LL));
  return buf;
}

std::vector<Eigen::Isometry3d> read_kitti_poses(const std::filesystem::path& path) {
  auto in = open(path, "KITTI pose file");
  std::vector<Eigen::Isometry3d> poses;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (skip(line)) continue;
    const auto v = split_numbers(line, ' ', where(path, n));
    if (v.size() != 12) {
      throw Error(where(path, n) + ": expected 12 numbers (3x4 pose, row-major), found " +
                  std::to_string(v.size()));
    }
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) T.matrix()(r, c) = v[4 * r + c];
    const Eigen::Matrix3d R = T.linear();
    const double err = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (err > kPoseRotationTolerance || R.determinant() <= 0) {
      std::ostringstream m;
      m << where(path, n) << ": expected a rotation in the left 3x3 (max|R^T R - I| <= "
        << kPoseRotationTolerance << ", det +1), found max|R^T R - I| = " << err << ", det "
        << R.determinant();
      throw Error(m.str());
    }
    poses.push_back(T);
  }
  return poses;
}

std::vector<StampedPose> read_tum_trajectory(const std::filesystem::path& path) {
  auto in = open(path, "TUM trajectory");
  std::vector<StampedPose> poses;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (skip(line)) continue;
    std::istringstream ls(line);
    std::string t;
    ls >> t;
    std::string rest;
    std::getline(ls, rest);
    const auto v = split_numbers(rest, ' ', where(path, n));
    if (v.size() != 7) {
      throw Error(where(path, n) + ": expected 8 values 'timestamp tx ty tz qx qy qz qw', found " +
                  std::to_string(v.size() + 1));
    }
    StampedPose p;
    p.timestamp_ns = parse_seconds_ns(t, where(path, n));
    p.pose = from_tq(v[0], v[1], v[2], v[6], v[3], v[4], v[5], where(path, n));
    poses.push_back(p);
    check_increasing(poses, where(path, n));
  }
  return poses;
}

std::vector<StampedPose> read_euroc_trajectory(const std::filesystem::path& path) {
  auto in = open(path, "EuRoC ground-truth CSV");
  std::vector<StampedPose> poses;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (skip(line)) continue;
    const size_t comma = line.find(',');
    if (comma == std::string::npos)
      throw Error(where(path, n) + ": expected comma-separated values");
    const std::string t = line.substr(0, comma);
    const auto v = split_numbers(line.substr(comma + 1), ',', where(path, n));
    if (v.size() < 7) {
      throw Error(where(path, n) +
                  ": expected at least 8 columns 'timestamp_ns, px, py, pz, qw, "
                  "qx, qy, qz', found " +
                  std::to_string(v.size() + 1));
    }
    StampedPose p;
    char* end = nullptr;
    errno = 0;
    p.timestamp_ns = std::strtoll(t.c_str(), &end, 10);
    if (end == t.c_str() || errno == ERANGE ||
        t.find_first_not_of(" \t", static_cast<size_t>(end - t.c_str())) != std::string::npos)
      throw Error(where(path, n) + ": expected a timestamp in ns, found '" + printable_excerpt(t) +
                  "'");
    p.pose = from_tq(v[0], v[1], v[2], v[3], v[4], v[5], v[6], where(path, n));
    poses.push_back(p);
    check_increasing(poses, where(path, n));
  }
  return poses;
}

std::vector<StampedPose> read_trajectory(const std::filesystem::path& path) {
  auto in = open(path, "trajectory");
  std::string line;
  while (std::getline(in, line) && skip(line)) {
  }
  in.close();
  if (line.find(',') != std::string::npos) return read_euroc_trajectory(path);
  std::istringstream ls(line);
  int count = 0;
  for (std::string tok; ls >> tok;) ++count;
  if (count == 12) {
    std::vector<StampedPose> out;
    const auto poses = read_kitti_poses(path);
    for (size_t i = 0; i < poses.size(); ++i) out.push_back({static_cast<int64_t>(i), poses[i]});
    return out;
  }
  return read_tum_trajectory(path);
}

std::string kitti_pose_line(const Eigen::Isometry3d& T) {
  std::string line;
  char buf[32];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) {
      std::snprintf(buf, sizeof(buf), "%s%.12e", (r || c) ? " " : "", T.matrix()(r, c));
      line += buf;
    }
  return line + "\n";
}

std::string tum_pose_line(const StampedPose& p) {
  const Eigen::Quaterniond q(p.pose.linear());
  const Eigen::Vector3d t = p.pose.translation();
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%s %.9f %.9f %.9f %.12f %.12f %.12f %.12f\n",
                format_seconds(p.timestamp_ns).c_str(), t.x(), t.y(), t.z(), q.x(), q.y(), q.z(),
                q.w());
  return buf;
}

void write_kitti_poses(const std::filesystem::path& path,
                       const std::vector<Eigen::Isometry3d>& poses) {
  std::FILE* f = std::fopen(path.string().c_str(), "w");
  if (!f) throw Error(path.string() + ": cannot create pose file: " + std::strerror(errno));
  for (const auto& T : poses) std::fputs(kitti_pose_line(T).c_str(), f);
  const bool bad = std::ferror(f) != 0;
  if (std::fclose(f) != 0 || bad)
    throw Error(path.string() + ": write failed: " + std::strerror(errno));
}

void write_tum_trajectory(const std::filesystem::path& path,
                          const std::vector<StampedPose>& poses) {
  std::FILE* f = std::fopen(path.string().c_str(), "w");
  if (!f) throw Error(path.string() + ": cannot create trajectory file: " + std::strerror(errno));
  std::fputs(kTumHeader, f);
  for (const auto& p : poses) std::fputs(tum_pose_line(p).c_str(), f);
  const bool bad = std::ferror(f) != 0;
  if (std::fclose(f) != 0 || bad)
    throw Error(path.string() + ": write failed: " + std::strerror(errno));
}

bool interpolate_pose(const std::vector<StampedPose>& traj, int64_t t, int64_t max_gap_ns,
                      Eigen::Isometry3d* pose) {
  auto it = std::lower_bound(traj.begin(), traj.end(), t,
                             [](const StampedPose& p, int64_t v) { return p.timestamp_ns < v; });
  if (it != traj.end() && it->timestamp_ns == t) {
    *pose = it->pose;
    return true;
  }
  // Text files round timestamps (TUM: often 10 us): a pose that close counts as exact, which
  // also covers the first and last frames just outside the ground truth's range.
  constexpr int64_t kSnapNs = 100'000;
  if (it != traj.end() && it->timestamp_ns - t <= kSnapNs &&
      (it == traj.begin() || t - (it - 1)->timestamp_ns > kSnapNs)) {
    *pose = it->pose;
    return true;
  }
  if (it != traj.begin() && t - (it - 1)->timestamp_ns <= kSnapNs && it == traj.end()) {
    *pose = (it - 1)->pose;
    return true;
  }
  if (it == traj.begin() || it == traj.end()) return false;
  const StampedPose& b = *it;
  const StampedPose& a = *(it - 1);
  if (b.timestamp_ns - a.timestamp_ns > max_gap_ns) return false;
  const double s = static_cast<double>(t - a.timestamp_ns) /
                   static_cast<double>(b.timestamp_ns - a.timestamp_ns);
  const Eigen::Quaterniond qa(a.pose.linear()), qb(b.pose.linear());
  *pose = Eigen::Isometry3d::Identity();
  pose->linear() = qa.slerp(s, qb).toRotationMatrix();
  pose->translation() = (1 - s) * a.pose.translation() + s * b.pose.translation();
  return true;
}

}  // namespace flexvo
