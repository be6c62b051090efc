// The first-frame calibration's patch matcher (vo/first_frame_calibration.h): one invocation
// per cell of camera i (p.cell px square: 16, smaller on small images). It picks the cell's
// most textured pixel (the larger smaller structure-tensor eigenvalue over a 7x7 window, every
// second pixel), then searches that 7x7 patch by ZNCC in camera j over a band of +-12 px
// across the epipolar line of the rest rig and from -2 to max_along px along it, keeps the
// best and the best away from it (more than
// 2 px along or across, in scan order as tests/reference/stereo_match_reference.cpp has it),
// and refines the best by a parabola across and along the line. The CPU reference is
// tests/reference/stereo_match_reference.cpp (double precision); the parity test is
// StereoMatch.KernelMatchesReference.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "stereo_match_layouts.h"

layout(std430, binding = STEREO_MATCH_KEY) readonly buffer Key { float key[]; };
layout(std430, binding = STEREO_MATCH_OTHER) readonly buffer Other { float other[]; };
layout(std430, binding = STEREO_MATCH_OUT) writeonly buffer Out { StereoMatchCell cells[]; };
layout(push_constant) uniform Push { StereoMatchParams p; };

const int R = STEREO_MATCH_RADIUS;
const int N = (2 * R + 1) * (2 * R + 1);

float key_at(int x, int y) { return key[y * int(p.key_width) + x]; }
float other_at(int x, int y) { return other[y * int(p.other_width) + x]; }

// The key patch minus its mean, and its sum of squares.
float da[N];
float va;
vec2 s0, along, across;

// ZNCC of the key patch against camera j's patch centred at s0 + a along + b across (bilinear,
// one set of weights for all samples: they share the centre's fraction); -2 outside the image.
float zncc(float a, float b) {
  const vec2 q = s0 + a * along + b * across;
  if (q.x < float(R + 1) || q.y < float(R + 1) || q.x > float(int(p.other_width) - R - 2) ||
      q.y > float(int(p.other_height) - R - 2))
    return -2.0;
  const vec2 f0 = floor(q);
  const vec2 fr = q - f0;
  const int x0 = int(f0.x) - R, y0 = int(f0.y) - R;
  // Two passes (the samples, then the centred sums): a one-pass variance in float cancels on
  // flat patches and gave ZNCC above 1.
  float pb[N];
  float prev[2 * R + 1];
  float mb = 0.0;
  [[unroll]] for (int r = 0; r <= 2 * R + 1; ++r) {
    const int base = (y0 + r) * int(p.other_width) + x0;
    float left = other[base];
    [[unroll]] for (int k = 0; k <= 2 * R; ++k) {
      const float right = other[base + k + 1];
      const float h = (1.0 - fr.x) * left + fr.x * right;
      if (r > 0) {
        const float v = (1.0 - fr.y) * prev[k] + fr.y * h;
        pb[(r - 1) * (2 * R + 1) + k] = v;
        mb += v;
      }
      prev[k] = h;
      left = right;
    }
  }
  mb /= float(N);
  float vb = 0.0, c = 0.0;
  [[unroll]] for (int t = 0; t < N; ++t) {
    const float v = pb[t] - mb;
    vb += v * v;
    c += da[t] * v;
  }
  return vb > 0.0 ? c / sqrt(va * vb) : -2.0;
}

void main() {
  const uint cell = gl_GlobalInvocationID.x;
  if (cell >= p.cells_x * p.cells_y) return;
  StereoMatchCell out_cell;
  out_cell.valid = 0;
  out_cell.key_x = out_cell.key_y = out_cell.other_x = out_cell.other_y = 0.0;
  out_cell.zncc = out_cell.runner_up = -2.0;
  out_cell.pad = 0.0;
  const int cs = int(p.cell);
  const int cx = R + 1 + int(cell % p.cells_x) * cs;
  const int cy = R + 1 + int(cell / p.cells_x) * cs;

  // The most textured pixel of the cell.
  float best_e = 0.0;
  int bx = -1, by = -1;
  for (int y = cy; y < cy + cs; y += 2)
    for (int x = cx; x < cx + cs; x += 2) {
      float sxx = 0.0, syy = 0.0, sxy = 0.0;
      [[unroll]] for (int dy = -R; dy <= R; ++dy)
        [[unroll]] for (int dx = -R; dx <= R; ++dx) {
          const float gx = 0.5 * (key_at(x + dx + 1, y + dy) - key_at(x + dx - 1, y + dy));
          const float gy = 0.5 * (key_at(x + dx, y + dy + 1) - key_at(x + dx, y + dy - 1));
          sxx += gx * gx;
          syy += gy * gy;
          sxy += gx * gy;
        }
      const float tr = 0.5 * (sxx + syy);
      const float e = tr - sqrt(max(0.0, tr * tr - (sxx * syy - sxy * sxy)));
      if (e > best_e) {
        best_e = e;
        bx = x;
        by = y;
      }
    }
  if (bx < 0 || best_e < float(N) * 25.0) {  // mean min-eigenvalue >= 25 (5 per px)
    cells[p.out_offset + cell] = out_cell;
    return;
  }
  float ma = 0.0;
  [[unroll]] for (int dy = -R; dy <= R; ++dy)
    [[unroll]] for (int dx = -R; dx <= R; ++dx) {
      const float v = key_at(bx + dx, by + dy);
      da[(dy + R) * (2 * R + 1) + dx + R] = v;
      ma += v;
    }
  ma /= float(N);
  va = 0.0;
  [[unroll]] for (int t = 0; t < N; ++t) {
    da[t] -= ma;
    va += da[t] * da[t];
  }
  if (!(va > 0.0)) {
    cells[p.out_offset + cell] = out_cell;
    return;
  }
  const mat3 rot = pose_rotation(p.other_from_key);
  const vec3 tr = pose_translation(p.other_from_key);
  const vec3 ray = vec3((float(bx) - p.key_cx) / p.key_fx, (float(by) - p.key_cy) / p.key_fy, 1.0);
  const vec3 p_inf = rot * ray;
  const vec3 p_near = p_inf + tr * 0.05;  // some inverse depth
  if (p_inf.z <= 1e-6 || p_near.z <= 1e-6) {
    cells[p.out_offset + cell] = out_cell;
    return;
  }
  const vec2 f = vec2(p.other_fx, p.other_fy), c = vec2(p.other_cx, p.other_cy);
  s0 = f * p_inf.xy / p_inf.z + c;
  const vec2 e = f * p_near.xy / p_near.z + c - s0;
  if (length(e) < 1e-9) {
    cells[p.out_offset + cell] = out_cell;
    return;
  }
  along = normalize(e);
  across = vec2(-along.y, along.x);

  float best = -2.0, second = -2.0;
  int ba = 0, bb = 0;
  for (int a = -2; a <= p.max_along; ++a)
    for (int b = -STEREO_MATCH_BAND; b <= STEREO_MATCH_BAND; ++b) {
      const float z = zncc(float(a), float(b));
      const bool away = abs(a - ba) > 2 || abs(b - bb) > 2;
      if (z > best) {
        if (away) second = max(second, best);
        best = z;
        ba = a;
        bb = b;
      } else if (z > second && away) {
        second = z;
      }
    }
  out_cell.zncc = best;
  out_cell.runner_up = second;
  if (best < 0.9 || second > best - 0.02) {
    cells[p.out_offset + cell] = out_cell;
    return;
  }
  // Sub-pixel across the line (the direction the rig parameters move it) and along it.
  const float zm = zncc(float(ba), float(bb - 1)), zp = zncc(float(ba), float(bb + 1));
  const float den = zm - 2.0 * best + zp;
  const float db = den < 0.0 ? clamp(0.5 * (zm - zp) / den, -0.5, 0.5) : 0.0;
  const float am = zncc(float(ba - 1), float(bb)), ap = zncc(float(ba + 1), float(bb));
  const float dena = am - 2.0 * best + ap;
  const float dda = dena < 0.0 ? clamp(0.5 * (am - ap) / dena, -0.5, 0.5) : 0.0;
  const vec2 q = s0 + (float(ba) + dda) * along + (float(bb) + db) * across;
  out_cell.valid = 1;
  out_cell.key_x = float(bx);
  out_cell.key_y = float(by);
  out_cell.other_x = q.x;
  out_cell.other_y = q.y;
  cells[p.out_offset + cell] = out_cell;
}
