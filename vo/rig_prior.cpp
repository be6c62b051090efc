// Rig-parameter prior (Ornstein-Uhlenbeck flex about the calibration at rest).
#include "vo/rig_prior.h"

#include <Eigen/Cholesky>

#include <cmath>
#include <sstream>

#include "runtime/error.h"
#include "vo/option_check.h"

namespace flexvo {

Eigen::VectorXd RigPriorOptions::sigmas_rad(int k, const std::string& field) const {
  std::vector<double> v;
  std::stringstream in(sigma_deg);
  for (std::string item; std::getline(in, item, ',');) {
    std::istringstream num(item);
    double d = 0;
    num >> d;
    check_option(!(!num || !(num >> std::ws).eof() || !std::isfinite(d) || d < 0), field,
                 "expected non-negative degrees, one value or one per rig parameter, found '" +
                     sigma_deg + "'");
    v.push_back(d);
  }
  check_option(!v.empty(), field,
               "expected non-negative degrees, one value or one per rig parameter, found '" +
                   sigma_deg + "'");
  if (k < 0) k = int(v.size());  // syntax check only
  check_option(v.size() == 1 || int(v.size()) == k, field,
               std::to_string(v.size()) + " values for a rig model of " + std::to_string(k) +
                   " parameter(s) (give one value or " + std::to_string(k) + ")");
  Eigen::VectorXd out(k);
  for (int i = 0; i < k; ++i) out[i] = (v.size() == 1 ? v[0] : v[i]) * M_PI / 180.0;
  return out;
}

RigPriorFilter::RigPriorFilter(const Eigen::VectorXd& rest, const Eigen::VectorXd& sigma,
                               double time_constant_s)
    : rest_(rest), sigma_(sigma), tau_(time_constant_s) {
  enabled_ = rest.size() > 0 && (sigma.array() > 0).all();
  reset(rest);
}

void RigPriorFilter::reset(const Eigen::VectorXd& theta) {
  mean_ = theta;
  cov_ = sigma_.array().square().matrix().asDiagonal();
}

RigPrior RigPriorFilter::predict(double dt) const {
  // theta_t - rest = a (theta_{t-1} - rest) + w,  w ~ N(0, (1 - a^2) S): stationary at N(rest, S).
  const double a = std::exp(-std::max(dt, 0.0) / tau_);
  RigPrior p;
  p.mean = rest_ + a * (mean_ - rest_);
  const Eigen::MatrixXd S = sigma_.array().square().matrix().asDiagonal();
  const Eigen::MatrixXd P = a * a * cov_ + (1.0 - a * a) * S;
  p.information = P.ldlt().solve(Eigen::MatrixXd::Identity(P.rows(), P.cols()));
  return p;
}

void RigPriorFilter::update(const Eigen::VectorXd& theta, const Eigen::MatrixXd& covariance) {
  mean_ = theta;
  if (covariance.rows() == theta.size() && covariance.allFinite() &&
      (covariance.diagonal().array() > 0).all())
    cov_ = 0.5 * (covariance + covariance.transpose());
}

double RigPriorFilter::max_sigmas_from_rest(const Eigen::VectorXd& theta) const {
  if (!enabled_) return 0.0;
  return ((theta - rest_).array().abs() / sigma_.array()).maxCoeff();
}

}  // namespace flexvo
