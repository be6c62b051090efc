// Tracking residuals (§3.2, eq. 5): for every enabled pair (grid y) and block of keyframe points
// (grid x), warps each point into frame camera j with camj_from_cami, samples the frame's
// intensity and gradient bilinearly, forms r = I_j(warp) - (a I_i + b), its weight (Huber, times
// the point's depth-variance weight, LSD-SLAM's eqs. 13-14) and the 6-vector Jacobian of the
// left perturbation of camj_from_cami, and writes one per-workgroup partial of the
// TRACK_WIDTH-float layout (track_layouts.h). Compiled once per variant
// (shaders/CMakeLists.txt): TRACK_WIDTH = TRACK_WIDTH_POSE or TRACK_WIDTH_BRIGHT, and
// FLEXVO_SUBGROUP for the subgroup reduction.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "track_layouts.h"
#ifndef TRACK_WIDTH
#error "TRACK_WIDTH is set per variant by flexvo_shader() (shaders/CMakeLists.txt)"
#endif
#include "track_reduce.glsl"
// Points: xn, yn, idepth, I_i.
layout(std430, binding = TRACK_RESIDUAL_POINTS) readonly buffer Points { vec4 points[]; };
layout(std430, binding = TRACK_RESIDUAL_INTENSITY) readonly buffer Intensity {
  float intensity[];
};
layout(std430, binding = TRACK_RESIDUAL_GRADIENT) readonly buffer Gradient { vec2 gradient[]; };
layout(std430, binding = TRACK_RESIDUAL_PAIRS) readonly buffer Pairs { TrackPair pairs[]; };
layout(std430, binding = TRACK_RESIDUAL_PARTIALS) writeonly buffer Partials { float partials[]; };
layout(std430, binding = TRACK_RESIDUAL_DEBUG) writeonly buffer Debug { float debug_out[]; };
layout(std430, binding = TRACK_RESIDUAL_POINT_VAR) readonly buffer PointVar { float point_var[]; };
layout(push_constant) uniform Push { TrackResidualParams p; };

void main() {
  const uint pair_index = gl_WorkGroupID.y;
  if (pair_index >= p.num_pairs) return;
  const TrackPair pr = pairs[pair_index];
  const uint per_group = gl_WorkGroupSize.x * p.points_per_invocation;
  // Whole workgroups past this pair's points leave together (uniform, before any barrier).
  if (gl_WorkGroupID.x * per_group >= pr.point_count) return;

  const mat3 R = pose_rotation(pr.camj_from_cami);
  const vec3 t = pose_translation(pr.camj_from_cami);
  const float k = p.huber_threshold;
  const float max_x = float(pr.width) - 2.0, max_y = float(pr.height) - 2.0;

  float v[TRACK_WIDTH];
  for (int c = 0; c < TRACK_WIDTH; ++c) v[c] = 0.0;

  for (uint s = 0; s < p.points_per_invocation; ++s) {
    const uint local = gl_WorkGroupID.x * per_group + s * gl_WorkGroupSize.x +
                       gl_LocalInvocationIndex;
    if (local >= pr.point_count) break;
    const vec4 pt = points[pr.point_offset + local];
    const float d = pt.z;
    // X_j = R X_i + t with X_i = (xn, yn, 1) / d; q = d X_j avoids dividing by d.
    const vec3 q = R * vec3(pt.x, pt.y, 1.0) + t * d;
    bool valid = q.z > 0.0;
    float r = 0.0, w = 0.0, u = -1.0, vv = -1.0, idz = 0.0;
    float J[6] = float[6](0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    if (valid) {
      const float x = q.x / q.z, y = q.y / q.z;
      idz = d / q.z;  // 1 / Z_j
      u = pr.fx * x + pr.cx;
      vv = pr.fy * y + pr.cy;
      // One pixel of margin: bilinear needs (x0 + 1) and the border gradients are one-sided.
      valid = u >= 1.0 && vv >= 1.0 && u < max_x && vv < max_y;
      if (valid) {
        const float fx0 = floor(u), fy0 = floor(vv);
        const float ax = u - fx0, ay = vv - fy0;
        const uint i00 = pr.image_offset + uint(fy0) * pr.width + uint(fx0);
        const uint i10 = i00 + 1, i01 = i00 + pr.width, i11 = i01 + 1;
        const float w00 = (1.0 - ax) * (1.0 - ay), w10 = ax * (1.0 - ay);
        const float w01 = (1.0 - ax) * ay, w11 = ax * ay;
        const float Ij = w00 * intensity[i00] + w10 * intensity[i10] + w01 * intensity[i01] +
                         w11 * intensity[i11];
        const vec2 g = w00 * gradient[i00] + w10 * gradient[i10] + w01 * gradient[i01] +
                       w11 * gradient[i11];
        r = Ij - (pr.gain * pt.w + pr.bias);
        // d r / d xi for the left perturbation X_j <- exp(xi) X_j, [v; w] order.
        const float gu = g.x * pr.fx, gv = g.y * pr.fy;
        // Depth-variance weight: the residual's variance is sigma_I^2 + (d r / d idepth)^2 var;
        // q moves by t per unit of inverse depth, so d(u, v) / d idepth = f (t - x t_z) / q_z.
        float f = 1.0;
        const float dvar = point_var[pr.point_offset + local];
        if (pr.noise_var > 0.0 && dvar > 0.0) {
          const float drdd = (gu * (t.x - x * t.z) + gv * (t.y - y * t.z)) / q.z;
          f = pr.noise_var / (pr.noise_var + drdd * drdd * dvar);
        }
        // Huber on the raw residual: a photometric outlier (an occlusion, a moving car) is
        // one whatever its point's depth certainty (docs/decisions.md, "Depth-variance
        // weighting": Huber on sqrt(f) r made nearly every residual an inlier).
        const float ar = abs(r);
        w = f * (ar <= k ? 1.0 : k / ar);
        J[0] = gu * idz;
        J[1] = gv * idz;
        J[2] = -(gu * x + gv * y) * idz;
        J[3] = -(gu * x * y + gv * (1.0 + y * y));
        J[4] = gu * (1.0 + x * x) + gv * x * y;
        J[5] = gv * x - gu * y;
        int n = TRACK_SUM_H;
        for (int i = 0; i < 6; ++i)
          for (int j = i; j < 6; ++j) v[n++] += J[i] * w * J[j];
        for (int i = 0; i < 6; ++i) v[TRACK_SUM_G + i] += J[i] * w * r;
        // f 2 rho_huber(r) = f hw (2 - hw) r^2 with hw = w / f.
        v[TRACK_SUM_ENERGY] += w * (2.0 - w / f) * r * r;
        v[TRACK_SUM_COUNT] += 1.0;
#if TRACK_WIDTH == TRACK_WIDTH_BRIGHT
        const float ja = -pt.w;  // d r / d a; d r / d b = -1
        for (int i = 0; i < 6; ++i) {
          v[TRACK_SUM_H_POSE_AB + 2 * i] += J[i] * w * ja;
          v[TRACK_SUM_H_POSE_AB + 2 * i + 1] -= J[i] * w;
        }
        v[TRACK_SUM_H_AB] += ja * w * ja;
        v[TRACK_SUM_H_AB + 1] -= ja * w;
        v[TRACK_SUM_H_AB + 2] += w;
        v[TRACK_SUM_G_AB] += ja * w * r;
        v[TRACK_SUM_G_AB + 1] -= w * r;
#endif
      }
    }
    if (p.write_debug != 0u) {
      const uint base = (pr.debug_offset + local) * TRACK_DEBUG_WIDTH;
      debug_out[base + 0] = r;
      debug_out[base + 1] = w;
      debug_out[base + 2] = valid ? 1.0 : 0.0;
      debug_out[base + 3] = u;
      debug_out[base + 4] = vv;
      debug_out[base + 5] = idz;
      for (int i = 0; i < 6; ++i) debug_out[base + 6 + i] = J[i];
    }
  }

  track_reduce_workgroup(v);
  if (gl_LocalInvocationIndex == 0) {
    const uint out_base = (pr.partial_offset + gl_WorkGroupID.x) * TRACK_WIDTH;
    for (int c = 0; c < TRACK_WIDTH; ++c) partials[out_base + c] = v[c];
  }
}
