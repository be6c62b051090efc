// Whether a rig's images fit the device's limits, checked before anything is allocated: an
// image too large for one storage buffer or one dispatch would otherwise fail deep inside
// Vulkan (or silently cover part of the image).
#pragma once

#include <string>

#include "rigs/rig.h"
#include "runtime/context.h"
#include "vo/camera_pairs.h"
#include "vo/track_options.h"

namespace flexvo {

// Throws flexvo::Error "<source>: ..." naming the camera (or the rig) and the limit when:
// - a camera's width or height needs more 16x16 workgroups than maxComputeWorkGroupCount[0]
//   or [1] (the per-pixel kernels),
// - a camera's pixels need more workgroups than maxComputeWorkGroupCount[0] for the tracker's
//   point kernel (tracker.workgroup_size x tracker.points_per_invocation points a group),
// - the depth states (one DepthState per pixel of every camera) or the depth observations of
//   the mapping pairs (depth_observation_records, one DepthObs each), the mapper's largest
//   buffers, exceed maxStorageBufferRange.
void check_rig_fits_device(const vk::Context& ctx, const Rig& rig, const TrackerOptions& tracker,
                           const PairConfig& mapping_pairs, const std::string& source);

}  // namespace flexvo
