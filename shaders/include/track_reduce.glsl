// Deterministic workgroup sum of TRACK_WIDTH floats per invocation (the tracker's 29- or
// 46-float layouts); result valid in invocation 0. Two variants, picked by the host from the
// device's features: FLEXVO_SUBGROUP (subgroupAdd, then invocation 0 sums the subgroups'
// partials in subgroup order) and a shared-memory tree in chunks of TRACK_CHUNK components, so
// shared memory stays at TRACK_CHUNK * workgroup floats (the 16 KiB Vulkan minimum holds for
// any width). Both need a power-of-two workgroup size (x only) and call barrier(), so every
// invocation must reach them. The order of additions is fixed for a device and workgroup size,
// so results repeat bit for bit.
#ifdef FLEXVO_SUBGROUP
#extension GL_KHR_shader_subgroup_arithmetic : require
#extension GL_KHR_shader_subgroup_basic : require
// At most 64 subgroups per workgroup: the host uses this variant only for workgroups of up to
// 256 invocations, which holds for any subgroup size >= 4 (never the reported size assumed).
#define TRACK_MAX_SUBGROUPS 64
shared float track_shared[TRACK_WIDTH * TRACK_MAX_SUBGROUPS];

void track_reduce_workgroup(inout float v[TRACK_WIDTH]) {
  for (int c = 0; c < TRACK_WIDTH; ++c) {
    const float s = subgroupAdd(v[c]);
    if (subgroupElect() && gl_SubgroupID < TRACK_MAX_SUBGROUPS)
      track_shared[gl_SubgroupID * TRACK_WIDTH + c] = s;
  }
  barrier();
  if (gl_LocalInvocationIndex == 0) {
    const uint n = min(gl_NumSubgroups, uint(TRACK_MAX_SUBGROUPS));
    for (int c = 0; c < TRACK_WIDTH; ++c) {
      float s = 0.0;
      for (uint i = 0; i < n; ++i) s += track_shared[i * TRACK_WIDTH + c];
      v[c] = s;
    }
  }
}
#else
#define TRACK_CHUNK 8
shared float track_shared[TRACK_CHUNK * gl_WorkGroupSize.x];

void track_reduce_workgroup(inout float v[TRACK_WIDTH]) {
  const uint t = gl_LocalInvocationIndex;
  const uint n = gl_WorkGroupSize.x;
  for (int c0 = 0; c0 < TRACK_WIDTH; c0 += TRACK_CHUNK) {
    for (int c = 0; c < TRACK_CHUNK; ++c)
      if (c0 + c < TRACK_WIDTH) track_shared[c * n + t] = v[c0 + c];
    barrier();
    for (uint stride = n / 2; stride > 0; stride >>= 1) {
      if (t < stride)
        for (int c = 0; c < TRACK_CHUNK; ++c) track_shared[c * n + t] += track_shared[c * n + t + stride];
      barrier();
    }
    if (t == 0)
      for (int c = 0; c < TRACK_CHUNK; ++c)
        if (c0 + c < TRACK_WIDTH) v[c0 + c] = track_shared[c * n];
    barrier();  // the next chunk overwrites the shared array
  }
}
#endif
