// Trajectories and flex for the synthetic presets. Every function of time here is smooth
// (analytic), so accelerations from finite differences are exact to ~1e-6 m/s^2.
#include "vo/synth/synth_motion.h"

#include <cmath>
#include <random>

#include "vo/synth/synth_scene.h"

namespace flexvo::synth {
namespace {

constexpr double kPi = 3.141592653589793;
constexpr double kTwoPi = 2 * kPi;
constexpr double kDeg = kPi / 180;
constexpr double kGravity = 9.81;

// Rig orientation with its forward axis along `heading` (scene xy), then small pitch and roll.
Eigen::Matrix3d rig_rotation(double heading, double pitch, double roll) {
  Eigen::Matrix3d level;
  const Eigen::Vector3d forward(std::cos(heading), std::sin(heading), 0);
  const Eigen::Vector3d right(std::sin(heading), -std::cos(heading), 0);
  level.col(0) = right;
  level.col(1) = Eigen::Vector3d(0, 0, -1);
  level.col(2) = forward;
  return level * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()).toRotationMatrix() *
         Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

}  // namespace

Path::Path(const PathSpec& spec) : spec_(spec) {
  if (spec_.kind == PathKind::kCityTurns) build_city_route(5000);
}

void Path::build_city_route(double length) {
  // Zig-zag through the road grid: +x, +y, +x, -y, +x, ... each leg one block long, corners
  // filleted with circular arcs so the heading changes smoothly enough for VO.
  const double P = kBlockPeriod, r = spec_.turn_radius;
  std::vector<Eigen::Vector2d> corners = {{-P * 0.5, 0}};
  const Eigen::Vector2d legs[4] = {{1, 0}, {0, 1}, {1, 0}, {0, -1}};
  double total = 0;
  for (int i = 0; total < length; ++i) {
    corners.push_back(corners.back() + P * legs[i % 4] * (i == 0 ? 1.5 : 1.0));
    total += P;
  }
  Eigen::Vector2d cursor = corners[0];
  for (size_t i = 1; i + 1 < corners.size(); ++i) {
    const Eigen::Vector2d d_in = (corners[i] - corners[i - 1]).normalized();
    const Eigen::Vector2d d_out = (corners[i + 1] - corners[i]).normalized();
    const Eigen::Vector2d arc_start = corners[i] - r * d_in, arc_end = corners[i] + r * d_out;
    Segment line;
    line.start = cursor;
    line.dir = d_in;
    line.length = (arc_start - cursor).norm();
    route_.push_back(line);
    const double turn = d_in.x() * d_out.y() - d_in.y() * d_out.x();  // +1 left, -1 right
    Segment arc;
    arc.arc = true;
    const Eigen::Vector2d normal =
        turn > 0 ? Eigen::Vector2d(-d_in.y(), d_in.x()) : Eigen::Vector2d(d_in.y(), -d_in.x());
    arc.centre = arc_start + r * normal;
    arc.radius = r;
    arc.a0 = std::atan2(arc_start.y() - arc.centre.y(), arc_start.x() - arc.centre.x());
    arc.sweep = turn > 0 ? kPi / 2 : -kPi / 2;
    arc.length = r * kPi / 2;
    route_.push_back(arc);
    cursor = arc_end;
  }
}

void Path::city_point(double s, Eigen::Vector2d& p, double& heading) const {
  for (const Segment& seg : route_) {
    if (s > seg.length && &seg != &route_.back()) {
      s -= seg.length;
      continue;
    }
    if (!seg.arc) {
      p = seg.start + s * seg.dir;
      heading = std::atan2(seg.dir.y(), seg.dir.x());
    } else {
      const double a = seg.a0 + seg.sweep * s / seg.length;
      p = seg.centre + seg.radius * Eigen::Vector2d(std::cos(a), std::sin(a));
      heading = a + (seg.sweep > 0 ? kPi / 2 : -kPi / 2);
    }
    return;
  }
}

Eigen::Isometry3d Path::scene_from_rig(int frame, double dt) const {
  const double t = frame / spec_.fps + dt;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  double heading = 0;
  const double pitch = 0.4 * kDeg * std::sin(kTwoPi * 0.8 * t + 1.0);
  const double roll = 0.3 * kDeg * std::sin(kTwoPi * 0.55 * t);
  const double bounce = 0.015 * std::sin(kTwoPi * 1.3 * t);
  switch (spec_.kind) {
    case PathKind::kStreetWeave: {
      // Speed varies by +-20% (longitudinal acceleration), the lane weaves by +-1 m.
      const double w = kTwoPi / 7.0, dv = 0.2 * spec_.speed;
      const double x = 3.0 + spec_.speed * t + dv / w * (1 - std::cos(w * t));
      const double wl = kTwoPi / 9.0;
      const double y = -1.5 + 1.0 * std::sin(wl * t);
      const double vx = spec_.speed + dv * std::sin(w * t), vy = 1.0 * wl * std::cos(wl * t);
      heading = std::atan2(vy, vx);
      p = {x, y, spec_.height + bounce};
      break;
    }
    case PathKind::kCityTurns: {
      const double w = kTwoPi / 11.0, dv = 0.1 * spec_.speed;
      const double s0 = spec_.start_in_turn ? route_.front().length : 0.0;
      const double s = s0 + spec_.speed * t + dv / w * (1 - std::cos(w * t));
      Eigen::Vector2d xy = Eigen::Vector2d::Zero();
      city_point(s, xy, heading);
      p = {xy.x(), xy.y(), spec_.height + bounce};
      break;
    }
    case PathKind::kRoomEllipse:
    case PathKind::kRoomFigure8: {
      // Exact phase at sample times so the loop closes bit for bit.
      const int k = frame % spec_.loop_frames;
      const double phi = kTwoPi * (static_cast<double>(k) / spec_.loop_frames +
                                   dt * spec_.fps / spec_.loop_frames);
      if (spec_.kind == PathKind::kRoomEllipse) {
        const double a = 3.0, b = 2.4;
        p = {a * std::cos(phi), b * std::sin(phi), spec_.height + 0.05 * std::sin(2 * phi)};
        heading = std::atan2(b * std::cos(phi), -a * std::sin(phi)) + 0.05 * std::sin(3 * phi);
      } else {
        const double a = 2.5, b = 2.0;
        p = {a * std::sin(phi), b * std::sin(phi) * std::cos(phi),
             spec_.height + 0.1 * std::sin(2 * phi)};
        heading = 0.35 * std::sin(phi) + 0.2 * std::sin(2 * phi);
      }
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = rig_rotation(heading, 3 * kDeg * std::sin(2 * phi), 2 * kDeg * std::sin(phi));
      T.translation() = p;
      return T;
    }
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = rig_rotation(heading, pitch, roll);
  T.translation() = p;
  return T;
}

Eigen::Vector3d Path::rig_acceleration(int frame) const {
  constexpr double h = 1e-3;
  const Eigen::Isometry3d T = scene_from_rig(frame, 0);
  const Eigen::Vector3d a = (scene_from_rig(frame, h).translation() - 2 * T.translation() +
                             scene_from_rig(frame, -h).translation()) /
                            (h * h);
  return T.linear().transpose() * a;
}

Eigen::Vector4d Path::extent(int frames) const {
  Eigen::Vector4d e(1e9, 1e9, -1e9, -1e9);
  for (int k = 0; k < frames; ++k) {
    const Eigen::Vector3d p = scene_from_rig(k).translation();
    e = Eigen::Vector4d(std::min(e[0], p.x()), std::min(e[1], p.y()), std::max(e[2], p.x()),
                        std::max(e[3], p.y()));
  }
  return e;
}

std::vector<Eigen::Vector2d> Path::footprint(int frames) const {
  std::vector<Eigen::Vector2d> pts;
  const int n = spec_.loop_frames > 0 ? spec_.loop_frames : frames;
  for (int k = 0; k < n; ++k) pts.push_back(scene_from_rig(k).translation().head<2>());
  return pts;
}

Flex::Flex(const FlexSpec& spec, const std::vector<std::string>& names, uint64_t seed)
    : spec_(spec) {
  std::mt19937_64 rng(seed * 977 + 13);
  std::uniform_real_distribution<double> uni(0, 1);
  for (size_t p = 0; p < names.size(); ++p) {
    Eigen::Vector3d dir;
    double f;
    if (names[p] == "roll") {
      // Vertical acceleration bends the carrier in its vertical plane: roll about the optical axes.
      f = 0.23, dir = {0, 1, 0};
    } else if (names[p] == "pan") {
      // Longitudinal acceleration bends it horizontally: pan (toe-in / toe-out).
      f = 0.37, dir = {0, 0, 1};
    } else if (names[p] == "tilt") {
      // Cameras sit above the carrier: longitudinal and lateral acceleration twist it.
      f = 0.51, dir = Eigen::Vector3d(0.5, 0, 0.5);
    } else {
      f = 0.15 + 0.45 * uni(rng);
      dir = Eigen::Vector3d(uni(rng) - 0.5, uni(rng) - 0.5, uni(rng) - 0.5).normalized();
    }
    freq_hz_.push_back(f);
    phase_.push_back(kTwoPi * uni(rng));
    accel_dir_.push_back(dir);
  }
}

Eigen::VectorXd Flex::theta(double t, const Eigen::Vector3d& a_rig) const {
  Eigen::VectorXd theta(static_cast<int>(freq_hz_.size()));
  const double per_ms2 = spec_.deg_per_g * kDeg / kGravity;
  for (size_t p = 0; p < freq_hz_.size(); ++p) {
    theta[static_cast<int>(p)] =
        spec_.amplitude_deg * kDeg * std::sin(kTwoPi * freq_hz_[p] * t + phase_[p]) +
        per_ms2 * accel_dir_[p].dot(a_rig);
  }
  return theta;
}

}  // namespace flexvo::synth
