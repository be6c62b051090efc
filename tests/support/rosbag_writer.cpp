// rosbag_writer.h: bags written with rosbag::Bag, as a recorder writes them. C++17.
#include "support/rosbag_writer.h"

#include <rosbag/bag.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>

namespace flexvo::test {

void write_bag(const std::filesystem::path& path, const std::vector<BagMessage>& messages) {
  rosbag::Bag bag(path.string(), rosbag::bagmode::Write);
  for (const BagMessage& m : messages) {
    ros::Time stamp;
    stamp.fromNSec(static_cast<uint64_t>(m.stamp_ns));
    if (m.compressed) {
      sensor_msgs::CompressedImage c;
      c.header.stamp = stamp;
      c.format = m.encoding;
      c.data = m.data;
      bag.write(m.topic, stamp, c);
    } else {
      sensor_msgs::Image im;
      im.header.stamp = stamp;
      im.width = m.width;
      im.height = m.height;
      im.step = m.step;
      im.encoding = m.encoding;
      im.data = m.data;
      bag.write(m.topic, stamp, im);
    }
  }
  bag.close();
}

}  // namespace flexvo::test
