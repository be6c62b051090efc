#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
// Propagation pass 2 (§3.6): the z-buffer winner of every target pixel writes its predicted
// inverse depth with inflated variance; winners next to a clearly nearer surface are dropped.
#include "depth_common.glsl"

layout(std430, binding = DEPTH_PROPAGATE_STATES_OLD) readonly buffer StatesOld {
  uvec4 state_old[];  // DepthStates (depth_state, depth_common.glsl)
};
layout(std430, binding = DEPTH_PROPAGATE_ZBUF) readonly buffer ZBuffer { uint zbuf[]; };
layout(std430, binding = DEPTH_PROPAGATE_STATES_NEW) writeonly buffer StatesNew {
  uvec4 state_new[];
};
layout(push_constant) uniform Push { DepthPropagateParams p; };

void main() {
  const uint x = gl_GlobalInvocationID.x, y = gl_GlobalInvocationID.y;
  if (x >= p.width || y >= p.height) return;
  const DepthState s = depth_state(state_old[p.offset + y * p.width + x]);
  if (s.validity <= 0 || !(s.idepth > 0.0)) return;
  const mat3 R = pose_rotation(p.camnew_from_camold);
  const vec3 X = vec3((float(x) - p.cx) / p.fx, (float(y) - p.cy) / p.fy, 1.0) / s.idepth;
  const vec3 Y = R * X + pose_translation(p.camnew_from_camold);
  if (!(Y.z > 0.0)) return;
  const vec2 q = depth_project(Y, p.fx, p.fy, p.cx, p.cy);
  const int u = int(floor(q.x + 0.5)), v = int(floor(q.y + 0.5));
  if (u < 0 || v < 0 || u >= int(p.width) || v >= int(p.height)) return;
  const uint target = p.offset + uint(v) * p.width + uint(u);
  const uint bits = floatBitsToUint(Y.z);
  if (zbuf[target] != bits) return;  // something nearer landed here: occluded
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      const int uu = u + dx, vv = v + dy;
      if (uu < 0 || vv < 0 || uu >= int(p.width) || vv >= int(p.height)) continue;
      const uint nb = zbuf[p.offset + uint(vv) * p.width + uint(uu)];
      if (nb != 0xffffffffu && uintBitsToFloat(nb) < Y.z * (1.0 - p.occlusion_margin)) return;
    }
  const float rho = 1.0 / Y.z;
  const float ratio = rho / s.idepth;
  const float sigma_pred = p.rel_sigma * rho;
  // Variance of the predicted inverse depth: d rho'/d rho ~= (rho'/rho)^2 (LSD-SLAM),
  // plus prediction noise for the pose and the moved sample position.
  const float var = s.var * ratio * ratio * ratio * ratio + sigma_pred * sigma_pred;
  state_new[target] = depth_state_bits(DepthState(rho, var, s.validity, 0));
}
