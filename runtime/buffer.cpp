// Storage buffers with a mapped fast path where the device exposes host-visible device memory.
#include "runtime/buffer.h"

#include <cassert>
#include <cstring>
#include <utility>

#include "runtime/error.h"

namespace flexvo::vk {
namespace {

constexpr VkMemoryPropertyFlags kHostMapped =
    VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;

struct RawBuffer {
  VkBuffer buffer = VK_NULL_HANDLE;
  VkDeviceMemory memory = VK_NULL_HANDLE;
  uint32_t type = 0;
};

RawBuffer create_raw(Context& ctx, size_t bytes, VkBufferUsageFlags usage,
                     VkMemoryPropertyFlags required, VkMemoryPropertyFlags preferred) {
  RawBuffer raw;
  VkBufferCreateInfo ci{};
  ci.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO;
  ci.size = bytes;
  ci.usage = usage;
  ci.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  check(vkCreateBuffer(ctx.device(), &ci, nullptr, &raw.buffer), "vkCreateBuffer");
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(ctx.device(), raw.buffer, &req);
  VkMemoryAllocateInfo ai{};
  ai.sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO;
  ai.allocationSize = req.size;
  try {
    raw.type = ctx.find_memory_type(req.memoryTypeBits, required, preferred);
  } catch (...) {
    vkDestroyBuffer(ctx.device(), raw.buffer, nullptr);
    throw;
  }
  ai.memoryTypeIndex = raw.type;
  VkResult r = vkAllocateMemory(ctx.device(), &ai, nullptr, &raw.memory);
  if (r != VK_SUCCESS) {
    vkDestroyBuffer(ctx.device(), raw.buffer, nullptr);
    throw Error("out of GPU memory allocating a buffer of " + std::to_string(bytes) +
                " bytes on " + ctx.info().name);
  }
  vkBindBufferMemory(ctx.device(), raw.buffer, raw.memory, 0);
  return raw;
}

// One-shot command buffer for staging copies (not on hot paths: uploads happen once per frame).
void one_shot_copy(Context& ctx, VkBuffer src, VkBuffer dst, size_t src_off, size_t dst_off,
                   size_t bytes) {
  VkCommandBufferAllocateInfo ai{};
  ai.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO;
  ai.commandPool = ctx.command_pool();
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  VkCommandBuffer cb;
  check(vkAllocateCommandBuffers(ctx.device(), &ai, &cb), "vkAllocateCommandBuffers");
  VkCommandBufferBeginInfo bi{};
  bi.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO;
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  vkBeginCommandBuffer(cb, &bi);
  VkBufferCopy region{src_off, dst_off, bytes};
  vkCmdCopyBuffer(cb, src, dst, 1, &region);
  vkEndCommandBuffer(cb);
  VkFenceCreateInfo fci{};
  fci.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO;
  VkFence fence;
  check(vkCreateFence(ctx.device(), &fci, nullptr, &fence), "vkCreateFence");
  VkSubmitInfo si{};
  si.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO;
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cb;
  check(vkQueueSubmit(ctx.queue(), 1, &si, fence), "vkQueueSubmit");
  check(vkWaitForFences(ctx.device(), 1, &fence, VK_TRUE, UINT64_MAX), "vkWaitForFences");
  vkDestroyFence(ctx.device(), fence, nullptr);
  vkFreeCommandBuffers(ctx.device(), ctx.command_pool(), 1, &cb);
}

}  // namespace

Buffer::Buffer(Context& ctx, size_t bytes) : ctx_(&ctx), bytes_(bytes) {
  assert(bytes > 0);
  // Indirect too, so that a kernel can size a later dispatch (Stream::dispatch_indirect).
  const VkBufferUsageFlags usage =
      VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
      VK_BUFFER_USAGE_TRANSFER_DST_BIT | VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT;
  const bool direct = ctx.info().device_local_host_visible;
  auto raw = direct ? create_raw(ctx, bytes, usage, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT | kHostMapped, 0)
                    : create_raw(ctx, bytes, usage, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, 0);
  buffer_ = raw.buffer;
  memory_ = raw.memory;
  if (direct) check(vkMapMemory(ctx.device(), memory_, 0, VK_WHOLE_SIZE, 0, &mapped_), "vkMapMemory");
}

Buffer::~Buffer() { release(); }

Buffer::Buffer(Buffer&& o) noexcept
    : ctx_(o.ctx_), buffer_(o.buffer_), memory_(o.memory_), bytes_(o.bytes_), mapped_(o.mapped_) {
  o.buffer_ = VK_NULL_HANDLE;
  o.memory_ = VK_NULL_HANDLE;
  o.mapped_ = nullptr;
  o.bytes_ = 0;
}

Buffer& Buffer::operator=(Buffer&& o) noexcept {
  if (this != &o) {
    release();
    std::swap(ctx_, o.ctx_);
    std::swap(buffer_, o.buffer_);
    std::swap(memory_, o.memory_);
    std::swap(bytes_, o.bytes_);
    std::swap(mapped_, o.mapped_);
  }
  return *this;
}

void Buffer::release() {
  if (!ctx_) return;
  if (mapped_) vkUnmapMemory(ctx_->device(), memory_);
  if (buffer_) vkDestroyBuffer(ctx_->device(), buffer_, nullptr);
  if (memory_) vkFreeMemory(ctx_->device(), memory_, nullptr);
  buffer_ = VK_NULL_HANDLE;
  memory_ = VK_NULL_HANDLE;
  mapped_ = nullptr;
}

void Buffer::staged_copy(const void* src, void* dst, size_t bytes, size_t offset,
                         bool to_device) const {
  auto staging = create_raw(*ctx_, bytes,
                            VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                            kHostMapped, VK_MEMORY_PROPERTY_HOST_CACHED_BIT);
  void* p = nullptr;
  check(vkMapMemory(ctx_->device(), staging.memory, 0, VK_WHOLE_SIZE, 0, &p), "vkMapMemory");
  if (to_device) {
    std::memcpy(p, src, bytes);
    one_shot_copy(*ctx_, staging.buffer, buffer_, 0, offset, bytes);
  } else {
    one_shot_copy(*ctx_, buffer_, staging.buffer, offset, 0, bytes);
    std::memcpy(dst, p, bytes);
  }
  vkUnmapMemory(ctx_->device(), staging.memory);
  vkDestroyBuffer(ctx_->device(), staging.buffer, nullptr);
  vkFreeMemory(ctx_->device(), staging.memory, nullptr);
}

void Buffer::upload(const void* data, size_t bytes, size_t offset) {
  assert(offset + bytes <= bytes_);
  if (bytes == 0) return;
  if (mapped_) std::memcpy(static_cast<char*>(mapped_) + offset, data, bytes);
  else staged_copy(data, nullptr, bytes, offset, true);
}

void Buffer::download(void* data, size_t bytes, size_t offset) const {
  assert(offset + bytes <= bytes_);
  if (bytes == 0) return;
  if (mapped_) std::memcpy(data, static_cast<const char*>(mapped_) + offset, bytes);
  else staged_copy(nullptr, data, bytes, offset, false);
}

void Buffer::fill_zero() {
  std::vector<char> zeros(bytes_, 0);
  upload(zeros.data(), bytes_);
}

}  // namespace flexvo::vk
