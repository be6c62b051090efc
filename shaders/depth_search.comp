#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
// Epipolar SSD search (§3.1, §3.4), every enabled pair in one dispatch (z = pair), in two
// kernels from this source. depth_search_select (FLEXVO_SEARCH_SELECT): one invocation per
// (keyframe pixel, pair) works out the pixel's epipolar segment and either writes its rejection
// or appends the pixel to its pair's list (one list of pixels with a prior, one without).
// depth_search_prior (FLEXVO_SEARCH_PRIOR, the list with prior) and depth_search (the list
// without): one invocation per listed pixel, dispatched indirectly with the sizes the select
// pass wrote, searches the segment. Together they write one DepthObs per keyframe pixel
// and pair. The split keeps every SIMD lane of the search busy: in a dispatch over all pixels
// most lanes of a vector had rejected their pixel and waited for the few that search, and
// short prior searches waited for long searches without prior (docs/decisions.md, "Search
// lists").
#include "depth_common.glsl"

// Intensities of pyramid levels 0 and 1 (half size; pixel centre x1 = x0 / 2 - 0.25), packed
// at DepthCamera.offset and .offset1; level 1 serves the coarse pass of a search without prior.
// As row pairs (depth_pack_rows.comp): a pixel's word holds it and the pixel below it.
layout(std430, binding = DEPTH_SEARCH_KEY_INTENSITY) readonly buffer KeyIntensity {
  uint key_i[];
};
layout(std430, binding = DEPTH_SEARCH_KEY_GRADIENT) readonly buffer KeyGradient { vec2 key_g[]; };
layout(std430, binding = DEPTH_SEARCH_FRAME_INTENSITY) readonly buffer FrameIntensity {
  uint frame_i[];
};
// DepthStates as uvec4 (depth_state, depth_common.glsl).
layout(std430, binding = DEPTH_SEARCH_STATES) readonly buffer States { uvec4 states[]; };
layout(std430, binding = DEPTH_SEARCH_CAMERAS) readonly buffer Cameras { DepthCamera cams[]; };
// DepthPairs as seven uvec4 words each (FLEXVO_DEPTH_PAIR, depth_common.glsl).
layout(std430, binding = DEPTH_SEARCH_PAIRS) readonly buffer Pairs { uvec4 pair_words[]; };
layout(std430, binding = DEPTH_SEARCH_OBSERVATIONS) writeonly buffer Observations {
  uvec4 obs[];  // DepthObs words (depth_obs_bits, depth_common.glsl)
};
layout(std430, binding = DEPTH_SEARCH_COUNTERS) buffer Counters { DepthSearchCounters counters[]; };
// The indirect dispatch sizes of the two lists (x, y, z each) and each pair's list lengths.
layout(std430, binding = DEPTH_SEARCH_LISTS) buffer Lists {
  uint dispatch_size[FLEXVO_SEARCH_LIST_HEADER];
  uvec2 list_length[];  // per pair: (with prior, without prior)
};
// Per pair, in its obs range: the listed pixels (y * width + x); the list with prior grows
// from the range's start, the one without from its end.
layout(std430, binding = DEPTH_SEARCH_ITEMS) buffer Items { uint items[]; };
layout(push_constant) uniform Push { DepthSearchParams p; };

#include "depth_rows.glsl"
FLEXVO_BILINEAR(sample_key, key_i)
FLEXVO_BILINEAR(sample_frame, frame_i)

// Adds `terms` compared samples to pair z's 64-bit counter.
void count_terms(uint z, uint terms) {
  if (atomicAdd(counters[z].ssd_terms_lo, terms) > 0xffffffffu - terms)
    atomicAdd(counters[z].ssd_terms_hi, 1u);
}

struct LineMatch {
  float best, best_prev, best_next;  // SSD at the best sample and its two neighbours
  float second;                      // least SSD not adjacent to the best
  int ib, is;                        // best sample and that second, -1 if none
};

// A window of up to 16 samples in vec4 registers, filled by pushing into the last slot (15),
// and one loop-based line search per window type rather than unrolled copies: on lavapipe a
// kernel's cost per invocation grows with its code even where that code does not run (an
// immediately returning search cost 200 ms per KITTI static stereo with three unrolled
// array-based copies, 89 ms like this, 30 ms without the line search). Windows of at most 8
// samples (a prior's 5, the coarse pass's 7) keep slots 8..15 only (Window8): half the
// registers and arithmetic, and the same sums (the slots left out are masked to zero in a
// Window16).
struct Window8 { vec4 a2, a3; };
struct Window16 { vec4 a0, a1, a2, a3; };
Window8 window8_zero() { return Window8(vec4(0.0), vec4(0.0)); }
Window16 window16_zero() { return Window16(vec4(0.0), vec4(0.0), vec4(0.0), vec4(0.0)); }
// Shift every sample one slot down and put v into slot 15.
void push(inout Window8 w, float v) {
  w.a2 = vec4(w.a2.yzw, w.a3.x);
  w.a3 = vec4(w.a3.yzw, v);
}
void push(inout Window16 w, float v) {
  w.a0 = vec4(w.a0.yzw, w.a1.x);
  w.a1 = vec4(w.a1.yzw, w.a2.x);
  w.a2 = vec4(w.a2.yzw, w.a3.x);
  w.a3 = vec4(w.a3.yzw, v);
}
// Sums of squared differences over slots first..15 (Window8: first >= 8), less zm times the
// squared sum of the differences (zm = 1 / n: the SSD of zero-mean windows; 0: plain SSD).
float window_ssd(Window8 w, Window8 r, float first, float zm) {
  const vec4 lane = vec4(8.0, 9.0, 10.0, 11.0);
  const vec4 d2 = (w.a2 - r.a2) * step(first, lane), d3 = (w.a3 - r.a3) * step(first, lane + 4.0);
  const float sum = dot(d2 + d3, vec4(1.0));
  return dot(d2, d2) + dot(d3, d3) - zm * sum * sum;
}
float window_ssd(Window16 w, Window16 r, float first, float zm) {
  const vec4 lane = vec4(0.0, 1.0, 2.0, 3.0);
  const vec4 d0 = (w.a0 - r.a0) * step(first, lane), d1 = (w.a1 - r.a1) * step(first, lane + 4.0);
  const vec4 d2 = (w.a2 - r.a2) * step(first, lane + 8.0), d3 = (w.a3 - r.a3) * step(first, lane + 12.0);
  const float sum = dot(d0 + d1 + d2 + d3, vec4(1.0));
  return dot(d0, d0) + dot(d1, d1) + dot(d2, d2) + dot(d3, d3) - zm * sum * sum;
}

#define LINE_SSD_NAME line_ssd8
#define LINE_SSD_WINDOW Window8
#define LINE_SSD_ZERO window8_zero
#include "depth_line_ssd.glsl"
#undef LINE_SSD_NAME
#undef LINE_SSD_WINDOW
#undef LINE_SSD_ZERO
#define LINE_SSD_NAME line_ssd16
#define LINE_SSD_WINDOW Window16
#define LINE_SSD_ZERO window16_zero
#include "depth_line_ssd.glsl"

bool inside(vec2 q, float margin, DepthCamera c) {
  return q.x >= margin && q.y >= margin && q.x <= float(c.width) - 1.0 - margin &&
         q.y <= float(c.height) - 1.0 - margin;
}

void emit(uint o, int status, float idepth, float var, float position, int best) {
  obs[o] = depth_obs_bits(idepth, var, position, status, best);
}
void reject(uint o, int status) { emit(o, status, depth_nan(), depth_nan(), 0.0, -1); }

// A pixel's epipolar segment in the frame camera and what the search needs of it.
struct Segment {
  vec3 a, t;      // frame-camera point of inverse depth rho: (a + rho t) / rho
  vec2 pix;       // the keyframe pixel
  vec2 start, ej; // first position of the clipped segment and its direction (frame px)
  vec2 step_i;    // keyframe sample spacing along the matching direction
  float s0;       // start's distance along ej from the projection of the range's smallest idepth
  float scale;    // frame px per keyframe px along the line
  float ge;       // keyframe gradient along the line
  vec2 g;         // keyframe gradient
  int hw;         // half window
  int steps;      // positions on the segment
  bool prior;     // the pixel has a prior (short search around it)
};

// Works out pixel (x, y)'s segment for pair pr; returns FLEXVO_SEARCH_GO if it is to be
// searched, else the FLEXVO_OBS_* status of its rejection.
#define FLEXVO_SEARCH_GO -1
int segment(uint x, uint y, DepthPair pr, DepthCamera ci, DepthCamera cj, DepthState s,
            out Segment sg) {
  sg.prior = s.validity > 0;
  if (s.blacklist > (sg.prior ? p.max_blacklist : p.max_blacklist_new)) return FLEXVO_OBS_SKIPPED;

  const mat3 R = pose_rotation(pr.camj_from_cami);
  const vec3 t = pose_translation(pr.camj_from_cami);
  const vec2 pix = vec2(float(x), float(y));
  const vec3 ray = vec3((pix.x - pr.cxi) / pr.fxi, (pix.y - pr.cyi) / pr.fyi, 1.0);
  const vec3 a = R * ray;  // frame-camera point of inverse depth rho is (a + rho t) / rho
  sg.a = a;
  sg.t = t;
  sg.pix = pix;

  // Search range in inverse depth: prior +- k sigma, or everything for new pixels; only the
  // part in front of the frame camera (a.z + rho t.z > 0).
  float lo = p.min_idepth, hi = p.max_idepth;
  if (s.validity > 0) {
    const float k = p.prior_sigmas * sqrt(s.var);
    lo = max(s.idepth - k, p.min_idepth);
    hi = min(s.idepth + k, p.max_idepth);
  }
  const float kMinZ = 1e-3;
  if (abs(t.z) > 1e-12) {
    const float r0 = (kMinZ - a.z) / t.z;  // a.z + rho t.z = kMinZ
    if (t.z > 0.0) lo = max(lo, r0); else hi = min(hi, r0);
  } else if (a.z < kMinZ) {
    hi = lo - 1.0;
  }
  if (!(hi > lo)) return FLEXVO_OBS_OUT_OF_IMAGE;

  const vec2 pa = depth_project(a + lo * t, pr.fxj, pr.fyj, pr.cxj, pr.cyj);
  const vec2 pb = depth_project(a + hi * t, pr.fxj, pr.fyj, pr.cxj, pr.cyj);
  // Line direction from the derivative at the range centre (well defined even for a range of
  // almost zero length).
  const float mid = 0.5 * (lo + hi);
  const vec3 qm = a + mid * t;
  const vec2 dmid = vec2(pr.fxj * (t.x * qm.z - qm.x * t.z), pr.fyj * (t.y * qm.z - qm.y * t.z)) /
                    (qm.z * qm.z);
  // No baseline: the line has no extent.
  if (length(dmid) * (p.max_idepth - p.min_idepth) < 0.5) return FLEXVO_OBS_SKIPPED;
  const vec2 ej = normalize(dmid);
  sg.ej = ej;
  float s0 = 0.0;  // segment [s0, s1] along ej from pa
  float s1 = dot(pb - pa, ej);
  if (s1 < p.min_search_px) {
    const float pad = 0.5 * (p.min_search_px - s1);
    s0 -= pad;
    s1 += pad;
  }
  // Window: 5 samples around a prior; a longer one for the full-range search of a pixel without
  // prior, where a short window too often finds a second, equally good match somewhere on a
  // line hundreds of px long.
  const int hw = s.validity > 0 ? 2 : p.init_half_window;
  sg.hw = hw;
  // Clip to the frame image with room for the +-hw window along the line (Liang-Barsky on s);
  // per axis the window reaches hw * |ej[k]| px.
  const vec2 m = float(hw) * abs(ej);
  const vec2 lim_lo = m, lim_hi = vec2(float(cj.width) - 1.0, float(cj.height) - 1.0) - m;
  for (int k = 0; k < 2; ++k) {
    if (abs(ej[k]) < 1e-9) {
      if (pa[k] < lim_lo[k] || pa[k] > lim_hi[k]) s1 = s0 - 1.0;
    } else {
      float u0 = (lim_lo[k] - pa[k]) / ej[k], u1 = (lim_hi[k] - pa[k]) / ej[k];
      if (u0 > u1) { const float tmp = u0; u0 = u1; u1 = tmp; }
      s0 = max(s0, u0);
      s1 = min(s1, u1);
    }
  }
  if (!(s1 >= s0)) return FLEXVO_OBS_OUT_OF_IMAGE;
  sg.s0 = s0;
  sg.start = pa + s0 * ej;
  // The small epsilon keeps exact integer lengths (pure stereo) away from the floor boundary.
  sg.steps = min(int(floor(s1 - s0 + 1e-3)) + 1, int(p.max_steps));

  // Keyframe direction that corresponds to ej: the image of ej in the keyframe at the same
  // depth, from the epipole geometry (the line through the pixel and the epipole).
  const vec3 c = -(transpose(R) * t);  // frame camera centre in keyframe coordinates
  vec2 ei = vec2(pr.fxi * c.x - c.z * (pix.x - pr.cxi), pr.fyi * c.y - c.z * (pix.y - pr.cyi));
  if (length(ei) < 1e-12) return FLEXVO_OBS_SKIPPED;
  ei = normalize(ei);
  // Scale of the line between the images at the range centre: frame px per keyframe px. The
  // keyframe samples are taken 1 / scale apart so that they line up with the 1-px frame
  // samples (a camera moving forward magnifies near surfaces; unscaled windows bias the match).
  float scale;
  {
    const vec2 pix2 = pix + ei;
    const vec3 ray2 = vec3((pix2.x - pr.cxi) / pr.fxi, (pix2.y - pr.cyi) / pr.fyi, 1.0);
    const vec2 q1 = depth_project(qm, pr.fxj, pr.fyj, pr.cxj, pr.cyj);
    const vec2 q2 = depth_project(R * ray2 + mid * t, pr.fxj, pr.fyj, pr.cxj, pr.cyj);
    if (dot(q2 - q1, ej) < 0.0) ei = -ei;
    // Measured at the prior's depth; a pixel without prior has no depth to measure it at and
    // keeps scale 1 (its later, prior-guided updates correct for it).
    scale = 1.0;
    if (s.validity > 0) {
      const vec3 qs = a + s.idepth * t;
      if (qs.z > kMinZ)
        scale = length(depth_project(R * ray2 + s.idepth * t, pr.fxj, pr.fyj, pr.cxj, pr.cyj) -
                       depth_project(qs, pr.fxj, pr.fyj, pr.cxj, pr.cyj));
    }
  }
  if (!(scale >= p.min_scale && scale <= p.max_scale)) return FLEXVO_OBS_SKIPPED;
  sg.scale = scale;
  sg.step_i = ei / scale;
  sg.g = key_g[ci.offset + y * ci.width + x];
  sg.ge = dot(sg.g, ei);
  if (abs(sg.ge) < (sg.prior ? p.min_epl_grad : p.min_epl_grad_new)) return FLEXVO_OBS_SKIPPED;
  if (!inside(pix - float(hw) * sg.step_i, 0.0, ci) || !inside(pix + float(hw) * sg.step_i, 0.0, ci))
    return FLEXVO_OBS_OUT_OF_IMAGE;
  return FLEXVO_SEARCH_GO;
}

#ifdef FLEXVO_SEARCH_SELECT

// One pixel's selection: its rejection written, or the pixel appended to one of the pair's lists.
void select_pixel(uint x, uint y, uint z, DepthPair pr, DepthCamera ci, DepthCamera cj) {
  const uint o = pr.obs_offset + y * ci.width + x;
  Segment sg;
  const int status =
      segment(x, y, pr, ci, cj, depth_state(states[ci.offset + y * ci.width + x]), sg);
  if (status != FLEXVO_SEARCH_GO) { reject(o, status); return; }
  atomicAdd(counters[z].searched, 1u);
  // Append to the pair's list; the first pixel of each workgroup's worth of the list raises
  // that list's indirect dispatch size, in rows of FLEXVO_SEARCH_ROW_GROUPS workgroups (the
  // lists of all pairs share one dispatch, z = pair; the host starts y at 1).
  const uint list = sg.prior ? 0u : 1u;
  const uint i = list == 0u ? atomicAdd(list_length[z].x, 1u) : atomicAdd(list_length[z].y, 1u);
  const uint cap = ci.width * ci.height;
  items[pr.obs_offset + (list == 0u ? i : cap - 1u - i)] = y * ci.width + x;
  if (i % FLEXVO_SEARCH_GROUP == 0u) {
    const uint g = i / FLEXVO_SEARCH_GROUP;
    atomicMax(dispatch_size[3u * list], min(g + 1u, FLEXVO_SEARCH_ROW_GROUPS));
    atomicMax(dispatch_size[3u * list + 1u], g / FLEXVO_SEARCH_ROW_GROUPS + 1u);
  }
}

// Rows of one column per invocation (mapper.select_rows, the device's choice by default: 8 on a
// CPU device, 1 on a GPU). On llvmpipe an invocation of this kernel costs about a third of its
// selection even where it returns at once (the cost grows with the kernel's code, not with what
// runs), so fewer invocations over more pixels each are cheaper there (docs/decisions.md,
// "Rows per select invocation"); a GPU wants the invocations many.
layout(constant_id = 3) const uint kSelectRows = 1u;

void main() {
  // The pair is the workgroup's z (local size z is 1): uniform over the workgroup, so its
  // records are loaded once per workgroup rather than per invocation.
  // With a sample stride (the brightness probe) the rows are sampled rows, the columns sampled
  // columns: the other pixels' observations are not written (the probe fuses its lists only).
  const uint st = max(p.sample_stride, 1u);
  const uint z = gl_WorkGroupID.z;
  if (z >= p.num_pairs) return;
  DepthPair pr;
  FLEXVO_DEPTH_PAIR(pair_words, z, pr)
  const DepthCamera ci = cams[pr.key_cam];
  const DepthCamera cj = cams[pr.frame_cam];
  const uint x = gl_GlobalInvocationID.x * st + st / 2u;
  if (x >= ci.width) return;
  for (uint r = 0u; r < kSelectRows; ++r) {
    const uint y = (gl_GlobalInvocationID.y * kSelectRows + r) * st + st / 2u;
    if (y >= ci.height) break;
    select_pixel(x, y, z, pr, ci, cj);
  }
}

#else

void main() {
  // One invocation per listed pixel of list p.list (0: with prior, 1: without) and pair z.
  const uint i = depth_list_item(), z = gl_WorkGroupID.z;
  if (z >= p.num_pairs) return;
  const uint n = p.list == 0u ? list_length[z].x : list_length[z].y;
  if (i >= n) return;
  DepthPair pr;
  FLEXVO_DEPTH_PAIR(pair_words, z, pr)
  const DepthCamera ci = cams[pr.key_cam];
  const DepthCamera cj = cams[pr.frame_cam];
  const uint cap = ci.width * ci.height;
  const uint px = items[pr.obs_offset + (p.list == 0u ? i : cap - 1u - i)];
  const uint x = px % ci.width, y = px / ci.width;
  const uint o = pr.obs_offset + px;
  const DepthState s = depth_state(states[ci.offset + px]);
  // The select pass decided to search this pixel; the same code gives the same segment.
  Segment sg;
  segment(x, y, pr, ci, cj, s, sg);
  const vec3 a = sg.a, t = sg.t;
  const vec2 pix = sg.pix, start = sg.start, ej = sg.ej, step_i = sg.step_i, g = sg.g;
  const float s0 = sg.s0, scale = sg.scale, ge = sg.ge;
  const int hw = sg.hw, nw = 2 * hw + 1, steps = sg.steps;
  // A pixel with prior, or on a short line: one pass over the whole line at level 0. A pixel
  // without prior on a line of at least p.coarse_min_steps (> 0): coarse to fine. A coarse pass
  // at level 1 over every second level-0 position with half the window finds the best and the
  // second best (not adjacent) positions; a level-0 pass of +-3 positions around each refines
  // them; the better is the match and the other is its second best for the ambiguity test
  // (as a whole-line search would have it, where the coarse pass found the right two).
  // Cost: (steps / 2) (hw + 1) + 14 (2 hw + 1) instead of steps (2 hw + 1).
#ifdef FLEXVO_SEARCH_PRIOR
  const bool two_pass = false;  // the list of pixels with prior
#else
  const bool two_pass = s.validity <= 0 && p.coarse_min_steps > 0 && steps >= p.coarse_min_steps;
#endif
  int lo_f = 0, n_f = steps;  // the level-0 window of the result
  LineMatch lm, other;        // the result, and the refined coarse second (two_pass)
  other.ib = -1;
  // Level-0 windows [lo_a, hi_a] and [lo_b, hi_b] (none: hi < lo) of the fine passes 1 and 2.
  int lo_a = 0, hi_a = steps - 1, lo_b = 0, hi_b = -1;
  for (int pass = two_pass ? 0 : 1; pass < 3; ++pass) {
    if (pass == 2 && hi_b < lo_b) break;
    const bool coarse = pass == 0;
    const int hwp = coarse ? (p.init_half_window + 1) / 2 : hw;
    const int lo = coarse ? 0 : pass == 1 ? lo_a : lo_b;
    const int np = coarse ? (steps - 1) / 2 + 1 : (pass == 1 ? hi_a : hi_b) - lo + 1;
    count_terms(z, uint(np) * uint(2 * hwp + 1));
    // Windows of at most 8 samples in a Window8: a prior's, the coarse pass's.
    const Level li = coarse ? level1(ci) : level0(ci), lj = coarse ? level1(cj) : level0(cj);
    const vec2 pix_p = coarse ? 0.5 * pix - 0.25 : pix;
    const vec2 start_p = coarse ? 0.5 * start - 0.25 : start + float(lo) * ej;
#ifdef FLEXVO_SEARCH_PRIOR
    const LineMatch m = line_ssd8(hwp, li, lj, pix_p, step_i, start_p, ej, np, pr.gain, pr.bias);
#else
    const LineMatch m = coarse ? line_ssd8(hwp, li, lj, pix_p, step_i, start_p, ej, np, pr.gain, pr.bias)
                               : line_ssd16(hwp, li, lj, pix_p, step_i, start_p, ej, np, pr.gain, pr.bias);
#endif
    if (coarse) {
      if (m.ib <= 0 || m.ib >= np - 1) {  // no verified minimum (see below)
        emit(o, FLEXVO_OBS_BAD_MATCH, depth_nan(), depth_nan(), s0 + float(2 * m.ib), 2 * m.ib);
        return;
      }
      // +-3 around each; windows that overlap or touch are searched as one (so that a minimum
      // they share is judged in one window, not at the end of one of them).
      lo_a = max(2 * m.ib - 3, 0);
      hi_a = min(2 * m.ib + 3, steps - 1);
      if (m.is >= 0) {
        lo_b = max(2 * m.is - 3, 0);
        hi_b = min(2 * m.is + 3, steps - 1);
        if (lo_b <= hi_a + 1 && lo_a <= hi_b + 1) {
          lo_a = min(lo_a, lo_b);
          hi_a = max(hi_a, hi_b);
          hi_b = lo_b - 1;
        }
      }
    } else if (pass == 2 && m.best < lm.best) {
      other = lm;
      other.ib += lo_f;
      lm = m;
      lo_f = lo;
      n_f = np;
    } else if (pass == 2) {
      other = m;
      other.ib += lo;
    } else {
      lm = m;
      lo_f = lo;
      n_f = np;
    }
  }
  const float best = lm.best, best_prev = lm.best_prev, best_next = lm.best_next;
  const int ib = lo_f + lm.ib;
  // Second best: of the result's own window, and the other refined candidate where it is a
  // different minimum (not adjacent).
  float second = lm.second;
  if (other.ib >= 0 && abs(other.ib - ib) >= 2) second = min(second, other.best);
  if (best * (5.0 / float(nw)) > p.max_ssd) {  // max_ssd is per 5 samples
    emit(o, FLEXVO_OBS_BAD_MATCH, depth_nan(), depth_nan(), s0 + float(ib), ib);
    return;
  }
  // A best sample at either end of the searched window is no verified minimum: the true match
  // may lie beyond it (the segment was clipped at the image border, the prior is off, or the
  // coarse best was not the level-0 one).
  if (lm.ib == 0 || lm.ib == n_f - 1) {
    emit(o, FLEXVO_OBS_BAD_MATCH, depth_nan(), depth_nan(), s0 + float(ib), ib);
    return;
  }
  if (second < p.ambiguity * best) {
    emit(o, FLEXVO_OBS_AMBIGUOUS, depth_nan(), depth_nan(), s0 + float(ib), ib);
    return;
  }
  // Parabola through the best and its neighbours (both inside the searched line, see above).
  float delta = 0.0;
  {
    const float den = best_prev - 2.0 * best + best_next;
    if (den > 0.0) delta = clamp(0.5 * (best_prev - best_next) / den, -0.5, 0.5);
  }
  const float disp = float(ib) + delta;
  const vec2 hit = start + disp * ej;
  float rho;
  if (abs(ej.x) >= abs(ej.y)) {
    const float u = (hit.x - pr.cxj) / pr.fxj;
    rho = (a.x - u * a.z) / (u * t.z - t.x);
  } else {
    const float v = (hit.y - pr.cyj) / pr.fyj;
    rho = (a.y - v * a.z) / (v * t.z - t.y);
  }
  const vec3 q = a + rho * t;
  if (!(rho > 0.0) || q.z <= 0.0) {
    emit(o, FLEXVO_OBS_BAD_MATCH, depth_nan(), depth_nan(), disp + s0, ib);
    return;
  }
  const vec2 dq = vec2(pr.fxj * (t.x * q.z - q.x * t.z), pr.fyj * (t.y * q.z - q.y * t.z)) /
                  (q.z * q.z);
  // Disparity variance in frame px: photometric (noise of both images over the gradient along
  // the line, ge / scale per frame px) plus geometric (pose error, large when the gradient is
  // orthogonal to the line); converted to inverse depth with (d rho / d disparity)^2.
  const float disp_var =
      (2.0 * p.noise_var * scale * scale + p.pose_var_px * dot(g, g)) / (ge * ge);
  emit(o, FLEXVO_OBS_OK, rho, disp_var / dot(dq, dq), disp + s0, ib);
}

#endif
