// Shared by every kernel: the layouts header and the workgroup-size convention
// (specialization constants 0, 1, 2; see runtime/kernel.h).
// [[unroll]] on loops with constant bounds: lavapipe (and some GPU compilers) otherwise keep
// them rolled, and the local arrays they index go to slow indexed memory.
#extension GL_EXT_control_flow_attributes : require
#include "layouts.h"
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
