// Vulkan instance + device for compute: device choice, validation messenger, pipeline cache.
// No globals: a Context& is passed to everything that touches the GPU.
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <mutex>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

namespace flexvo::vk {

// Throws flexvo::Error naming the call when a Vulkan call fails.
void check(VkResult result, const char* what);

struct DeviceInfo {
  uint32_t index = 0;
  std::string name;
  std::string type;  // "discrete", "integrated", "virtual", "cpu", "other"
  std::string driver;
  std::string api_version;
  uint32_t subgroup_size = 0;
  bool subgroup_arithmetic = false;  // subgroupAdd usable in compute shaders
  float timestamp_period_ns = 0.0f;  // float, never truncated
  uint32_t timestamp_valid_bits = 0;
  bool device_local_host_visible = false;  // staging can be skipped (UMA, ReBAR, CPU drivers)
  uint32_t max_workgroup_invocations = 0;
  uint64_t max_storage_buffer_range = 0;
};

struct ContextOptions {
  // Index or case-insensitive name substring; empty: best device by type
  // (discrete > integrated > virtual > cpu).
  std::string device;
  // The Khronos validation layer, with its synchronisation validation (hazards between
  // dispatches, copies and host access that a missing barrier would cause).
  bool validation = false;
  // With validation: GPU-assisted validation too (the layer instruments every shader and
  // reports out-of-bounds descriptor and buffer accesses). Slow; for parity tests.
  bool gpu_assisted = false;
  std::ostream* log = nullptr;  // device line is written here once, if set
  // Reads FLEXVO_DEVICE and FLEXVO_VALIDATION (0 off, 1 validation with synchronisation
  // checks, gpu also GPU-assisted validation) from the environment; other values are an Error.
  static ContextOptions from_env();
};

// Enumerates devices with a temporary instance (for `flexvo devices`).
std::vector<DeviceInfo> list_devices();

std::string describe(const DeviceInfo& info);

class Context {
 public:
  explicit Context(const ContextOptions& options = ContextOptions::from_env());
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  const DeviceInfo& info() const { return info_; }
  VkDevice device() const { return device_; }
  VkPhysicalDevice physical_device() const { return physical_; }
  VkQueue queue() const { return queue_; }
  uint32_t queue_family() const { return queue_family_; }
  VkPipelineCache pipeline_cache() const { return pipeline_cache_; }
  VkCommandPool command_pool() const { return command_pool_; }
  bool validation_enabled() const { return messenger_ != VK_NULL_HANDLE; }
  bool gpu_assisted_validation() const { return validation_enabled() && gpu_assisted_; }

  // Memory type with all `required` flags (and `preferred` ones if possible); throws if none.
  uint32_t find_memory_type(uint32_t type_bits, VkMemoryPropertyFlags required,
                            VkMemoryPropertyFlags preferred = 0) const;
  VkMemoryPropertyFlags memory_type_flags(uint32_t type) const;

  // Validation-layer warnings and errors seen so far (each one fails a test): all counted,
  // the first kKeptValidationMessages kept, so that a long run's memory stays bounded.
  static constexpr size_t kKeptValidationMessages = 100;
  size_t validation_message_count() const;
  std::vector<std::string> validation_messages() const;
  void report_validation_message(std::string message);

 private:
  void release();

  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  bool gpu_assisted_ = false;
  VkPhysicalDevice physical_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  uint32_t queue_family_ = 0;
  VkPipelineCache pipeline_cache_ = VK_NULL_HANDLE;
  VkCommandPool command_pool_ = VK_NULL_HANDLE;
  VkPhysicalDeviceMemoryProperties memory_{};
  DeviceInfo info_;
  mutable std::mutex messages_mutex_;
  std::vector<std::string> messages_;
  size_t message_count_ = 0;
};

}  // namespace flexvo::vk
