#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
// Affine brightness of each search pair, frame = gain * keyframe + bias, fitted before the
// search (docs/decisions.md, "Brightness of the search pairs"): cameras with their own
// auto-exposure, and one camera whose exposure changes between keyframe and frame, otherwise
// make the SSD of every match large and biased. Two kernels from this source:
// depth_brightness_sums (one invocation per sampled keyframe pixel and pair, z = pair) writes
// each workgroup's partial sums; depth_brightness_solve (FLEXVO_BRIGHTNESS_SOLVE, one workgroup
// per pair) adds them and writes the pair's gain and bias (one pass). The correspondences are keyframe
// pixels with an estimate, projected at their inverse depth into the frame camera, weighted
// towards flat pixels (a small depth error moves a textured pixel's intensity most). Without
// enough of them the pair keeps the gain and bias the host gave it (the last fitted for those
// cameras), or, where the host asks for it (a map's first static stereo, checked after it),
// the two images' moments at the sampled pixels give the fit. Mirrored in
// tests/reference/depth_reference.cpp.
#include "depth_common.glsl"

layout(std430, binding = DEPTH_BRIGHTNESS_KEY_INTENSITY) readonly buffer KeyIntensity {
  uint key_i[];
};
layout(std430, binding = DEPTH_BRIGHTNESS_KEY_GRADIENT) readonly buffer KeyGradient { vec2 key_g[]; };
layout(std430, binding = DEPTH_BRIGHTNESS_FRAME_INTENSITY) readonly buffer FrameIntensity {
  uint frame_i[];
};
layout(std430, binding = DEPTH_BRIGHTNESS_STATES) readonly buffer States { DepthState states[]; };
layout(std430, binding = DEPTH_BRIGHTNESS_CAMERAS) readonly buffer Cameras { DepthCamera cams[]; };
layout(std430, binding = DEPTH_BRIGHTNESS_PAIRS) buffer Pairs { DepthPair pairs[]; };
layout(std430, binding = DEPTH_BRIGHTNESS_PARTIALS) buffer Partials { float partials[]; };
layout(push_constant) uniform Push { DepthBrightnessParams p; };

#include "depth_rows.glsl"
FLEXVO_BILINEAR(sample_frame, frame_i)
FLEXVO_BILINEAR(sample_key, key_i)

shared float sums[FLEXVO_BRIGHTNESS_SUMS][FLEXVO_BRIGHTNESS_GROUP];

// Tree sum over the workgroup of every sums[k][]; the total is left in sums[k][0].
void reduce_sums(uint l) {
  for (uint s = FLEXVO_BRIGHTNESS_GROUP / 2u; s > 0u; s >>= 1u) {
    barrier();
    if (l < s)
      [[unroll]] for (int k = 0; k < FLEXVO_BRIGHTNESS_SUMS; ++k) sums[k][l] += sums[k][l + s];
  }
  barrier();
}

#ifndef FLEXVO_BRIGHTNESS_SOLVE

void main() {
  const uint l = gl_LocalInvocationIndex, z = gl_WorkGroupID.z;
  float v[FLEXVO_BRIGHTNESS_SUMS];
  [[unroll]] for (int k = 0; k < FLEXVO_BRIGHTNESS_SUMS; ++k) v[k] = 0.0;
  if (z < p.num_pairs) {
    const DepthPair pr = pairs[z];
    const DepthCamera ci = cams[pr.key_cam], cj = cams[pr.frame_cam];
    const uint x = gl_GlobalInvocationID.x * p.stride + p.stride / 2u;
    const uint y = gl_GlobalInvocationID.y * p.stride + p.stride / 2u;
    if (x < ci.width && y < ci.height) {
      const uint px = ci.offset + y * ci.width + x;
      const float xi = float(key_i[px] & 0xffffu) * (1.0 / 64.0) - 128.0;
      // Moments: the frame camera's pixel at the same coordinates.
      if (x < cj.width && y < cj.height) {
        const float yj = float(frame_i[cj.offset + y * cj.width + x] & 0xffffu) * (1.0 / 64.0) - 128.0;
        v[0] = 1.0;
        v[1] = xi;
        v[2] = xi * xi;
        v[3] = yj;
        v[4] = yj * yj;
      }
      // Correspondence at the keyframe's inverse depth, from a keyframe sample as smooth as the
      // frame's are on average (FLEXVO_BRIGHTNESS_OFFSET).
      const DepthState s = states[px];
      if (s.validity > 0 && s.idepth > 0.0) {
        const vec2 pk = vec2(float(x), float(y)) + FLEXVO_BRIGHTNESS_OFFSET;
        const float xs = sample_key(level0(ci), pk) - 128.0;
        const vec3 ray = vec3((pk.x - pr.cxi) / pr.fxi, (pk.y - pr.cyi) / pr.fyi, 1.0);
        const vec3 q = pose_rotation(pr.camj_from_cami) * ray + s.idepth * pose_translation(pr.camj_from_cami);
        if (q.z > 1e-3 * s.idepth) {
          const vec2 qj = depth_project(q, pr.fxj, pr.fyj, pr.cxj, pr.cyj);
          if (qj.x >= 1.0 && qj.y >= 1.0 && qj.x <= float(cj.width) - 2.0 &&
              qj.y <= float(cj.height) - 2.0) {
            const float yj = sample_frame(level0(cj), qj) - 128.0;
            const vec2 g = key_g[px];
            float w = 1.0 / (1.0 + dot(g, g) / p.grad_var);
            if (p.pass == 1u) {  // Tukey's biweight about pass 0's line
              const float u = (yj + 128.0 - (pr.gain * (xs + 128.0) + pr.bias)) / p.inlier_k;
              w *= abs(u) < 1.0 ? (1.0 - u * u) * (1.0 - u * u) : 0.0;
            }
            v[5] = w;
            v[6] = w * xs;
            v[7] = w * yj;
            v[8] = w * xs * xs;
            v[9] = w * yj * yj;
            v[10] = w * xs * yj;
            v[11] = 1.0;
          }
        }
      }
    }
  }
  [[unroll]] for (int k = 0; k < FLEXVO_BRIGHTNESS_SUMS; ++k) sums[k][l] = v[k];
  reduce_sums(l);
  if (l == 0u && z < p.num_pairs) {
    const uint g = (z * p.groups_y + gl_WorkGroupID.y) * p.groups_x + gl_WorkGroupID.x;
    [[unroll]] for (int k = 0; k < FLEXVO_BRIGHTNESS_SUMS; ++k)
      partials[g * FLEXVO_BRIGHTNESS_SUMS + k] = sums[k][0];
  }
}

#else

void main() {
  const uint l = gl_LocalInvocationIndex, z = gl_WorkGroupID.z;
  if (z >= p.num_pairs) return;  // uniform over the workgroup
  const uint n = p.groups_x * p.groups_y;
  float v[FLEXVO_BRIGHTNESS_SUMS];
  [[unroll]] for (int k = 0; k < FLEXVO_BRIGHTNESS_SUMS; ++k) v[k] = 0.0;
  for (uint g = l; g < n; g += FLEXVO_BRIGHTNESS_GROUP)
    [[unroll]] for (int k = 0; k < FLEXVO_BRIGHTNESS_SUMS; ++k)
      v[k] += partials[(z * n + g) * FLEXVO_BRIGHTNESS_SUMS + k];
  [[unroll]] for (int k = 0; k < FLEXVO_BRIGHTNESS_SUMS; ++k) sums[k][l] = v[k];
  reduce_sums(l);
  if (l != 0u) return;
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
  const float sw = sums[5][0];
  if (sums[11][0] >= float(p.min_samples) && sw > 0.0) {
    const float mx = sums[6][0] / sw, my = sums[7][0] / sw;
    const float vxx = sums[8][0] / sw - mx * mx, vyy = sums[9][0] / sw - my * my;
    const float vxy = sums[10][0] / sw - mx * my;
    if (vxx > 1.0 && vyy > 0.0 && vxy > 0.0) {
      gain = p.pass == 1u ? vxy / vxx : sqrt(vyy / vxx);
      c = my - gain * mx;
      fitted = true;
    }
  }
  if (!fitted && p.pass == 0u && p.use_moments != 0u && sums[0][0] >= float(p.min_samples)) {
    const float mx = sums[1][0] / sums[0][0], my = sums[3][0] / sums[0][0];
    const float vxx = sums[2][0] / sums[0][0] - mx * mx, vyy = sums[4][0] / sums[0][0] - my * my;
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
