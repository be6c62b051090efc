// Vulkan context: instance, device choice, debug messenger, queues and pools.
#include "runtime/context.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <cstring>
#include <sstream>

#include "runtime/error.h"
#include "runtime/excerpt.h"

namespace flexvo::vk {
namespace {

const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

std::string version_string(uint32_t v) {
  return std::to_string(VK_API_VERSION_MAJOR(v)) + "." + std::to_string(VK_API_VERSION_MINOR(v)) +
         "." + std::to_string(VK_API_VERSION_PATCH(v));
}

const char* type_name(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "cpu";
    default: return "other";
  }
}

int type_rank(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 4;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 3;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return 1;
    default: return 0;
  }
}

bool has_layer(const char* name) {
  uint32_t n = 0;
  vkEnumerateInstanceLayerProperties(&n, nullptr);
  std::vector<VkLayerProperties> layers(n);
  vkEnumerateInstanceLayerProperties(&n, layers.data());
  for (const auto& l : layers)
    if (std::strcmp(l.layerName, name) == 0) return true;
  return false;
}

// An instance extension of the loader and drivers (layer null) or of one layer.
bool has_instance_extension(const char* name, const char* layer = nullptr) {
  uint32_t n = 0;
  vkEnumerateInstanceExtensionProperties(layer, &n, nullptr);
  std::vector<VkExtensionProperties> ext(n);
  vkEnumerateInstanceExtensionProperties(layer, &n, ext.data());
  for (const auto& e : ext)
    if (std::strcmp(e.extensionName, name) == 0) return true;
  return false;
}

VKAPI_ATTR VkBool32 VKAPI_CALL debug_callback(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                              VkDebugUtilsMessageTypeFlagsEXT,
                                              const VkDebugUtilsMessengerCallbackDataEXT* data,
                                              void* user) {
  if (severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
    auto* ctx = static_cast<Context*>(user);
    ctx->report_validation_message(data && data->pMessage ? data->pMessage : "(no message)");
  }
  return VK_FALSE;
}

VkInstance create_instance(bool validation, bool gpu_assisted, bool& debug_utils) {
  VkApplicationInfo app{};
  app.sType = VK_STRUCTURE_TYPE_APPLICATION_INFO;
  app.pApplicationName = "flexvo";
  app.apiVersion = VK_API_VERSION_1_1;
  std::vector<const char*> layers;
  std::vector<const char*> extensions;
  debug_utils = false;
  if (validation) {
    if (!has_layer(kValidationLayer))
      throw Error(
          "FLEXVO_VALIDATION=1: layer VK_LAYER_KHRONOS_validation is not installed "
          "(apt-get install vulkan-validationlayers)");
    layers.push_back(kValidationLayer);
    if (has_instance_extension(VK_EXT_DEBUG_UTILS_EXTENSION_NAME)) {
      extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
      debug_utils = true;
    }
    if (!has_instance_extension(VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME, kValidationLayer))
      throw Error(
          "FLEXVO_VALIDATION: layer VK_LAYER_KHRONOS_validation lacks "
          "VK_EXT_validation_features (synchronisation validation needs it)");
    extensions.push_back(VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME);
  }
  // Synchronisation validation always comes with validation; GPU-assisted on request.
  std::vector<VkValidationFeatureEnableEXT> enables;
  enables.push_back(VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT);
  if (gpu_assisted) {
    enables.push_back(VK_VALIDATION_FEATURE_ENABLE_GPU_ASSISTED_EXT);
    enables.push_back(VK_VALIDATION_FEATURE_ENABLE_GPU_ASSISTED_RESERVE_BINDING_SLOT_EXT);
  }
  VkValidationFeaturesEXT features{};
  features.sType = VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT;
  features.enabledValidationFeatureCount = static_cast<uint32_t>(enables.size());
  features.pEnabledValidationFeatures = enables.data();
  VkInstanceCreateInfo ci{};
  ci.sType = VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO;
  if (validation) ci.pNext = &features;
  if (has_instance_extension(VK_KHR_PORTABILITY_ENUMERATION_EXTENSION_NAME)) {
    extensions.push_back(VK_KHR_PORTABILITY_ENUMERATION_EXTENSION_NAME);
    ci.flags |= VK_INSTANCE_CREATE_ENUMERATE_PORTABILITY_BIT_KHR;
  }
  ci.pApplicationInfo = &app;
  ci.enabledLayerCount = static_cast<uint32_t>(layers.size());
  ci.ppEnabledLayerNames = layers.data();
  ci.enabledExtensionCount = static_cast<uint32_t>(extensions.size());
  ci.ppEnabledExtensionNames = extensions.data();
  VkInstance instance = VK_NULL_HANDLE;
  VkResult r = vkCreateInstance(&ci, nullptr, &instance);
  if (r == VK_ERROR_INCOMPATIBLE_DRIVER || r == VK_ERROR_INITIALIZATION_FAILED)
    throw Error("no Vulkan device found: install mesa-vulkan-drivers (CPU driver) or a GPU driver");
  check(r, "vkCreateInstance");
  return instance;
}

std::vector<VkPhysicalDevice> physical_devices(VkInstance instance) {
  uint32_t n = 0;
  VkResult r = vkEnumeratePhysicalDevices(instance, &n, nullptr);
  if (r != VK_SUCCESS && r != VK_INCOMPLETE) n = 0;
  std::vector<VkPhysicalDevice> devs(n);
  if (n) vkEnumeratePhysicalDevices(instance, &n, devs.data());
  return devs;
}

bool compute_queue_family(VkPhysicalDevice pd, uint32_t& family, uint32_t& ts_bits) {
  uint32_t n = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, nullptr);
  std::vector<VkQueueFamilyProperties> q(n);
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, q.data());
  // Prefer a compute family without graphics (dedicated compute queue), else any compute one.
  int best = -1;
  for (uint32_t i = 0; i < n; ++i) {
    if (!(q[i].queueFlags & VK_QUEUE_COMPUTE_BIT)) continue;
    if (best < 0 || !(q[i].queueFlags & VK_QUEUE_GRAPHICS_BIT)) best = static_cast<int>(i);
  }
  if (best < 0) return false;
  family = static_cast<uint32_t>(best);
  ts_bits = q[family].timestampValidBits;
  return true;
}

DeviceInfo query_info(VkPhysicalDevice pd, uint32_t index) {
  VkPhysicalDeviceSubgroupProperties sub{};
  sub.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES;
  VkPhysicalDeviceDriverProperties drv{};
  drv.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES;
  VkPhysicalDeviceProperties base{};
  vkGetPhysicalDeviceProperties(pd, &base);
  const bool v12 = base.apiVersion >= VK_API_VERSION_1_2;
  sub.pNext = v12 ? &drv : nullptr;
  VkPhysicalDeviceProperties2 props{};
  props.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2;
  props.pNext = &sub;
  vkGetPhysicalDeviceProperties2(pd, &props);
  DeviceInfo info;
  info.index = index;
  info.name = props.properties.deviceName;
  info.type = type_name(props.properties.deviceType);
  info.api_version = version_string(props.properties.apiVersion);
  info.driver = v12 ? std::string(drv.driverName) + " " + drv.driverInfo
                    : "driver " + std::to_string(props.properties.driverVersion);
  info.subgroup_size = sub.subgroupSize;
  info.subgroup_arithmetic = (sub.supportedStages & VK_SHADER_STAGE_COMPUTE_BIT) &&
                             (sub.supportedOperations & VK_SUBGROUP_FEATURE_ARITHMETIC_BIT);
  info.timestamp_period_ns = props.properties.limits.timestampPeriod;
  info.max_workgroup_invocations = props.properties.limits.maxComputeWorkGroupInvocations;
  info.max_storage_buffer_range = props.properties.limits.maxStorageBufferRange;
  uint32_t fam = 0, bits = 0;
  if (compute_queue_family(pd, fam, bits)) info.timestamp_valid_bits = bits;
  if (!props.properties.limits.timestampComputeAndGraphics && bits == 0)
    info.timestamp_valid_bits = 0;
  VkPhysicalDeviceMemoryProperties mem{};
  vkGetPhysicalDeviceMemoryProperties(pd, &mem);
  const VkMemoryPropertyFlags want = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT |
                                     VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT |
                                     VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
  // Only count it as the fast path when such memory backs a large heap (not a 256 MiB BAR window).
  for (uint32_t i = 0; i < mem.memoryTypeCount; ++i) {
    if ((mem.memoryTypes[i].propertyFlags & want) != want) continue;
    const auto heap = mem.memoryHeaps[mem.memoryTypes[i].heapIndex].size;
    uint64_t largest_local = 0;
    for (uint32_t h = 0; h < mem.memoryHeapCount; ++h)
      if (mem.memoryHeaps[h].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)
        largest_local = std::max<uint64_t>(largest_local, mem.memoryHeaps[h].size);
    if (heap >= largest_local) info.device_local_host_visible = true;
  }
  return info;
}

}  // namespace

void check(VkResult result, const char* what) {
  if (result != VK_SUCCESS)
    throw Error(std::string("Vulkan call ") + what + " failed with VkResult " +
                std::to_string(static_cast<int>(result)));
}

ContextOptions ContextOptions::from_env() {
  ContextOptions o;
  if (const char* d = std::getenv("FLEXVO_DEVICE")) o.device = d;
  if (const char* v = std::getenv("FLEXVO_VALIDATION")) {
    const std::string value = v;
    if (value != "0" && value != "1" && value != "gpu")
      throw Error("FLEXVO_VALIDATION=" + printable_excerpt(value) + ": expected 0 (off), 1 (validation) or gpu "
                  "(validation with GPU-assisted checks)");
    o.validation = value != "0";
    o.gpu_assisted = value == "gpu";
  }
  return o;
}

std::string describe(const DeviceInfo& i) {
  std::ostringstream s;
  s << "[" << i.index << "] " << i.name << " (" << i.type << "), driver " << i.driver
    << ", Vulkan " << i.api_version << ", subgroup " << i.subgroup_size
    << (i.subgroup_arithmetic ? " (arithmetic)" : "") << ", timestamp period "
    << i.timestamp_period_ns << " ns, " << i.timestamp_valid_bits << " valid bits"
    << (i.device_local_host_visible ? ", host-visible device memory" : "");
  return s.str();
}

std::vector<DeviceInfo> list_devices() {
  bool debug = false;
  VkInstance instance = create_instance(false, false, debug);
  std::vector<DeviceInfo> out;
  auto devs = physical_devices(instance);
  for (uint32_t i = 0; i < devs.size(); ++i) out.push_back(query_info(devs[i], i));
  vkDestroyInstance(instance, nullptr);
  return out;
}

Context::Context(const ContextOptions& options) {
  bool debug_utils = false;
  gpu_assisted_ = options.validation && options.gpu_assisted;
  instance_ = create_instance(options.validation, gpu_assisted_, debug_utils);
  try {
    if (debug_utils) {
      auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
          vkGetInstanceProcAddr(instance_, "vkCreateDebugUtilsMessengerEXT"));
      VkDebugUtilsMessengerCreateInfoEXT ci{};
      ci.sType = VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT;
      ci.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT |
                           VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
      ci.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
      ci.pfnUserCallback = debug_callback;
      ci.pUserData = this;
      if (create) check(create(instance_, &ci, nullptr, &messenger_), "vkCreateDebugUtilsMessengerEXT");
    }
    auto devs = physical_devices(instance_);
    std::vector<DeviceInfo> infos;
    std::vector<VkPhysicalDeviceType> types;
    for (uint32_t i = 0; i < devs.size(); ++i) {
      VkPhysicalDeviceProperties p{};
      vkGetPhysicalDeviceProperties(devs[i], &p);
      uint32_t fam = 0, bits = 0;
      if (p.apiVersion < VK_API_VERSION_1_1 || !compute_queue_family(devs[i], fam, bits)) {
        infos.emplace_back();  // unusable, keep indices aligned
        types.push_back(VK_PHYSICAL_DEVICE_TYPE_MAX_ENUM);
        continue;
      }
      infos.push_back(query_info(devs[i], i));
      types.push_back(p.deviceType);
    }
    int chosen = -1;
    if (!options.device.empty()) {
      const bool numeric = std::all_of(options.device.begin(), options.device.end(),
                                       [](unsigned char c) { return std::isdigit(c); });
      std::string names;
      for (uint32_t i = 0; i < infos.size(); ++i) {
        if (types[i] == VK_PHYSICAL_DEVICE_TYPE_MAX_ENUM) continue;
        names += (names.empty() ? "" : ", ") + std::to_string(i) + ": " + infos[i].name;
        const bool match = numeric ? std::stoul(options.device) == i
                                   : lower(infos[i].name).find(lower(options.device)) !=
                                         std::string::npos;
        if (match && chosen < 0) chosen = static_cast<int>(i);
      }
      if (chosen < 0)
        throw Error("FLEXVO_DEVICE=" + options.device + " matches no usable Vulkan device (have: " +
                    (names.empty() ? std::string("none") : names) + ")");
    } else {
      int best_rank = -1;
      for (uint32_t i = 0; i < infos.size(); ++i) {
        if (types[i] == VK_PHYSICAL_DEVICE_TYPE_MAX_ENUM) continue;
        if (type_rank(types[i]) > best_rank) {
          best_rank = type_rank(types[i]);
          chosen = static_cast<int>(i);
        }
      }
    }
    if (chosen < 0)
      throw Error("no Vulkan device found: install mesa-vulkan-drivers (CPU driver) or a GPU driver");
    physical_ = devs[chosen];
    info_ = infos[chosen];
    uint32_t ts_bits = 0;
    compute_queue_family(physical_, queue_family_, ts_bits);
    vkGetPhysicalDeviceMemoryProperties(physical_, &memory_);

    const float priority = 1.0f;
    VkDeviceQueueCreateInfo qci{};
    qci.sType = VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO;
    qci.queueFamilyIndex = queue_family_;
    qci.queueCount = 1;
    qci.pQueuePriorities = &priority;
    VkDeviceCreateInfo dci{};
    dci.sType = VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO;
    dci.queueCreateInfoCount = 1;
    dci.pQueueCreateInfos = &qci;
    check(vkCreateDevice(physical_, &dci, nullptr, &device_), "vkCreateDevice");
    vkGetDeviceQueue(device_, queue_family_, 0, &queue_);

    VkPipelineCacheCreateInfo pcci{};

    pcci.sType = VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO;
    check(vkCreatePipelineCache(device_, &pcci, nullptr, &pipeline_cache_), "vkCreatePipelineCache");
    VkCommandPoolCreateInfo cpci{};
    cpci.sType = VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO;
    cpci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    cpci.queueFamilyIndex = queue_family_;
    check(vkCreateCommandPool(device_, &cpci, nullptr, &command_pool_), "vkCreateCommandPool");
  } catch (...) {
    release();
    throw;
  }
  if (options.log) *options.log << "flexvo: Vulkan device " << describe(info_) << "\n";
}

Context::~Context() { release(); }

void Context::release() {
  if (device_) {
    if (command_pool_) vkDestroyCommandPool(device_, command_pool_, nullptr);
    if (pipeline_cache_) vkDestroyPipelineCache(device_, pipeline_cache_, nullptr);
    vkDestroyDevice(device_, nullptr);
    device_ = VK_NULL_HANDLE;
  }
  if (messenger_) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy) destroy(instance_, messenger_, nullptr);
    messenger_ = VK_NULL_HANDLE;
  }
  if (instance_) vkDestroyInstance(instance_, nullptr);
  instance_ = VK_NULL_HANDLE;
}

uint32_t Context::find_memory_type(uint32_t type_bits, VkMemoryPropertyFlags required,
                                   VkMemoryPropertyFlags preferred) const {
  int fallback = -1;
  for (uint32_t i = 0; i < memory_.memoryTypeCount; ++i) {
    if (!(type_bits & (1u << i))) continue;
    const auto f = memory_.memoryTypes[i].propertyFlags;
    if ((f & required) != required) continue;
    if ((f & preferred) == preferred) return i;
    if (fallback < 0) fallback = static_cast<int>(i);
  }
  if (fallback < 0) throw Error("Vulkan device " + info_.name + " has no memory type with the required flags");
  return static_cast<uint32_t>(fallback);
}

VkMemoryPropertyFlags Context::memory_type_flags(uint32_t type) const {
  return memory_.memoryTypes[type].propertyFlags;
}

size_t Context::validation_message_count() const {
  std::lock_guard lock(messages_mutex_);
  return message_count_;
}

std::vector<std::string> Context::validation_messages() const {
  std::lock_guard lock(messages_mutex_);
  return messages_;
}

void Context::report_validation_message(std::string message) {
  std::lock_guard lock(messages_mutex_);
  ++message_count_;
  if (messages_.size() < kKeptValidationMessages) messages_.push_back(std::move(message));
}

}  // namespace flexvo::vk
