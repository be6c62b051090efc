// Rig models (§3.3): a parameter vector theta (k values) -> cam_from_rig for every camera, plus
// d xi_cam / d theta. The tracker and the shaders never see the parameterisation.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "rigs/rig.h"

namespace flexvo {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Mat6X = Eigen::Matrix<double, 6, Eigen::Dynamic>;

struct RigModelOptions {
  double pan_lambda = 0.1;  // stereo3 low-pass pan correction, eqs. 8-10
};

class RigModel {
 public:
  virtual ~RigModel() = default;
  virtual std::string name() const = 0;
  virtual int num_params() const = 0;
  // Names used in CSV headers and reports, e.g. "roll", "pan", "tilt", "cam1_rx".
  virtual std::vector<std::string> param_names() const = 0;
  // theta at rest (the calibration as it is): zeros for every model of this project.
  virtual Eigen::VectorXd rest_params() const { return Eigen::VectorXd::Zero(num_params()); }
  virtual Eigen::Isometry3d cam_from_rig(int cam, const Eigen::VectorXd& theta) const = 0;
  // d xi / d theta (6 x k), xi the left perturbation of cam_from_rig(cam, theta):
  // cam_from_rig(theta + d) ~= exp(J d) * cam_from_rig(theta). Tangent order [v; w].
  virtual Mat6X dxi_dtheta(int cam, const Eigen::VectorXd& theta) const = 0;
  // Called by the tracker after each frame (stereo3: pan correction). Default: nothing.
  virtual void post_step(Eigen::VectorXd& /*theta*/) {}
};

// "rigid", "stereo5", "stereo3", "free_rotation". Throws flexvo::Error for unknown names or a
// model that does not fit the rig (stereo models need 2 cameras).
std::unique_ptr<RigModel> make_rig_model(const std::string& name, const Rig& rig,
                                         const RigModelOptions& options = {});

// Pair Jacobian of eq. 7: camj_from_cami = cam_from_rig_j(theta_j) * rigj_from_rigi *
// cam_from_rig_i(theta_i)^-1, left perturbation zeta of rigj_from_rigi (6) and theta_j (k):
// returns A (6 x (6 + k)) with d xi(camj_from_cami) = A * [d zeta; d theta_j].
Mat6X pair_jacobian(const RigModel& model, int cam_i, const Eigen::VectorXd& theta_i, int cam_j,
                    const Eigen::VectorXd& theta_j, const Eigen::Isometry3d& rigj_from_rigi);

}  // namespace flexvo
