// `flexvo run --gstreamer` / `--camera` end to end without a camera: GStreamer's videotestsrc as
// two live cameras (the run pairs their frames, counts every drop, stops on SIGTERM), a fast
// pipeline against the slower odometry (the queue drops, the counts add up), a synthetic
// sequence replayed through GStreamer without drops (exactly the folder run's trajectory), and
// bad input refused by name before --out is touched; and the library's live source itself.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "support/test_support.h"
#include "vo/io/dataset.h"

namespace flexvo {
namespace {

namespace fs = std::filesystem;

using test::cli;

TEST(CliLive, HelpDocumentsTheLiveOptions) {
  std::string text;
  ASSERT_EQ(test::run_command(cli() + " run --help", &text), 0) << text;
  for (const char* want : {"--camera", "--gstreamer", "ending in appsink", "--sync-tolerance-ms",
                           "half the frame period", "--queue", "--no-drop", "a count N"})
    EXPECT_NE(text.find(want), std::string::npos) << want << "\n" << text;
}

#ifndef FLEXVO_HAVE_VIDEOIO

TEST(CliLive, BuiltWithoutVideoInputSaysSo) {
  const auto out = test::temp_dir("cli_live_missing") / "out";
  std::string text;
  EXPECT_NE(
      test::run_command(cli() + " run --camera 0,1 --rig rig.yaml --out " + out.string(), &text),
      0);
  EXPECT_NE(text.find("error: --camera: this OpenCV has no V4L2 video backend"), std::string::npos)
      << text;
  EXPECT_FALSE(fs::exists(out));
}

#else

using test::read_text;

size_t read_tum_lines(const fs::path& path) {
  std::ifstream in(path);
  size_t n = 0;
  for (std::string line; std::getline(in, line);) n += !line.empty() && line[0] != '#';
  return n;
}

nlohmann::json read_json(const fs::path& path) { return nlohmann::json::parse(read_text(path)); }

std::vector<nlohmann::json> read_lines(const fs::path& path) {
  std::vector<nlohmann::json> lines;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) lines.push_back(nlohmann::json::parse(line));
  return lines;
}

// The fast rigid L2L+S of tests/cli_run.cpp.
constexpr const char* kRunOptions = " --pairs L2L+S --rig-model rigid --quiet";

// kitti-like at 320x96 (rows of GRAY8 need no padding in GStreamer at a width divisible by 4),
// 6 frames at 10 Hz, and each camera's frames as one raw GRAY8 file for rawvideoparse.
constexpr int kFrames = 6;
struct Sequence {
  fs::path folder, rig;
  std::vector<fs::path> raw;
};

const Sequence& sequence() {
  static const Sequence seq = [] {
    Sequence s;
    s.folder = test::temp_dir("cli_live_data");
    s.rig = s.folder / "rig.yaml";
    std::string out;
    EXPECT_EQ(
        test::run_command(cli() + " synth --preset kitti-like --frames " + std::to_string(kFrames) +
                              " --size 320x96 --quiet --out " + s.folder.string(),
                          &out),
        0)
        << out;
    for (int c = 0; c < 2; ++c) {
      s.raw.push_back(s.folder / ("cam" + std::to_string(c) + ".gray"));
      std::ofstream raw(s.raw.back(), std::ios::binary);
      for (int i = 0; i < kFrames; ++i) {
        char name[32];
        std::snprintf(name, sizeof(name), "image_%d/%06d.png", c, i);
        const cv::Mat img = cv::imread((s.folder / name).string(), cv::IMREAD_GRAYSCALE);
        EXPECT_EQ(img.size(), cv::Size(320, 96)) << name;
        raw.write(reinterpret_cast<const char*>(img.data),
                  static_cast<std::streamsize>(img.total()));
      }
    }
    return s;
  }();
  return seq;
}

// videotestsrc as a camera: `buffers` frames (-1: endless) at `fps`, in real time or (sync=false)
// as fast as the pipeline goes.
std::string test_camera(int buffers, int fps, bool real_time, const std::string& size = "320x96") {
  const auto x = size.find('x');
  return " --gstreamer 'videotestsrc num-buffers=" + std::to_string(buffers) +
         " pattern=ball ! video/x-raw,format=GRAY8,width=" + size.substr(0, x) +
         ",height=" + size.substr(x + 1) + ",framerate=" + std::to_string(fps) + "/1 ! appsink" +
         (real_time ? "" : " sync=false") + "'";
}

// Every frame a camera captured is accounted for: processed in a bundle, or dropped by a reason.
void expect_counts_add_up(const nlohmann::json& summary, const std::vector<nlohmann::json>& lines) {
  ASSERT_TRUE(summary.contains("cameras")) << summary.dump();
  const int64_t frames = summary["frames"].get<int64_t>();
  int64_t queue_full = 0, unpaired = 0;
  for (const auto& cam : summary["cameras"]) {
    EXPECT_EQ(cam["captured"].get<int64_t>(),
              frames + cam["queue_full"].get<int64_t>() + cam["unpaired"].get<int64_t>())
        << summary.dump();
    queue_full += cam["queue_full"].get<int64_t>();
    unpaired += cam["unpaired"].get<int64_t>();
  }
  EXPECT_EQ(summary["dropped"]["queue_full"], queue_full);
  EXPECT_EQ(summary["dropped"]["unpaired"], unpaired);
  // The lines count the drops before each processed frame: at most the totals (the rest came
  // after the last frame).
  int64_t line_queue_full = 0, line_unpaired = 0;
  for (const auto& l : lines) {
    line_queue_full += l["dropped"]["queue_full"].get<int64_t>();
    line_unpaired += l["dropped"]["unpaired"].get<int64_t>();
  }
  EXPECT_LE(line_queue_full, queue_full);
  EXPECT_LE(line_unpaired, unpaired);
  EXPECT_EQ(static_cast<int64_t>(lines.size()), frames);
}

// Two endless real-time test cameras at 30 Hz and --frames 6: the run pairs their frames at the
// cameras' steady-clock timestamps within half a frame period, stops after 6 frames, and writes
// every output with the drop counts.
TEST(CliLive, TwoTestCamerasRunForAFrameCount) {
  const Sequence& seq = sequence();
  const auto out = test::temp_dir("cli_live_run");
  std::string text;
  ASSERT_EQ(test::run_command(cli() + " run" + test_camera(-1, 30, true) +
                                  test_camera(-1, 30, true) + " --frames 6 --rig " +
                                  seq.rig.string() + " --out " + out.string() + kRunOptions,
                              &text),
            0)
      << text;
  const auto summary = read_json(out / "summary.json");
  EXPECT_EQ(summary["stopped"], "finished");
  EXPECT_EQ(summary["complete"], true);
  EXPECT_EQ(summary["frames"], 6);
  EXPECT_EQ(summary["frames_planned"], 6);
  const auto lines = read_lines(out / "frames.jsonl");
  expect_counts_add_up(summary, lines);
  // Camera 0's grab times: increasing (a loaded machine may grab two frames close together).
  for (size_t k = 1; k < lines.size(); ++k)
    EXPECT_GT(lines[k]["timestamp"].get<double>(), lines[k - 1]["timestamp"].get<double>()) << k;
  EXPECT_EQ(read_tum_lines(out / "trajectory_tum.txt"), 6u);
}

// A pipeline far faster than the odometry with a queue of 2: frames are dropped, never
// buffered, and the counts add up.
TEST(CliLive, AFastCameraDropsFramesFromItsQueue) {
  const Sequence& seq = sequence();
  const auto out = test::temp_dir("cli_live_fast");
  std::string text;
  ASSERT_EQ(test::run_command(cli() + " run" + test_camera(60, 30, false) +
                                  test_camera(60, 30, false) + " --fps 30 --queue 2 --rig " +
                                  seq.rig.string() + " --out " + out.string() + kRunOptions,
                              &text),
            0)
      << text;
  const auto summary = read_json(out / "summary.json");
  EXPECT_EQ(summary["stopped"], "finished");
  EXPECT_GT(summary["dropped"]["queue_full"].get<int64_t>(), 0) << summary.dump();
  EXPECT_LT(summary["frames"].get<int64_t>(), 60);
  expect_counts_add_up(summary, read_lines(out / "frames.jsonl"));
  int64_t most = 0;
  for (const auto& cam : summary["cameras"]) most = std::max(most, cam["captured"].get<int64_t>());
  EXPECT_EQ(most, 60);  // the run ended with a camera's end of stream, every frame captured
}

// The determinism check: the synthetic sequence's frames replayed through GStreamer
// (rawvideoparse, as fast as it goes) with --no-drop and --fps 10 pair exactly, frame by frame,
// and give the folder run's trajectory to the last digit.
TEST(CliLive, AReplayedSequenceMatchesTheFolderRunExactly) {
  const Sequence& seq = sequence();
  const auto from_png = test::temp_dir("cli_live_png");
  std::string text;
  ASSERT_EQ(test::run_command(
                cli() + " run " + seq.folder.string() + " --out " + from_png.string() + kRunOptions,
                &text),
            0)
      << text;
  std::string cameras;
  for (const auto& raw : seq.raw)
    cameras += " --gstreamer 'filesrc location=" + raw.string() +
               " ! rawvideoparse format=gray8 width=320 height=96 framerate=10/1 ! appsink "
               "sync=false'";
  const auto live = test::temp_dir("cli_live_replay");
  ASSERT_EQ(test::run_command(cli() + " run" + cameras + " --fps 10 --no-drop --queue 1 --rig " +
                                  seq.rig.string() + " --out " + live.string() + kRunOptions,
                              &text),
            0)
      << text;
  for (const char* f : {"trajectory_tum.txt", "trajectory_kitti.txt", "rig_params.csv"}) {
    const std::string want = read_text(from_png / f);
    EXPECT_FALSE(want.empty()) << f;
    EXPECT_EQ(read_text(live / f), want) << f;
  }
  const auto summary = read_json(live / "summary.json");
  EXPECT_EQ(summary["frames"], kFrames);
  EXPECT_EQ(summary["dropped"]["queue_full"], 0);
  EXPECT_EQ(summary["dropped"]["unpaired"], 0);
  for (const auto& cam : summary["cameras"]) EXPECT_EQ(cam["captured"], kFrames);
}

// Endless live cameras stop on SIGTERM after the current frame, as every run does.
TEST(CliLive, SigtermStopsAnEndlessRun) {
  const Sequence& seq = sequence();
  const auto out = test::temp_dir("cli_live_sigterm");
  const std::string jl = (out / "frames.jsonl").string();
  const std::string cam =
      " --gstreamer \"videotestsrc is-live=true ! video/x-raw,format=GRAY8,width=320,height=96,"
      "framerate=30/1 ! appsink\"";
  const std::string script = cli() + " run" + cam + cam + " --rig " + seq.rig.string() + " --out " +
                             out.string() + kRunOptions +
                             " & pid=$!; for i in $(seq 1200); do n=$(cat " + jl +
                             " 2>/dev/null | wc -l); [ \"$n\" -ge 3 ] && break; sleep 0.05; "
                             "done; kill -TERM $pid; wait $pid; echo \"rc=$?\"";
  std::string text;
  test::run_command("bash -c '" + script + "'", &text);
  const size_t at = text.rfind("rc=");
  ASSERT_NE(at, std::string::npos) << text;
  EXPECT_EQ(std::stoi(text.substr(at + 3)), 143) << text;
  const auto summary = read_json(out / "summary.json");
  EXPECT_EQ(summary["stopped"], "terminated (SIGTERM)");
  EXPECT_TRUE(summary["frames_planned"].is_null()) << summary.dump();  // no --frames
  EXPECT_GE(summary["frames"].get<int>(), 3);
  expect_counts_add_up(summary, read_lines(out / "frames.jsonl"));
}

// Each problem is refused with its message, before the output folder exists.
TEST(CliLive, BadInputIsRefusedBeforeTheOutputFolder) {
  const Sequence& seq = sequence();
  const std::string rig = " --rig " + seq.rig.string();
  const fs::path dir = test::temp_dir("cli_live_bad");
  const fs::path out = dir / "out";
  const std::string o = " --out " + out.string();
  const std::string cam = test_camera(5, 30, false);
  const std::string bad_pipeline = "videotestsrc ! video/x-raw,format=GRAY8 ! fakesink";
  std::string folder(" ");  // (appended: GCC 12 warns falsely on " " + string, -Wrestrict)
  folder += seq.folder.string();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {" --camera 9,8" + rig + o, "--camera 9: /dev/video9: no such V4L2 device"},
      {" --camera /dev/null,/dev/null" + rig + o,
       "--camera /dev/null: cannot open /dev/null as a V4L2 camera (not a capture device, busy, or "
       "no permission)"},
      {cam + " --gstreamer '" + bad_pipeline + "'" + rig + o,
       "--gstreamer #2: cannot open the GStreamer pipeline '" + bad_pipeline +
           "' (an element, property or caps GStreamer does not know, or no appsink at its end; "
           "OpenCV's warning above tells which)"},
      {cam + rig + o, seq.rig.string() +
                          ": has 2 camera(s) but 1 camera source(s) were given (expected one per "
                          "camera, in rig order)"},
      {cam + test_camera(5, 30, false, "64x48") + rig + o,
       "--gstreamer #2: frames are 64x48 but the calibration of cam1 says 320x96"},
      {cam + cam + o,
       "--gstreamer: needs --rig FILE (the calibration of the cameras, one "
       "--gstreamer entry per camera)"},
      {folder + " --camera 0,1" + rig + o, "--camera: excludes a dataset folder or bag ('" +
                                               seq.folder.string() + "'); give one or the other"},
      {" --video a.mkv,b.mkv --camera 0,1" + rig + o,
       "--camera: excludes --video; give one or the other"},
      {" --camera 0,1" + cam + rig + o,
       "--camera: excludes --gstreamer (give every camera the same way, in rig order)"},
      {cam + cam + " --topics /a,/b" + rig + o,
       "--topics: only with a ROS bag (a file ending in .bag), not with --gstreamer"},
      {cam + cam + " --queue 0" + rig + o, "--queue: expected at least 1 frame, found 0"},
      {cam + cam + " --sync-tolerance-ms=-1" + rig + o,
       "--sync-tolerance-ms: expected milliseconds >= 0, found -1"},
      {cam + cam + " --frames 2:5" + rig + o,
       "--frames: with live cameras, expected a frame count N >= 1, found '2:5'"},
      {folder + " --queue 2" + o, "--queue: only with --camera or --gstreamer"},
  };
  for (const auto& [args, message] : cases) {
    std::string text;
    EXPECT_NE(test::run_command(cli() + " run" + args, &text), 0) << args;
    EXPECT_NE(text.find("error: " + message + "\n"), std::string::npos)
        << args << "\nwant: " << message << "\ngot:  " << text;
    EXPECT_FALSE(fs::exists(out)) << args;
  }
}

// A missing backend is named (OpenCV's own switch takes it out of its registry).
TEST(CliLive, AMissingBackendIsNamed) {
  const Sequence& seq = sequence();
  const fs::path out = test::temp_dir("cli_live_nobackend") / "out";
  const std::string rest = " --rig " + seq.rig.string() + " --out " + out.string();
  for (const auto& [env, args, message] :
       {std::tuple<std::string, std::string, std::string>{
            "OPENCV_VIDEOIO_PRIORITY_GSTREAMER=0",
            test_camera(5, 30, false) + test_camera(5, 30, false),
            "--gstreamer: this OpenCV has no GStreamer video backend (cv::videoio_registry does "
            "not list it)"},
        {"OPENCV_VIDEOIO_PRIORITY_V4L2=0", " --camera 0,1",
         "--camera: this OpenCV has no V4L2 video backend (cv::videoio_registry does not list "
         "it)"}}) {
    std::string text;
    EXPECT_NE(test::run_command(env + " " + cli() + " run" + args + rest, &text), 0);
    EXPECT_NE(text.find("error: " + message + "\n"), std::string::npos)
        << env << "\nwant: " << message << "\ngot:  " << text;
    EXPECT_FALSE(fs::exists(out));
  }
}

// The library's live source (what `flexvo run` drives): no index, bundles from next() until the
// stop predicate says so, within about a frame period, and captured = given + dropped.
TEST(LiveSource, NextStopsWhenAskedAndAccountsForEveryFrame) {
  const Sequence& seq = sequence();
  const std::string pipeline =
      "videotestsrc is-live=true ! video/x-raw,format=GRAY8,width=320,height=96,framerate=5/1 ! "
      "appsink";
  const Rig rig = load_rig(seq.rig);
  auto live = open_cameras({{CameraSource::Kind::kGstreamer, pipeline, ""},
                            {CameraSource::Kind::kGstreamer, pipeline, ""}},
                           rig);
  EXPECT_TRUE(live->is_live());
  EXPECT_EQ(live->format(), DatasetFormat::kLive);
  EXPECT_EQ(live->size(), 0u);
  EXPECT_EQ(test::error_of([&] { live->frame(0); }),
            "GStreamer pipeline 1: a live source has no frames by index (read them with next())");
  const auto start = std::chrono::steady_clock::now();
  const auto stop_at = start + std::chrono::milliseconds(600);
  auto stop = [&] { return std::chrono::steady_clock::now() > stop_at; };
  FrameDrops given;
  int bundles = 0;
  while (auto b = live->next(&given, stop)) {
    EXPECT_EQ(b->index, bundles);
    ASSERT_EQ(b->images.size(), 2u);
    EXPECT_EQ(b->images[1].size(), cv::Size(320, 96));
    ++bundles;
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 0.6 + 1.0) << "stopping took more than a frame period and the grace";
  EXPECT_GE(bundles, 1);
  EXPECT_FALSE(live->next(nullptr, {}));  // closed
  const FrameDrops total = live->drops_total();
  const auto captured = live->frames_captured();
  ASSERT_EQ(captured.size(), 2u);
  for (size_t c = 0; c < 2; ++c)
    EXPECT_EQ(captured[c], bundles + total.queue_full[c] + total.unpaired[c]) << c;
  auto folder = open_dataset(seq.folder);
  EXPECT_FALSE(folder->is_live());
  EXPECT_EQ(test::error_of([&] { folder->next(nullptr, {}); }),
            seq.folder.string() + ": not a live source (read its frames by index)");
}

#endif

}  // namespace
}  // namespace flexvo
