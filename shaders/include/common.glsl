// Shared by every kernel: the layouts header and the workgroup-size convention
// (specialization constants 0, 1, 2; see runtime/kernel.h).
// [[unroll]] on loops with constant bounds: lavapipe (and some GPU compilers) otherwise keep
// them rolled, and the local arrays they index go to slow indexed memory.
#extension GL_EXT_control_flow_attributes : require
#include "layouts.h"
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;

// The one unpacking of a PackedPose (layouts.h): mat3() takes columns, the pose stores rows.
mat3 pose_rotation(PackedPose p) {
  return mat3(p.r00, p.r10, p.r20, p.r01, p.r11, p.r21, p.r02, p.r12, p.r22);
}
vec3 pose_translation(PackedPose p) { return vec3(p.t0, p.t1, p.t2); }
