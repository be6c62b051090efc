// Reader of ROS 1 bags (librosbag_storage, through rosbag_internal.h): one image topic per camera,
// messages paired across topics by header stamp, decoded on demand. Built without it, open_rosbag
// refuses.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "runtime/error.h"
#include "vo/io/dataset_internal.h"
#include "vo/io/image_file.h"
#include "vo/io/trajectory_io.h"

#ifdef FLEXVO_HAVE_ROSBAG
#include "vo/io/rosbag_internal.h"
#endif

namespace fs = std::filesystem;

namespace flexvo {

#ifndef FLEXVO_HAVE_ROSBAG

bool rosbag_input_available() { return false; }

std::unique_ptr<Dataset> open_rosbag(const fs::path&, const Rig&, const RosbagOptions&) {
  throw Error("flexvo was built without ROS bag input (librosbag-storage-dev not found)");
}

#else

namespace {

using rosbag_detail::BagImage;
using rosbag_detail::BagTopic;

std::string size_text(uint32_t w, uint32_t h) {
  return std::to_string(w) + "x" + std::to_string(h);
}

bool is_image_type(const std::string& datatype) {
  return datatype == rosbag_detail::kImageType || datatype == rosbag_detail::kCompressedImageType;
}

// "/cam0/image_raw (sensor_msgs/Image, 40 messages), ..." or "none".
std::string image_topics_text(const std::vector<BagTopic>& topics) {
  std::string text;
  for (const BagTopic& t : topics) {
    if (!is_image_type(t.datatype)) continue;
    if (!text.empty()) text += ", ";
    text += t.name + " (" + t.datatype + ", " + std::to_string(t.messages) + " messages)";
  }
  return text.empty() ? "none" : text;
}

// "2 ms", "0.5 ms".
std::string ms_text(int64_t ns) {
  std::ostringstream s;
  s << static_cast<double>(ns) / 1e6 << " ms";
  return s.str();
}

// OpenCV type of a raw encoding, or -1 for one the reader does not take.
int raw_type(const std::string& encoding) {
  if (encoding == "mono8") return CV_8UC1;
  if (encoding == "mono16") return CV_16UC1;
  if (encoding == "bgr8" || encoding == "rgb8") return CV_8UC3;
  return -1;
}

class RosbagDataset final : public dataset_detail::ImageDataset {
 public:
  RosbagDataset(const fs::path& bag, const Rig& rig, const RosbagOptions& options)
      : topics_(options.topics) {
    format_ = DatasetFormat::kRosbag;
    root_ = bag;
    rig_ = rig;
    const auto warn = dataset_detail::warner(options.dataset);
    dataset_detail::require_file(bag, "ROS bag");
    file_ = std::make_unique<rosbag_detail::BagFile>(bag);
    const std::vector<BagTopic> in_bag = file_->topics();
    if (topics_.empty()) {
      throw Error(bag.string() + ": no topics given (expected one image topic per camera, in rig " +
                  "order; the bag's image topics: " + image_topics_text(in_bag) + ")");
    }
    if (topics_.size() != static_cast<size_t>(rig_.num_cameras())) {
      throw Error(options.rig_source + ": has " + std::to_string(rig_.num_cameras()) +
                  " camera(s) but " + std::to_string(topics_.size()) +
                  " topic(s) were given (expected one image topic per camera, in rig order)");
    }
    for (const std::string& topic : topics_) {
      const auto it = std::find_if(in_bag.begin(), in_bag.end(),
                                   [&](const BagTopic& t) { return t.name == topic; });
      if (it == in_bag.end()) {
        throw Error(bag.string() + ": no topic " + topic +
                    " in the bag (its image topics: " + image_topics_text(in_bag) + ")");
      }
      if (!is_image_type(it->datatype)) {
        throw Error(bag.string() + ": " + topic + " is " + it->datatype + ", not an image topic " +
                    "(expected " + rosbag_detail::kImageType + " or " +
                    rosbag_detail::kCompressedImageType +
                    "; the bag's image topics: " + image_topics_text(in_bag) + ")");
      }
      if (it->messages == 0) throw Error(bag.string() + ": " + topic + " has no messages");
    }
    const auto index = file_->index(topics_);
    for (size_t c = 0; c < topics_.size(); ++c) {
      for (size_t k = 0; k < index[c].size(); ++k) check_header(index[c][k], c, k);
      // A compressed image's size is known only once decoded: the first one is checked here.
      if (index[c].front().compressed) decode(c, 0);
    }
    pair(index, options.dataset.max_time_diff_ns, warn);
    check_not_empty();
    if (!options.dataset.gt_poses.empty()) {
      dataset_detail::require_file(options.dataset.gt_poses, "ground-truth file");
      load_gt(options.dataset.gt_poses, warn);
    }
  }

  FrameBundle frame(size_t i) const override {
    FrameBundle b;
    b.timestamp_ns = times_.at(i);
    b.index = static_cast<int>(i);
    for (size_t c = 0; c < topics_.size(); ++c) b.images.push_back(decode(c, bundles_[i][c]));
    return b;
  }

 private:
  std::string where(size_t cam, size_t k, int64_t stamp_ns) const {
    return root_.string() + ": " + topics_[cam] + ": message " + std::to_string(k) + " (stamp " +
           format_seconds(stamp_ns) + " s)";
  }

  void check_size(uint32_t width, uint32_t height, size_t cam, size_t k, int64_t stamp) const {
    const CameraCalibration& calib = rig_.cameras[cam];
    if (static_cast<int>(width) != calib.width || static_cast<int>(height) != calib.height) {
      throw Error(where(cam, k, stamp) + " is " + size_text(width, height) +
                  " but the calibration of " + calib.name + " says " +
                  size_text(calib.width, calib.height));
    }
  }

  void check_header(const BagImage& m, size_t cam, size_t k) const {
    if (m.compressed) return;
    if (raw_type(m.encoding) < 0) {
      throw Error(where(cam, k, m.stamp_ns) + " has encoding '" + m.encoding +
                  "' (expected mono8, mono16, bgr8 or rgb8, or a CompressedImage)");
    }
    check_size(m.width, m.height, cam, k, m.stamp_ns);
  }

  // The 8-bit grey image of message k of camera `cam`, converted as the folder readers convert.
  cv::Mat decode(size_t cam, size_t k) const {
    BagImage m = file_->read(cam, k);
    cv::Mat gray;
    if (m.compressed) {
      std::string why;
      const cv::Mat img = image_file::decode(m.data.data(), m.data.size(), &why);
      if (img.empty()) {
        throw Error(where(cam, k, m.stamp_ns) + ": cannot decode the compressed image (format '" +
                    m.encoding + "': " + why + ")");
      }
      gray = dataset_detail::to_gray8(img);
      if (gray.empty()) {
        throw Error(where(cam, k, m.stamp_ns) +
                    ": unsupported image type (expected 8-bit grey or colour)");
      }
      check_size(gray.cols, gray.rows, cam, k, m.stamp_ns);
      return gray;
    }
    check_header(m, cam, k);
    const int type = raw_type(m.encoding);
    const size_t row_bytes = static_cast<size_t>(m.width) * CV_ELEM_SIZE(type);
    if (m.step < row_bytes || m.data.size() < static_cast<size_t>(m.step) * m.height) {
      throw Error(where(cam, k, m.stamp_ns) + ": holds " + std::to_string(m.data.size()) +
                  " bytes with step " + std::to_string(m.step) + " (expected at least " +
                  std::to_string(row_bytes) + " per row, " + std::to_string(m.height) + " rows)");
    }
    cv::Mat img(static_cast<int>(m.height), static_cast<int>(m.width), type, m.data.data(), m.step);
    if (type == CV_16UC1 && m.big_endian) {
      img = img.clone();
      for (int y = 0; y < img.rows; ++y) {
        auto* row = img.ptr<uint16_t>(y);
        for (int x = 0; x < img.cols; ++x)
          row[x] = static_cast<uint16_t>((row[x] >> 8) | (row[x] << 8));
      }
    }
    if (m.encoding == "rgb8") {
      cv::cvtColor(img, gray, cv::COLOR_RGB2GRAY);
      return gray;
    }
    // to_gray8 returns mono8 as it is: a copy, since the message's buffer goes away.
    return dataset_detail::to_gray8(img).clone();
  }

  // Bundles: each message of camera 0 with the nearest message of every other camera within
  // the tolerance, in stamp order, each message used at most once.
  void pair(const std::vector<std::vector<BagImage>>& index, int64_t tolerance_ns,
            const std::function<void(const std::string&)>& warn) {
    const size_t n_cam = topics_.size();
    std::vector<std::vector<size_t>> order(n_cam);  // message indices by stamp
    for (size_t c = 0; c < n_cam; ++c) {
      order[c].resize(index[c].size());
      std::iota(order[c].begin(), order[c].end(), 0);
      std::stable_sort(order[c].begin(), order[c].end(), [&](size_t a, size_t b) {
        return index[c][a].stamp_ns < index[c][b].stamp_ns;
      });
    }
    auto stamp = [&](size_t c, size_t j) { return index[c][order[c][j]].stamp_ns; };
    std::vector<size_t> next(n_cam, 0);
    for (size_t j0 = 0; j0 < order[0].size(); ++j0) {
      const int64_t t = stamp(0, j0);
      if (!times_.empty() && t <= times_.back()) continue;  // a repeated stamp: dropped
      std::vector<size_t> bundle = {order[0][j0]};
      std::vector<size_t> chosen(n_cam, 0);
      bool complete = true;
      for (size_t c = 1; c < n_cam && complete; ++c) {
        while (next[c] < order[c].size() && stamp(c, next[c]) < t - tolerance_ns) ++next[c];
        size_t best = order[c].size();
        for (size_t j = next[c]; j < order[c].size() && stamp(c, j) <= t + tolerance_ns; ++j) {
          if (best == order[c].size() ||
              std::llabs(stamp(c, j) - t) < std::llabs(stamp(c, best) - t))
            best = j;
        }
        complete = best < order[c].size();
        chosen[c] = best;
        if (complete) bundle.push_back(order[c][best]);
      }
      if (!complete) continue;
      for (size_t c = 1; c < n_cam; ++c) next[c] = chosen[c] + 1;
      times_.push_back(t);
      bundles_.push_back(std::move(bundle));
    }
    const std::string tolerance = ms_text(tolerance_ns);
    if (bundles_.empty()) {
      std::string firsts;
      for (size_t c = 0; c < n_cam; ++c)
        firsts += (c ? ", " : "") + topics_[c] + " " + format_seconds(stamp(c, 0)) + " s";
      throw Error(root_.string() + ": no message of " + topics_[0] + " has a partner within " +
                  tolerance + " on every other topic (first header stamps: " + firsts + ")");
    }
    size_t dropped = 0;
    std::string counts;
    for (size_t c = 0; c < n_cam; ++c) {
      const size_t d = index[c].size() - bundles_.size();
      dropped += d;
      counts += (c ? ", " : "") + topics_[c] + ": " + std::to_string(d) + " of " +
                std::to_string(index[c].size());
    }
    if (dropped > 0) {
      warn(root_.string() + ": dropped " + std::to_string(dropped) +
           " message(s) without a partner within " + tolerance + " on every other topic (" +
           counts + ")");
    }
  }

  std::vector<std::string> topics_;
  std::unique_ptr<rosbag_detail::BagFile> file_;
  std::vector<std::vector<size_t>> bundles_;  // [bundle][camera]: message index in bag order
};

}  // namespace

bool rosbag_input_available() { return true; }

std::unique_ptr<Dataset> open_rosbag(const fs::path& bag, const Rig& rig,
                                     const RosbagOptions& options) {
  return std::make_unique<RosbagDataset>(bag, rig, options);
}

#endif

}  // namespace flexvo
