// Deterministic workgroup sum of FLEXVO_REDUCE_WIDTH floats per invocation; the result is
// valid in invocation 0. Two variants: FLEXVO_SUBGROUP (subgroupAdd, then shared memory across
// subgroups) and a shared-memory tree. Both need a power-of-two workgroup size (x only).
// The order of additions is fixed for a given device and workgroup size, so results repeat.
#ifdef FLEXVO_SUBGROUP
#extension GL_KHR_shader_subgroup_arithmetic : require
#extension GL_KHR_shader_subgroup_basic : require
shared float reduce_shared[FLEXVO_REDUCE_WIDTH * 128];  // up to 128 subgroups per workgroup
void reduce29_workgroup(inout float v[FLEXVO_REDUCE_WIDTH]) {
  const uint sg = gl_SubgroupID;
  for (int c = 0; c < FLEXVO_REDUCE_WIDTH; ++c) {
    float s = subgroupAdd(v[c]);
    if (subgroupElect()) reduce_shared[sg * FLEXVO_REDUCE_WIDTH + c] = s;
  }
  barrier();
  if (gl_LocalInvocationIndex == 0) {
    for (int c = 0; c < FLEXVO_REDUCE_WIDTH; ++c) {
      float s = 0.0;
      for (uint i = 0; i < gl_NumSubgroups; ++i) s += reduce_shared[i * FLEXVO_REDUCE_WIDTH + c];
      v[c] = s;
    }
  }
}
#else
shared float reduce_shared[FLEXVO_REDUCE_WIDTH * gl_WorkGroupSize.x];
void reduce29_workgroup(inout float v[FLEXVO_REDUCE_WIDTH]) {
  const uint t = gl_LocalInvocationIndex;
  for (int c = 0; c < FLEXVO_REDUCE_WIDTH; ++c) reduce_shared[c * gl_WorkGroupSize.x + t] = v[c];
  barrier();
  for (uint stride = gl_WorkGroupSize.x / 2; stride > 0; stride >>= 1) {
    if (t < stride)
      for (int c = 0; c < FLEXVO_REDUCE_WIDTH; ++c)
        reduce_shared[c * gl_WorkGroupSize.x + t] += reduce_shared[c * gl_WorkGroupSize.x + t + stride];
    barrier();
  }
  if (t == 0)
    for (int c = 0; c < FLEXVO_REDUCE_WIDTH; ++c) v[c] = reduce_shared[c * gl_WorkGroupSize.x];
}
#endif
