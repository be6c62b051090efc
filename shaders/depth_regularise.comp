#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
// Regularisation (§3.1 step 3): inverse-variance smoothing over agreeing neighbours, removal
// of isolated estimates, hole filling. Reads state_in, writes state_out (no in-place races).
#include "depth_common.glsl"

// DepthStates as uvec4 (depth_state, depth_common.glsl).
layout(std430, binding = DEPTH_REGULARISE_STATES_IN) readonly buffer StatesIn {
  uvec4 state_in[];
};
layout(std430, binding = DEPTH_REGULARISE_STATES_OUT) writeonly buffer StatesOut {
  uvec4 state_out[];
};
layout(std430, binding = DEPTH_REGULARISE_CAMERAS) readonly buffer Cameras { DepthCamera cams[]; };
layout(push_constant) uniform Push { DepthRegulariseParams p; };

// Window half size (mapper.regularise_radius, also in the push constants for the CPU
// reference): a specialization constant so that the window loops unroll and the neighbourhood
// stays in registers.
layout(constant_id = 3) const int kRadius = 2;
const int kSide = 2 * kRadius + 1;
const int kCentre = kRadius * kSide + kRadius;
// Rows per invocation (FLEXVO_REGULARISE_ROWS, depth_layouts.h): the invocation slides its
// window down a column of this many pixels, loading one new row of kSide states per pixel
// instead of the whole window; on lavapipe an invocation's fixed cost is as large as a copy of
// its state, so fewer, longer invocations are most of the gain (docs/decisions.md,
// "Regularisation kernel").
const int kRows = FLEXVO_REGULARISE_ROWS;

void main() {
  const uint x = gl_GlobalInvocationID.x, y0 = gl_GlobalInvocationID.y * uint(kRows);
  const uint c = gl_GlobalInvocationID.z;
  if (c >= p.num_cams) return;
  const DepthCamera cam = cams[c];
  if (x >= cam.width || y0 >= cam.height) return;
  const float k2 = p.agree_sigmas * p.agree_sigmas;

  // The window in row-major order (the centre slot holds the pixel's own state and is left
  // out of the sums); outside the image: invalid.
  float qd[kSide * kSide], qv[kSide * kSide];
  bool qok[kSide * kSide];
  // Rows y0 - kRadius .. y0 + kRadius - 1 first; each output row then loads its bottom row.
  [[unroll]] for (int k = 0; k < kSide * kSide; ++k) {
    qok[k] = false;
    qd[k] = 0.0;
    qv[k] = 1.0;
  }
  [[unroll]] for (int dy = -kRadius; dy < kRadius; ++dy)
    [[unroll]] for (int dx = -kRadius; dx <= kRadius; ++dx) {
      const int k = (dy + kRadius + 1) * kSide + dx + kRadius;
      const int xx = int(x) + dx, yy = int(y0) + dy;
      if (xx < 0 || yy < 0 || xx >= int(cam.width) || yy >= int(cam.height)) continue;
      const DepthState q = depth_state(state_in[cam.offset + uint(yy) * cam.width + uint(xx)]);
      if (q.validity <= 0) continue;
      qok[k] = true;
      qd[k] = q.idepth;
      qv[k] = q.var;
    }

  for (int r = 0; r < kRows; ++r) {
    const uint y = y0 + uint(r);
    if (y >= cam.height) break;
    // Slide the window down one row and load its new bottom row.
    [[unroll]] for (int k = 0; k < kSide * (kSide - 1); ++k) {
      qok[k] = qok[k + kSide];
      qd[k] = qd[k + kSide];
      qv[k] = qv[k + kSide];
    }
    [[unroll]] for (int dx = -kRadius; dx <= kRadius; ++dx) {
      const int k = (kSide - 1) * kSide + dx + kRadius;
      const int xx = int(x) + dx, yy = int(y) + kRadius;
      qok[k] = false;
      qd[k] = 0.0;
      qv[k] = 1.0;
      if (xx < 0 || xx >= int(cam.width) || yy >= int(cam.height)) continue;
      const DepthState q = depth_state(state_in[cam.offset + uint(yy) * cam.width + uint(xx)]);
      if (q.validity <= 0) continue;
      qok[k] = true;
      qd[k] = q.idepth;
      qv[k] = q.var;
    }
    const uint idx = cam.offset + y * cam.width + x;
    DepthState s = depth_state(state_in[idx]);

    // One pass for both cases (on a SIMD device every lane runs both sides of a branch that
    // its vector diverges on): the inverse-variance mean of the valid neighbours (a hole's
    // candidate value), then the neighbours that agree with the reference (the pixel's own
    // estimate, or that mean for a hole) within agree_sigmas of their combined sigma (a hole's
    // own variance counts as 0). Same sums in the same order as separate passes.
    const bool has = s.validity > 0;
    float sw_all = 0.0, swd_all = 0.0;
    int valid = 0;
    [[unroll]] for (int k = 0; k < kSide * kSide; ++k) {
      if (k == kCentre || !qok[k]) continue;
      ++valid;
      sw_all += 1.0 / qv[k];
      swd_all += qd[k] / qv[k];
    }
    const float ref = has ? s.idepth : swd_all / sw_all;
    const float ref_var = has ? s.var : 0.0;
    float sw = has ? 1.0 / s.var : 0.0, swd = has ? s.idepth / s.var : 0.0, sv = 0.0;
    int agree = 0;
    [[unroll]] for (int k = 0; k < kSide * kSide; ++k) {
      if (k == kCentre || !qok[k]) continue;
      const float diff = qd[k] - ref;
      if (diff * diff > k2 * (ref_var + qv[k])) continue;
      ++agree;
      sw += 1.0 / qv[k];
      swd += qd[k] / qv[k];
      sv += qv[k];
    }
    if (has) {
      // An estimate without enough agreeing neighbours is removed as isolated; else smoothed.
      if (agree < p.min_support) s.validity = 0;
      else if (p.smoothing != 0u) s.idepth = swd / sw;
    } else if (p.fill_min > 0 && valid >= p.fill_min && agree >= p.fill_min) {
      // A hole is filled where enough neighbours agree with their mean (holes across depth
      // edges stay holes), as uncertain as its typical neighbour.
      s.idepth = ref;
      s.var = sv / float(agree);
      s.validity = 1;
    }
    state_out[idx] = depth_state_bits(s);
  }
}
