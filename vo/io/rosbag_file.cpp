// librosbag_storage behind rosbag_internal.h: opening a bag, listing its topics, indexing image
// messages and reading one back. Built as C++17 (vo/io/CMakeLists.txt): the ROS headers need it.
#include <rosbag/bag.h>
#include <rosbag/exceptions.h>
#include <rosbag/view.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>

#include <map>

#include "runtime/error.h"
#include "vo/io/rosbag_internal.h"

namespace fs = std::filesystem;

namespace flexvo::rosbag_detail {

struct BagFile::Impl {
  fs::path path;
  rosbag::Bag bag;
  std::vector<std::string> topics;
  // Where each indexed message is; valid while `bag` is open.
  std::vector<std::vector<rosbag::MessageInstance>> messages;
};

namespace {

BagImage from_message(const rosbag::MessageInstance& m, bool pixels) {
  BagImage out;
  if (const auto im = m.instantiate<sensor_msgs::Image>()) {
    out.stamp_ns = static_cast<int64_t>(im->header.stamp.toNSec());
    out.width = im->width;
    out.height = im->height;
    out.step = im->step;
    out.big_endian = im->is_bigendian != 0;
    out.encoding = im->encoding;
    if (pixels) out.data = std::move(im->data);
  } else if (const auto cm = m.instantiate<sensor_msgs::CompressedImage>()) {
    out.stamp_ns = static_cast<int64_t>(cm->header.stamp.toNSec());
    out.compressed = true;
    out.encoding = cm->format;
    if (pixels) out.data = std::move(cm->data);
  } else {
    throw Error("message of type " + m.getDataType() + " (expected " + kImageType + " or " +
                kCompressedImageType + ")");
  }
  return out;
}

}  // namespace

BagFile::BagFile(const fs::path& path) : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  try {
    impl_->bag.open(path.string(), rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    throw Error(path.string() + ": not a ROS bag (librosbag: " + e.what() + ")");
  }
}

BagFile::~BagFile() = default;

std::vector<BagTopic> BagFile::topics() const {
  std::map<std::string, BagTopic> by_name;
  try {
    rosbag::View all(impl_->bag);
    for (const rosbag::ConnectionInfo* c : all.getConnections()) {
      BagTopic& t = by_name[c->topic];
      t.name = c->topic;
      t.datatype = c->datatype;
    }
    for (auto& [name, t] : by_name) {
      rosbag::View one(impl_->bag, rosbag::TopicQuery(name));
      t.messages = one.size();
    }
  } catch (const rosbag::BagException& e) {
    throw Error(impl_->path.string() + ": cannot read the bag's index (librosbag: " + e.what() +
                ")");
  }
  std::vector<BagTopic> out;
  for (auto& [name, t] : by_name) out.push_back(std::move(t));
  return out;
}

std::vector<std::vector<BagImage>> BagFile::index(const std::vector<std::string>& topics) {
  impl_->topics = topics;
  impl_->messages.clear();  // MessageInstance is copyable but not assignable
  impl_->messages.resize(topics.size());
  std::vector<std::vector<BagImage>> out(topics.size());
  for (size_t t = 0; t < topics.size(); ++t) {
    try {
      rosbag::View view(impl_->bag, rosbag::TopicQuery(topics[t]));
      for (const rosbag::MessageInstance& m : view) {
        impl_->messages[t].push_back(m);
        out[t].push_back(from_message(m, false));
      }
    } catch (const std::exception& e) {
      throw Error(impl_->path.string() + ": " + topics[t] + ": message " +
                  std::to_string(out[t].size()) + ": cannot read: " + e.what());
    }
  }
  return out;
}

BagImage BagFile::read(size_t topic, size_t k) const {
  try {
    return from_message(impl_->messages.at(topic).at(k), true);
  } catch (const std::exception& e) {
    throw Error(impl_->path.string() + ": " + impl_->topics.at(topic) + ": message " +
                std::to_string(k) + ": cannot read: " + e.what());
  }
}

}  // namespace flexvo::rosbag_detail
