#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
// Epipolar SSD search (§3.1, §3.4): one invocation per (keyframe pixel, camera pair), every
// enabled pair in one dispatch (z = pair). Writes one DepthObs per keyframe pixel and pair.
#include "depth_common.glsl"

layout(std430, binding = 0) readonly buffer KeyIntensity { float key_i[]; };
layout(std430, binding = 1) readonly buffer KeyGradient { vec2 key_g[]; };
layout(std430, binding = 2) readonly buffer FrameIntensity { float frame_i[]; };
layout(std430, binding = 3) readonly buffer States { DepthState states[]; };
layout(std430, binding = 4) readonly buffer Cameras { DepthCamera cams[]; };
layout(std430, binding = 5) readonly buffer Pairs { DepthPair pairs[]; };
layout(std430, binding = 6) writeonly buffer Observations { DepthObs obs[]; };
layout(std430, binding = 7) buffer Counters { DepthSearchCounters counters[]; };
layout(push_constant) uniform Push { DepthSearchParams p; };

// Bilinear samples; callers keep (x, y) inside [0, w-1] x [0, h-1].
float sample_key(DepthCamera c, vec2 pos) {
  const int x0 = clamp(int(floor(pos.x)), 0, max(int(c.width) - 2, 0));
  const int y0 = clamp(int(floor(pos.y)), 0, max(int(c.height) - 2, 0));
  const float ax = pos.x - float(x0), ay = pos.y - float(y0);
  const uint i = c.offset + uint(y0) * c.width + uint(x0);
  const float top = mix(key_i[i], key_i[i + 1], ax);
  const float bottom = mix(key_i[i + c.width], key_i[i + c.width + 1], ax);
  return mix(top, bottom, ay);
}
float sample_frame(DepthCamera c, vec2 pos) {
  const int x0 = clamp(int(floor(pos.x)), 0, max(int(c.width) - 2, 0));
  const int y0 = clamp(int(floor(pos.y)), 0, max(int(c.height) - 2, 0));
  const float ax = pos.x - float(x0), ay = pos.y - float(y0);
  const uint i = c.offset + uint(y0) * c.width + uint(x0);
  const float top = mix(frame_i[i], frame_i[i + 1], ax);
  const float bottom = mix(frame_i[i + c.width], frame_i[i + c.width + 1], ax);
  return mix(top, bottom, ay);
}

// Window half size of a pixel without prior (mapper.init_half_window; a specialization
// constant so that the window loops below have constant bounds: unrolled, the windows live in
// registers instead of indexed local memory).
layout(constant_id = 3) const int kInitHalfWindow = 6;

struct LineMatch {
  float best, best_prev, best_next;  // SSD at the best sample and its two neighbours
  float second;                      // least SSD not adjacent to the best
  int ib;                            // best sample, -1 if none
};

// SSD of the 2 hw + 1 keyframe samples around pix (spaced step_i) against every position
// start + i ej, i in [0, steps), of the frame line. Called with constant hw only.
LineMatch line_ssd(const int hw, DepthCamera ci, DepthCamera cj, vec2 pix, vec2 step_i,
                   vec2 start, vec2 ej, int steps) {
  const int nw = 2 * hw + 1;
  float ref[2 * FLEXVO_MAX_HALF_WINDOW + 1];
  [[unroll]] for (int k = 0; k < nw; ++k) ref[k] = sample_key(ci, pix + float(k - hw) * step_i);

  // Sliding window along the line; second best excludes the best's neighbours:
  // min over [0, best-2] (running min lagged by 2) and over [best+2, end].
  float win[2 * FLEXVO_MAX_HALF_WINDOW + 1];
  [[unroll]] for (int k = 0; k < nw - 1; ++k) win[k] = sample_frame(cj, start + float(k - hw) * ej);
  float best = 1e30, best_prev = 1e30, best_next = 1e30, left = 1e30, right = 1e30;
  float lag1 = 1e30, lag2 = 1e30, running = 1e30;  // SSD at i-1, i-2; min over [0, i-3]
  int ib = -1;
  for (int i = 0; i < steps; ++i) {
    win[nw - 1] = sample_frame(cj, start + float(i + hw) * ej);
    float e = 0.0;
    [[unroll]] for (int k = 0; k < nw; ++k) {
      const float d = win[k] - ref[k];
      e += d * d;
    }
    running = min(running, lag2);  // now min over [0, i-2]
    if (i == ib + 1) best_next = e;
    if (e < best) {
      best = e;
      ib = i;
      best_prev = lag1;
      left = running;
      right = 1e30;
      best_next = 1e30;
    } else if (i >= ib + 2) {
      right = min(right, e);
    }
    lag2 = lag1;
    lag1 = e;
    [[unroll]] for (int k = 0; k < nw - 1; ++k) win[k] = win[k + 1];
  }
  return LineMatch(best, best_prev, best_next, min(left, right), ib);
}

bool inside(vec2 q, float margin, DepthCamera c) {
  return q.x >= margin && q.y >= margin && q.x <= float(c.width) - 1.0 - margin &&
         q.y <= float(c.height) - 1.0 - margin;
}

void emit(uint o, int status, float idepth, float var, float position, int best) {
  obs[o] = DepthObs(idepth, var, position, status, best);
}
void reject(uint o, int status) { emit(o, status, depth_nan(), depth_nan(), 0.0, -1); }

void main() {
  const uint x = gl_GlobalInvocationID.x, y = gl_GlobalInvocationID.y, z = gl_GlobalInvocationID.z;
  if (z >= p.num_pairs) return;
  const DepthPair pr = pairs[z];
  const DepthCamera ci = cams[pr.key_cam];
  const DepthCamera cj = cams[pr.frame_cam];
  if (x >= ci.width || y >= ci.height) return;
  const uint o = pr.obs_offset + y * ci.width + x;
  const DepthState s = states[ci.offset + y * ci.width + x];
  if (s.blacklist > p.max_blacklist) { reject(o, FLEXVO_OBS_SKIPPED); return; }

  const mat3 R = transpose(mat3(pr.r00, pr.r01, pr.r02, pr.r10, pr.r11, pr.r12, pr.r20, pr.r21,
                                pr.r22));  // mat3() takes columns; the pair stores rows
  const vec3 t = vec3(pr.t0, pr.t1, pr.t2);
  const vec2 pix = vec2(float(x), float(y));
  const vec3 ray = vec3((pix.x - pr.cxi) / pr.fxi, (pix.y - pr.cyi) / pr.fyi, 1.0);
  const vec3 a = R * ray;  // frame-camera point of inverse depth rho is (a + rho t) / rho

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
  if (!(hi > lo)) { reject(o, FLEXVO_OBS_OUT_OF_IMAGE); return; }

  const vec2 pa = depth_project(a + lo * t, pr.fxj, pr.fyj, pr.cxj, pr.cyj);
  const vec2 pb = depth_project(a + hi * t, pr.fxj, pr.fyj, pr.cxj, pr.cyj);
  // Line direction from the derivative at the range centre (well defined even for a range of
  // almost zero length).
  const float mid = 0.5 * (lo + hi);
  const vec3 qm = a + mid * t;
  const vec2 dmid = vec2(pr.fxj * (t.x * qm.z - qm.x * t.z), pr.fyj * (t.y * qm.z - qm.y * t.z)) /
                    (qm.z * qm.z);
  if (length(dmid) * (p.max_idepth - p.min_idepth) < 0.5) {
    reject(o, FLEXVO_OBS_SKIPPED);  // no baseline: the line has no extent
    return;
  }
  const vec2 ej = normalize(dmid);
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
  const int hw = s.validity > 0 ? 2 : kInitHalfWindow;
  const int nw = 2 * hw + 1;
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
  if (!(s1 >= s0)) { reject(o, FLEXVO_OBS_OUT_OF_IMAGE); return; }
  const vec2 start = pa + s0 * ej;
  // The small epsilon keeps exact integer lengths (pure stereo) away from the floor boundary.
  const int steps = min(int(floor(s1 - s0 + 1e-3)) + 1, int(p.max_steps));

  // Keyframe direction that corresponds to ej: the image of ej in the keyframe at the same
  // depth, from the epipole geometry (the line through the pixel and the epipole).
  const vec3 c = -(transpose(R) * t);  // frame camera centre in keyframe coordinates
  vec2 ei = vec2(pr.fxi * c.x - c.z * (pix.x - pr.cxi), pr.fyi * c.y - c.z * (pix.y - pr.cyi));
  if (length(ei) < 1e-12) { reject(o, FLEXVO_OBS_SKIPPED); return; }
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
  if (!(scale >= p.min_scale && scale <= p.max_scale)) { reject(o, FLEXVO_OBS_SKIPPED); return; }
  const vec2 step_i = ei / scale;
  const vec2 g = key_g[ci.offset + y * ci.width + x];
  const float ge = dot(g, ei);
  if (abs(ge) < p.min_epl_grad) { reject(o, FLEXVO_OBS_SKIPPED); return; }
  if (!inside(pix - float(hw) * step_i, 0.0, ci) || !inside(pix + float(hw) * step_i, 0.0, ci)) {
    reject(o, FLEXVO_OBS_OUT_OF_IMAGE);
    return;
  }
  {
    atomicAdd(counters[z].searched, 1u);
    const uint terms = uint(steps) * uint(nw);
    if (atomicAdd(counters[z].ssd_terms_lo, terms) > 0xffffffffu - terms)
      atomicAdd(counters[z].ssd_terms_hi, 1u);
  }
  LineMatch lm;
  if (hw == 2) lm = line_ssd(2, ci, cj, pix, step_i, start, ej, steps);
  else lm = line_ssd(kInitHalfWindow, ci, cj, pix, step_i, start, ej, steps);
  const float best = lm.best, best_prev = lm.best_prev, best_next = lm.best_next;
  const int ib = lm.ib;
  if (best * (5.0 / float(nw)) > p.max_ssd) {  // max_ssd is per 5 samples
    emit(o, FLEXVO_OBS_BAD_MATCH, depth_nan(), depth_nan(), s0 + float(ib), ib);
    return;
  }
  // A best sample at either end of the segment is no verified minimum: the true match may lie
  // beyond it (the segment was clipped at the image border, or the prior is off).
  if (ib == 0 || ib == steps - 1) {
    emit(o, FLEXVO_OBS_BAD_MATCH, depth_nan(), depth_nan(), s0 + float(ib), ib);
    return;
  }
  if (lm.second < p.ambiguity * best) {
    emit(o, FLEXVO_OBS_AMBIGUOUS, depth_nan(), depth_nan(), s0 + float(ib), ib);
    return;
  }
  // Parabola through the best and its neighbours.
  float delta = 0.0;
  if (ib > 0 && ib + 1 < steps) {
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
