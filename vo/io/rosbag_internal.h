// ROS 1 bag access for the bag reader (not installed): plain C++17 types in front of
// librosbag_storage, whose generated message headers do not compile as C++20 (rosbag_file.cpp).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace flexvo::rosbag_detail {

inline constexpr const char* kImageType = "sensor_msgs/Image";
inline constexpr const char* kCompressedImageType = "sensor_msgs/CompressedImage";

struct BagTopic {
  std::string name;
  std::string datatype;  // "sensor_msgs/Image", ...
  size_t messages = 0;
};

// One image message: a sensor_msgs/Image (compressed false: width, height, encoding, step,
// big_endian, data) or a sensor_msgs/CompressedImage (compressed true: format, data).
struct BagImage {
  int64_t stamp_ns = 0;  // header stamp
  bool compressed = false;
  uint32_t width = 0, height = 0, step = 0;
  bool big_endian = false;
  std::string encoding;  // Image: "mono8", ...; CompressedImage: its format ("png", ...)
  std::vector<uint8_t> data;
};

class BagFile {
 public:
  // Throws flexvo::Error "PATH: not a ROS bag (...)" when librosbag cannot open it.
  explicit BagFile(const std::filesystem::path& path);
  ~BagFile();
  BagFile(const BagFile&) = delete;
  BagFile& operator=(const BagFile&) = delete;

  // Every topic of the bag, by name.
  std::vector<BagTopic> topics() const;
  // Reads every message of `topics` (image topics) once, in bag order, and keeps where each
  // is; the result holds each message's header without its pixels (data empty).
  // Throws flexvo::Error naming the bag and the topic when a message cannot be read.
  std::vector<std::vector<BagImage>> index(const std::vector<std::string>& topics);
  // Message k (in bag order) of topics[topic] of the last index(), pixels included.
  BagImage read(size_t topic, size_t k) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace flexvo::rosbag_detail
