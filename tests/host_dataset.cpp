// Dataset readers on the shared real data (KITTI, EuRoC, Middlebury), PFM and trajectory IO,
// and bad input: each problem gives a flexvo::Error whose message names the file and problem.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "runtime/error.h"
#include "support/test_support.h"
#include "vo/io/dataset.h"
#include "vo/io/pfm.h"
#include "vo/io/trajectory_io.h"

namespace flexvo {
namespace {

namespace fs = std::filesystem;

TEST(Dataset, KittiSequence06) {
  FLEXVO_REQUIRE_DATA(dir, "kitti06_f0-50");
  auto ds = open_dataset(dir);
  EXPECT_EQ(ds->format(), DatasetFormat::kKitti);
  ASSERT_EQ(ds->size(), 51u);
  ASSERT_EQ(ds->rig().num_cameras(), 2);
  EXPECT_NEAR((ds->rig().cameras[1].rig_from_cam.translation() -
               ds->rig().cameras[0].rig_from_cam.translation())
                  .norm(),
              0.537, 1e-3);
  for (size_t i : {size_t(0), size_t(50)}) {
    const FrameBundle b = ds->frame(i);
    ASSERT_EQ(b.images.size(), 2u);
    for (const auto& img : b.images) {
      EXPECT_EQ(img.cols, 1226);
      EXPECT_EQ(img.rows, 370);
      EXPECT_EQ(img.type(), CV_8UC1);
    }
    EXPECT_EQ(b.timestamp_ns, static_cast<int64_t>(i) * 100'000'000);
  }
  ASSERT_TRUE(ds->has_gt_poses());
  // 59.9 m mostly straight drive.
  EXPECT_NEAR(
      (ds->gt_world_from_rig(50).translation() - ds->gt_world_from_rig(0).translation()).norm(),
      59.9, 1.0);
  EXPECT_FALSE(ds->has_gt_depth());
}

TEST(Dataset, EurocStatic) {
  FLEXVO_REQUIRE_DATA(dir, "euroc_v101_static");
  std::vector<std::string> warnings;
  DatasetOptions o;
  o.warn = [&](const std::string& w) { warnings.push_back(w); };
  auto ds = open_dataset(dir, DatasetFormat::kAuto, o);
  EXPECT_EQ(ds->format(), DatasetFormat::kEuroc);
  EXPECT_TRUE(warnings.empty());
  ASSERT_EQ(ds->size(), 40u);
  ASSERT_EQ(ds->rig().num_cameras(), 2);
  EXPECT_EQ(ds->rig().rig_frame, "body");
  const FrameBundle b = ds->frame(39);
  for (const auto& img : b.images) {
    EXPECT_EQ(img.cols, 752);
    EXPECT_EQ(img.rows, 480);
  }
  EXPECT_EQ(ds->timestamp_ns(0), 1403715273262142976LL);
  for (size_t i = 1; i < ds->size(); ++i)
    EXPECT_NEAR((ds->timestamp_ns(i) - ds->timestamp_ns(i - 1)) * 1e-9, 0.05, 1e-3);
  ASSERT_TRUE(ds->has_gt_poses());
  // The drone stands still: ground truth moves < 2 mm.
  EXPECT_LT(
      (ds->gt_world_from_rig(39).translation() - ds->gt_world_from_rig(0).translation()).norm(),
      0.002);
  EXPECT_NEAR(ds->gt_world_from_rig(0).translation().x(), 0.878895, 1e-4);
}

TEST(Dataset, MiddleburyMotorcycle) {
  FLEXVO_REQUIRE_DATA(dir, "middlebury2014_motorcycle_q");
  auto ds = open_dataset(dir);
  EXPECT_EQ(ds->format(), DatasetFormat::kMiddlebury);
  ASSERT_EQ(ds->size(), 1u);
  const FrameBundle b = ds->frame(0);
  ASSERT_EQ(b.images.size(), 2u);
  EXPECT_EQ(b.images[0].cols, 741);
  EXPECT_EQ(b.images[0].rows, 500);
  EXPECT_EQ(b.images[0].type(), CV_8UC1);
  ASSERT_TRUE(ds->has_gt_depth());
  const cv::Mat disp = read_pfm(dir / "disp0GT.pfm");
  const cv::Mat inv = ds->gt_inverse_depth(0, 0);
  ASSERT_EQ(inv.size(), disp.size());
  EXPECT_TRUE(ds->gt_inverse_depth(0, 1).empty());
  int known = 0, unknown = 0;
  for (int y = 0; y < inv.rows; y += 7)
    for (int x = 0; x < inv.cols; x += 7) {
      const float d = disp.at<float>(y, x);
      if (std::isinf(d)) {
        EXPECT_TRUE(std::isnan(inv.at<float>(y, x)));
        ++unknown;
      } else {
        // Z = baseline * f / (d + doffs), baseline 193.001 mm, f 994.978, doffs 31.086.
        EXPECT_NEAR(inv.at<float>(y, x), (d + 31.086) / (0.193001 * 994.978), 1e-4);
        ++known;
      }
    }
  EXPECT_GT(known, 1000);
  EXPECT_GT(unknown, 0);
}

TEST(Pfm, RoundTripBottomToTopLittleEndian) {
  const fs::path dir = test::temp_dir("pfm_roundtrip");
  cv::Mat img(3, 4, CV_32FC1);
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 4; ++x) img.at<float>(y, x) = 10.0f * y + x;
  img.at<float>(1, 1) = std::numeric_limits<float>::quiet_NaN();
  write_pfm(dir / "a.pfm", img);
  std::ifstream raw(dir / "a.pfm", std::ios::binary);
  std::string header((std::istreambuf_iterator<char>(raw)), {});
  ASSERT_EQ(header.substr(0, 12), "Pf\n4 3\n-1.0\n");
  float first;
  std::memcpy(&first, header.data() + 12, 4);
  EXPECT_EQ(first, 20.0f);  // bottom row first
  const cv::Mat back = read_pfm(dir / "a.pfm");
  ASSERT_EQ(back.size(), img.size());
  EXPECT_EQ(back.at<float>(2, 3), 23.0f);
  EXPECT_TRUE(std::isnan(back.at<float>(1, 1)));
  // Truncated file.
  std::ofstream(dir / "short.pfm", std::ios::binary) << header.substr(0, 20);
  EXPECT_TRUE(
      test::error_contains([&] { read_pfm(dir / "short.pfm"); }, {"short.pfm", "truncated"}));
  // A header claiming 40 GB is refused against the file's size, before allocating it.
  std::ofstream(dir / "huge.pfm", std::ios::binary) << "Pf\n100000 100000\n-1.0\n0123456789abcdef";
  EXPECT_TRUE(test::error_contains(
      [&] { read_pfm(dir / "huge.pfm"); },
      {"huge.pfm: truncated PFM: expected 40000000000 bytes of data for 100000x100000x1, "
       "found 16"}));
  std::ofstream(dir / "junk.pfm", std::ios::binary) << "\x1b[2J\x01" << std::string(100, 'A');
  EXPECT_TRUE(
      test::error_contains([&] { read_pfm(dir / "junk.pfm"); },
                           {"junk.pfm: not a PFM file (expected a 'Pf' or 'PF' header, found "
                            "'\\x1b[2J\\x01" +
                            std::string(35, 'A') + "...')"}));
  EXPECT_TRUE(
      test::error_contains([&] { read_pfm(dir / "none.pfm"); }, {"none.pfm", "cannot open"}));
}

TEST(TrajectoryIo, TumRoundTripAndBadLines) {
  const fs::path dir = test::temp_dir("traj_io");
  std::vector<StampedPose> poses(3);
  for (int i = 0; i < 3; ++i) {
    poses[i].timestamp_ns = 1403715273262142976LL + i * 50'000'000LL;
    poses[i].pose.linear() =
        Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    poses[i].pose.translation() = Eigen::Vector3d(i, -2.0 * i, 0.5);
  }
  write_tum_trajectory(dir / "t.txt", poses);
  const auto back = read_tum_trajectory(dir / "t.txt");
  ASSERT_EQ(back.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(back[i].timestamp_ns, poses[i].timestamp_ns);
    EXPECT_TRUE(back[i].pose.isApprox(poses[i].pose, 1e-9));
  }
  std::vector<Eigen::Isometry3d> k = {poses[0].pose, poses[2].pose};
  write_kitti_poses(dir / "k.txt", k);
  const auto kb = read_kitti_poses(dir / "k.txt");
  ASSERT_EQ(kb.size(), 2u);
  EXPECT_TRUE(kb[1].isApprox(k[1], 1e-10));
  std::ofstream(dir / "bad.txt") << "1 0 0 4 0 1 0 8 0 0 1 12\n1 2 3\n";
  EXPECT_TRUE(test::error_contains([&] { read_kitti_poses(dir / "bad.txt"); },
                                   {"bad.txt:2", "expected 12 numbers", "found 3"}));
  std::ofstream(dir / "back.txt") << "2.0 0 0 0 0 0 0 1\n1.0 0 0 0 0 0 0 1\n";
  EXPECT_TRUE(test::error_contains([&] { read_tum_trajectory(dir / "back.txt"); },
                                   {"back.txt:2", "backwards"}));
  EXPECT_EQ(parse_seconds_ns("1403715273.262142976", "x"), 1403715273262142976LL);
  EXPECT_EQ(parse_seconds_ns("1.000000e-01", "x"), 100'000'000LL);
}

// A tiny KITTI layout with 3 frames of 40x30 images: the base for the bad-input tests.
fs::path make_tiny_kitti(const std::string& name) {
  const fs::path dir = test::temp_dir(name);
  std::ofstream(dir / "calib.txt")
      << "P0: 50 0 19.5 0 0 50 14.5 0 0 0 1 0\nP1: 50 0 19.5 -25 0 50 14.5 0 0 0 1 0\n";
  std::ofstream(dir / "times.txt") << "0.0\n0.1\n0.2\n";
  for (int c = 0; c < 2; ++c) {
    fs::create_directories(dir / ("image_" + std::to_string(c)));
    for (int i = 0; i < 3; ++i) {
      char name_buf[32];
      std::snprintf(name_buf, sizeof(name_buf), "%06d.png", i);
      cv::imwrite((dir / ("image_" + std::to_string(c)) / name_buf).string(),
                  cv::Mat(30, 40, CV_8UC1, cv::Scalar(10 * i)));
    }
  }
  return dir;
}

TEST(DatasetBadInput, MissingFolder) {
  EXPECT_TRUE(test::error_contains([] { open_dataset("/nonexistent/flexvo_data"); },
                                   {"/nonexistent/flexvo_data", "not found"}));
  EXPECT_TRUE(
      test::error_contains([] { open_dataset("/nonexistent/kitti", DatasetFormat::kKitti); },
                           {"/nonexistent/kitti", "folder not found"}));
  const fs::path dir = test::temp_dir("ds_unknown");
  EXPECT_TRUE(test::error_contains([&] { open_dataset(dir); },
                                   {dir.string(), "cannot tell the dataset format"}));
}

TEST(DatasetBadInput, TinyKittiReads) {
  const fs::path dir = make_tiny_kitti("ds_tiny_ok");
  auto ds = open_dataset(dir);
  ASSERT_EQ(ds->size(), 3u);
  EXPECT_EQ(ds->frame(2).images[1].at<uint8_t>(0, 0), 20);
  EXPECT_FALSE(ds->has_gt_poses());
}

TEST(DatasetBadInput, MissingImage) {
  const fs::path dir = make_tiny_kitti("ds_missing_image");
  fs::remove(dir / "image_1" / "000002.png");
  EXPECT_TRUE(
      test::error_contains([&] { open_dataset(dir); }, {"image_1/000002.png", "missing image"}));
}

TEST(DatasetBadInput, UnreadableImage) {
  const fs::path dir = make_tiny_kitti("ds_unreadable_image");
  std::ofstream(dir / "image_0" / "000001.png", std::ios::binary) << "this is not a png";
  auto ds = open_dataset(dir);
  EXPECT_TRUE(
      test::error_contains([&] { ds->frame(1); }, {"image_0/000001.png", "cannot read image"}));
}

TEST(DatasetBadInput, ImageSizeDiffersFromCalibration) {
  const fs::path dir = make_tiny_kitti("ds_wrong_size");
  cv::imwrite((dir / "image_1" / "000001.png").string(), cv::Mat(31, 40, CV_8UC1, cv::Scalar(0)));
  auto ds = open_dataset(dir);
  EXPECT_TRUE(test::error_contains([&] { ds->frame(1); },
                                   {"image_1/000001.png", "is 40x31", "says 40x30"}));
}

TEST(DatasetBadInput, TimesNotFiniteNegativeOrBeyondInt64) {
  const fs::path dir = make_tiny_kitti("ds_bad_times");
  const std::string t = (dir / "times.txt").string();
  const std::string range = "expected a time in seconds within +-9223372035 s (int64 nanoseconds)";
  const std::pair<std::string, std::string> cases[] = {
      {"0.0\nnan\n0.2\n", t + ":2: expected a time in seconds, found 'nan'"},
      {"0.0\n0.1\ninf\n", t + ":3: expected a time in seconds, found 'inf'"},
      {"-0.1\n0.0\n0.1\n", t + ":1: expected a time in seconds >= 0, found '-0.1'"},
      {"0.0\n0.1\n9300000000.5\n", t + ":3: " + range + ", found '9300000000.5'"},
      {"0.0\n0.1\n99999999999999999999999\n",
       t + ":3: " + range + ", found '99999999999999999999999'"},
      {"0.0\n0.1\n1e300\n", t + ":3: " + range + ", found '1e300'"},
      {"0.0\n0.1\n\x01\x02\xff\n", t + ":3: expected a time in seconds, found '\\x01\\x02\\xff'"},
  };
  for (const auto& [text, message] : cases) {
    std::ofstream(dir / "times.txt") << text;
    EXPECT_EQ(test::error_of([&] { open_dataset(dir); }), message);
  }
}

TEST(DatasetBadInput, TimesShorterOrLongerThanTheImages) {
  const fs::path dir = make_tiny_kitti("ds_times_count");
  std::ofstream(dir / "times.txt") << "0.0\n0.1\n";
  EXPECT_EQ(test::error_of([&] { open_dataset(dir); }),
            (dir / "times.txt").string() + ": has 2 timestamps but " + (dir / "image_0").string() +
                " has 3 images (expected one timestamp per image)");
  std::ofstream(dir / "times.txt") << "0.0\n0.1\n0.2\n0.3\n";
  EXPECT_EQ(test::error_of([&] { open_dataset(dir); }),
            (dir / "image_0" / "000003.png").string() +
                ": missing image (times.txt lists 4 frames, image_0/ has 3 images)");
}

TEST(DatasetBadInput, UnreadableFolderGivesPathAndReason) {
  const fs::path dir = make_tiny_kitti("ds_unreadable_folder");
  fs::remove_all(dir / "image_1");
  fs::create_directory_symlink("image_1", dir / "image_1");  // a loop: nothing can read it
  EXPECT_EQ(test::error_of([&] { open_dataset(dir); }),
            (dir / "image_1").string() + ": cannot read: Too many levels of symbolic links");
}

TEST(DatasetBadInput, TimestampsBackwards) {
  const fs::path dir = make_tiny_kitti("ds_backwards");
  std::ofstream(dir / "times.txt") << "0.0\n0.2\n0.1\n";
  EXPECT_TRUE(test::error_contains([&] { open_dataset(dir); }, {"times.txt:3", "goes backwards"}));
}

TEST(DatasetBadInput, EmptySequence) {
  const fs::path dir = make_tiny_kitti("ds_empty");
  std::ofstream(dir / "times.txt") << "";
  EXPECT_TRUE(test::error_contains([&] { open_dataset(dir); }, {dir.string(), "empty sequence"}));
}

TEST(DatasetBadInput, MismatchedCameraCounts) {
  const fs::path dir = make_tiny_kitti("ds_cameras");
  fs::create_directories(dir / "image_2");
  EXPECT_TRUE(test::error_contains([&] { open_dataset(dir); },
                                   {"mismatched camera counts", "2 cameras", "image_2"}));
  // The other way round is what real KITTI downloads look like: documented warning and skip.
  const fs::path dir2 = make_tiny_kitti("ds_cameras_fewer");
  fs::remove_all(dir2 / "image_1");
  std::vector<std::string> warnings;
  DatasetOptions o;
  o.warn = [&](const std::string& w) { warnings.push_back(w); };
  auto ds = open_dataset(dir2, DatasetFormat::kAuto, o);
  EXPECT_EQ(ds->rig().num_cameras(), 1);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("using the first 1"), std::string::npos) << warnings[0];
}

TEST(DatasetBadInput, PosesCountMismatch) {
  const fs::path dir = make_tiny_kitti("ds_poses");
  std::ofstream(dir / "poses.txt") << "1 0 0 0 0 1 0 0 0 0 1 0\n";
  EXPECT_TRUE(
      test::error_contains([&] { open_dataset(dir); }, {"poses.txt", "has 1 poses", "(3)"}));
}

// EuRoC copy with cam1 missing one frame and cam0 listing a frame twice out of order.
fs::path copy_euroc(const fs::path& src, const std::string& name) {
  const fs::path dir = test::temp_dir(name);
  for (int c = 0; c < 2; ++c) {
    const fs::path cam = dir / "mav0" / ("cam" + std::to_string(c));
    fs::create_directories(cam / "data");
    fs::copy_file(src / "mav0" / ("cam" + std::to_string(c)) / "sensor.yaml", cam / "sensor.yaml");
    std::ifstream in(src / "mav0" / ("cam" + std::to_string(c)) / "data.csv");
    std::ofstream out(cam / "data.csv");
    std::string line;
    int n = 0;
    while (std::getline(in, line) && n < 6) {
      out << line << "\n";
      if (line[0] == '#') continue;
      const std::string file = line.substr(line.find(',') + 1);
      fs::copy_file(src / "mav0" / ("cam" + std::to_string(c)) / "data" / file,
                    cam / "data" / file);
      ++n;
    }
  }
  return dir;
}

TEST(DatasetBadInput, EurocDroppedFramesOneWarning) {
  FLEXVO_REQUIRE_DATA(src, "euroc_v101_static");
  const fs::path dir = copy_euroc(src, "ds_euroc_drop");
  // Remove two frames of cam1 from its list.
  std::ifstream in(dir / "mav0/cam1/data.csv");
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  in.close();
  std::ofstream out(dir / "mav0/cam1/data.csv");
  for (size_t i = 0; i < lines.size(); ++i)
    if (i != 2 && i != 4) out << lines[i] << "\n";
  out.close();
  std::vector<std::string> warnings;
  DatasetOptions o;
  o.warn = [&](const std::string& w) { warnings.push_back(w); };
  auto ds = open_dataset(dir, DatasetFormat::kEuroc, o);
  EXPECT_EQ(ds->size(), 4u);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("dropped 2 images"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("cam0: 2, cam1: 0"), std::string::npos) << warnings[0];
}

TEST(DatasetBadInput, EurocTimestampsBackwardsAndMissingImage) {
  FLEXVO_REQUIRE_DATA(src, "euroc_v101_static");
  const fs::path dir = copy_euroc(src, "ds_euroc_back");
  std::ifstream in(dir / "mav0/cam0/data.csv");
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  in.close();
  {
    std::ofstream out(dir / "mav0/cam0/data.csv");
    out << lines[0] << "\n" << lines[2] << "\n" << lines[1] << "\n";
  }
  EXPECT_TRUE(
      test::error_contains([&] { open_dataset(dir); }, {"cam0/data.csv:3", "goes backwards"}));
  {
    std::ofstream out(dir / "mav0/cam0/data.csv");
    for (const auto& l : lines) out << l << "\n";
  }
  const std::string file = lines[3].substr(lines[3].find(',') + 1);
  fs::remove(dir / "mav0/cam0/data" / file);
  EXPECT_TRUE(test::error_contains([&] { open_dataset(dir); }, {file, "missing image"}));
}

}  // namespace
}  // namespace flexvo
