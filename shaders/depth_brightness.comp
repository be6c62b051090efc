#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
// Affine brightness of each search pair, frame = gain * keyframe + bias, fitted before the
// search (docs/decisions.md, "Brightness of the search pairs"): cameras with their own
// auto-exposure, and one camera whose exposure changes between keyframe and frame, otherwise
// make the SSD of every match large and biased. Two kernels from this source:
// depth_brightness_sums (one invocation per sampled keyframe row and pair, z = pair) writes
// each row's partial sums; depth_brightness_solve (FLEXVO_BRIGHTNESS_SOLVE, one invocation
// per pair) adds them and writes the pair's gain and bias. The host runs both twice: pass 0
// fits the reduced major axis, pass 1 least squares with Tukey's weights about it. The
// correspondences are keyframe pixels with an estimate, projected at their inverse depth into
// the frame camera, weighted towards flat pixels (a small depth error moves a textured pixel's
// intensity most). Without enough of them the pair keeps the gain and bias the host gave it
// (the last fitted for those cameras), or, where the host asks for it (the probe before a
// map's first static stereo), the two images' moments at the sampled pixels give the fit.
// Mirrored in tests/reference/depth_reference.cpp.
#include "depth_common.glsl"

layout(std430, binding = DEPTH_BRIGHTNESS_KEY_INTENSITY) readonly buffer KeyIntensity {
  uint key_i[];
};
layout(std430, binding = DEPTH_BRIGHTNESS_KEY_GRADIENT) readonly buffer KeyGradient { vec2 key_g[]; };
layout(std430, binding = DEPTH_BRIGHTNESS_FRAME_INTENSITY) readonly buffer FrameIntensity {
  uint frame_i[];
};
// DepthStates as uvec4 (depth_state, depth_common.glsl).
layout(std430, binding = DEPTH_BRIGHTNESS_STATES) readonly buffer States { uvec4 states[]; };
layout(std430, binding = DEPTH_BRIGHTNESS_CAMERAS) readonly buffer Cameras { DepthCamera cams[]; };
layout(std430, binding = DEPTH_BRIGHTNESS_PAIRS) buffer Pairs { DepthPair pairs[]; };
layout(std430, binding = DEPTH_BRIGHTNESS_PARTIALS) buffer Partials { float partials[]; };
layout(push_constant) uniform Push { DepthBrightnessParams p; };

#include "depth_rows.glsl"
FLEXVO_BILINEAR(sample_frame, frame_i)
FLEXVO_BILINEAR(sample_key, key_i)

#ifndef FLEXVO_BRIGHTNESS_SOLVE

// One invocation per sampled keyframe row (x) and pair (z), summing along the row in registers:
// no workgroup reduction (on lavapipe its barriers cost more than the sums of a 1/16 sample).
void main() {
  const uint row = gl_GlobalInvocationID.x, z = gl_WorkGroupID.z;
  if (z >= p.num_pairs || row >= p.grid_height) return;
  float v[FLEXVO_BRIGHTNESS_SUMS];
  [[unroll]] for (int k = 0; k < FLEXVO_BRIGHTNESS_SUMS; ++k) v[k] = 0.0;
  const DepthPair pr = pairs[z];
  const DepthCamera ci = cams[pr.key_cam], cj = cams[pr.frame_cam];
  const mat3 R = pose_rotation(pr.camj_from_cami);
  const vec3 t = pose_translation(pr.camj_from_cami);
  const uint y = row * p.stride + p.stride / 2u;
  for (uint x = p.stride / 2u; y < ci.height && x < ci.width; x += p.stride) {
    const uint px = ci.offset + y * ci.width + x;
    const float xi = float(key_i[px] & 0xffffu) * (1.0 / 64.0) - 128.0;
    // Moments: the frame camera's pixel at the same coordinates.
    if (x < cj.width && y < cj.height) {
      const float yj = float(frame_i[cj.offset + y * cj.width + x] & 0xffffu) * (1.0 / 64.0) - 128.0;
      v[0] += 1.0;
      v[1] += xi;
      v[2] += xi * xi;
      v[3] += yj;
      v[4] += yj * yj;
    }
    // Correspondence at the keyframe's inverse depth, from a keyframe sample as smooth as the
    // frame's are on average (FLEXVO_BRIGHTNESS_OFFSET).
    const DepthState s = depth_state(states[px]);
    if (!(s.validity > 0 && s.idepth > 0.0)) continue;
    const vec2 pk = vec2(float(x), float(y)) + FLEXVO_BRIGHTNESS_OFFSET;
    const float xs = sample_key(level0(ci), pk) - 128.0;
    const vec3 q = R * vec3((pk.x - pr.cxi) / pr.fxi, (pk.y - pr.cyi) / pr.fyi, 1.0) + s.idepth * t;
    if (!(q.z > 1e-3 * s.idepth)) continue;
    const vec2 qj = depth_project(q, pr.fxj, pr.fyj, pr.cxj, pr.cyj);
    if (!(qj.x >= 1.0 && qj.y >= 1.0 && qj.x <= float(cj.width) - 2.0 &&
          qj.y <= float(cj.height) - 2.0))
      continue;
    const float yj = sample_frame(level0(cj), qj) - 128.0;
    const vec2 g = key_g[px];
    float w = 1.0 / (1.0 + dot(g, g) / p.grad_var);
    if (p.pass == 1u) {  // Tukey's biweight about pass 0's line
      const float u = (yj + 128.0 - (pr.gain * (xs + 128.0) + pr.bias)) / p.inlier_k;
      w *= abs(u) < 1.0 ? (1.0 - u * u) * (1.0 - u * u) : 0.0;
    }
    v[5] += w;
    v[6] += w * xs;
    v[7] += w * yj;
    v[8] += w * xs * xs;
    v[9] += w * yj * yj;
    v[10] += w * xs * yj;
    v[11] += 1.0;
  }
  [[unroll]] for (int k = 0; k < FLEXVO_BRIGHTNESS_SUMS; ++k)
    partials[(z * p.grid_height + row) * FLEXVO_BRIGHTNESS_SUMS + k] = v[k];
}

#else

// One invocation per pair (z): the rows' partial sums, then the fit.
void main() {
  const uint z = gl_WorkGroupID.z;
  if (z >= p.num_pairs) return;
  float sums[FLEXVO_BRIGHTNESS_SUMS];
  [[unroll]] for (int k = 0; k < FLEXVO_BRIGHTNESS_SUMS; ++k) sums[k] = 0.0;
  for (uint r = 0u; r < p.grid_height; ++r)
    [[unroll]] for (int k = 0; k < FLEXVO_BRIGHTNESS_SUMS; ++k)
      sums[k] += partials[(z * p.grid_height + r) * FLEXVO_BRIGHTNESS_SUMS + k];
  // The line through the means with the ratio of the standard deviations as its slope (the
  // reduced major axis; the sign of the covariance, which is positive unless the images are
  // unrelated), of the correspondences, else of the moments. A least-squares slope of frame on
  // keyframe intensity would be pulled towards 0 by every mismatched correspondence (an
  // occlusion, a wrong estimate, a textured pixel a fraction of a px off), whose frame
  // intensity is another pixel's; the standard deviations are not. Centred intensities:
  // y - 128 = gain (x - 128) + c, so bias = c + 128 (1 - gain).
  // Pass 1 fits again by least squares, with the correspondences far from pass 0's line left
  // out (Tukey's weights): the mismatches that pass 0 tolerates, whose frame intensities are
  // another pixel's, would also narrow the spread of the frame intensities it measures.
  float gain = 0.0, c = 0.0;
  bool fitted = false;
  const float sw = sums[5];
  if (sums[11] >= float(p.min_samples) && sw > 0.0) {
    const float mx = sums[6] / sw, my = sums[7] / sw;
    const float vxx = sums[8] / sw - mx * mx, vyy = sums[9] / sw - my * my;
    const float vxy = sums[10] / sw - mx * my;
    if (vxx > 1.0 && vyy > 0.0 && vxy > 0.0) {
      gain = p.pass == 1u ? vxy / vxx : sqrt(vyy / vxx);
      c = my - gain * mx;
      fitted = true;
    }
  }
  if (!fitted && p.pass == 0u && p.use_moments != 0u && sums[0] >= float(p.min_samples)) {
    const float mx = sums[1] / sums[0], my = sums[3] / sums[0];
    const float vxx = sums[2] / sums[0] - mx * mx, vyy = sums[4] / sums[0] - my * my;
    if (vxx > 1.0 && vyy > 0.0) {
      gain = sqrt(vyy / vxx);
      c = my - gain * mx;
      fitted = true;
    }
  }
  // Otherwise (or a gain beyond the bounds) the pair keeps the host's gain 1 and bias 0.
  if (fitted && gain >= p.min_gain && gain <= p.max_gain) {
    pairs[z].gain = gain;
    pairs[z].bias = c + 128.0 * (1.0 - gain);
  }
}

#endif
