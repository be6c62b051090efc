#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
// Propagation pass 1 (§3.6): forward-warps one camera's keyframe depth into the new keyframe
// and keeps the nearest depth per target pixel by atomicMin on the depth's bits.
#include "depth_common.glsl"

layout(std430, binding = DEPTH_PROPAGATE_STATES_OLD) readonly buffer StatesOld {
  uvec4 state_old[];  // DepthStates (depth_state, depth_common.glsl)
};
layout(std430, binding = DEPTH_PROPAGATE_ZBUF) buffer ZBuffer { uint zbuf[]; };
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
  // Positive floats order like their bit patterns, so atomicMin on the bits keeps the nearest.
  atomicMin(zbuf[p.offset + uint(v) * p.width + uint(u)], floatBitsToUint(Y.z));
}
