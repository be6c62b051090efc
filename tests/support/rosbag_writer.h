// Test input for the ROS bag reader: bags written with librosbag_storage itself (rosbag::Bag in
// write mode) from plain messages. The writer (rosbag_writer.cpp) is built as C++17, as the ROS
// headers need; only test binaries built with FLEXVO_HAVE_ROSBAG (tests/CMakeLists.txt) have it.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace flexvo::test {

// One message: a sensor_msgs/Image (compressed false: encoding, width, height, step, data) or a
// sensor_msgs/CompressedImage (compressed true: encoding is its format, data the encoded file).
struct BagMessage {
  std::string topic;
  int64_t stamp_ns = 0;  // header stamp and the bag's record time
  bool compressed = false;
  std::string encoding = "mono8";
  uint32_t width = 0, height = 0, step = 0;
  std::vector<uint8_t> data;
};

// Writes `messages` in the order given to a new bag at `path`.
void write_bag(const std::filesystem::path& path, const std::vector<BagMessage>& messages);

}  // namespace flexvo::test
