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
  // stereo3's low-pass pan correction, eqs. 8-10 (the paper uses 0.1). Off: it pulls a real
  // slow pan flex back to the calibration (docs/decisions.md, "Pan correction off").
  double pan_lambda = 0.0;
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
  // The direction in theta (k values) that toes the two cameras of a stereo rig in towards each
  // other by one radian per unit, about the axis orthogonal to their baseline and optical axes:
  // the pan that static stereo between them cannot tell from an inverse-depth offset. The
  // first-frame calibration holds it and the pan settling moves theta along it. Empty where the
  // model has none. Default: the parameter named "pan" (stereo3, whose pan is that direction
  // for cameras side by side only: for a vertical pair it would be the tilt), else none.
  virtual Eigen::VectorXd pan_direction() const;
};

// Conventions shared by every model (all angles in radians, all zero at rest, i.e. theta = 0
// reproduces the calibration exactly):
// - Camera axes: x right, y down, z forward (optical axis). Roll is about z, pan about y, tilt
//   about x of the camera's own rest frame. Right-handed: a positive pan turns the optical
//   axis towards +x (right), a positive tilt towards -y (up), a positive roll turns the camera's
//   x axis towards +y (clockwise as seen from behind the camera).
// - Every parameter rotates a camera about its own centre; camera centres (and so the
//   baseline length) never move. With B = camera_body_rotation(roll, pan, tilt) =
//   Rz(roll) * Ry(pan) * Rx(tilt) (tilt applied first, roll last, all about the rest camera's
//   axes; Rz(a) = [c -s 0; s c 0; 0 0 1] etc.) the camera body turns by B, i.e. B is
//   rest_cam_from_cam, and
//       cam_from_rig(cam, theta) = R_cam * cam_from_rig_rest(cam),  R_cam = B^T,
//   where R_cam is applied to rotation and translation alike (rotation about the centre).
// Models:
// - "rigid": k = 0.
// - "stereo5": k = 5, theta = [cam0_roll, cam0_pan, cam1_roll, cam1_pan, tilt];
//   camera c uses B = camera_body_rotation(theta[2c], theta[2c+1], theta[4]) (shared tilt,
//   same sign for both cameras). Fig. 4 left; its shared tilt is nearly a common rotation of
//   the rig, which is why the paper moved on to stereo3.
// - "stereo3": k = 3, theta = [roll, pan, tilt]; camera 0 uses
//   B_0 = camera_body_rotation(+roll/2, +pan/2, +tilt/2) and camera 1
//   B_1 = camera_body_rotation(-roll/2, -pan/2, -tilt/2) (camera 0 gets +half). For a rig with
//   parallel cameras side by side (KITTI: camera 1 at +x) a positive pan toes both cameras in
//   (the left one turns right, the right one left), so the mean viewing direction stays the
//   rest one and the baseline stays orthogonal to it (Fig. 4 right). post_step applies the
//   low-pass pan correction of eqs. 8-10 with lambda = RigModelOptions::pan_lambda and
//   pan_init = 0: pan_avg <- (1 - lambda) pan_avg + lambda pan; pan <- pan - pan_avg.
//   pan_avg starts at 0 and lives in the model object (one model per tracked sequence).
// - "free_rotation": k = 3 (N - 1), theta = [w_1; w_2; ...] (names cam1_rx, cam1_ry, cam1_rz,
//   ...); camera 0 is the reference and fixed, camera c >= 1 turns by the rotation vector
//   w_c: B_c = so3_exp(w_c), so cam_from_rig(c) = so3_exp(-w_c) * cam_from_rig_rest(c).
//   With two cameras its pan_direction is camera 1's rotation vector along z1 x d, z1 its
//   optical axis and d the unit direction to camera 0's centre orthogonal to z1 (both in
//   camera 1's rest frame): camera 1 alone toes in. With more cameras it has none (there is a
//   pan per static pair).
// - pan_direction of stereo5: half a radian of each camera's pan, each turning towards the
//   other camera, where the baseline lies along both cameras' x axes (else none).
// dxi_dtheta is analytic for every model (rotation rows only, the translation rows are zero
// because the centres do not move).

// Rz(roll) * Ry(pan) * Rx(tilt): rest_cam_from_cam of a camera turned by these angles.
Eigen::Matrix3d camera_body_rotation(double roll, double pan, double tilt);

// The names make_rig_model knows: "rigid", "stereo5", "stereo3", "free_rotation".
const std::vector<std::string>& rig_model_names();
// The same, comma-separated, for messages.
std::string rig_model_names_text();
// One of rig_model_names(). Throws flexvo::Error for unknown names or a model that does not fit
// the rig (stereo models need 2 cameras).
std::unique_ptr<RigModel> make_rig_model(const std::string& name, const Rig& rig,
                                         const RigModelOptions& options = {});

// Pair Jacobian of eq. 7: camj_from_cami = cam_from_rig_j(theta_j) * rigj_from_rigi *
// cam_from_rig_i(theta_i)^-1, left perturbation zeta of rigj_from_rigi (6) and theta_j (k):
// returns A (6 x (6 + k)) with d xi(camj_from_cami) = A * [d zeta; d theta_j].
Mat6X pair_jacobian(const RigModel& model, int cam_i, const Eigen::VectorXd& theta_i, int cam_j,
                    const Eigen::VectorXd& theta_j, const Eigen::Isometry3d& rigj_from_rigi);

}  // namespace flexvo
