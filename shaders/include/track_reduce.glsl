// Deterministic workgroup sum of TRACK_WIDTH floats per invocation (the tracker's 29- or
// 46-float layouts); result valid in invocation 0. Shared-memory tree in chunks of
// TRACK_CHUNK components, so shared memory stays at TRACK_CHUNK * workgroup floats (the 16 KiB
// Vulkan minimum holds for any width). Needs a power-of-two workgroup size (x only). The order
// of additions depends only on the workgroup size, so results repeat bit for bit.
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
