// Keyframe depth on the GPU: buffers, pair records and the dispatch order of search, fusion,
// regularisation, propagation and static stereo (kernels in shaders/depth_*.comp).
#include "vo/mapper.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "runtime/error.h"
#include "runtime/image_ops.h"
#include "vo/option_check.h"
#include "vo/packed_pose.h"

namespace flexvo {

static_assert(sizeof(gpu::DepthState) == 16);
static_assert(sizeof(gpu::DepthObs) == 16);
static_assert(sizeof(gpu::DepthCamera) == 16);
static_assert(sizeof(gpu::DepthPair) == 112);
static_assert(sizeof(gpu::DepthBrightnessParams) == 48);
static_assert(sizeof(gpu::DepthSearchParams) == 92);
static_assert(sizeof(gpu::DepthFuseParams) == 48);
static_assert(sizeof(gpu::DepthRegulariseParams) == 32);
static_assert(sizeof(gpu::DepthPackParams) == 16);
static_assert(sizeof(gpu::DepthPropagateParams) == 96);

namespace {

constexpr std::array<uint32_t, 3> kLocal2d = {16, 16, 1};
constexpr int kMaxPairsPerCamera = 16;  // depth_fuse.comp keeps this many products
// The brightness fit (depth_brightness.comp; docs/decisions.md, "Brightness of the search
// pairs"): every 4th keyframe pixel in x and y, correspondences weighted 1 / (1 + |g|^2 / 10^2);
// at least 200 of them (or of the moments' pixels) for a fit, and a gain within [0.5, 2] to
// take it.
constexpr uint32_t kBrightnessStride = 4;
constexpr float kBrightnessGradVar = 100.0f;
constexpr float kBrightnessInlier = 10.0f;
constexpr uint32_t kBrightnessMinSamples = 200;
constexpr float kBrightnessMinGain = 0.5f, kBrightnessMaxGain = 2.0f;
// A map's first static stereo takes the probe's fit where it moves gain * I + bias by more than 2
// intensity units (about the images' noise) at I = 32 or 224 from the brightness it had.
constexpr float kBrightnessChangeUnits = 2.0f;
constexpr float kBrightnessChangeLow = 32.0f, kBrightnessChangeHigh = 224.0f;

}  // namespace

void MapperOptions::validate(const std::string& prefix) const {
  auto require = [&](bool ok, const std::string& field, const std::string& what) {
    check_option(ok, prefix + field, what);
  };
  require(min_idepth >= 0 && max_idepth > min_idepth, "min_idepth/max_idepth",
          "need 0 <= min_idepth < max_idepth, got " + std::to_string(min_idepth) + ", " +
              std::to_string(max_idepth));
  require(prior_sigmas > 0, "prior_sigmas", "must be > 0");
  require(min_search_px >= 3, "min_search_px", "must be >= 3 (the parabola needs neighbours)");
  // The observations keep the best sample in 16 bits (gpu::DepthObs).
  require(max_search_steps >= 3 && max_search_steps <= 32767, "max_search_steps",
          "must be 3..32767, got " + std::to_string(max_search_steps));
  require(max_search_fraction > 0 && max_search_fraction <= 2, "max_search_fraction",
          "must be in (0, 2]");
  require(min_search_reach_px >= 3, "min_search_reach_px", "must be >= 3");
  require(min_epl_gradient >= 0, "min_epl_gradient", "must be >= 0");
  require(min_epl_gradient_new >= 0, "min_epl_gradient_new", "must be >= 0");
  require(image_noise_sigma > 0, "image_noise_sigma", "must be > 0");
  require(pose_sigma_px >= 0, "pose_sigma_px", "must be >= 0");
  require(max_ssd > 0, "max_ssd", "must be > 0");
  require(ambiguity >= 1, "ambiguity", "must be >= 1");
  require(max_scale_change >= 1, "max_scale_change", "must be >= 1");
  require(init_half_window >= 2 && init_half_window <= FLEXVO_MAX_HALF_WINDOW, "init_half_window",
          "must be 2.." + std::to_string(FLEXVO_MAX_HALF_WINDOW));
  require(coarse_min_px == 0 || coarse_min_px >= 8, "coarse_min_px", "must be 0 (off) or >= 8");
  require(select_rows >= 0 && select_rows <= 64, "select_rows",
          "must be 0 (the device's choice) to 64, got " + std::to_string(select_rows));
  require(outlier_sigmas > 0, "outlier_sigmas", "must be > 0");
  require(fail_var_factor >= 1, "fail_var_factor", "must be >= 1");
  require(max_var > 0, "max_var", "must be > 0");
  require(max_validity >= 1, "max_validity", "must be >= 1");
  require(max_blacklist >= 0, "max_blacklist", "must be >= 0");
  require(max_blacklist_new >= 0, "max_blacklist_new", "must be >= 0");
  require(obs_correlation >= 0 && obs_correlation <= 1, "obs_correlation", "must be in [0, 1]");
  require(regularise_radius >= 1 && regularise_radius <= 4, "regularise_radius", "must be 1..4");
  require(agree_sigmas > 0, "agree_sigmas", "must be > 0");
  const int window = (2 * regularise_radius + 1) * (2 * regularise_radius + 1) - 1;
  require(min_support >= 0 && min_support <= window, "min_support",
          "must be 0.." + std::to_string(window));
  require(fill_min >= 0 && fill_min <= window, "fill_min", "must be 0.." + std::to_string(window));
  require(propagation_rel_sigma >= 0, "propagation_rel_sigma", "must be >= 0");
  require(occlusion_margin > 0 && occlusion_margin < 1, "occlusion_margin", "must be in (0, 1)");
}

Mapper::Mapper(vk::Context& ctx, const Rig& rig, const MapperOptions& options)
    : rig_(rig), options_(options), stream_(ctx) {
  options_.validate();
  pairs_ = parse_pairs(options_.pairs, rig_.num_cameras(), "mapper pairs");
  for (int c = 0; c < rig_.num_cameras(); ++c) {
    intrinsics_.push_back(pinhole_levels(rig_.cameras[c], 1)[0]);
    const auto& in = intrinsics_.back();
    cams_.push_back({in.width, in.height, total_px_, 0});
    total_px_ += in.width * in.height;
    max_w_ = std::max(max_w_, in.width);
    max_h_ = std::max(max_h_, in.height);
  }
  // Level 1 of every camera follows level 0 of all of them in the intensity buffers.
  uint32_t px1 = 0;
  for (auto& cam : cams_) {
    cam.offset1 = total_px_ + px1;
    const auto l1 = vk::pyramid_sizes(cam.width, cam.height, 2)[1];
    px1 += l1.width * l1.height;
  }
  const size_t intensity_px = size_t(total_px_) + px1;
  for (const auto* set : {&pairs_.dynamic_pairs, &pairs_.static_pairs}) {
    std::vector<int> per_cam(rig_.num_cameras(), 0);
    for (const auto& p : *set)
      if (++per_cam[p.key_cam] > kMaxPairsPerCamera)
        throw Error("mapper pairs: camera " + std::to_string(p.key_cam) + " is in more than " +
                    std::to_string(kMaxPairsPerCamera) + " pairs");
  }
  // Observation capacity: the larger of the two pair sets, one record per key-camera pixel.
  const size_t obs_capacity = std::max<size_t>(1, depth_observation_records(rig_, pairs_));
  const size_t max_pairs =
      std::max<size_t>(1, std::max(pairs_.dynamic_pairs.size(), pairs_.static_pairs.size()));

  brightness_sums_ = vk::Kernel(ctx, {"depth_brightness_sums", DEPTH_BRIGHTNESS_BINDINGS,
                                      sizeof(gpu::DepthBrightnessParams),
                                      {FLEXVO_BRIGHTNESS_GROUP, 1, 1}, {}});
  brightness_solve_ = vk::Kernel(ctx, {"depth_brightness_solve", DEPTH_BRIGHTNESS_BINDINGS,
                                       sizeof(gpu::DepthBrightnessParams), {1, 1, 1}, {}});
  select_rows_ = uint32_t(select_rows_for(options_.select_rows, ctx.info().type));
  select_ = vk::Kernel(ctx, {"depth_search_select", DEPTH_SEARCH_BINDINGS,
                             sizeof(gpu::DepthSearchParams), kLocal2d, {select_rows_}});
  // The list of pixels with prior and the list without have kernels of their own.
  search_prior_ = vk::Kernel(ctx, {"depth_search_prior", DEPTH_SEARCH_BINDINGS,
                                   sizeof(gpu::DepthSearchParams), {FLEXVO_SEARCH_GROUP, 1, 1}, {}});
  search_ = vk::Kernel(ctx, {"depth_search", DEPTH_SEARCH_BINDINGS,
                             sizeof(gpu::DepthSearchParams), {FLEXVO_SEARCH_GROUP, 1, 1}, {}});
  fuse_ = vk::Kernel(ctx, {"depth_fuse", DEPTH_FUSE_BINDINGS, sizeof(gpu::DepthFuseParams),
                           kLocal2d, {}});
  fuse_listed_ = vk::Kernel(ctx, {"depth_fuse_listed", DEPTH_FUSE_LISTED_BINDINGS,
                                  sizeof(gpu::DepthFuseParams), {FLEXVO_SEARCH_GROUP, 1, 1}, {}});
  regularise_ = vk::Kernel(ctx, {"depth_regularise", DEPTH_REGULARISE_BINDINGS,
                                 sizeof(gpu::DepthRegulariseParams), kLocal2d,
                                 {uint32_t(options_.regularise_radius)}});
  prop_zbuf_ = vk::Kernel(ctx, {"depth_propagate_zbuf", DEPTH_PROPAGATE_ZBUF_BINDINGS,
                                sizeof(gpu::DepthPropagateParams), kLocal2d, {}});
  prop_write_ = vk::Kernel(ctx, {"depth_propagate_write", DEPTH_PROPAGATE_WRITE_BINDINGS,
                                 sizeof(gpu::DepthPropagateParams), kLocal2d, {}});
  pack_rows_ = vk::Kernel(ctx, {"depth_pack_rows", DEPTH_PACK_BINDINGS, sizeof(gpu::DepthPackParams),
                                kLocal2d, {}});

  key_gradient_ = vk::Buffer(ctx, size_t(total_px_) * 2 * sizeof(float));
  key_rows_ = vk::Buffer(ctx, intensity_px * sizeof(uint32_t));
  frame_rows_ = vk::Buffer(ctx, intensity_px * sizeof(uint32_t));
  state_ = vk::Buffer(ctx, size_t(total_px_) * sizeof(gpu::DepthState));
  state_tmp_ = vk::Buffer(ctx, size_t(total_px_) * sizeof(gpu::DepthState));
  cams_buf_ = vk::Buffer(ctx, cams_.size() * sizeof(gpu::DepthCamera));
  pairs_buf_ = vk::Buffer(ctx, max_pairs * sizeof(gpu::DepthPair));
  obs_ = vk::Buffer(ctx, obs_capacity * sizeof(gpu::DepthObs));
  search_counters_ = vk::Buffer(ctx, max_pairs * sizeof(gpu::DepthSearchCounters));
  search_counters_.fill_zero();
  search_lists_ = vk::Buffer(ctx, (FLEXVO_SEARCH_LIST_HEADER + 2 * max_pairs) * sizeof(uint32_t));
  search_lists_.fill_zero();
  search_items_ = vk::Buffer(ctx, obs_capacity * sizeof(uint32_t));
  search_items_.fill_zero();
  {
    const auto bp = brightness_params();
    brightness_partials_ =
        vk::Buffer(ctx, max_pairs * bp.grid_height * FLEXVO_BRIGHTNESS_SUMS * sizeof(float));
    brightness_partials_.fill_zero();
  }
  zbuf_ = vk::Buffer(ctx, size_t(total_px_) * sizeof(uint32_t));
  cams_buf_.upload(cams_.data(), cams_.size() * sizeof(gpu::DepthCamera));
  key_gradient_.fill_zero();
  key_rows_.fill_zero();
  frame_rows_.fill_zero();
  state_.fill_zero();
  state_tmp_.fill_zero();
  obs_.fill_zero();
  key_cam_from_rig_.resize(rig_.num_cameras());
  for (int c = 0; c < rig_.num_cameras(); ++c) key_cam_from_rig_[c] = rig_.cam_from_rig(c);
}

gpu::DepthSearchParams Mapper::search_params() const {
  gpu::DepthSearchParams p{};
  p.num_pairs = static_cast<uint32_t>(last_pair_count_);
  p.max_width = max_w_;
  p.max_height = max_h_;
  p.max_steps = static_cast<uint32_t>(std::min<double>(
      options_.max_search_steps,
      std::max({options_.min_search_px, double(options_.min_search_reach_px),
                std::ceil(options_.max_search_fraction * max_w_)})));
  p.min_idepth = static_cast<float>(options_.min_idepth);
  p.max_idepth = static_cast<float>(options_.max_idepth);
  p.prior_sigmas = static_cast<float>(options_.prior_sigmas);
  p.min_epl_grad = static_cast<float>(options_.min_epl_gradient);
  p.min_epl_grad_new = static_cast<float>(std::max(options_.min_epl_gradient, options_.min_epl_gradient_new));
  p.noise_var = static_cast<float>(options_.image_noise_sigma * options_.image_noise_sigma);
  p.pose_var_px = static_cast<float>(options_.pose_sigma_px * options_.pose_sigma_px);
  p.max_ssd = static_cast<float>(options_.max_ssd);
  p.ambiguity = static_cast<float>(options_.ambiguity);
  p.min_search_px = static_cast<float>(options_.min_search_px);
  p.max_blacklist = options_.max_blacklist;
  p.max_blacklist_new = std::min(options_.max_blacklist, options_.max_blacklist_new);
  p.min_scale = static_cast<float>(1.0 / options_.max_scale_change);
  p.max_scale = static_cast<float>(options_.max_scale_change);
  p.init_half_window = options_.init_half_window;
  p.coarse_min_steps = options_.coarse_min_px;
  return p;
}

gpu::DepthBrightnessParams Mapper::brightness_params() const {
  gpu::DepthBrightnessParams p{};
  p.num_pairs = static_cast<uint32_t>(last_pair_count_);
  p.stride = kBrightnessStride;
  p.grid_height = (max_h_ + kBrightnessStride - 1) / kBrightnessStride;
  p.grad_var = kBrightnessGradVar;
  p.inlier_k = kBrightnessInlier;
  p.min_samples = kBrightnessMinSamples;
  p.min_gain = kBrightnessMinGain;
  p.max_gain = kBrightnessMaxGain;
  return p;
}

gpu::DepthFuseParams Mapper::fuse_params() const {
  gpu::DepthFuseParams p{};
  p.num_pairs = static_cast<uint32_t>(last_pair_count_);
  p.num_cams = static_cast<uint32_t>(cams_.size());
  p.max_width = max_w_;
  p.max_height = max_h_;
  p.outlier_sigmas = static_cast<float>(options_.outlier_sigmas);
  p.fail_var_factor = static_cast<float>(options_.fail_var_factor);
  p.max_var = static_cast<float>(options_.max_var);
  p.max_validity = options_.max_validity;
  p.max_blacklist = options_.max_blacklist;
  p.obs_correlation = static_cast<float>(options_.obs_correlation);
  return p;
}

gpu::DepthRegulariseParams Mapper::regularise_params() const {
  gpu::DepthRegulariseParams p{};
  p.num_cams = static_cast<uint32_t>(cams_.size());
  p.max_width = max_w_;
  p.max_height = max_h_;
  p.radius = options_.regularise_radius;
  p.agree_sigmas = static_cast<float>(options_.agree_sigmas);
  p.min_support = options_.min_support;
  p.fill_min = options_.fill_min;
  p.smoothing = options_.smoothing ? 1u : 0u;
  return p;
}

void Mapper::submit() {
  counters_["dispatches"] += stream_.dispatch_count();
  counters_["submissions"] += 1;
  stream_.submit_and_wait();
  times_.insert(times_.end(), stream_.stage_times().begin(), stream_.stage_times().end());
  if (pending_counters_) {
    // What the search of this submission did: pixels searched and compared samples.
    const auto c = search_counters_.download_vector<gpu::DepthSearchCounters>(last_pair_count_);
    double searched = 0, terms = 0;
    for (const auto& x : c) {
      searched += x.searched;
      terms += double(x.ssd_terms_lo) + 4294967296.0 * double(x.ssd_terms_hi);
    }
    const std::string kind = pending_static_ ? "static" : "temporal";
    // Each pair's two list lengths: the pixels searched around a prior, and those searched
    // over the whole range (coarse to fine), which cost several times more per pixel.
    const auto lists = search_lists_.download_vector<uint32_t>(
        FLEXVO_SEARCH_LIST_HEADER + 2 * size_t(last_pair_count_));
    double without_prior = 0;
    for (size_t q = 0; q < last_pair_count_; ++q)
      without_prior += lists[FLEXVO_SEARCH_LIST_HEADER + 2 * q + 1];
    // The pairs' fitted brightness, kept as the start of the next fit of the same cameras.
    if (options_.fit_brightness) {
      pairs_buf_.download(last_pairs_.data(), last_pair_count_ * sizeof(gpu::DepthPair));
      counters_["bytes_read_back"] += double(last_pair_count_ * sizeof(gpu::DepthPair));
      for (const auto& d : last_pairs_)
        brightness_[{pending_static_ ? 1 : 0, int(d.key_cam), int(d.frame_cam)}] = {d.gain, d.bias};
    }
    counters_["map_" + kind + "_pixels_searched"] += searched;
    counters_["map_" + kind + "_pixels_without_prior"] += without_prior;
    counters_["map_" + kind + "_ssd_terms"] += terms;
    counters_["bytes_read_back"] += double(c.size() * sizeof(gpu::DepthSearchCounters) +
                                           lists.size() * sizeof(uint32_t));
    pending_counters_ = false;
  }
}

void Mapper::record_images(const GpuFrame& frame, vk::Buffer& rows, vk::Buffer* gradient,
                           const std::vector<bool>* which) {
  if (frame.num_cameras() != static_cast<int>(cams_.size()))
    throw Error("mapper: frame has " + std::to_string(frame.num_cameras()) +
                " camera(s), the rig " + std::to_string(cams_.size()));
  if (frame.num_levels() < 2)
    throw Error("mapper: frame pyramids need at least 2 levels (the coarse search reads level 1)");
  // Levels 0 and 1 of every camera as the search's row pairs (depth_pack_rows.comp); the
  // dispatches write disjoint ranges and may overlap.
  stream_.begin_stage("images");
  bool first = true;
  for (size_t c = 0; c < cams_.size(); ++c) {
    if (which && !(*which)[c]) continue;
    const auto& pyr = frame.pyramid(static_cast<int>(c));
    // The packed buffers hold exactly the rig's sizes: a frame of other sizes would write
    // beyond its camera's range.
    const uint32_t w = cams_[c].width, h = cams_[c].height;
    if (pyr.sizes[0].width != w || pyr.sizes[0].height != h ||
        pyr.sizes[1].width != std::max(w / 2, 1u) || pyr.sizes[1].height != std::max(h / 2, 1u))
      throw Error("mapper: camera " + std::to_string(c) + " of the frame is " +
                  std::to_string(pyr.sizes[0].width) + "x" + std::to_string(pyr.sizes[0].height) +
                  ", the rig's " + std::to_string(w) + "x" + std::to_string(h));
    for (int level = 0; level < 2; ++level) {
      gpu::DepthPackParams p{};
      p.src_offset = pyr.offsets[level];
      p.dst_offset = level == 0 ? cams_[c].offset : cams_[c].offset1;
      p.width = pyr.sizes[level].width;
      p.height = pyr.sizes[level].height;
      const std::initializer_list<vk::Binding> buffers = {{DEPTH_PACK_INTENSITY, &pyr.intensity},
                                                          {DEPTH_PACK_ROW_PAIRS, &rows}};
      const auto groups =
          pack_rows_.groups_for(p.width, (p.height + FLEXVO_PACK_ROWS - 1) / FLEXVO_PACK_ROWS);
      if (first) stream_.dispatch(pack_rows_, buffers, p, groups);
      else stream_.dispatch_concurrent(pack_rows_, buffers, p, groups);
      first = false;
    }
  }
  if (gradient)
    for (size_t c = 0; c < cams_.size(); ++c) {
      const auto& pyr = frame.pyramid(static_cast<int>(c));
      const size_t n = size_t(cams_[c].width) * cams_[c].height;
      stream_.copy(pyr.gradient, *gradient, n * 2 * sizeof(float),
                   pyr.offsets[0] * 2 * sizeof(float), cams_[c].offset * 2 * sizeof(float));
    }
  stream_.end_stage();
}

std::vector<MapperPair> Mapper::make_pairs(
    const std::vector<CameraPair>& which, const Eigen::Isometry3d& rigf_from_rigk,
    const std::vector<Eigen::Isometry3d>& cam_from_rig_f) const {
  if (cam_from_rig_f.size() != cams_.size())
    throw Error("mapper: " + std::to_string(cam_from_rig_f.size()) +
                " cam_from_rig pose(s) for a rig of " + std::to_string(cams_.size()));
  std::vector<MapperPair> out;
  for (const auto& p : which)
    out.push_back({p, cam_from_rig_f[p.frame_cam] * rigf_from_rigk *
                          key_cam_from_rig_[p.key_cam].inverse()});  // eq. 11
  return out;
}

template <class Params>
void Mapper::dispatch_lists(const vk::Kernel& with_prior, const vk::Kernel& without,
                            std::initializer_list<vk::Binding> buffers, Params params) {
  params.list = 0;
  stream_.dispatch_indirect(with_prior, buffers, params, search_lists_, 0);
  params.list = 1;
  stream_.dispatch_indirect_concurrent(without, buffers, params, search_lists_,
                                       3 * sizeof(uint32_t));
}

void Mapper::record_search(const std::vector<MapperPair>& pairs, bool static_stereo, bool fit,
                           bool moments, bool probe) {
  last_pairs_.clear();
  uint32_t obs_offset = 0;
  for (const auto& mp : pairs) {
    gpu::DepthPair d{};
    d.camj_from_cami = pack_pose(mp.camj_from_cami);
    const auto& ki = intrinsics_[mp.cams.key_cam];
    const auto& kj = intrinsics_[mp.cams.frame_cam];
    d.fxi = float(ki.fx), d.fyi = float(ki.fy), d.cxi = float(ki.cx), d.cyi = float(ki.cy);
    d.fxj = float(kj.fx), d.fyj = float(kj.fy), d.cxj = float(kj.cx), d.cyj = float(kj.cy);
    d.key_cam = static_cast<uint32_t>(mp.cams.key_cam);
    d.frame_cam = static_cast<uint32_t>(mp.cams.frame_cam);
    d.obs_offset = obs_offset;
    const auto last = brightness_.find(
        {static_stereo ? 1 : 0, int(mp.cams.key_cam), int(mp.cams.frame_cam)});
    d.gain = last == brightness_.end() ? 1.0f : last->second[0];
    d.bias = last == brightness_.end() ? 0.0f : last->second[1];
    obs_offset += cams_[mp.cams.key_cam].width * cams_[mp.cams.key_cam].height;
    last_pairs_.push_back(d);
  }
  assert(obs_offset * sizeof(gpu::DepthObs) <= obs_.size());
  last_pair_count_ = last_pairs_.size();
  if (last_pairs_.empty()) return;
  // Host writes before recording: the Stream contract (nothing in flight uses pairs_buf_).
  pairs_buf_.upload(last_pairs_.data(), last_pairs_.size() * sizeof(gpu::DepthPair));
  const vk::Buffer& frame = static_stereo ? key_rows_ : frame_rows_;
  if (options_.fit_brightness && fit) record_brightness(frame, moments);
  stream_.begin_stage(static_stereo ? "static_stereo_search" : "search");
  stream_.fill(search_counters_, 0u);
  pending_counters_ = true;
  pending_static_ = static_stereo;
  // Empty lists whose dispatches cover no workgroup along x until the select pass appends (one
  // row along y; the select pass adds rows of FLEXVO_SEARCH_ROW_GROUPS workgroups).
  const auto num_pairs = static_cast<uint32_t>(last_pairs_.size());
  std::vector<uint32_t> lists(FLEXVO_SEARCH_LIST_HEADER + 2 * last_pairs_.size(), 0u);
  lists[1] = lists[4] = 1;
  lists[2] = lists[5] = num_pairs;
  stream_.update(search_lists_, lists.data(), lists.size() * sizeof(uint32_t));
  const std::initializer_list<vk::Binding> buffers = {
      {DEPTH_SEARCH_KEY_INTENSITY, &key_rows_},
      {DEPTH_SEARCH_KEY_GRADIENT, &key_gradient_},
      {DEPTH_SEARCH_FRAME_INTENSITY, &frame},
      {DEPTH_SEARCH_STATES, &state_},
      {DEPTH_SEARCH_CAMERAS, &cams_buf_},
      {DEPTH_SEARCH_PAIRS, &pairs_buf_},
      {DEPTH_SEARCH_OBSERVATIONS, &obs_},
      {DEPTH_SEARCH_COUNTERS, &search_counters_},
      {DEPTH_SEARCH_LISTS, &search_lists_},
      {DEPTH_SEARCH_ITEMS, &search_items_}};
  gpu::DepthSearchParams params = search_params();
  if (probe) {
    params.zero_mean = 1;
    params.sample_stride = kBrightnessStride;
  }
  const uint32_t stride = std::max(params.sample_stride, 1u);
  stream_.dispatch(select_, buffers, params,
                   select_.groups_for((max_w_ + stride - 1) / stride,
                                      ((max_h_ + stride - 1) / stride + select_rows_ - 1) /
                                          select_rows_,
                                      num_pairs));
  dispatch_lists(search_prior_, search_, buffers, params);
  stream_.end_stage();
}

void Mapper::record_brightness(const vk::Buffer& frame, bool moments) {
  stream_.begin_stage("brightness");
  const std::initializer_list<vk::Binding> buffers = {
      {DEPTH_BRIGHTNESS_KEY_INTENSITY, &key_rows_},
      {DEPTH_BRIGHTNESS_KEY_GRADIENT, &key_gradient_},
      {DEPTH_BRIGHTNESS_FRAME_INTENSITY, &frame},
      {DEPTH_BRIGHTNESS_STATES, &state_},
      {DEPTH_BRIGHTNESS_CAMERAS, &cams_buf_},
      {DEPTH_BRIGHTNESS_PAIRS, &pairs_buf_},
      {DEPTH_BRIGHTNESS_PARTIALS, &brightness_partials_}};
  gpu::DepthBrightnessParams params = brightness_params();
  params.use_moments = moments ? 1u : 0u;
  // Pass 0 writes each pair's reduced-major-axis fit, pass 1 refits about it (each solve reads
  // what the sums before it left).
  for (uint32_t pass = 0; pass < 2; ++pass) {
    params.pass = pass;
    stream_.dispatch(brightness_sums_, buffers, params,
                     {(params.grid_height + FLEXVO_BRIGHTNESS_GROUP - 1) / FLEXVO_BRIGHTNESS_GROUP, 1,
                      params.num_pairs});
    stream_.dispatch(brightness_solve_, buffers, params, {1, 1, params.num_pairs});
  }
  stream_.end_stage();
}

void Mapper::record_fuse(bool listed) {
  if (last_pair_count_ == 0) return;
  stream_.begin_stage("fusion");
  if (!listed) {
    stream_.dispatch(fuse_,
                     {{DEPTH_FUSE_STATES, &state_},
                      {DEPTH_FUSE_CAMERAS, &cams_buf_},
                      {DEPTH_FUSE_PAIRS, &pairs_buf_},
                      {DEPTH_FUSE_OBSERVATIONS, &obs_}},
                     fuse_params(),
                     fuse_.groups_for(max_w_, max_h_, static_cast<uint32_t>(cams_.size())));
  } else {
    // A camera's pixel is in the same list for each of its pairs, so the two dispatches
    // write different states.
    dispatch_lists(fuse_listed_, fuse_listed_,
                   {{DEPTH_FUSE_STATES, &state_},
                    {DEPTH_FUSE_CAMERAS, &cams_buf_},
                    {DEPTH_FUSE_PAIRS, &pairs_buf_},
                    {DEPTH_FUSE_OBSERVATIONS, &obs_},
                    {DEPTH_FUSE_LISTS, &search_lists_},
                    {DEPTH_FUSE_ITEMS, &search_items_}},
                   fuse_params());
  }
  stream_.end_stage();
}

void Mapper::record_regularise() {
  stream_.begin_stage("regularise");
  stream_.dispatch(regularise_,
                   {{DEPTH_REGULARISE_STATES_IN, &state_},
                    {DEPTH_REGULARISE_STATES_OUT, &state_tmp_},
                    {DEPTH_REGULARISE_CAMERAS, &cams_buf_}},
                   regularise_params(),
                   regularise_.groups_for(max_w_,
                                          (max_h_ + FLEXVO_REGULARISE_ROWS - 1) / FLEXVO_REGULARISE_ROWS,
                                          static_cast<uint32_t>(cams_.size())));
  // The output becomes the state: the buffers swap roles (the recorded dispatch keeps the
  // handles it was given) instead of a copy of every state back (14.5 MB at KITTI's size). The
  // old states are overwritten whole before they are read again (every pixel of every camera
  // here, the fill in record_propagate).
  std::swap(state_, state_tmp_);
  stream_.end_stage();
}

void Mapper::record_propagate(const Eigen::Isometry3d& rignew_from_rigk,
                              const std::vector<Eigen::Isometry3d>& cam_from_rig_new) {
  if (cam_from_rig_new.size() != cams_.size())
    throw Error("mapper: " + std::to_string(cam_from_rig_new.size()) +
                " cam_from_rig pose(s) for a rig of " + std::to_string(cams_.size()));
  stream_.begin_stage("propagate");
  stream_.fill(zbuf_, 0xffffffffu);
  stream_.fill(state_tmp_, 0u);
  std::vector<gpu::DepthPropagateParams> params;
  for (size_t c = 0; c < cams_.size(); ++c) {
    gpu::DepthPropagateParams p{};
    const Eigen::Isometry3d camnew_from_camold =
        cam_from_rig_new[c] * rignew_from_rigk * key_cam_from_rig_[c].inverse();
    p.camnew_from_camold = pack_pose(camnew_from_camold);
    const auto& k = intrinsics_[c];
    p.fx = float(k.fx), p.fy = float(k.fy), p.cx = float(k.cx), p.cy = float(k.cy);
    p.width = cams_[c].width;
    p.height = cams_[c].height;
    p.offset = cams_[c].offset;
    p.rel_sigma = static_cast<float>(options_.propagation_rel_sigma);
    p.occlusion_margin = static_cast<float>(options_.occlusion_margin);
    params.push_back(p);
  }
  // Cameras write disjoint ranges, so each pass's dispatches may overlap.
  for (size_t c = 0; c < cams_.size(); ++c) {
    const auto groups = prop_zbuf_.groups_for(cams_[c].width, cams_[c].height);
    const std::initializer_list<vk::Binding> buffers = {{DEPTH_PROPAGATE_STATES_OLD, &state_},
                                                        {DEPTH_PROPAGATE_ZBUF, &zbuf_}};
    if (c == 0) stream_.dispatch(prop_zbuf_, buffers, params[c], groups);
    else stream_.dispatch_concurrent(prop_zbuf_, buffers, params[c], groups);
  }
  for (size_t c = 0; c < cams_.size(); ++c) {
    const auto groups = prop_write_.groups_for(cams_[c].width, cams_[c].height);
    const std::initializer_list<vk::Binding> buffers = {{DEPTH_PROPAGATE_STATES_OLD, &state_},
                                                        {DEPTH_PROPAGATE_ZBUF, &zbuf_},
                                                        {DEPTH_PROPAGATE_STATES_NEW, &state_tmp_}};
    if (c == 0) stream_.dispatch(prop_write_, buffers, params[c], groups);
    else stream_.dispatch_concurrent(prop_write_, buffers, params[c], groups);
  }
  std::swap(state_, state_tmp_);  // as in record_regularise
  stream_.end_stage();
  key_cam_from_rig_ = cam_from_rig_new;
}

void Mapper::set_keyframe(const GpuFrame& frame,
                          const std::vector<Eigen::Isometry3d>& cam_from_rig) {
  if (cam_from_rig.size() != cams_.size())
    throw Error("mapper: " + std::to_string(cam_from_rig.size()) +
                " cam_from_rig pose(s) for a rig of " + std::to_string(cams_.size()));
  record_images(frame, key_rows_, &key_gradient_);
  key_cam_from_rig_ = cam_from_rig;
  times_.clear();
  counters_.clear();
  submit();
}

void Mapper::initialise(const GpuFrame& frame,
                        const std::vector<Eigen::Isometry3d>& cam_from_rig, bool probe_brightness) {
  times_.clear();
  counters_.clear();
  if (cam_from_rig.size() != cams_.size())
    throw Error("mapper: " + std::to_string(cam_from_rig.size()) +
                " cam_from_rig pose(s) for a rig of " + std::to_string(cams_.size()));
  key_cam_from_rig_ = cam_from_rig;
  record_images(frame, key_rows_, &key_gradient_);
  stream_.fill(state_, 0u);
  const auto pairs = make_pairs(pairs_.static_pairs, Eigen::Isometry3d::Identity(), cam_from_rig);
  // No estimates yet to fit the brightness from, and a fit from a search that assumed a
  // brightness is biased towards it (the matches it finds are where the images agree under that
  // assumption). So a probe first: static stereo of the pixels the fit samples, with zero-mean
  // windows (blind to an offset, nearly so to a gain), fused, and the fit from its estimates
  // (where those are too few, none). The static stereo proper then runs with
  // that fit, or with the brightness it started from where the fit is within
  // kBrightnessChangeUnits of it (cameras that agree keep gain 1, bias 0 exactly);
  // docs/decisions.md, "Brightness of the search pairs".
  if (options_.fit_brightness && probe_brightness && !pairs.empty()) {
    record_search(pairs, true, /*fit=*/false, /*moments=*/false, /*probe=*/true);
    const std::vector<gpu::DepthPair> start = last_pairs_;
    record_fuse(/*listed=*/true);  // the probe wrote the observations of its pixels only
    // Without enough correspondences the start is kept: the images' moments are no fit for
    // cameras that see different parts of the scene (ladybug6's neighbours overlap little:
    // with the moments its ATE went 0.70% -> 0.88% of path, recall@3% 0.16 -> 0.08).
    record_brightness(key_rows_, /*moments=*/false);
    submit();
    for (size_t k = 0; k < start.size(); ++k) {
      const auto& f = last_pairs_[k];
      bool changed = false;
      for (const float v : {kBrightnessChangeLow, kBrightnessChangeHigh})
        changed |= std::abs((f.gain - start[k].gain) * v + (f.bias - start[k].bias)) >
                   kBrightnessChangeUnits;
      if (!changed)
        brightness_[{1, int(f.key_cam), int(f.frame_cam)}] = {start[k].gain, start[k].bias};
    }
    stream_.fill(state_, 0u);
  }
  record_search(pairs, true, /*fit=*/false);
  record_fuse();
  record_regularise();
  submit();
}

void Mapper::update(const GpuFrame& frame, const Eigen::Isometry3d& rigf_from_rigk,
                    const std::vector<Eigen::Isometry3d>& cam_from_rig_frame) {
  times_.clear();
  counters_.clear();
  const auto pairs = make_pairs(pairs_.dynamic_pairs, rigf_from_rigk, cam_from_rig_frame);
  // Only the frame cameras of the pairs are read (and need to be uploaded).
  std::vector<bool> read(cams_.size(), false);
  for (const auto& pr : pairs) read[pr.cams.frame_cam] = true;
  record_images(frame, frame_rows_, nullptr, &read);
  record_search(pairs, false);
  // Every state here passed a fusion (static stereo's or an update's) and a regularisation
  // since, which keeps what the fusion checks: only the searched pixels can change.
  record_fuse(true);
  record_regularise();
  submit();
}

void Mapper::propagate_to(const GpuFrame& frame, const Eigen::Isometry3d& rignew_from_rigk,
                          const std::vector<Eigen::Isometry3d>& cam_from_rig_new) {
  times_.clear();
  counters_.clear();
  record_propagate(rignew_from_rigk, cam_from_rig_new);
  record_regularise();
  record_images(frame, key_rows_, &key_gradient_);
  if (!pairs_.static_pairs.empty()) {
    record_search(
        make_pairs(pairs_.static_pairs, Eigen::Isometry3d::Identity(), cam_from_rig_new), true);
    record_fuse();
    record_regularise();
  }
  submit();
}

void Mapper::search(const GpuFrame* frame, const std::vector<MapperPair>& pairs) {
  times_.clear();
  counters_.clear();
  if (frame) record_images(*frame, frame_rows_, nullptr);
  record_search(pairs, frame == nullptr, /*fit=*/true, /*moments=*/true);
  submit();
}

void Mapper::fuse() {
  times_.clear();
  counters_.clear();
  record_fuse();
  submit();
}

void Mapper::fuse_listed() {
  times_.clear();
  counters_.clear();
  record_fuse(true);
  submit();
}

void Mapper::regularise() {
  times_.clear();
  counters_.clear();
  record_regularise();
  submit();
}

void Mapper::propagate(const Eigen::Isometry3d& rignew_from_rigk,
                       const std::vector<Eigen::Isometry3d>& cam_from_rig_new) {
  times_.clear();
  counters_.clear();
  record_propagate(rignew_from_rigk, cam_from_rig_new);
  submit();
}

std::vector<gpu::DepthState> Mapper::download_state() const {
  return state_.download_vector<gpu::DepthState>(total_px_);
}

void Mapper::upload_state(const std::vector<gpu::DepthState>& state) {
  assert(state.size() == total_px_);
  state_.upload(state.data(), state.size() * sizeof(gpu::DepthState));
}

std::vector<gpu::DepthObs> Mapper::download_observations() const {
  size_t n = 0;
  for (const auto& p : last_pairs_) n += size_t(cams_[p.key_cam].width) * cams_[p.key_cam].height;
  return obs_.download_vector<gpu::DepthObs>(n);
}

void Mapper::upload_observations(const std::vector<gpu::DepthObs>& obs) {
  assert(obs.size() * sizeof(gpu::DepthObs) <= obs_.size());
  obs_.upload(obs.data(), obs.size() * sizeof(gpu::DepthObs));
}

namespace {
std::vector<uint32_t> words_of(const vk::Buffer& rows) {
  return rows.download_vector<uint32_t>(rows.size() / sizeof(uint32_t));
}
// The intensities of row-pair words (their low halves, exact: depth_pack_rows.comp).
std::vector<float> intensities_of(const std::vector<uint32_t>& rows) {
  std::vector<float> out(rows.size());
  for (size_t i = 0; i < rows.size(); ++i) out[i] = float(rows[i] & 0xffffu) / 64.0f;
  return out;
}
}  // namespace

std::vector<float> Mapper::download_key_intensity() const {
  return intensities_of(words_of(key_rows_));
}
std::vector<uint32_t> Mapper::download_key_rows() const { return words_of(key_rows_); }
std::vector<float> Mapper::download_key_gradient() const {
  return key_gradient_.download_vector<float>(size_t(total_px_) * 2);
}
std::vector<float> Mapper::download_frame_intensity() const {
  return intensities_of(words_of(frame_rows_));
}

void Mapper::set_depth(const std::vector<cv::Mat>& idepth, const std::vector<cv::Mat>& var) {
  if (idepth.size() != cams_.size() || var.size() != cams_.size())
    throw Error("mapper: set_depth needs one inverse depth and one variance map per camera");
  std::vector<gpu::DepthState> state(total_px_, gpu::DepthState{0, 0, 0, 0});
  for (size_t c = 0; c < cams_.size(); ++c) {
    const auto& cam = cams_[c];
    if (idepth[c].type() != CV_32F || var[c].type() != CV_32F ||
        idepth[c].cols != int(cam.width) || idepth[c].rows != int(cam.height) ||
        var[c].size() != idepth[c].size())
      throw Error("mapper: set_depth camera " + std::to_string(c) + ": expected CV_32F " +
                  std::to_string(cam.width) + "x" + std::to_string(cam.height) + " maps");
    for (uint32_t y = 0; y < cam.height; ++y)
      for (uint32_t x = 0; x < cam.width; ++x) {
        const float d = idepth[c].at<float>(y, x), v = var[c].at<float>(y, x);
        if (std::isfinite(d) && d > 0 && std::isfinite(v) && v > 0)
          state[cam.offset + y * cam.width + x] = {d, v, options_.max_validity, 0};
      }
  }
  upload_state(state);
}

void Mapper::depth_and_variance(int cam, cv::Mat* inv_depth, cv::Mat* var) const {
  const auto& c = cams_.at(cam);
  const auto state =
      state_.download_vector<gpu::DepthState>(size_t(c.width) * c.height, c.offset);
  cv::Mat d(int(c.height), int(c.width), CV_32F), v(int(c.height), int(c.width), CV_32F);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (uint32_t i = 0; i < c.width * c.height; ++i) {
    const auto& s = state[i];
    const int y = int(i / c.width), x = int(i % c.width);
    d.at<float>(y, x) = s.validity > 0 ? s.idepth : nan;
    v.at<float>(y, x) = s.validity > 0 ? s.var : nan;
  }
  if (inv_depth) *inv_depth = d;
  if (var) *var = v;
}

cv::Mat Mapper::inverse_depth(int cam) const {
  cv::Mat d;
  depth_and_variance(cam, &d, nullptr);
  return d;
}

cv::Mat Mapper::variance(int cam) const {
  cv::Mat v;
  depth_and_variance(cam, nullptr, &v);
  return v;
}

}  // namespace flexvo
