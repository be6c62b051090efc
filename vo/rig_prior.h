// The rig-parameter prior of tracking: flex as a stationary Ornstein-Uhlenbeck process around
// the calibration at rest (docs/decisions.md, "Rig-parameter prior"). Each frame's prior is
// the previous frame's posterior pulled towards rest; the tracker adds it to its normal
// equations, so a parameter the images do not determine stays at its prior and a well
// observed one follows the images.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

#include "vo/tracker.h"

namespace flexvo {

struct RigPriorOptions {
  // Stationary standard deviation of each rig parameter about the calibration at rest, in
  // degrees: one value for every parameter, or a comma-separated value per parameter in the
  // rig model's order (stereo3: roll,pan,tilt). 0 disables the prior (the parameters are then
  // held only by LM damping; a parameter no tracked pair sees wanders). 1 deg: the order of the
  // paper's 0.56-deg bend at 1 g (§1); docs/decisions.md ("Rig-parameter prior") measures it
  // against no prior only.
  std::string sigma_deg = "1";
  // Correlation time of the flex, seconds: the prior mean relaxes from the previous frame's
  // estimate towards rest by exp(-dt / time_constant_s), and its variance grows by
  // (1 - exp(-2 dt / time_constant_s)) * sigma^2 per frame (at 30 fps and 1 s: 0.26 sigma).
  // 1 s: flex that changes over seconds, as paper-720p's pan swing (docs/decisions.md, "Pan
  // correction off"); untuned.
  double time_constant_s = 1.0;
  // A tracked rig parameter farther than this many sigma from rest is a runaway: the frame is
  // treated as lost (the rig does not bend 6 sigma; the optimiser found a wrong basin).
  double max_sigmas = 6.0;

  // Per-parameter sigmas in radians for a model of k parameters (k < 0: only the syntax is
  // checked). Throws flexvo::Error naming `field` for a bad list.
  Eigen::VectorXd sigmas_rad(int k, const std::string& field) const;
};

class RigPriorFilter {
 public:
  RigPriorFilter() = default;
  // rest: theta at rest; sigma: stationary sigma per parameter (radians; 0 = no prior).
  RigPriorFilter(const Eigen::VectorXd& rest, const Eigen::VectorXd& sigma, double time_constant_s);

  bool enabled() const { return enabled_; }
  // Starts the filter at theta with the stationary covariance (the first frame).
  void reset(const Eigen::VectorXd& theta);
  // The prior of a frame dt seconds after the last update.
  RigPrior predict(double dt) const;
  // The frame's posterior (mean and covariance from the tracker).
  void update(const Eigen::VectorXd& theta, const Eigen::MatrixXd& covariance);
  // |theta - rest| / sigma, largest over the parameters (0 without prior).
  double max_sigmas_from_rest(const Eigen::VectorXd& theta) const;
  const Eigen::MatrixXd& covariance() const { return cov_; }

 private:
  bool enabled_ = false;
  Eigen::VectorXd rest_, sigma_, mean_;
  Eigen::MatrixXd cov_;
  double tau_ = 1.0;
};

}  // namespace flexvo
