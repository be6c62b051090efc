// Smooth rig trajectories for the synthetic presets (street drives, loops through a room) and
// the ground-truth flex of the cameras inside the rig (sinusoids plus acceleration-driven
// deflection). Scene frame: z up; rig frame: x right, y down, z forward (as a camera).
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace flexvo::synth {

enum class PathKind {
  kStreetWeave,  // straight road along +x with a gentle lane weave and speed changes
  kCityTurns,    // city route with 90 degree turns (filleted) at intersections
  kRoomEllipse,  // closed ellipse through a room, heading along the path
  kRoomFigure8,  // closed figure-eight through a room, looking around
};

struct PathSpec {
  PathKind kind = PathKind::kStreetWeave;
  double fps = 30;
  double speed = 5;     // m/s (street paths)
  int loop_frames = 0;  // room paths: frames per loop; frame k and k + loop_frames coincide
  double height = 1.6;  // metres above the floor
  // City routes: radius of the filleted corners, and whether frame 0 is where the first turn
  // begins (a sequence that starts in a turn) instead of a straight run-up.
  double turn_radius = 12.0;
  bool start_in_turn = false;
};

class Path {
 public:
  explicit Path(const PathSpec& spec);
  // scene_from_rig at frame `frame` plus `dt` seconds (dt is for finite differences only; at
  // dt = 0 loop paths use the exact phase, so frame loop_frames equals frame 0 bit for bit).
  Eigen::Isometry3d scene_from_rig(int frame, double dt = 0) const;
  // Rig acceleration without gravity (at rest the calibration already includes the sag),
  // expressed in the rig frame, m/s^2.
  Eigen::Vector3d rig_acceleration(int frame) const;
  // Rectangle (x0, y0, x1, y1) of the scene that `frames` frames pass through.
  Eigen::Vector4d extent(int frames) const;
  // Path positions (xy) sampled over one loop, to keep objects off the path.
  std::vector<Eigen::Vector2d> footprint(int frames) const;
  const PathSpec& spec() const { return spec_; }

 private:
  struct Segment {
    bool arc = false;
    Eigen::Vector2d start = Eigen::Vector2d::Zero(), dir = Eigen::Vector2d::UnitX();  // line
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();                                 // arc
    double radius = 0, a0 = 0, sweep = 0;
    double length = 0;
  };
  void build_city_route(double length);
  void city_point(double s, Eigen::Vector2d& p, double& heading) const;
  PathSpec spec_;
  std::vector<Segment> route_;
};

// Ground-truth rig parameters over time in the rig model's parameterisation.
struct FlexSpec {
  std::string model = "rigid";  // "rigid", "stereo3", "free_rotation"
  double amplitude_deg = 0;     // amplitude of every parameter's sinusoid
  double deg_per_g = 0;         // deflection per 1 g of rig acceleration
};

class Flex {
 public:
  // param_names from the rig model; seed picks phases (and, for free_rotation, frequencies and
  // acceleration directions).
  Flex(const FlexSpec& spec, const std::vector<std::string>& param_names, uint64_t seed);
  // theta (radians) at time t with rig acceleration a_rig (m/s^2, rig frame).
  Eigen::VectorXd theta(double t, const Eigen::Vector3d& a_rig) const;

 private:
  FlexSpec spec_;
  std::vector<double> freq_hz_, phase_;
  std::vector<Eigen::Vector3d> accel_dir_;
};

}  // namespace flexvo::synth
