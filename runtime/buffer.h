// Storage buffers: device-local with staged upload/readback, or mapped directly where the
// device's memory types make host-visible device-local memory the fast path (UMA, CPU drivers).
#pragma once

#include <vulkan/vulkan.h>

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "runtime/context.h"

namespace flexvo::vk {

class Buffer {
 public:
  Buffer() = default;
  // `bytes` > 0. The buffer is a storage buffer usable as transfer source and destination and
  // as the source of indirect dispatch sizes.
  Buffer(Context& ctx, size_t bytes);
  ~Buffer();
  Buffer(Buffer&& other) noexcept;
  Buffer& operator=(Buffer&& other) noexcept;
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;

  VkBuffer handle() const { return buffer_; }
  size_t size() const { return bytes_; }
  bool mapped() const { return mapped_ != nullptr; }
  explicit operator bool() const { return buffer_ != VK_NULL_HANDLE; }

  // Blocking copies between host memory and the buffer. Callers must not overlap them with
  // GPU work that uses the buffer (the Stream contract: upload, record, submit, wait, read).
  void upload(const void* data, size_t bytes, size_t offset = 0);
  void download(void* data, size_t bytes, size_t offset = 0) const;

  template <class T>
  void upload(std::span<const T> data, size_t offset_elems = 0) {
    upload(data.data(), data.size_bytes(), offset_elems * sizeof(T));
  }
  template <class T>
  std::vector<T> download_vector(size_t count, size_t offset_elems = 0) const {
    std::vector<T> out(count);
    download(out.data(), count * sizeof(T), offset_elems * sizeof(T));
    return out;
  }
  void fill_zero();

 private:
  void release();
  void staged_copy(const void* src, void* dst, size_t bytes, size_t offset, bool to_device) const;

  Context* ctx_ = nullptr;
  VkBuffer buffer_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  size_t bytes_ = 0;
  void* mapped_ = nullptr;
};

}  // namespace flexvo::vk
