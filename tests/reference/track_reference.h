// Double-precision CPU reference of the tracking kernels (track_residual*.comp) and of the
// tracker's full energy over [zeta; theta_j; (a, b) per pair], written for clarity.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <functional>
#include <vector>

#include "rigs/rig_model.h"
#include "vo/camera_pairs.h"
#include "vo/tracker_kernels.h"

namespace flexvo::reference {

// Intensity and gradient at a real pixel position of a frame camera image.
struct TrackImage {
  int width = 0, height = 0;
  std::function<void(double u, double v, double* intensity, Eigen::Vector2d* gradient)> sample;
};

// Bilinear sampling of a level image and its interleaved gradient, as the shader does.
TrackImage bilinear_image(const float* intensity, const float* gradient, int width, int height);

struct TrackPoint {
  double xn = 0, yn = 0, inv_depth = 0, intensity = 0;  // as in the device buffer
  double inv_depth_var = 0;                             // the variance buffer
};

struct TrackCamera {
  double fx = 0, fy = 0, cx = 0, cy = 0;
};

struct TrackResidual {
  bool valid = false;
  double r = 0, w = 0, u = -1, v = -1, inv_depth_j = 0;
  double f = 1;  // depth-variance weight: w = f * Huber weight of r
  Vec6 J = Vec6::Zero();  // d r / d xi, xi the left perturbation of camj_from_cami
};

// One point of one pair: warp, bilinear sample, r = I_j - (a I_i + b), weight, J. noise_var >
// 0: the weight is f times the Huber weight of r, f = noise_var / (noise_var + (d r / d
// inv_depth)^2 var) (LSD-SLAM's eqs. 13-14 for the variance; Huber on the raw residual).
TrackResidual track_residual(const TrackPoint& point, const Eigen::Isometry3d& camj_from_cami,
                             const TrackCamera& cam_j, const TrackImage& image, double gain,
                             double bias, double huber, double noise_var = 0);

// The reduced layout of track_layouts.h (46 entries; the brightness ones only when asked).
PairSums track_pair_sums(const std::vector<TrackPoint>& points,
                         const Eigen::Isometry3d& camj_from_cami, const TrackCamera& cam_j,
                         const TrackImage& image, double gain, double bias, double huber,
                         bool brightness, double noise_var = 0);

// Huber robust cost rho(r) (r^2 / 2 inside k, k|r| - k^2/2 outside).
double huber_rho(double r, double k);

// The tracker's problem at one level: keyframe points per camera, frame images per camera.
struct TrackProblem {
  const RigModel* model = nullptr;
  std::vector<CameraPair> pairs;
  Eigen::VectorXd theta_kf;
  std::vector<std::vector<TrackPoint>> points;  // per keyframe camera
  std::vector<TrackImage> images;               // per frame camera
  std::vector<TrackCamera> cameras;             // per frame camera
  double huber = 6;
  bool brightness = true;
  double noise_var = 0;  // depth-variance weighting (track_residual)
};

struct TrackState {
  Eigen::Isometry3d rigf_from_rigk = Eigen::Isometry3d::Identity();
  Eigen::VectorXd theta;
  std::vector<Eigen::Vector2d> brightness;  // per pair
};

// E = sum over pairs and valid points of f rho(r).
double track_energy(const TrackProblem& problem, const TrackState& state);
// The full system (H, g with g = dE/dx) assembled from reference pair sums and eq. 7, in the
// unknown order [zeta (6); theta (k); (a, b) per pair when brightness].
void track_system(const TrackProblem& problem, const TrackState& state, Eigen::MatrixXd& H,
                  Eigen::VectorXd& g);
// State moved by delta in the same order (zeta left-multiplied).
TrackState track_state_plus(const TrackProblem& problem, const TrackState& state,
                            const Eigen::VectorXd& delta);

}  // namespace flexvo::reference
