#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
// Regularisation (§3.1 step 3): inverse-variance smoothing over agreeing neighbours, removal
// of isolated estimates, hole filling. Reads state_in, writes state_out (no in-place races).
#include "depth_common.glsl"

layout(std430, binding = DEPTH_REGULARISE_STATES_IN) readonly buffer StatesIn {
  DepthState state_in[];
};
layout(std430, binding = DEPTH_REGULARISE_STATES_OUT) writeonly buffer StatesOut {
  DepthState state_out[];
};
layout(std430, binding = DEPTH_REGULARISE_CAMERAS) readonly buffer Cameras { DepthCamera cams[]; };
layout(push_constant) uniform Push { DepthRegulariseParams p; };

// Window half size (mapper.regularise_radius, also in the push constants for the CPU
// reference): a specialization constant so that the window loops unroll and the neighbourhood,
// read once, stays in registers.
layout(constant_id = 3) const int kRadius = 2;
const int kSide = 2 * kRadius + 1;

void main() {
  const uint x = gl_GlobalInvocationID.x, y = gl_GlobalInvocationID.y, c = gl_GlobalInvocationID.z;
  if (c >= p.num_cams) return;
  const DepthCamera cam = cams[c];
  if (x >= cam.width || y >= cam.height) return;
  const uint idx = cam.offset + y * cam.width + x;
  DepthState s = state_in[idx];
  const float k2 = p.agree_sigmas * p.agree_sigmas;

  // The neighbourhood in row-major order (the centre included); outside the image: invalid.
  float qd[kSide * kSide], qv[kSide * kSide];
  bool qok[kSide * kSide];
  int valid = 0;
  [[unroll]] for (int dy = -kRadius; dy <= kRadius; ++dy)
    [[unroll]] for (int dx = -kRadius; dx <= kRadius; ++dx) {
      const int k = (dy + kRadius) * kSide + dx + kRadius;
      const int xx = int(x) + dx, yy = int(y) + dy;
      qok[k] = false;
      qd[k] = 0.0;
      qv[k] = 1.0;
      if (xx < 0 || yy < 0 || xx >= int(cam.width) || yy >= int(cam.height)) continue;
      if (dx == 0 && dy == 0) continue;
      const DepthState q = state_in[cam.offset + uint(yy) * cam.width + uint(xx)];
      if (q.validity <= 0) continue;
      qok[k] = true;
      qd[k] = q.idepth;
      qv[k] = q.var;
      ++valid;
    }

  if (s.validity > 0) {
    float sw = 1.0 / s.var, swd = s.idepth / s.var;
    int support = 0;
    [[unroll]] for (int k = 0; k < kSide * kSide; ++k) {
      if (!qok[k]) continue;
      const float diff = qd[k] - s.idepth;
      if (diff * diff > k2 * (s.var + qv[k])) continue;
      ++support;
      sw += 1.0 / qv[k];
      swd += qd[k] / qv[k];
    }
    if (support < p.min_support) s.validity = 0;
    else if (p.smoothing != 0u) s.idepth = swd / sw;
    state_out[idx] = s;
    return;
  }
  // Hole: inverse-variance mean of the valid neighbours, filled only where enough of them
  // agree with that mean (so holes across depth edges stay holes).
  if (p.fill_min <= 0 || valid < p.fill_min) { state_out[idx] = s; return; }
  float sw = 0.0, swd = 0.0;
  [[unroll]] for (int k = 0; k < kSide * kSide; ++k) {
    if (!qok[k]) continue;
    sw += 1.0 / qv[k];
    swd += qd[k] / qv[k];
  }
  const float mean = swd / sw;
  int agree = 0;
  float sv = 0.0;
  [[unroll]] for (int k = 0; k < kSide * kSide; ++k) {
    if (!qok[k]) continue;
    const float diff = qd[k] - mean;
    if (diff * diff > k2 * qv[k]) continue;
    ++agree;
    sv += qv[k];
  }
  if (agree >= p.fill_min) {
    s.idepth = mean;
    s.var = sv / float(agree);  // a filled value is as uncertain as its typical neighbour
    s.validity = 1;
  }
  state_out[idx] = s;
}
