#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
// Multi-observation fusion (§3.5): one invocation per (pixel, keyframe camera) merges the
// observations of every pair of that camera into its state with product-then-merge (14-16).
// Variant FLEXVO_FUSE_LISTED (depth_fuse_listed): one invocation per pixel the search listed
// (the lists of depth_search.comp, dispatched with their indirect sizes), for updates whose
// states all passed a fusion before, where a pixel no pair searched keeps its state exactly
// (docs/decisions.md, "Fusion of the listed pixels").
#include "depth_common.glsl"

// DepthStates as uvec4 (depth_state, depth_common.glsl).
layout(std430, binding = DEPTH_FUSE_STATES) buffer States { uvec4 states[]; };
layout(std430, binding = DEPTH_FUSE_CAMERAS) readonly buffer Cameras { DepthCamera cams[]; };
layout(std430, binding = DEPTH_FUSE_PAIRS) readonly buffer Pairs { DepthPair pairs[]; };
// DepthObs words (depth_obs, depth_common.glsl).
layout(std430, binding = DEPTH_FUSE_OBSERVATIONS) readonly buffer Observations { uvec4 obs[]; };
layout(push_constant) uniform Push { DepthFuseParams p; };
#ifdef FLEXVO_FUSE_LISTED
layout(std430, binding = DEPTH_FUSE_LISTS) readonly buffer Lists {
  uint dispatch_size[FLEXVO_SEARCH_LIST_HEADER];
  uvec2 list_length[];  // per pair: (with prior, without prior)
};
layout(std430, binding = DEPTH_FUSE_ITEMS) readonly buffer Items { uint items[]; };
#endif

// An observation that agrees with the prior (d0, v0) within outlier_sigmas combined sigma.
bool agrees(DepthObs ob, float d0, float v0) {
  const float diff = ob.idepth - d0;
  return diff * diff <= p.outlier_sigmas * p.outlier_sigmas * (v0 + ob.var);
}

// Merges camera c's pixel pix (y * width + x).
void fuse(uint c, DepthCamera cam, uint pix) {
  DepthState s = depth_state(states[cam.offset + pix]);
  if (s.blacklist > p.max_blacklist) return;  // the search skipped it, nothing to fuse

  // Prior: the state, or for a new pixel the observation with the smallest variance.
  bool have_prior = s.validity > 0;
  float d0 = s.idepth, v0 = s.var;
  int failed = 0;  // ambiguous or bad matches
  uint prior_pair = 0xffffffffu;
  if (!have_prior) {
    for (uint k = 0; k < p.num_pairs; ++k) {
      if (pairs[k].key_cam != c) continue;
      const DepthObs ob = depth_obs(obs[pairs[k].obs_offset + pix]);
      if (ob.status == FLEXVO_OBS_OK && (prior_pair == 0xffffffffu || ob.var < v0)) {
        d0 = ob.idepth;
        v0 = ob.var;
        prior_pair = k;
      }
    }
  }

  // Products N_prior * N_obs for every inlier (at most 16 pairs per keyframe camera take part),
  // merged (eq. 16): a first loop for the weights and the mean, a second for the variance
  // about it (the products are recomputed rather than kept: lavapipe keeps indexed local
  // arrays in slow per-invocation memory).
  const bool any_prior = have_prior || prior_pair != 0xffffffffu;
  float sw = 0.0, swd = 0.0;
  // The most certain observation of this update (a new pixel's prior is one), for the floor.
  float v_obs_min = have_prior ? 3.0e38 : v0;
  int inliers = 0, outliers = 0;
  for (uint k = 0; k < p.num_pairs; ++k) {
    if (pairs[k].key_cam != c || k == prior_pair) continue;
    const DepthObs ob = depth_obs(obs[pairs[k].obs_offset + pix]);
    if (ob.status == FLEXVO_OBS_AMBIGUOUS || ob.status == FLEXVO_OBS_BAD_MATCH) ++failed;
    if (ob.status != FLEXVO_OBS_OK || !any_prior) continue;
    if (!agrees(ob, d0, v0)) {
      ++outliers;
      continue;
    }
    if (inliers >= 16) continue;
    v_obs_min = min(v_obs_min, ob.var);
    float pd, pv, pw;
    depth_product(d0, v0, ob.idepth, ob.var, pd, pv, pw);
    sw += pw;
    swd += pw * pd;
    ++inliers;
  }

  if (!any_prior) {
    // Nothing observed a new pixel: repeated failures blacklist it.
    s.blacklist += failed;
    states[cam.offset + pix] = depth_state_bits(s);
    return;
  }
  if (inliers > 0 && sw > 0.0) {
    const float d = swd / sw;
    float v = 0.0;
    int n = 0;
    for (uint k = 0; k < p.num_pairs && n < inliers; ++k) {
      if (pairs[k].key_cam != c || k == prior_pair) continue;
      const DepthObs ob = depth_obs(obs[pairs[k].obs_offset + pix]);
      if (ob.status != FLEXVO_OBS_OK || !agrees(ob, d0, v0)) continue;
      float pd, pv, pw;
      depth_product(d0, v0, ob.idepth, ob.var, pd, pv, pw);
      v += pw / sw * (pv + (pd - d) * (pd - d));
      ++n;
    }
    d0 = d;
    // Repeated observations of one keyframe patch are not independent (the same reference
    // samples, nearly the same geometry): with correlation c, many of them average to no
    // less than c times one's variance.
    v0 = max(v, p.obs_correlation * v_obs_min);
  } else if (have_prior && outliers + failed > 0) {
    // Only outliers or failed matches against the prior: do not move it, trust it less and
    // count it down (LSD-SLAM's validity), so a wrong prior whose +-2 sigma range misses the
    // true match is not kept for ever; at 0 the pixel is searched over the full range again.
    v0 *= pow(p.fail_var_factor, float(outliers + failed));
  }
  const int base = have_prior ? s.validity : 1;
  s.idepth = d0;
  s.var = v0;
  s.validity = (have_prior && inliers == 0) ? max(s.validity - outliers - failed, 0)
                                            : min(base + inliers, p.max_validity);
  s.blacklist += outliers + failed;
  // A pixel that keeps failing is no longer searched: it keeps no estimate either.
  if (!(v0 <= p.max_var) || !(d0 > 0.0) || s.blacklist > p.max_blacklist) s.validity = 0;
  states[cam.offset + pix] = depth_state_bits(s);
}

#ifdef FLEXVO_FUSE_LISTED
// A searched pixel's observation: OK, ambiguous or a bad match (a pixel the select pass
// rejected is skipped or out of the image).
bool searched(uint k, uint pix) {
  const int st = int(obs[pairs[k].obs_offset + pix].w & 0xffffu);  // the status (depth_obs)
  return st == FLEXVO_OBS_OK || st == FLEXVO_OBS_AMBIGUOUS || st == FLEXVO_OBS_BAD_MATCH;
}

void main() {
  // Listed pixel i of pair z's list p.list (0: with prior, 1: without; a camera's pixel is in
  // the same list of each of its pairs, so the two dispatches write disjoint states).
  const uint i = depth_list_item(), z = gl_WorkGroupID.z;
  if (z >= p.num_pairs) return;
  const uint n = p.list == 0u ? list_length[z].x : list_length[z].y;
  if (i >= n) return;
  const uint c = pairs[z].key_cam;
  const DepthCamera cam = cams[c];
  const uint cap = cam.width * cam.height;
  const uint pix = items[pairs[z].obs_offset + (p.list == 0u ? i : cap - 1u - i)];
  // A pixel several pairs of its camera searched is merged once, by the first of them.
  for (uint k = 0; k < z; ++k)
    if (pairs[k].key_cam == c && searched(k, pix)) return;
  fuse(c, cam, pix);
}
#else
void main() {
  const uint x = gl_GlobalInvocationID.x, y = gl_GlobalInvocationID.y, c = gl_GlobalInvocationID.z;
  if (c >= p.num_cams) return;
  const DepthCamera cam = cams[c];
  if (x >= cam.width || y >= cam.height) return;
  fuse(c, cam, y * cam.width + x);
}
#endif
