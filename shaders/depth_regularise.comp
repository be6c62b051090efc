#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
// Regularisation (§3.1 step 3): inverse-variance smoothing over agreeing neighbours, removal
// of isolated estimates, hole filling. Reads state_in, writes state_out (no in-place races).
#include "depth_common.glsl"

layout(std430, binding = 0) readonly buffer StatesIn { DepthState state_in[]; };
layout(std430, binding = 1) writeonly buffer StatesOut { DepthState state_out[]; };
layout(std430, binding = 2) readonly buffer Cameras { DepthCamera cams[]; };
layout(push_constant) uniform Push { DepthRegulariseParams p; };

void main() {
  const uint x = gl_GlobalInvocationID.x, y = gl_GlobalInvocationID.y, c = gl_GlobalInvocationID.z;
  if (c >= p.num_cams) return;
  const DepthCamera cam = cams[c];
  if (x >= cam.width || y >= cam.height) return;
  const uint idx = cam.offset + y * cam.width + x;
  DepthState s = state_in[idx];
  const int x0 = max(int(x) - p.radius, 0), x1 = min(int(x) + p.radius, int(cam.width) - 1);
  const int y0 = max(int(y) - p.radius, 0), y1 = min(int(y) + p.radius, int(cam.height) - 1);
  const float k2 = p.agree_sigmas * p.agree_sigmas;

  if (s.validity > 0) {
    float sw = 1.0 / s.var, swd = s.idepth / s.var;
    int support = 0;
    for (int yy = y0; yy <= y1; ++yy)
      for (int xx = x0; xx <= x1; ++xx) {
        if (xx == int(x) && yy == int(y)) continue;
        const DepthState q = state_in[cam.offset + uint(yy) * cam.width + uint(xx)];
        if (q.validity <= 0) continue;
        const float diff = q.idepth - s.idepth;
        if (diff * diff > k2 * (s.var + q.var)) continue;
        ++support;
        sw += 1.0 / q.var;
        swd += q.idepth / q.var;
      }
    if (support < p.min_support) s.validity = 0;
    else if (p.smoothing != 0u) s.idepth = swd / sw;
    state_out[idx] = s;
    return;
  }
  if (p.fill_min <= 0) { state_out[idx] = s; return; }
  // Hole: inverse-variance mean of the valid neighbours, filled only where enough of them
  // agree with that mean (so holes across depth edges stay holes).
  float sw = 0.0, swd = 0.0;
  for (int yy = y0; yy <= y1; ++yy)
    for (int xx = x0; xx <= x1; ++xx) {
      const DepthState q = state_in[cam.offset + uint(yy) * cam.width + uint(xx)];
      if (q.validity <= 0) continue;
      sw += 1.0 / q.var;
      swd += q.idepth / q.var;
    }
  if (sw > 0.0) {
    const float mean = swd / sw;
    int agree = 0;
    float sv = 0.0;
    for (int yy = y0; yy <= y1; ++yy)
      for (int xx = x0; xx <= x1; ++xx) {
        const DepthState q = state_in[cam.offset + uint(yy) * cam.width + uint(xx)];
        if (q.validity <= 0) continue;
        const float diff = q.idepth - mean;
        if (diff * diff > k2 * q.var) continue;
        ++agree;
        sv += q.var;
      }
    if (agree >= p.fill_min) {
      s.idepth = mean;
      s.var = sv / float(agree);  // a filled value is as uncertain as its typical neighbour
      s.validity = 1;
    }
  }
  state_out[idx] = s;
}
