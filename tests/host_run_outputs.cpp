// The outputs of `flexvo run` without a device: RunWriter fed with made-up frame results and
// keyframes (files valid after every frame, stale files removed, sigma and counter columns,
// streamed cloud, a live run's drop counts), checked writes (a full disk, a file-size limit), and
// the --frames parser.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <csignal>
#include <cstring>
#include <fstream>
#include <limits>
#include <tuple>
#include <nlohmann/json.hpp>

#include "runtime/error.h"
#include "support/test_support.h"
#include "tools/run_outputs.h"
#include "vo/eval/eval.h"
#include "vo/io/pfm.h"
#include "vo/io/trajectory_io.h"

namespace flexvo {
namespace {

namespace fs = std::filesystem;
using cli::RunWriter;

using test::error_of;

nlohmann::json read_json(const fs::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

std::vector<std::string> lines_of(const fs::path& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

Rig two_cameras() { return test::parallel_stereo_rig(4, 3, 4, 0.1); }

OdometryResult frame_result(int i, bool sigma = true) {
  OdometryResult r;
  r.status = i == 0 ? OdometryStatus::kInitialising : OdometryStatus::kOk;
  r.timestamp_ns = 1'000'000'000LL + i * 100'000'000LL;
  r.world_from_rig.translation() = Eigen::Vector3d(0, 0, 0.5 * i);
  r.rig_params = Eigen::Vector2d(0.01 * i, -0.02);
  if (sigma) r.rig_params_sigma = Eigen::Vector2d(0.001, 0.002);
  r.is_keyframe = i % 3 == 0;
  r.keyframe_id = i / 3;
  r.total_ms = 10 + i;
  r.times.ms["track"] = 5;
  r.counters["points"] = 100 + i;
  r.counters["dispatches"] = 7;
  return r;
}

KeyframeEvent keyframe(const Rig& rig, int frame, int width = 4, int height = 3) {
  KeyframeEvent e;
  e.frame_index = frame;
  e.world_from_rig = Eigen::Isometry3d::Identity();
  for (int c = 0; c < rig.num_cameras(); ++c) {
    e.cam_from_rig.push_back(rig.cam_from_rig(c));
    e.images.push_back(cv::Mat(height, width, CV_8UC1, cv::Scalar(50 + c)));
    cv::Mat d(height, width, CV_32FC1, cv::Scalar(0.5f));
    d.at<float>(0, 0) = std::numeric_limits<float>::quiet_NaN();  // no estimate
    e.inverse_depth.push_back(d);
    e.variance.push_back(d.clone());
  }
  return e;
}

void configure(RunWriter& w, const Rig& rig) {
  w.set_device("test device");
  w.set_rig(rig);
  w.set_rig_model("stereo3");
  w.set_param_names({"roll", "pan"});
  w.set_frames_planned(9);
}

// The vertex count of cloud.ply and the number of vertex bytes after its header.
std::pair<size_t, size_t> cloud_counts(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string text((std::istreambuf_iterator<char>(in)), {});
  const size_t at = text.find("element vertex ");
  const size_t end = text.find("end_header\n");
  EXPECT_NE(at, std::string::npos);
  EXPECT_NE(end, std::string::npos);
  const size_t count = std::stoul(text.substr(at + 15));
  return {count, text.size() - end - 11};
}

// A live run: each frames.jsonl line counts the drops since the line before, the summary the
// running totals until the source's final per-camera counts replace them; a run of folders has
// neither.
TEST(RunOutputs, LiveRunsCountDroppedFrames) {
  const Rig rig = two_cameras();
  const fs::path dir = test::temp_dir("run_outputs_live") / "run";
  RunWriter w(dir);
  configure(w, rig);
  w.set_frames_planned(0);
  w.set_live();
  w.start();
  EXPECT_TRUE(read_json(dir / "summary.json")["frames_planned"].is_null());
  const std::vector<std::pair<int64_t, int64_t>> drops = {{0, 1}, {3, 0}, {2, 2}};
  for (int i = 0; i < 3; ++i) {
    w.set_frame_drops(drops[i].first, drops[i].second);
    w.add_frame(i, frame_result(i));
    if (i == 0) {  // the first frame's summary: the totals so far
      const auto first = read_json(dir / "summary.json");
      EXPECT_EQ(first["dropped"]["queue_full"], 0);
      EXPECT_EQ(first["dropped"]["unpaired"], 1);
    }
  }
  const auto lines = lines_of(dir / "frames.jsonl");
  ASSERT_EQ(lines.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    const auto j = nlohmann::json::parse(lines[i]);
    EXPECT_EQ(j["dropped"]["queue_full"], drops[i].first) << i;
    EXPECT_EQ(j["dropped"]["unpaired"], drops[i].second) << i;
  }
  w.set_drop_totals({3, 4}, {2, 3}, {13, 15});
  w.finish("interrupted (SIGINT)");
  auto s = read_json(dir / "summary.json");
  EXPECT_EQ(s["dropped"]["queue_full"], 7);
  EXPECT_EQ(s["dropped"]["unpaired"], 5);
  ASSERT_EQ(s["cameras"].size(), 2u);
  EXPECT_EQ(s["cameras"][1]["captured"], 15);
  EXPECT_EQ(s["cameras"][1]["queue_full"], 4);
  EXPECT_EQ(s["cameras"][1]["unpaired"], 3);

  const fs::path folder_run = test::temp_dir("run_outputs_not_live") / "run";
  RunWriter f(folder_run);
  configure(f, rig);
  f.start();
  f.add_frame(0, frame_result(0));
  f.finish("finished");
  EXPECT_FALSE(nlohmann::json::parse(lines_of(folder_run / "frames.jsonl")[0]).contains("dropped"));
  s = read_json(folder_run / "summary.json");
  EXPECT_FALSE(s.contains("dropped"));
  EXPECT_FALSE(s.contains("cameras"));
  EXPECT_EQ(s["frames_planned"], 9);
}

// --cloud-step N: cloud.ply takes every N-th pixel of every N-th row; the keyframe maps stay
// whole, and summary.json says which step the cloud has.
TEST(RunOutputs, CloudStepThinsTheCloudOnly) {
  const fs::path dir = test::temp_dir("run_outputs_cloud_step") / "run";
  const Rig rig = two_cameras();
  RunWriter w(dir);
  configure(w, rig);
  FLEXVO_EXPECT_ERROR(w.set_cloud_step(0), "--cloud-step: expected an integer >= 1, found 0");
  w.set_cloud_step(2);
  w.start();
  w.add_frame(0, frame_result(0));
  w.on_keyframe(keyframe(rig, 0));
  w.finish("finished");
  // Of a 4x3 map, pixels (0,0), (2,0), (0,2), (2,2); (0,0) has no depth: 3 per camera.
  EXPECT_EQ(cloud_counts(dir / "cloud.ply"), std::make_pair(size_t(6), size_t(6 * 13)));
  const auto s = read_json(dir / "summary.json");
  EXPECT_EQ(s["cloud_points"], 6);
  EXPECT_EQ(s["cloud_step"], 2);
  const cv::Mat map = read_pfm(dir / "keyframes" / "000000_cam1_invdepth.pfm");
  EXPECT_EQ(map.size(), cv::Size(4, 3));
  EXPECT_EQ(map.at<float>(1, 3), 0.5f);
}

TEST(RunOutputs, EveryFileValidAfterEveryFrame) {
  const fs::path dir = test::temp_dir("run_outputs_frames") / "run";
  const Rig rig = two_cameras();
  RunWriter w(dir);
  configure(w, rig);
  w.set_background(true);
  EXPECT_FALSE(fs::exists(dir)) << "the constructor touches nothing";
  w.start();
  auto s = read_json(dir / "summary.json");
  EXPECT_EQ(s["complete"], false);
  EXPECT_TRUE(s["stopped"].is_null());
  EXPECT_EQ(s["frames"], 0);
  EXPECT_EQ(cloud_counts(dir / "cloud.ply"), std::make_pair(size_t(0), size_t(0)));

  for (int i = 0; i < 5; ++i) {
    if (i == 3) w.on_keyframe(keyframe(rig, 0));  // keyframe 0 finished when frame 3 starts one
    w.add_frame(i, frame_result(i));
    // As after a kill -9 here: every file parses and holds every finished frame.
    EXPECT_EQ(read_tum_trajectory(dir / "trajectory_tum.txt").size(), size_t(i + 1));
    EXPECT_EQ(read_kitti_poses(dir / "trajectory_kitti.txt").size(), size_t(i + 1));
    const ParamTable p = read_param_table(dir / "rig_params.csv");
    EXPECT_EQ(p.names, (std::vector<std::string>{"roll", "pan"}));
    ASSERT_EQ(p.rows.size(), size_t(i + 1));
    ASSERT_EQ(p.sigma_rows.size(), size_t(i + 1));
    EXPECT_NEAR(p.rows[i][0], 0.01 * i * 180 / M_PI, 1e-6);
    EXPECT_NEAR(p.sigma_rows[i][1], 0.002 * 180 / M_PI, 1e-6);
    const auto jl = lines_of(dir / "frames.jsonl");
    ASSERT_EQ(jl.size(), size_t(i + 1));
    EXPECT_EQ(nlohmann::json::parse(jl.back())["counters"]["points"], 100 + i);
    s = read_json(dir / "summary.json");
    EXPECT_EQ(s["complete"], false);
    EXPECT_LE(s["frames"].get<size_t>(), size_t(i + 1));
  }
  EXPECT_EQ(lines_of(dir / "rig_params.csv")[0], "timestamp,roll,pan,roll_sigma,pan_sigma");
  // Written at frame 0 (the first) and frame 3 (a keyframe).
  EXPECT_EQ(read_json(dir / "summary.json")["frames"], 4);
  // Keyframe 0 is written on the writer's thread; flush waits for it. 11 of 12 pixels per
  // camera have depth.
  w.flush();
  EXPECT_EQ(cloud_counts(dir / "cloud.ply"), std::make_pair(size_t(22), size_t(22 * 13)));
  const cv::Mat map = read_pfm(dir / "keyframes" / "000000_cam1_invdepth.pfm");
  EXPECT_EQ(map.at<float>(2, 3), 0.5f);
  EXPECT_TRUE(fs::exists(dir / "keyframes" / "000000_cam0_invdepth.png"));
  EXPECT_FALSE(fs::exists(dir / "keyframes" / "000000_cam0_invdepth.pfm.tmp"));

  w.on_keyframe(keyframe(rig, 3));
  w.finish("finished");
  s = read_json(dir / "summary.json");
  EXPECT_EQ(s["complete"], true);
  EXPECT_EQ(s["stopped"], "finished");
  EXPECT_EQ(s["frames"], 5);
  EXPECT_EQ(s["keyframes"], 2);
  EXPECT_EQ(s["keyframes_written"], 2);
  EXPECT_EQ(s["cloud_points"], 44);
  EXPECT_EQ(s["counters_total"]["points"], 510);
  EXPECT_EQ(s["counters_total"]["dispatches"], 35);
  EXPECT_EQ(s["ms_per_frame"]["median"], 12);
  EXPECT_EQ(cloud_counts(dir / "cloud.ply"), std::make_pair(size_t(44), size_t(44 * 13)));
  EXPECT_FALSE(fs::exists(dir / "summary.json.tmp"));
}

// Provisional frames (OdometryResult::provisional): their trajectory and rig_params lines wait
// for the result that lists them in `revised`, and go out in time order with the revised values
// (frames.jsonl gets every frame's line at once); a run that ends first writes them as reported.
TEST(RunOutputs, ProvisionalFramesAreWrittenAsRevised) {
  const fs::path dir = test::temp_dir("run_outputs_provisional") / "run";
  RunWriter w(dir);
  configure(w, two_cameras());
  w.start();
  auto provisional = [](int i) {
    OdometryResult r = frame_result(i);
    r.provisional = true;
    return r;
  };
  w.add_frame(0, frame_result(0));
  w.add_frame(1, provisional(1));
  w.add_frame(2, provisional(2));
  EXPECT_EQ(read_tum_trajectory(dir / "trajectory_tum.txt").size(), 1u);
  EXPECT_EQ(read_param_table(dir / "rig_params.csv").rows.size(), 1u);
  EXPECT_EQ(lines_of(dir / "frames.jsonl").size(), 3u);
  EXPECT_EQ(nlohmann::json::parse(lines_of(dir / "frames.jsonl")[1])["provisional"], true);
  // Frame 3 revises frame 1 and confirms frame 2.
  OdometryResult r3 = frame_result(3);
  RevisedEstimate a;
  a.timestamp_ns = frame_result(1).timestamp_ns;
  a.world_from_rig.translation() = Eigen::Vector3d(0, 0, 0.75);
  a.rig_params = Eigen::Vector2d(0.03, -0.02);
  a.rig_params_sigma = Eigen::Vector2d(0.001, 0.002);
  a.changed = true;
  RevisedEstimate b;
  b.timestamp_ns = frame_result(2).timestamp_ns;
  b.world_from_rig = frame_result(2).world_from_rig;
  b.rig_params = frame_result(2).rig_params;
  b.rig_params_sigma = frame_result(2).rig_params_sigma;
  r3.revised = {a, b};
  w.add_frame(3, r3);
  auto tum = read_tum_trajectory(dir / "trajectory_tum.txt");
  ASSERT_EQ(tum.size(), 4u);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(tum[i].timestamp_ns, frame_result(i).timestamp_ns);
  EXPECT_NEAR(tum[1].pose.translation().z(), 0.75, 1e-9);
  EXPECT_NEAR(tum[2].pose.translation().z(), 1.0, 1e-9);
  EXPECT_NEAR(read_param_table(dir / "rig_params.csv").rows[1][0], 0.03 * 180 / M_PI, 1e-6);
  EXPECT_EQ(nlohmann::json::parse(lines_of(dir / "frames.jsonl")[3])["revised_frames"], 1);
  // A provisional frame the run ends before: written as reported by finish().
  w.add_frame(4, provisional(4));
  EXPECT_EQ(read_kitti_poses(dir / "trajectory_kitti.txt").size(), 4u);
  w.finish("finished");
  tum = read_tum_trajectory(dir / "trajectory_tum.txt");
  ASSERT_EQ(tum.size(), 5u);
  EXPECT_NEAR(tum[4].pose.translation().z(), 2.0, 1e-9);
  EXPECT_EQ(read_kitti_poses(dir / "trajectory_kitti.txt").size(), 5u);
  EXPECT_EQ(read_param_table(dir / "rig_params.csv").rows.size(), 5u);
}

TEST(RunOutputs, NoSigmaColumnsWithoutPosterior) {
  const fs::path dir = test::temp_dir("run_outputs_nosigma");
  RunWriter w(dir);
  configure(w, two_cameras());
  w.start();
  w.add_frame(0, frame_result(0, false));
  w.finish("interrupted (SIGINT)");
  EXPECT_EQ(lines_of(dir / "rig_params.csv")[0], "timestamp,roll,pan");
  EXPECT_TRUE(read_param_table(dir / "rig_params.csv").sigma_rows.empty());
  const auto s = read_json(dir / "summary.json");
  EXPECT_EQ(s["complete"], false);
  EXPECT_EQ(s["stopped"], "interrupted (SIGINT)");
}

TEST(RunOutputs, StaleFilesOfAnEarlierRunAreRemoved) {
  const fs::path dir = test::temp_dir("run_outputs_stale");
  fs::create_directories(dir / "keyframes");
  fs::create_directories(dir / "plots");
  {
    std::ofstream tum(dir / "trajectory_tum.txt");
    for (int i = 0; i < 100; ++i) tum << i << " 0 0 0 0 0 0 1\n";
  }
  for (const char* f : {"eval.json", "depth_eval.json", "summary.json", "cloud.ply",
                        "plots/rig_params.png", "keyframes/000999_cam0_invdepth.pfm",
                        "keyframes/000999_cam0_invdepth.png.tmp", "keyframes/notes.txt",
                        "plots/mine.png", "my_notes.txt"})
    std::ofstream(dir / f) << "old";
  RunWriter w(dir);
  configure(w, two_cameras());
  w.start();
  for (const char* f : {"eval.json", "depth_eval.json", "plots/rig_params.png",
                        "keyframes/000999_cam0_invdepth.pfm",
                        "keyframes/000999_cam0_invdepth.png.tmp"})
    EXPECT_FALSE(fs::exists(dir / f)) << f;
  for (const char* f : {"keyframes/notes.txt", "plots/mine.png", "my_notes.txt"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  EXPECT_TRUE(read_tum_trajectory(dir / "trajectory_tum.txt").empty());
  w.finish("finished");
}

// Lowers this process's file-size limit (writes beyond it fail with EFBIG instead of raising
// SIGXFSZ) for the lifetime of the object.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    getrlimit(RLIMIT_FSIZE, &old_);
    previous_ = std::signal(SIGXFSZ, SIG_IGN);
    rlimit l = old_;
    l.rlim_cur = bytes;
    setrlimit(RLIMIT_FSIZE, &l);
  }
  ~FileSizeLimit() {
    setrlimit(RLIMIT_FSIZE, &old_);
    std::signal(SIGXFSZ, previous_);
  }

 private:
  rlimit old_{};
  void (*previous_)(int) = nullptr;
};

TEST(RunOutputs, WriteFailureNamesTheFileAndIsTheOneReported) {
  const fs::path dir = test::temp_dir("run_outputs_full");
  const Rig rig = two_cameras();
  RunWriter w(dir);
  configure(w, rig);
  w.start();
  std::string message;
  {
    const FileSizeLimit limit(4096);
    // trajectory_kitti.txt grows fastest (about 230 bytes a frame).
    for (int i = 0; i < 100 && message.empty(); ++i) {
      try {
        w.add_frame(i, frame_result(i));
      } catch (const Error& e) {
        message = e.what();
      }
    }
    w.abandon(message);
  }
  EXPECT_EQ(message,
            (dir / "trajectory_kitti.txt").string() + ": write failed: " + std::strerror(EFBIG));
  const auto s = read_json(dir / "summary.json");
  EXPECT_EQ(s["complete"], false);
  EXPECT_EQ(s["stopped"], "error: " + message);
  // What was written is still valid.
  EXPECT_EQ(read_tum_trajectory(dir / "trajectory_tum.txt").size(),
            lines_of(dir / "frames.jsonl").size() + 1);
}

TEST(RunOutputs, KeyframeWriteFailureComesOutOfALaterCall) {
  for (const bool background : {false, true}) {
    SCOPED_TRACE(background ? "in the background" : "on the caller's thread");
    const fs::path dir = test::temp_dir("run_outputs_keyframe_full");
    const Rig rig = two_cameras();
    RunWriter w(dir);
    configure(w, rig);
    w.set_background(background);
    w.start();
    w.add_frame(0, frame_result(0));
    const FileSizeLimit limit(8192);
    // A 64x64 map is 16 kB: over the limit. The failure waits inside the writer.
    Rig big = rig;
    for (auto& c : big.cameras) c.width = c.height = 64;
    w.set_rig(big);
    EXPECT_NO_THROW(w.on_keyframe(keyframe(big, 0, 64, 64)));
    const std::string expected = (dir / "keyframes" / "000000_cam0_invdepth.pfm.tmp").string() +
                                 ": write failed: " + std::strerror(EFBIG);
    EXPECT_EQ(error_of([&] { w.flush(); }), expected);
    // Every later call says it again, and nothing more is written.
    EXPECT_EQ(error_of([&] { w.add_frame(1, frame_result(1)); }), expected);
    EXPECT_NO_THROW(w.on_keyframe(keyframe(big, 1, 64, 64)));
    EXPECT_EQ(error_of([&] { w.finish("finished"); }), expected);
    EXPECT_EQ(lines_of(dir / "frames.jsonl").size(), 1u) << "no frame after the failure";
    w.abandon(expected);
    const auto s = read_json(dir / "summary.json");
    EXPECT_EQ(s["stopped"], "error: " + expected);
    EXPECT_EQ(s["keyframes_written"], 0);
  }
}

// In the background the keyframes are written on the writer's thread, in order, while the run
// goes on: finish and abandon wait for every one queued, and the callback sees each one's
// cloud points, as on the caller's thread.
TEST(RunOutputs, KeyframesWrittenInOrderBeforeTheEnd) {
  const Rig rig = two_cameras();
  for (const bool background : {false, true}) {
    for (const bool error : {false, true}) {
      SCOPED_TRACE(std::string(background ? "in the background" : "on the caller's thread") +
                   (error ? ", abandoned" : ", finished"));
      const fs::path dir = test::temp_dir(error ? "run_outputs_kf_abandon" : "run_outputs_kf_order");
      RunWriter w(dir);
      configure(w, rig);
      w.set_background(background);
      std::vector<std::tuple<int, size_t, size_t>> written;  // by the thread that writes
      w.set_on_keyframe_written([&](const KeyframeEvent& e, size_t from, size_t to) {
        written.emplace_back(e.frame_index, from, to);
      });
      w.start();
      for (int i = 0; i < 6; ++i) {
        w.add_frame(i, frame_result(i));
        w.on_keyframe(keyframe(rig, i));  // in the background, returns before it is written
      }
      if (error)
        w.abandon("frame 6: a corrupt image");
      else
        w.finish("finished");
      ASSERT_EQ(written.size(), 6u);
      for (int i = 0; i < 6; ++i)
        EXPECT_EQ(written[i], std::make_tuple(i, size_t(22 * i), size_t(22 * (i + 1)))) << i;
      EXPECT_EQ(cloud_counts(dir / "cloud.ply"), std::make_pair(size_t(132), size_t(132 * 13)));
      EXPECT_TRUE(fs::exists(dir / "keyframes" / "000005_cam1_invdepth.pfm"));
      const auto s = read_json(dir / "summary.json");
      EXPECT_EQ(s["keyframes_written"], 6);
      EXPECT_EQ(s["cloud_points"], 132);
      EXPECT_EQ(s["complete"], !error);
    }
  }
}

TEST(RunOutputs, CheckedWritesAndAtomicReplace) {
  cli::OutputFile f;
  f.open("/dev/full");
  f.write("x");
  EXPECT_EQ(error_of([&] { f.flush(); }), "/dev/full: write failed: No space left on device");
  EXPECT_EQ(error_of([] { cli::OutputFile g; g.open("/nonexistent/dir/file"); }),
            "/nonexistent/dir/file: cannot create: No such file or directory");
  const fs::path dir = test::temp_dir("run_outputs_atomic");
  cli::write_file_atomic(dir / "a.json", "one\n");
  cli::write_file_atomic(dir / "a.json", "two\n");
  EXPECT_EQ(lines_of(dir / "a.json"), std::vector<std::string>{"two"});
  EXPECT_FALSE(fs::exists(dir / "a.json.tmp"));
}

TEST(RunFrames, RangesAndSteps) {
  using cli::parse_frames;
  using V = std::vector<size_t>;
  EXPECT_EQ(parse_frames("", 3), (V{0, 1, 2}));
  EXPECT_EQ(parse_frames("2:8:3", 10), (V{2, 5}));
  EXPECT_EQ(parse_frames("2:9:3", 10), (V{2, 5, 8}));
  EXPECT_EQ(parse_frames(":3", 10), (V{0, 1, 2}));
  EXPECT_EQ(parse_frames("7:", 10), (V{7, 8, 9}));
  EXPECT_EQ(parse_frames("::4", 10), (V{0, 4, 8}));
  EXPECT_EQ(parse_frames("8:100", 10), (V{8, 9}));
  EXPECT_EQ(parse_frames("1:3:1000", 10), (V{1}));
  const std::string form =
      "expected A:B or A:B:S (B exclusive, A and B may be empty), found '";
  const std::pair<std::string, std::string> bad[] = {
      {"5", "--frames: " + form + "5'"},
      {"1:2:3:4", "--frames: " + form + "1:2:3:4'"},
      {"1:5:0", "--frames: expected a step S >= 1 in A:B:S, found '0'"},
      {"1:5:-2", "--frames: expected a step S >= 1 in A:B:S, found '-2'"},
      {"1:5:x", "--frames: expected a step S >= 1 in A:B:S, found 'x'"},
      {"1:5:", "--frames: expected a step S >= 1 in A:B:S, found ''"},
      {"1:5:2.5", "--frames: expected a step S >= 1 in A:B:S, found '2.5'"},
      {"1:5:99999999999999999999", "--frames: expected a step S >= 1 in A:B:S, found "
                                   "'99999999999999999999'"},
      {"a:5", "--frames: expected non-negative frame indices A:B, found 'a:5'"},
      {"-1:5", "--frames: expected non-negative frame indices A:B, found '-1:5'"},
      {"1:+5", "--frames: expected non-negative frame indices A:B, found '1:+5'"},
      {" 1:5", "--frames: expected non-negative frame indices A:B, found ' 1:5'"},
      {"99999999999999999999:5",
       "--frames: expected non-negative frame indices A:B, found '99999999999999999999:5'"},
      {"9:3", "--frames: range '9:3' selects no frame of the 10 in the dataset"},
      {"10:", "--frames: range '10:' selects no frame of the 10 in the dataset"},
  };
  for (const auto& [spec, message] : bad) {
    const std::string& s = spec;  // clang 14 lambdas cannot capture structured bindings
    EXPECT_EQ(error_of([&] { parse_frames(s, 10); }), message) << spec;
  }
}

}  // namespace
}  // namespace flexvo
