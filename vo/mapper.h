// Keyframe depth on the GPU (§3.1, §3.4-3.6): epipolar search for every enabled camera pair,
// multi-observation fusion, regularisation, propagation to a new keyframe and static stereo.
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <array>
#include <map>
#include <string>
#include <vector>

#include "depth_layouts.h"
#include "rigs/rig.h"
#include "runtime/buffer.h"
#include "runtime/context.h"
#include "runtime/kernel.h"
#include "runtime/stream.h"
#include "vo/camera_pairs.h"
#include "vo/frame.h"
#include "vo/option_check.h"

namespace flexvo {

// Every mapping option with its default. Inverse depths in 1/m, intensities in [0,255].
struct MapperOptions {
  // Pairs (docs/DESIGN.md presets): dynamic pairs update the keyframe from tracked frames, the "+S"
  // static pairs run static stereo inside the keyframe (initialisation and new keyframes).
  // "all+S", as the paper maps flexible rigs (LR2LR+S, §4.2); the odometry sets it from its pairs.
  std::string pairs = "all+S";
  // Search range for pixels without estimate (min 0 = the point at infinity).
  double min_idepth = 0.0;
  double max_idepth = 10.0;   // 0.1 m; untuned (LSD-SLAM's MIN_DEPTH is 0.05 m)
  // prior_sigmas 2 is LSD-SLAM's STEREO_EPL_VAR_FAC (§3.1 writes D +- 3 V).
  double prior_sigmas = 2.0;  // prior range: D +- prior_sigmas * sigma
  double min_search_px = 5.0; // shorter prior ranges are widened so the parabola has room
  // An untuned cap on one search's steps; with max_search_fraction 0.16 it binds only on
  // images wider than 12800 px.
  int max_search_steps = 2048;
  // Searches run from the far end of the range (the smallest inverse depth) for at most this
  // share of the image width: the largest disparity (temporal or static) searched. Longer lines
  // mostly add wrong minima (docs/decisions.md, "Search length"). A scene nearer than
  // fx * baseline / (fraction * width) is not matched at once (it is reached by propagation
  // and temporal pairs as the rig approaches, or raise this).
  double max_search_fraction = 0.16;
  // ... but never less than this many px: small images of near scenes keep their disparities
  // (docs/decisions.md, "Search length").
  int min_search_reach_px = 64;
  // |grad . line direction| in intensity/px to search. Low on purpose: the observation's
  // variance already grows as 1 / (grad . line)^2, so weak pixels get weak weights instead of
  // none (docs/decisions.md, "Epipolar gradient threshold").
  double min_epl_gradient = 1.0;
  // The same for a pixel without prior, whose line is searched whole (coarse to fine, several
  // times the work of a prior's window); the larger of the two applies.
  double min_epl_gradient_new = 1.0;
  // Both sigmas were set together with min_epl_gradient 1, measured as one change (commit 017ee4a).
  double image_noise_sigma = 1.0;  // per image, intensity units
  double pose_sigma_px = 0.1;      // geometric error of the line position, px
  // max_ssd is untuned (LSD-SLAM's MAX_ERROR_STEREO is 1300); ambiguity is LSD-SLAM's
  // MIN_DISTANCE_ERROR_STEREO.
  double max_ssd = 1000.0;         // 5-sample SSD: an rms error of ~14 intensity units
  double ambiguity = 1.5;          // second best (not adjacent) below ambiguity * best: reject
  // The keyframe's 5 samples are spaced 1 / scale apart, scale = frame px per keyframe px
  // along the line (forward motion magnifies near surfaces); beyond this ratio either way the
  // patch is too distorted to compare and the pair is skipped for that pixel. 2 is untuned
  // (LSD-SLAM skips outside 0.7-1.4).
  double max_scale_change = 2.0;
  // Pixels without estimate are searched over the whole range with a window of
  // 2 * init_half_window + 1 samples (pixels with a prior: 5). A 5-sample window finds an
  // equally good second match too often on a line hundreds of px long.
  int init_half_window = 6;
  // Lines of a pixel without estimate at least this many px long are searched coarse to fine
  // (pyramid level 1 with init_half_window + 1 samples, then level 0 around the two best;
  // docs/decisions.md, "Coarse-to-fine search"); 0: always the whole line at level 0. 16 for
  // twice the speed; the accuracy it trades is measured there.
  int coarse_min_px = 16;
  // Rows of one column that each invocation of the search's select pass works through; 0: the
  // device's choice (select_rows_for: 8 on a CPU device such as lavapipe, where an invocation
  // of that kernel costs about a third of its work even where it returns at once; 1 on a GPU,
  // which wants many invocations). The results are the same for any value (docs/decisions.md,
  // "Rows per select invocation").
  int select_rows = 0;
  // Fusion. fail_var_factor and max_var are LSD-SLAM's (FAIL_VAR_INC_FAC, MAX_VAR = 0.5^2);
  // outlier_sigmas, max_validity and max_blacklist are untuned.
  double outlier_sigmas = 2.0;     // farther than this from the prior (combined sigma): outlier
  double fail_var_factor = 1.1;    // prior variance grows by this per outlier
  double max_var = 0.25;           // variance above this: no estimate
  int max_validity = 20;
  int max_blacklist = 8;           // pixels failing more often are no longer searched
  // A pixel without estimate whose whole-range searches failed more often than this in the
  // current keyframe is no longer searched (LSD-SLAM's MIN_BLACKLIST -1: two failures); the
  // smaller of the two limits applies (docs/decisions.md, "Failed new pixels").
  int max_blacklist_new = 1;
  // Correlation of repeated observations of one keyframe pixel: an update leaves its variance
  // no smaller than this times the update's most certain observation's, so that no more than
  // 1/obs_correlation observations' worth of certainty builds up (docs/decisions.md,
  // "Correlated observations"). 0: independent observations.
  double obs_correlation = 0.1;
  // Regularisation (after every update and after propagation). Radius 2: LSD-SLAM's 5x5
  // neighbourhood; the three thresholds were set with the weak-pixel weights above, measured
  // as one change (commit 017ee4a).
  int regularise_radius = 2;
  double agree_sigmas = 1.5;  // neighbours within this take part in smoothing / filling
  int min_support = 6;        // fewer agreeing neighbours (of 24): an isolated estimate, removed
  int fill_min = 6;           // holes with this many agreeing neighbours are filled (0: off)
  bool smoothing = true;      // on: the paper smooths after every update (§3.1, step 3)
  // Propagation.
  // Prediction noise, relative to the inverse depth. Small: larger values gain little depth
  // recall and cost pose accuracy (docs/decisions.md, "Propagation noise").
  double propagation_rel_sigma = 0.005;
  double occlusion_margin = 0.1;         // a 3x3 neighbour this much nearer occludes; untuned
  // Brightness. Each search pair's affine brightness (frame = gain * keyframe + bias) is fitted
  // on the device before its search, from the keyframe's estimates projected into the frame
  // camera (before a map's first static stereo, which has none yet, from a probe of the fit's
  // pixels: initialise), and the search compares the keyframe's samples so transformed: cameras
  // with their own auto-exposure, and exposure changes between keyframe and frame
  // (docs/decisions.md, "Brightness of the search pairs"). false: gain 1, bias 0.
  bool fit_brightness = true;

  // Throws flexvo::Error naming the first bad field after `prefix` (vo/option_check.h; the
  // Mapper's prefix is "mapper option ", the odometry's "<source>: mapper.").
  void validate(const std::string& prefix = "mapper option ") const;
};

// The select pass's rows per invocation: `option` when it is >= 1, else 8 on a CPU device
// (device type "cpu", see vk::DeviceInfo::type) and 1 on any other.
inline int select_rows_for(int option, const std::string& device_type) {
  return device_choice(option, device_type, 8, 1);
}

// Per pair: which cameras and where the pair's camj_from_cami came from.
struct MapperPair {
  CameraPair cams;
  Eigen::Isometry3d camj_from_cami = Eigen::Isometry3d::Identity();
};

class Mapper {
 public:
  Mapper(vk::Context& ctx, const Rig& rig, const MapperOptions& options);

  // First keyframe: copies the frame's level-0 images and runs static stereo (absolute scale).
  // The frame's pyramids must have been built (stream submitted). probe_brightness: the static
  // pairs' brightness is probed and fitted first (with fit_brightness; see the .cpp); false:
  // the brightness of the last static stereo (the same images again at other rig parameters,
  // as the pan settling's candidates, which must be compared under one brightness).
  void initialise(const GpuFrame& frame, const std::vector<Eigen::Isometry3d>& cam_from_rig,
                  bool probe_brightness = true);
  // Depth update of the keyframe from a tracked frame: search over every dynamic pair,
  // fusion, regularisation.
  void update(const GpuFrame& frame, const Eigen::Isometry3d& rigf_from_rigk,
              const std::vector<Eigen::Isometry3d>& cam_from_rig_frame);
  // New keyframe: propagates every camera's depth to `frame` (same camera), regularises,
  // then one round of static stereo in the new keyframe.
  void propagate_to(const GpuFrame& frame, const Eigen::Isometry3d& rignew_from_rigk,
                    const std::vector<Eigen::Isometry3d>& cam_from_rig_new);

  // Inverse depth and variance of one keyframe camera, CV_32F, NaN where there is none.
  cv::Mat inverse_depth(int cam) const;
  cv::Mat variance(int cam) const;
  // Both maps of one camera from one read-back (either pointer may be null).
  void depth_and_variance(int cam, cv::Mat* inv_depth, cv::Mat* var) const;
  // GPU stage times of the last call (search, fusion, regularise, propagate, static_stereo).
  const std::vector<vk::StageTime>& stage_times() const { return times_; }
  const PairConfig& pairs() const { return pairs_; }
  // Device-independent work of the last call (dispatches, submissions, bytes read back, ...).
  const std::map<std::string, double>& counters() const { return counters_; }
  const MapperOptions& options() const { return options_; }

  // Building blocks (each submits and waits; used by the parity tests).
  void set_keyframe(const GpuFrame& frame, const std::vector<Eigen::Isometry3d>& cam_from_rig);
  // Sets every camera's state from inverse depth / variance maps (NaN: none).
  void set_depth(const std::vector<cv::Mat>& idepth, const std::vector<cv::Mat>& var);
  // Search of the given pairs; `frame` null: the keyframe's own images (static stereo).
  void search(const GpuFrame* frame, const std::vector<MapperPair>& pairs);
  void fuse();
  // Fusion of the pixels the last search listed, as update() runs it: the same states as
  // fuse() bit for bit where every valid state has passed a fusion (variance at most max_var,
  // inverse depth positive); a pixel no pair searched keeps its state.
  void fuse_listed();
  void regularise();
  void propagate(const Eigen::Isometry3d& rignew_from_rigk,
                 const std::vector<Eigen::Isometry3d>& cam_from_rig_new);
  std::vector<gpu::DepthState> download_state() const;
  void upload_state(const std::vector<gpu::DepthState>& state);
  std::vector<gpu::DepthObs> download_observations() const;
  void upload_observations(const std::vector<gpu::DepthObs>& obs);
  // Host copies of what the kernels read (packed over cameras; the intensities hold level 0 of
  // every camera, then level 1 at DepthCamera::offset1).
  std::vector<float> download_key_intensity() const;
  // The row-pair words the search reads (depth_pack_rows.comp), packed like the intensities.
  std::vector<uint32_t> download_key_rows() const;
  std::vector<float> download_key_gradient() const;  // gx, gy interleaved
  std::vector<float> download_frame_intensity() const;
  const std::vector<gpu::DepthCamera>& cameras() const { return cams_; }
  // The DepthPair records the last search used (obs offsets and fitted brightness included).
  const std::vector<gpu::DepthPair>& last_pairs() const { return last_pairs_; }
  gpu::DepthSearchParams search_params() const;
  gpu::DepthBrightnessParams brightness_params() const;
  gpu::DepthFuseParams fuse_params() const;
  gpu::DepthRegulariseParams regularise_params() const;

 private:
  // The frame's levels 0 and 1 as the search's row pairs into `rows` (depth_pack_rows.comp),
  // and level 0's gradient into `gradient` (if given).
  // Packs the frame's cameras (those `which` marks, or all) into `rows` (and their gradients).
  void record_images(const GpuFrame& frame, vk::Buffer& rows, vk::Buffer* gradient,
                     const std::vector<bool>* which = nullptr);
  // fit: the pairs' brightness is fitted first (if options_.fit_brightness), from the
  // correspondences or, with `moments`, the images' moments where those are too few; each pair
  // starts from (and without a fit keeps) the last brightness fitted for its cameras.
  // probe: the brightness probe of initialise (zero-mean windows, the fit's pixels only).
  void record_search(const std::vector<MapperPair>& pairs, bool static_stereo, bool fit = true,
                     bool moments = false, bool probe = false);
  // The brightness fit of the pairs in pairs_buf_ (depth_brightness.comp), before their search
  // of `frame` (the frame's rows, or the keyframe's for static stereo).
  void record_brightness(const vk::Buffer& frame, bool moments);
  // The last brightness fitted (gain, bias) per (static?, key camera, frame camera).
  std::map<std::array<int, 3>, std::array<float, 2>> brightness_;
  // A kernel's two dispatches over the search's lists, sized by them: the list with prior
  // (params.list 0), then the one without (1), which may overlap the first (the lists hold
  // different pixels of each camera).
  template <class Params>
  void dispatch_lists(const vk::Kernel& with_prior, const vk::Kernel& without,
                      std::initializer_list<vk::Binding> buffers, Params params);
  // listed: only the pixels the last search listed (an update; see Mapper::update).
  void record_fuse(bool listed = false);
  void record_regularise();
  void record_propagate(const Eigen::Isometry3d& rignew_from_rigk,
                        const std::vector<Eigen::Isometry3d>& cam_from_rig_new);
  std::vector<MapperPair> make_pairs(const std::vector<CameraPair>& which,
                                     const Eigen::Isometry3d& rigf_from_rigk,
                                     const std::vector<Eigen::Isometry3d>& cam_from_rig_f) const;
  void submit();

  Rig rig_;
  MapperOptions options_;
  PairConfig pairs_;
  std::vector<PinholeLevel> intrinsics_;  // level 0 per camera
  std::vector<gpu::DepthCamera> cams_;
  uint32_t total_px_ = 0, max_w_ = 0, max_h_ = 0;
  uint32_t select_rows_ = 1;  // select_rows_for(options_.select_rows, the device type)
  std::vector<Eigen::Isometry3d> key_cam_from_rig_;
  std::vector<gpu::DepthPair> last_pairs_;
  size_t last_pair_count_ = 0;

  vk::Kernel brightness_sums_, brightness_solve_;
  vk::Kernel select_, search_prior_, search_, fuse_, fuse_listed_, regularise_, prop_zbuf_, prop_write_, pack_rows_;
  // search_lists_: the indirect dispatch sizes and list lengths (depth_layouts.h), search_items_:
  // the listed pixels, one slot per observation.
  // key_rows_ / frame_rows_: the intensities as the search reads them (depth_pack_rows.comp).
  vk::Buffer key_gradient_, key_rows_, frame_rows_, state_, state_tmp_, cams_buf_,
      pairs_buf_, obs_, zbuf_, search_counters_, search_lists_, search_items_,
      brightness_partials_;
  bool pending_counters_ = false, pending_static_ = false;
  vk::Stream stream_;
  std::vector<vk::StageTime> times_;
  std::map<std::string, double> counters_;
};

}  // namespace flexvo
