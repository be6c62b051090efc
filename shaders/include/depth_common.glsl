// Shared by the depth kernels: pinhole projection along an epipolar line and the weighted
// Gaussian product / merge of §3.5 (eqs. 14-16). Mirrored in tests/reference/depth_reference.cpp.
#include "depth_layouts.h"

// The list item of this invocation of a list dispatch (depth_layouts.h, FLEXVO_SEARCH_ROW_GROUPS).
uint depth_list_item() {
  return (gl_WorkGroupID.y * FLEXVO_SEARCH_ROW_GROUPS + gl_WorkGroupID.x) * FLEXVO_SEARCH_GROUP +
         gl_LocalInvocationID.x;
}

// A DepthState as the buffers hold it, one uvec4 (the same 16 bytes, std430): on lavapipe a
// struct's fields are loaded and stored one by one and a uvec4 at once, which took a fifth off
// the regularisation (docs/decisions.md, "States as one word"). The same bits either way.
DepthState depth_state(uvec4 u) {
  return DepthState(uintBitsToFloat(u.x), uintBitsToFloat(u.y), int(u.z), int(u.w));
}
uvec4 depth_state_bits(DepthState s) {
  return uvec4(floatBitsToUint(s.idepth), floatBitsToUint(s.var), uint(s.validity),
               uint(s.blacklist));
}

// A DepthPair from its seven uvec4 words (depth_layouts.h) at words[7 z ...]: on lavapipe
// one load per word instead of one per field.
#define FLEXVO_DEPTH_PAIR_WORDS 7u
#define FLEXVO_DEPTH_PAIR(words, z, out_pair)                                                  \
  {                                                                                            \
    const uint b_ = (z) * FLEXVO_DEPTH_PAIR_WORDS;                                             \
    const vec4 w0_ = uintBitsToFloat(words[b_]), w1_ = uintBitsToFloat(words[b_ + 1u]);       \
    const vec4 w2_ = uintBitsToFloat(words[b_ + 2u]), w3_ = uintBitsToFloat(words[b_ + 3u]);  \
    const vec4 w4_ = uintBitsToFloat(words[b_ + 4u]);                                         \
    const uvec4 w5_ = words[b_ + 5u], w6_ = words[b_ + 6u];                                   \
    out_pair.camj_from_cami = PackedPose(w0_.x, w0_.y, w0_.z, w0_.w, w1_.x, w1_.y, w1_.z,      \
                                         w1_.w, w2_.x, w2_.y, w2_.z, w2_.w);                  \
    out_pair.fxi = w3_.x, out_pair.fyi = w3_.y, out_pair.cxi = w3_.z, out_pair.cyi = w3_.w;    \
    out_pair.fxj = w4_.x, out_pair.fyj = w4_.y, out_pair.cxj = w4_.z, out_pair.cyj = w4_.w;    \
    out_pair.key_cam = w5_.x, out_pair.frame_cam = w5_.y, out_pair.obs_offset = w5_.z;         \
    out_pair.gain = uintBitsToFloat(w5_.w), out_pair.bias = uintBitsToFloat(w6_.x);           \
    out_pair.pad = w6_.y, out_pair.pad1 = w6_.z, out_pair.pad2 = w6_.w;                       \
  }

// A DepthObs as the buffers hold it (depth_layouts.h): status in the low half of the last word,
// best (signed) in the high half.
DepthObs depth_obs(uvec4 u) {
  return DepthObs(uintBitsToFloat(u.x), uintBitsToFloat(u.y), uintBitsToFloat(u.z),
                  int(u.w & 0xffffu), int(u.w) >> 16);
}
uvec4 depth_obs_bits(float idepth, float var, float position_px, int status, int best) {
  return uvec4(floatBitsToUint(idepth), floatBitsToUint(var), floatBitsToUint(position_px),
               (uint(status) & 0xffffu) | (uint(best) << 16));
}

// Quiet NaN: "no estimate" in outputs (a function: GLSL has no constant bit casts).
float depth_nan() { return uintBitsToFloat(0x7fc00000u); }

// Projection of q (camera coordinates up to scale, q.z > 0) by a pinhole camera.
vec2 depth_project(vec3 q, float fx, float fy, float cx, float cy) {
  return vec2(fx * q.x / q.z + cx, fy * q.y / q.z + cy);
}

// Gaussian density N(x; m, v) with weight 1, as in eq. 15.
float depth_gauss(float x, float m, float v) {
  const float d = x - m;
  return exp(-0.5 * d * d / v) * inversesqrt(6.28318530718 * v);
}

// Product of N(d0, v0, 1) and N(d1, v1, 1) (eq. 15). The weight N(d;d0,v0) N(d;d1,v1) /
// N(d;d,v) equals N(d0; d1, v0 + v1); the closed form avoids the 0/0 of two tiny densities.
void depth_product(float d0, float v0, float d1, float v1, out float d, out float v, out float w) {
  const float s = v0 + v1;
  d = (d0 * v1 + d1 * v0) / s;
  v = v0 * v1 / s;
  w = depth_gauss(d0, d1, s);
}
