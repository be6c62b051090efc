// Image sizes against the device limits (see device_limits.h).
#include "vo/device_limits.h"

#include <vulkan/vulkan.h>

#include <algorithm>
#include <cstdint>

#include "depth_layouts.h"
#include "runtime/error.h"

namespace flexvo {

void check_rig_fits_device(const vk::Context& ctx, const Rig& rig, const TrackerOptions& tracker,
                           const PairConfig& mapping_pairs, const std::string& source) {
  VkPhysicalDeviceProperties props{};
  vkGetPhysicalDeviceProperties(ctx.physical_device(), &props);
  const VkPhysicalDeviceLimits& limits = props.limits;
  const uint64_t points_per_group =
      uint64_t(std::max(1, tracker.workgroup_size)) *
      uint64_t(points_per_invocation_for(tracker.points_per_invocation, ctx.info().type));
  uint64_t total_px = 0;
  for (int c = 0; c < rig.num_cameras(); ++c) {
    const auto& cam = rig.cameras[c];
    const std::string at = source + ": cameras[" + std::to_string(c) + "] (" + cam.name + "): " +
                           std::to_string(cam.width) + "x" + std::to_string(cam.height) +
                           " pixels ";
    const uint64_t gx = (uint64_t(cam.width) + 15) / 16, gy = (uint64_t(cam.height) + 15) / 16;
    if (gx > limits.maxComputeWorkGroupCount[0] || gy > limits.maxComputeWorkGroupCount[1])
      throw Error(at + "need " + std::to_string(gx) + "x" + std::to_string(gy) +
                  " workgroups of 16x16, beyond the device's maxComputeWorkGroupCount of " +
                  std::to_string(limits.maxComputeWorkGroupCount[0]) + "x" +
                  std::to_string(limits.maxComputeWorkGroupCount[1]));
    const uint64_t px = uint64_t(cam.width) * uint64_t(cam.height);
    const uint64_t groups = (px + points_per_group - 1) / points_per_group;
    if (groups > limits.maxComputeWorkGroupCount[0])
      throw Error(at + "need up to " + std::to_string(groups) + " tracker workgroups of " +
                  std::to_string(points_per_group) +
                  " points, beyond the device's maxComputeWorkGroupCount[0] of " +
                  std::to_string(limits.maxComputeWorkGroupCount[0]));
    total_px += px;
  }
  // The mapper's per-pixel state of every camera, and its observations (the largest buffers).
  const uint64_t state_bytes = total_px * sizeof(gpu::DepthState);
  if (state_bytes > limits.maxStorageBufferRange)
    throw Error(source + ": cameras: " + std::to_string(total_px) + " pixels in " +
                std::to_string(rig.num_cameras()) + " camera(s) need a storage buffer of " +
                std::to_string(state_bytes) + " bytes for the depth states, beyond the device's "
                "maxStorageBufferRange of " + std::to_string(limits.maxStorageBufferRange) +
                " bytes");
  const uint64_t records = depth_observation_records(rig, mapping_pairs);
  const uint64_t bytes = records * sizeof(gpu::DepthObs);
  if (bytes > limits.maxStorageBufferRange)
    throw Error(source + ": cameras: " + std::to_string(total_px) + " pixels in " +
                std::to_string(rig.num_cameras()) + " camera(s) with the mapping pairs " +
                mapping_pairs.description + " need a storage buffer of " + std::to_string(bytes) +
                " bytes for the depth observations (" + std::to_string(records) +
                " records), beyond the device's maxStorageBufferRange of " +
                std::to_string(limits.maxStorageBufferRange) + " bytes");
}

}  // namespace flexvo
