// The ROS bag reader (vo/io/dataset_rosbag.cpp) on small bags written in the test with
// librosbag_storage: every encoding it takes, pairing by header stamp with the dropped messages
// counted, ground truth, and bad input, each refused with a message naming the bag and topic.
#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "support/test_support.h"
#include "vo/io/dataset.h"
#include "vo/io/dataset_internal.h"

#ifdef FLEXVO_HAVE_ROSBAG
#include "support/rosbag_writer.h"
#endif

namespace flexvo {
namespace {

namespace fs = std::filesystem;

#ifndef FLEXVO_HAVE_ROSBAG

TEST(RosbagDataset, BuiltWithoutBagInputSaysSo) {
  EXPECT_FALSE(rosbag_input_available());
  RosbagOptions o;
  o.topics = {"/cam0/image_raw", "/cam1/image_raw"};
  FLEXVO_EXPECT_ERROR(open_rosbag("a.bag", test::parallel_stereo_rig(64, 48, 50, 0.1), o),
                      "flexvo was built without ROS bag input (librosbag-storage-dev not found)");
}

#else

constexpr int64_t kStart = 1'403'715'273'262'142'976;  // EuRoC V1_01's first stamp
constexpr int64_t kStep = 50'000'000;                  // 20 Hz

cv::Mat noise(int width, int height, int type, int seed) {
  cv::RNG rng(seed);
  cv::Mat m(height, width, type);
  rng.fill(m, cv::RNG::UNIFORM, 0, CV_MAT_DEPTH(type) == CV_16U ? 65536 : 256);
  return m;
}

// A raw sensor_msgs/Image of `img` (rows packed) with the given encoding.
test::BagMessage raw(const std::string& topic, int64_t stamp, const cv::Mat& img,
                     const std::string& encoding) {
  test::BagMessage m;
  m.topic = topic;
  m.stamp_ns = stamp;
  m.encoding = encoding;
  m.width = img.cols;
  m.height = img.rows;
  m.step = static_cast<uint32_t>(img.cols * img.elemSize());
  const cv::Mat packed = img.clone();
  m.data.assign(packed.data, packed.data + packed.total() * packed.elemSize());
  return m;
}

test::BagMessage png(const std::string& topic, int64_t stamp, const cv::Mat& img) {
  test::BagMessage m;
  m.topic = topic;
  m.stamp_ns = stamp;
  m.compressed = true;
  m.encoding = "png";
  EXPECT_TRUE(cv::imencode(".png", img, m.data));
  return m;
}

class RosbagDatasetFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::temp_dir(
        "host_rosbag_" +
        std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
  }
  fs::path write(const std::string& name, const std::vector<test::BagMessage>& messages) {
    const fs::path p = dir_ / name;
    test::write_bag(p, messages);
    return p;
  }
  RosbagOptions options(std::vector<std::string> topics = {"/cam0/image_raw", "/cam1/image_raw"}) {
    RosbagOptions o;
    o.topics = std::move(topics);
    o.rig_source = "rig.yaml";
    o.dataset.warn = [this](const std::string& w) { warnings_.push_back(w); };
    return o;
  }
  // Two cameras, `count` mono8 frames each at kStart + i * kStep, noise per camera and frame.
  std::vector<test::BagMessage> stereo(int count) {
    std::vector<test::BagMessage> out;
    for (int i = 0; i < count; ++i) {
      for (int c = 0; c < 2; ++c)
        out.push_back(raw("/cam" + std::to_string(c) + "/image_raw", kStart + i * kStep,
                          noise(64, 48, CV_8UC1, 10 * i + c), "mono8"));
    }
    return out;
  }

  fs::path dir_;
  std::vector<std::string> warnings_;
  const Rig rig_ = test::parallel_stereo_rig(64, 48, 50, 0.1);
};

// Every encoding gives the grey image the folder readers would give for the same pixels:
// to_gray8 of the image as OpenCV holds it (BGR order; mono16 scaled by 1/256), and PNG
// through cv::imdecode.
TEST_F(RosbagDatasetFiles, EveryEncodingGivesTheFolderReadersGrey) {
  EXPECT_TRUE(rosbag_input_available());
  const cv::Mat mono8 = noise(64, 48, CV_8UC1, 1), mono16 = noise(64, 48, CV_16UC1, 2);
  const cv::Mat bgr = noise(64, 48, CV_8UC3, 3), rgb_as_bgr = noise(64, 48, CV_8UC3, 4);
  cv::Mat rgb;
  cv::cvtColor(rgb_as_bgr, rgb, cv::COLOR_BGR2RGB);
  const cv::Mat grey_png = noise(64, 48, CV_8UC1, 5), colour_png = noise(64, 48, CV_8UC3, 6);
  // One topic holds one message type (rosbag::Bag keys its connections by topic): the raw
  // encodings in one bag, the compressed images in another.
  const std::vector<std::vector<std::pair<test::BagMessage, cv::Mat>>> bags = {
      {
          {raw("/cam1/image_raw", kStart, mono8, "mono8"), mono8},
          {raw("/cam1/image_raw", kStart + kStep, mono16, "mono16"), mono16},
          {raw("/cam1/image_raw", kStart + 2 * kStep, bgr, "bgr8"), bgr},
          {raw("/cam1/image_raw", kStart + 3 * kStep, rgb, "rgb8"), rgb_as_bgr},
      },
      {
          {png("/cam1/image_raw", kStart, grey_png), grey_png},
          {png("/cam1/image_raw", kStart + kStep, colour_png), colour_png},
      },
  };
  for (size_t n = 0; n < bags.size(); ++n) {
    const auto& cases = bags[n];
    std::vector<test::BagMessage> messages;
    for (size_t i = 0; i < cases.size(); ++i) {
      messages.push_back(raw("/cam0/image_raw", kStart + int64_t(i) * kStep, mono8, "mono8"));
      messages.push_back(cases[i].first);
    }
    const fs::path bag = write("encodings" + std::to_string(n) + ".bag", messages);
    const auto ds = open_rosbag(bag, rig_, options());
    EXPECT_TRUE(warnings_.empty());
    EXPECT_EQ(ds->format(), DatasetFormat::kRosbag);
    EXPECT_EQ(ds->root(), bag);
    EXPECT_FALSE(ds->has_gt_poses());
    ASSERT_EQ(ds->size(), cases.size());
    for (size_t i : {0, 1, 3, 2, 0}) {
      if (i >= cases.size()) continue;
      const FrameBundle b = ds->frame(i);
      EXPECT_EQ(b.index, static_cast<int>(i));
      EXPECT_EQ(b.timestamp_ns, kStart + int64_t(i) * kStep);
      ASSERT_EQ(b.images.size(), 2u);
      EXPECT_EQ(cv::norm(b.images[0], mono8, cv::NORM_INF), 0) << i;
      const cv::Mat want = dataset_detail::to_gray8(cases[i].second.clone());
      ASSERT_EQ(b.images[1].type(), CV_8UC1) << i;
      EXPECT_EQ(cv::norm(b.images[1], want, cv::NORM_INF), 0) << "bag " << n << " message " << i;
    }
  }
}

// Messages pair by header stamp within 2 ms whatever their order in the bag; the others are
// dropped with one warning that counts them per topic.
TEST_F(RosbagDatasetFiles, PairsByStampAndCountsTheDroppedOnce) {
  auto messages = stereo(6);
  std::reverse(messages.begin(), messages.end());  // bag order is not stamp order
  messages[0].stamp_ns += 1'500'000;               // cam1 frame 5: 1.5 ms late, still paired
  messages[2].stamp_ns += 3'000'000;               // cam1 frame 4: 3 ms late, no partner
  messages.push_back(raw("/cam1/image_raw", kStart + 10 * kStep, noise(64, 48, CV_8UC1, 99),
                         "mono8"));  // no cam0 message near it
  const fs::path bag = write("pairs.bag", messages);
  const auto ds = open_rosbag(bag, rig_, options());
  ASSERT_EQ(ds->size(), 5u);
  for (size_t i = 0; i < 5; ++i) {
    const int64_t frame = i < 4 ? int64_t(i) : 5;
    EXPECT_EQ(ds->timestamp_ns(i), kStart + frame * kStep) << i;
    const FrameBundle b = ds->frame(i);
    for (int c = 0; c < 2; ++c) {
      EXPECT_EQ(cv::norm(b.images[c], noise(64, 48, CV_8UC1, int(10 * frame) + c), cv::NORM_INF), 0)
          << "bundle " << i << " cam " << c;
    }
  }
  ASSERT_EQ(warnings_.size(), 1u);
  EXPECT_EQ(warnings_[0], bag.string() +
                              ": dropped 3 message(s) without a partner within 2 ms on every "
                              "other topic (/cam0/image_raw: 1 of 6, /cam1/image_raw: 2 of 7)");
}

// Ground truth from a file beside the bag (TUM here), interpolated at the bundles' stamps.
TEST_F(RosbagDatasetFiles, GroundTruthFromAFile) {
  const fs::path bag = write("gt.bag", stereo(3));
  const fs::path gt = dir_ / "gt_tum.txt";
  {
    std::ofstream out(gt);
    for (int k = 0; k <= 9; ++k)
      out << "1403715273." << k << " " << 0.1 * k << " 0 " << 0.3 * k << " 0 0 0 1\n";
  }
  auto o = options();
  o.dataset.gt_poses = gt;
  const auto ds = open_rosbag(bag, rig_, o);
  ASSERT_TRUE(ds->has_gt_poses());
  const double s = (kStart + kStep - 1'403'715'273'000'000'000) * 1e-9;
  EXPECT_NEAR(ds->gt_world_from_rig(1).translation().x(), s, 1e-6);
  EXPECT_NEAR(ds->gt_world_from_rig(1).translation().z(), 3 * s, 1e-6);
  o.dataset.gt_poses = dir_ / "none.txt";
  FLEXVO_EXPECT_ERROR(open_rosbag(bag, rig_, o),
                      (dir_ / "none.txt").string() + ": ground-truth file not found");
}

TEST_F(RosbagDatasetFiles, BadInputNamesTheBagAndTopic) {
  const fs::path good = write("good.bag", stereo(3));
  const std::string topics_text =
      "/cam0/image_raw (sensor_msgs/Image, 3 messages), /cam1/image_raw (sensor_msgs/Image, 3 "
      "messages)";
  FLEXVO_EXPECT_ERROR(open_rosbag(dir_ / "none.bag", rig_, options()),
                      (dir_ / "none.bag").string() + ": ROS bag not found");
  const fs::path text = dir_ / "notes.bag";
  std::ofstream(text) << "not a bag\n";
  FLEXVO_EXPECT_ERROR(open_rosbag(text, rig_, options()),
                      text.string() + ": not a ROS bag (librosbag: Error reading version line)");
  FLEXVO_EXPECT_ERROR(open_rosbag(good, rig_, options({"/cam0/image_raw", "/cam2/image_raw"})),
                      good.string() + ": no topic /cam2/image_raw in the bag (its image topics: " +
                          topics_text + ")");
  FLEXVO_EXPECT_ERROR(open_rosbag(good, rig_, options({})),
                      good.string() +
                          ": no topics given (expected one image topic per camera, in rig order; "
                          "the bag's image topics: " +
                          topics_text + ")");
  FLEXVO_EXPECT_ERROR(open_rosbag(good, rig_, options({"/cam0/image_raw"})),
                      "rig.yaml: has 2 camera(s) but 1 topic(s) were given (expected one image "
                      "topic per camera, in rig order)");
  // A depth image (32FC1) on one topic.
  auto messages = stereo(3);
  messages[3] = raw("/cam1/image_raw", kStart + kStep, noise(64, 48, CV_32FC1, 7), "32FC1");
  const fs::path depth = write("depth.bag", messages);
  FLEXVO_EXPECT_ERROR(open_rosbag(depth, rig_, options()),
                      depth.string() +
                          ": /cam1/image_raw: message 1 (stamp 1403715273.312142976 s) has "
                          "encoding '32FC1' (expected mono8, mono16, bgr8 or rgb8, or a "
                          "CompressedImage)");
  // Sizes other than the calibration's, raw and compressed.
  messages = stereo(3);
  messages[4] = raw("/cam0/image_raw", kStart + 2 * kStep, noise(32, 24, CV_8UC1, 8), "mono8");
  const fs::path small = write("small.bag", messages);
  FLEXVO_EXPECT_ERROR(open_rosbag(small, rig_, options()),
                      small.string() +
                          ": /cam0/image_raw: message 2 (stamp 1403715273.362142976 s) is 32x24 "
                          "but the calibration of cam0 says 64x48");
  messages = stereo(3);
  for (size_t k = 1; k < messages.size(); k += 2)
    messages[k] = png("/cam1/image_raw", messages[k].stamp_ns,
                      noise(k == 1 ? 32 : 64, k == 1 ? 24 : 48, CV_8UC1, 9));
  const fs::path small_png = write("small_png.bag", messages);
  FLEXVO_EXPECT_ERROR(open_rosbag(small_png, rig_, options()),
                      small_png.string() +
                          ": /cam1/image_raw: message 0 (stamp 1403715273.262142976 s) is 32x24 "
                          "but the calibration of cam1 says 64x48");
  // Every cam1 message 10 ms after its cam0 partner: nothing pairs within 2 ms.
  messages = stereo(3);
  for (auto& m : messages)
    if (m.topic == "/cam1/image_raw") m.stamp_ns += 10'000'000;
  const fs::path apart = write("apart.bag", messages);
  FLEXVO_EXPECT_ERROR(open_rosbag(apart, rig_, options()),
                      apart.string() +
                          ": no message of /cam0/image_raw has a partner within 2 ms on every "
                          "other topic (first header stamps: /cam0/image_raw "
                          "1403715273.262142976 s, /cam1/image_raw 1403715273.272142976 s)");
  // The tolerance is the option's: 20 ms pairs them.
  auto wide = options();
  wide.dataset.max_time_diff_ns = 20'000'000;
  EXPECT_EQ(open_rosbag(apart, rig_, wide)->size(), 3u);
}

#endif

}  // namespace
}  // namespace flexvo
