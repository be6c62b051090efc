// Coarse-to-fine Levenberg-Marquardt over rig motion, rig parameters and brightness (eqs. 4-7).
#include "vo/tracker.h"

#include <Eigen/Cholesky>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <utility>

#include "rigs/se3.h"
#include "runtime/error.h"
#include "vo/tracker_kernels.h"
#include "vo/tracker_system.h"

namespace flexvo {

const char* track_status_name(TrackStatus status) {
  switch (status) {
    case TrackStatus::kOk: return "ok";
    case TrackStatus::kWeak: return "weak";
    case TrackStatus::kLost: return "lost";
  }
  return "lost";
}

Eigen::Isometry3d constant_velocity_guess(const Eigen::Isometry3d& world_from_rig_prev2,
                                          const Eigen::Isometry3d& world_from_rig_prev,
                                          const Eigen::Isometry3d& world_from_rig_keyframe) {
  const Eigen::Isometry3d prev2_from_prev = world_from_rig_prev2.inverse() * world_from_rig_prev;
  const Eigen::Isometry3d world_from_next = world_from_rig_prev * prev2_from_prev;
  return normalized(world_from_next.inverse() * world_from_rig_keyframe);
}

namespace {
TrackerOptions checked(const TrackerOptions& options) {
  options.validate("tracker options: ");
  return options;
}
}  // namespace

Tracker::Tracker(vk::Context& ctx, const Rig& rig, RigModel& model, const TrackerOptions& options)
    : ctx_(ctx),
      rig_(rig),
      model_(model),
      options_(checked(options)),
      pairs_(parse_pairs(options.tracking_pairs, rig.num_cameras(), "tracking_pairs").dynamic_pairs),
      kernels_(std::make_unique<TrackKernels>(ctx, options.workgroup_size,
                                              options.points_per_invocation, options.reduction)),
      stream_(ctx) {
  if (pairs_.empty()) throw Error("tracking_pairs: '" + options.tracking_pairs + "' has no pair");
  theta_kf_ = model.rest_params();
}

Tracker::~Tracker() = default;

void Tracker::set_keyframe(const GpuFrame& keyframe, const std::vector<cv::Mat>& inv_depth_per_cam,
                           const Eigen::VectorXd& theta_kf,
                           const std::vector<cv::Mat>& var_per_cam,
                           KeyframeImageCache* image_cache) {
  if (theta_kf.size() != model_.num_params())
    throw Error("set_keyframe: theta has " + std::to_string(theta_kf.size()) +
                " value(s), the rig model " + model_.name() + " has " +
                std::to_string(model_.num_params()));
  points_ = KeyframePoints(ctx_, keyframe, inv_depth_per_cam, options_.points,
                           options_.depth_variance_weighting != "off" ? var_per_cam
                                                                      : std::vector<cv::Mat>(),
                           image_cache);
  theta_kf_ = theta_kf;
  brightness_.assign(pairs_.size(), Eigen::Vector2d(1.0, 0.0));
  has_keyframe_ = true;
  tracked_frame_ = nullptr;
}

Tracker::Evaluation Tracker::evaluate(const GpuFrame& frame, int level, const State& state,
                                      TrackResult& result, const RigPrior* prior) {
  return std::move(evaluate_many(frame, level, {&state}, result, prior).front());
}

std::vector<Tracker::Evaluation> Tracker::evaluate_many(const GpuFrame& frame, int level,
                                                        const std::vector<const State*>& states,
                                                        TrackResult& result,
                                                        const RigPrior* prior) {
  const int k = model_.num_params();
  const bool bright = options_.estimate_brightness;
  const size_t np = pairs_.size();
  const int n = 6 + k + (bright ? 2 * static_cast<int>(np) : 0);
  // The pairs of every state, one after another: each pair's sums come from its own
  // workgroups, so a state's sums do not depend on what else the submission holds.
  std::vector<PairState> pair_states;
  std::vector<Mat6X> jacobians;
  std::vector<Evaluation> evs(states.size());
  for (size_t e = 0; e < states.size(); ++e) {
    const State& state = *states[e];
    for (size_t p = 0; p < np; ++p) {
      const int ci = pairs_[p].key_cam, cj = pairs_[p].frame_cam;
      PairState ps;
      ps.key_cam = ci;
      ps.frame_cam = cj;
      ps.camj_from_cami = model_.cam_from_rig(cj, state.theta) * state.rigf_from_rigk *
                          model_.cam_from_rig(ci, theta_kf_).inverse();
      ps.gain = state.brightness[p].x();
      ps.bias = state.brightness[p].y();
      const std::string& dvw = options_.depth_variance_weighting;
      if (dvw == "all" || (dvw == "cross" && ci != cj))
        ps.noise_var = options_.noise_sigma * options_.noise_sigma;
      pair_states.push_back(ps);
      jacobians.push_back(
          pair_jacobian(model_, ci, theta_kf_, cj, state.theta, state.rigf_from_rigk));
      evs[e].points += points_.count(ci, level);
    }
  }
  if (!frame_recorded_) {
    kernels_->record_frame(stream_, frame);
    frame_recorded_ = true;
  }
  const auto sums = kernels_->evaluate(stream_, points_, frame, level, pair_states, bright,
                                       options_.huber_k * options_.noise_sigma, nullptr,
                                       &result.gpu_ms);
  ++result.submissions;
  result.dispatches += static_cast<int>(stream_.dispatch_count());
  for (size_t e = 0; e < states.size(); ++e) {
    Evaluation& ev = evs[e];
    result.points_evaluated += ev.points;
    ev.H = Eigen::MatrixXd::Zero(n, n);
    ev.g = Eigen::VectorXd::Zero(n);
    for (size_t p = 0; p < np; ++p) {
      const PairSystem sys = unpack_pair_sums(sums[e * np + p], bright);
      add_pair_system(sys, jacobians[e * np + p], bright ? 6 + k + 2 * static_cast<int>(p) : -1,
                      ev.H, ev.g);
      ev.energy += sys.energy;
      ev.count += sys.count;
    }
    if (prior && k > 0) {
      // The photometric terms are sums of squared intensity residuals (likelihood
      // exp(-E / 2 sigma^2)), so the prior enters scaled by sigma^2 to share their units.
      const double s2 = options_.noise_sigma * options_.noise_sigma;
      const Eigen::VectorXd d = states[e]->theta - prior->mean;
      ev.H.block(6, 6, k, k) += s2 * prior->information;
      ev.g.segment(6, k) += s2 * prior->information * d;
      ev.prior_energy = s2 * d.dot(prior->information * d);
    }
  }
  return evs;
}

double Tracker::energy_at(int level, const Eigen::Isometry3d& rigf_from_rigk,
                          const Eigen::VectorXd& theta, TrackResult* work) {
  if (!has_keyframe_ || !tracked_frame_)
    throw Error("Tracker::energy_at: needs a keyframe and a frame tracked against it");
  TrackResult scratch;
  State state{rigf_from_rigk, theta, brightness_};
  if (!options_.estimate_brightness) state.brightness.assign(pairs_.size(), Eigen::Vector2d(1.0, 0.0));
  const int lv = std::clamp(level, 0, std::min(tracked_frame_->num_levels(), points_.num_levels()) - 1);
  const Evaluation ev = evaluate(*tracked_frame_, lv, state, work ? *work : scratch, nullptr);
  return ev.count > 0 ? ev.energy / ev.count : std::numeric_limits<double>::infinity();
}

void Tracker::set_brightness(const std::vector<Eigen::Vector2d>& brightness) {
  if (brightness.size() != brightness_.size())
    throw Error("tracker: set_brightness: " + std::to_string(brightness.size()) +
                " pair(s) for " + std::to_string(brightness_.size()) + " tracked pair(s)");
  brightness_ = brightness;
}

TrackResult Tracker::track(const GpuFrame& frame, const Eigen::Isometry3d& rigf_from_rigk_guess,
                           const Eigen::VectorXd& theta_guess, const RigPrior* prior,
                           int start_level, int end_level) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!has_keyframe_) throw Error("Tracker::track: no keyframe set");
  const int k = model_.num_params();
  if (theta_guess.size() != k)
    throw Error("Tracker::track: theta guess has " + std::to_string(theta_guess.size()) +
                " value(s), the rig model " + model_.name() + " has " + std::to_string(k));
  const bool bright = options_.estimate_brightness;
  const int np = static_cast<int>(pairs_.size());
  const int n = 6 + k + (bright ? 2 * np : 0);
  TrackResult result;
  result.pairs = pairs_;
  frame_recorded_ = false;
  tracked_frame_ = &frame;

  State state{rigf_from_rigk_guess, theta_guess, brightness_};
  if (!bright) state.brightness.assign(np, Eigen::Vector2d(1.0, 0.0));
  const int levels = std::min({options_.levels, frame.num_levels(), points_.num_levels()});
  Evaluation last;
  const int top = start_level >= 0 ? std::max(options_.finest_level, std::min(levels - 1, start_level))
                                    : levels - 1;
  const int bottom = end_level >= 0 ? std::min(top, std::max(options_.finest_level, end_level))
                                    : options_.finest_level;
  // One LM step from `from` with damping `lam` (the candidate state and the step).
  struct Step {
    State cand;
    Eigen::VectorXd delta;
    bool finite = false;
  };
  auto make_step = [&](const State& from, const Evaluation& at, double lam) {
    Step st;
    Eigen::MatrixXd A = at.H;
    const double scale = std::max(1e-12, A.diagonal().maxCoeff());
    for (int i = 0; i < n; ++i) A(i, i) = A(i, i) * (1.0 + lam) + 1e-9 * scale;
    st.delta = A.ldlt().solve(-at.g);
    st.finite = st.delta.allFinite();
    if (!st.finite) return st;
    st.cand = from;
    st.cand.rigf_from_rigk = normalized(se3_exp(st.delta.head<6>()) * from.rigf_from_rigk);
    if (k > 0) st.cand.theta += st.delta.segment(6, k);
    if (bright)
      for (int p = 0; p < np; ++p) st.cand.brightness[p] += st.delta.segment<2>(6 + k + 2 * p);
    return st;
  };
  auto raised = [&](double lam) { return lam > 0 ? lam * options_.lambda_up : 1e-6; };
  for (int level = top; level >= bottom; --level) {
    Evaluation cur = evaluate(frame, level, state, result, prior);
    // Speculation (TrackerOptions::speculate_max_points): the step of the next, larger lambda
    // is evaluated with each step; `spare` holds it (and its evaluation) for the iteration
    // after a rejection, which would compute exactly that step.
    const bool speculate = options_.speculate_max_points > 0 &&
                           cur.points <= double(options_.speculate_max_points);
    std::optional<std::pair<Step, Evaluation>> spare;
    double lambda = options_.initial_lambda;
    int it = 0;
    while (it < options_.max_iterations && cur.count > 0) {
      ++it;
      Step st;
      Evaluation next;
      if (spare) {
        st = std::move(spare->first);
        next = std::move(spare->second);
        spare.reset();
      } else {
        st = make_step(state, cur, lambda);
        if (!st.finite) break;
        Step alt = speculate ? make_step(state, cur, raised(lambda)) : Step{};
        if (alt.finite) {
          auto both = evaluate_many(frame, level, {&st.cand, &alt.cand}, result, prior);
          next = std::move(both[0]);
          spare.emplace(std::move(alt), std::move(both[1]));
        } else {
          next = evaluate(frame, level, st.cand, result, prior);
        }
      }
      const Eigen::VectorXd& delta = st.delta;
      const double e_cur = cur.total();
      const double e_next = next.total();
      if (e_next < e_cur) {
        state = std::move(st.cand);
        cur = std::move(next);
        spare.reset();  // a step from the previous state
        lambda = lambda / options_.lambda_down;
        if (1.0 - e_next / e_cur < options_.convergence_eps ||
            delta.lpNorm<Eigen::Infinity>() < options_.min_step)
          break;
      } else {
        if (delta.lpNorm<Eigen::Infinity>() < options_.min_step) break;
        lambda = raised(lambda);
        if (lambda > options_.max_lambda) break;
      }
    }
    result.iterations += it;
    result.iterations_per_level.insert(result.iterations_per_level.begin(), it);
    last = std::move(cur);
  }

  result.rigf_from_rigk = state.rigf_from_rigk;
  result.theta_optimized = state.theta;
  result.brightness = state.brightness;
  result.valid_share = last.points > 0 ? last.count / last.points : 0.0;
  result.residual_rms = last.count > 0 ? std::sqrt(last.energy / last.count)
                                       : std::numeric_limits<double>::infinity();
  const bool finite = state.rigf_from_rigk.matrix().allFinite() && state.theta.allFinite();
  if (finite && last.count > 0 && result.valid_share >= options_.ok_valid_share &&
      result.residual_rms <= options_.ok_rms)
    result.status = TrackStatus::kOk;
  else if (finite && last.count > 0 && result.valid_share >= options_.weak_valid_share &&
           result.residual_rms <= options_.weak_rms)
    result.status = TrackStatus::kWeak;
  else
    result.status = TrackStatus::kLost;
  result.theta = state.theta;
  result.theta_covariance = Eigen::MatrixXd::Zero(k, k);
  if (k > 0 && last.count > 0) {
    const Eigen::MatrixXd cov = last.H.ldlt().solve(Eigen::MatrixXd::Identity(n, n));
    if (cov.allFinite())
      result.theta_covariance =
          options_.noise_sigma * options_.noise_sigma * cov.block(6, 6, k, k);
  }
  if (options_.apply_post_step && result.status != TrackStatus::kLost) model_.post_step(result.theta);
  if (result.status != TrackStatus::kLost && bright) brightness_ = state.brightness;
  result.wall_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace flexvo
