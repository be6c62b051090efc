// `flexvo view` and `flexvo run --view`: bad input refused by name; the page, exported, served
// and live, loaded in headless Chromium (tests/browser/page_check.py), which must report the
// points and poses of the run's files, draw a picture that is not blank and log no error.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <arpa/inet.h>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <regex>
#include <sstream>
#include <thread>

#include "support/test_support.h"

extern char** environ;

namespace flexvo {
namespace {

namespace fs = std::filesystem;
using test::read_text;

using test::cli;

#ifndef FLEXVO_HAVE_VIEWER

TEST(CliView, BuiltWithoutTheViewerSaysSo) {
  std::string text;
  EXPECT_EQ(test::run_command(cli() + " view somewhere", &text), 1);
  EXPECT_EQ(text,
            "error: flexvo was built without the viewer (libcpp-httplib-dev or libjs-three not "
            "found)\n");
}

#else

// kitti-like, 60 frames at 128x40 (the live run's), and a finished run of its first 12
// (stereo3, the default for stereo: rig parameters with sigma).
struct ViewRun {
  fs::path dataset, dir;
};

const ViewRun& finished_run() {
  static const ViewRun run = [] {
    ViewRun r;
    r.dataset = test::temp_dir("cli_view_data");
    r.dir = test::temp_dir("cli_view_run");
    std::string out;
    EXPECT_EQ(test::run_command(cli() + " synth --preset kitti-like --frames 60 --size 128x40 "
                                        "--quiet --out " + r.dataset.string(), &out), 0) << out;
    EXPECT_EQ(test::run_command(cli() + " run " + r.dataset.string() + " --out " +
                                    r.dir.string() + " --frames 0:12 --pairs L2L+S --quiet", &out),
              0) << out;
    return r;
  }();
  return run;
}

// A copy of the run to break.
fs::path copy_of_run(const std::string& name) {
  const fs::path dir = test::temp_dir(name);
  fs::remove_all(dir);
  fs::copy(finished_run().dir, dir, fs::copy_options::recursive);
  return dir;
}

size_t trajectory_poses(const fs::path& dir) {
  std::istringstream in(read_text(dir / "trajectory_tum.txt"));
  size_t n = 0;
  for (std::string line; std::getline(in, line);) n += !line.empty() && line[0] != '#';
  return n;
}

size_t cloud_count(const fs::path& dir) {
  const std::string text = read_text(dir / "cloud.ply");
  std::smatch m;
  const std::string header = text.substr(0, text.find("end_header"));
  EXPECT_TRUE(std::regex_search(header, m, std::regex("element vertex ([0-9]+)")));
  return std::stoull(m[1]);
}

size_t keyframe_maps(const fs::path& dir) {
  size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir / "keyframes"))
    n += e.path().filename().string().ends_with("_cam0_invdepth.pfm");
  return n;
}

std::string view_error(const std::string& args) {
  std::string text;
  const int rc = test::run_command(cli() + " view " + args, &text);
  EXPECT_EQ(rc, 1) << args << "\n" << text;
  return text;
}

TEST(CliView, RefusesBadInputByName) {
  const fs::path missing = test::temp_dir("cli_view_missing") / "nothing";
  EXPECT_EQ(view_error(missing.string()), "error: " + missing.string() + ": no such run folder\n");

  const fs::path no_traj = copy_of_run("cli_view_no_traj");
  fs::remove(no_traj / "trajectory_tum.txt");
  EXPECT_EQ(view_error(no_traj.string()),
            "error: " + (no_traj / "trajectory_tum.txt").string() +
                ": cannot read (missing or unreadable)\n");

  const fs::path bad_json = copy_of_run("cli_view_bad_json");
  {
    std::string frames = read_text(bad_json / "frames.jsonl");
    const size_t second = frames.find('\n') + 1;
    frames.insert(second, "{not json");
    std::ofstream(bad_json / "frames.jsonl") << frames;
  }
  const std::string text = view_error(bad_json.string());
  EXPECT_EQ(text.rfind("error: " + (bad_json / "frames.jsonl").string() + ":2: not valid JSON (", 0),
            0u) << text;

  const fs::path short_traj = copy_of_run("cli_view_short_traj");
  {
    std::string t = read_text(short_traj / "trajectory_tum.txt");
    t.erase(t.rfind('\n', t.size() - 2) + 1);
    std::ofstream(short_traj / "trajectory_tum.txt") << t;
  }
  EXPECT_EQ(view_error(short_traj.string()),
            "error: " + short_traj.string() +
                ": trajectory_tum.txt holds 11 poses, frames.jsonl 12 frames, rig_params.csv 12 "
                "rows (files of different runs?)\n");

  const fs::path cut_cloud = copy_of_run("cli_view_cut_cloud");
  const size_t points = cloud_count(cut_cloud);
  ASSERT_GT(points, 10u);
  fs::resize_file(cut_cloud / "cloud.ply", fs::file_size(cut_cloud / "cloud.ply") - 13 * 10);
  EXPECT_EQ(view_error(cut_cloud.string()),
            "error: " + (cut_cloud / "cloud.ply").string() + ": truncated: the header counts " +
                std::to_string(points) + " points, the file holds " + std::to_string(points - 10) +
                "\n");

  const std::string run = finished_run().dir.string();
  for (const char* port : {"70000", "http"})
    EXPECT_EQ(view_error(run + " --port " + port),
              std::string("error: --port: expected a port 0..65535 (0: any free port), found '") +
                  port + "'\n");
  const fs::path page = test::temp_dir("cli_view_missing") / "no" / "page.html";
  EXPECT_EQ(view_error(run + " --export " + page.string()),
            "error: " + page.string() + ": cannot write: No such file or directory\n");
}

// A run with --cloud-step 2 (a quarter of the points) is read with the step its summary.json
// names; a step that is not a positive integer is refused by name.
TEST(CliView, ReadsAThinnedCloud) {
  const fs::path dir = test::temp_dir("cli_view_thinned");
  std::string out;
  ASSERT_EQ(test::run_command(cli() + " run " + finished_run().dataset.string() + " --out " +
                                  dir.string() + " --frames 0:12 --pairs L2L+S --quiet --cloud-step 2",
                              &out),
            0) << out;
  const size_t thinned = cloud_count(dir), whole = cloud_count(finished_run().dir);
  EXPECT_GT(thinned, 0u);
  EXPECT_LT(thinned, whole / 3) << whole;
  const fs::path page = test::temp_dir("cli_view_thinned_page") / "page.html";
  EXPECT_EQ(test::run_command(cli() + " view " + dir.string() + " --export " + page.string(), &out),
            0) << out;
  EXPECT_TRUE(fs::exists(page));
  // The same folder read as a run of every point would not add up.
  std::string summary = read_text(dir / "summary.json");
  const std::string key = "\"cloud_step\": 2";
  ASSERT_NE(summary.find(key), std::string::npos) << summary;
  summary.replace(summary.find(key), key.size(), "\"cloud_step\": 0");
  std::ofstream(dir / "summary.json") << summary;
  EXPECT_EQ(view_error(dir.string()),
            "error: " + (dir / "summary.json").string() +
                ": cloud_step: expected an integer >= 1, found 0\n");
}

TEST(CliView, RefusesAPortInUse) {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  ASSERT_GE(s, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  ::inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
  ASSERT_EQ(::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
  ASSERT_EQ(::listen(s, 1), 0);
  socklen_t len = sizeof(a);
  ::getsockname(s, reinterpret_cast<sockaddr*>(&a), &len);
  const std::string port = std::to_string(ntohs(a.sin_port));
  EXPECT_EQ(view_error(finished_run().dir.string() + " --port " + port),
            "error: --port: cannot listen on 127.0.0.1:" + port + ": Address already in use\n");
  // flexvo run checks --view before it touches --out.
  const fs::path out = test::temp_dir("cli_view_run_port") / "out";
  std::string text;
  EXPECT_EQ(test::run_command(cli() + " run " + finished_run().dataset.string() + " --out " +
                                  out.string() + " --quiet --view 123456", &text), 1);
  EXPECT_EQ(text, "error: --view: expected a port 0..65535 (0: any free port), found '123456'\n");
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(test::run_command(cli() + " run " + finished_run().dataset.string() + " --out " +
                                  out.string() + " --quiet --view " + port, &text), 1);
  EXPECT_EQ(text, "error: --view: cannot listen on 127.0.0.1:" + port + ": Address already in use\n");
  EXPECT_FALSE(fs::exists(out));
  ::close(s);
}

// ---- the browser ------------------------------------------------------------------------------

std::string chromium() {
  for (const char* p : {"/usr/bin/chromium", "/usr/bin/chromium-browser"})
    if (fs::exists(p)) return p;
  return "";
}

#define REQUIRE_CHROMIUM()                                                                  \
  if (chromium().empty())                                                                   \
  GTEST_SKIP() << "chromium is not installed (Debian package chromium, which tools/setup.sh " \
                  "installs): no browser test"

// A process of its own (stdout and stderr to `log`), so that the test can signal it.
pid_t spawn(const std::string& command, const fs::path& log) {
  const std::string sh = "exec " + command + " >" + log.string() + " 2>&1";
  const char* argv[] = {"/bin/sh", "-c", sh.c_str(), nullptr};
  pid_t pid = 0;
  EXPECT_EQ(posix_spawn(&pid, "/bin/sh", nullptr, nullptr, const_cast<char**>(argv), environ), 0);
  return pid;
}

// The port the process says it serves on ("http://127.0.0.1:PORT/"); 0 after 60 s without.
int served_port(const fs::path& log) {
  const std::regex url("http://127\\.0\\.0\\.1:([0-9]+)/");
  for (int i = 0; i < 600; ++i) {
    std::smatch m;
    const std::string text = fs::exists(log) ? read_text(log) : "";
    if (std::regex_search(text, m, url)) return std::stoi(m[1]);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return 0;
}

// The exit status, or -1 after 30 s (then killed).
int wait_exit(pid_t pid) {
  for (int i = 0; i < 300; ++i) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : -2;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  return -1;
}

// The 3D view (left of the 340-pixel panel) is no flat picture: points and lines drawn on the
// background.
void expect_drawn(const fs::path& png) {
  const cv::Mat img = cv::imread(png.string(), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(img.empty()) << png;
  ASSERT_GT(img.cols, 400);
  const cv::Mat view = img(cv::Rect(0, 0, img.cols - 340, img.rows));
  cv::Scalar mean, sd;
  cv::meanStdDev(view, mean, sd);
  const double background = view.at<uint8_t>(0, 0);
  const double drawn = cv::countNonZero(cv::abs(view - background) > 8) / double(view.total());
  EXPECT_GT(sd[0], 4.0) << png;
  EXPECT_GT(drawn, 0.005) << png;
}

// What the page reports is what the run's files hold.
void expect_page_matches_run(const nlohmann::json& page, const fs::path& dir, bool with_gt) {
  ASSERT_TRUE(page.is_object() && page["status"].is_object()) << page.dump();
  const auto& s = page["status"];
  EXPECT_TRUE(s["ready"].get<bool>()) << page["url"];
  EXPECT_EQ(s["points"].get<size_t>(), cloud_count(dir)) << page["url"];
  EXPECT_EQ(s["drawn_points"].get<size_t>(), cloud_count(dir)) << page["url"];
  EXPECT_EQ(s["poses"].get<size_t>(), trajectory_poses(dir)) << page["url"];
  EXPECT_EQ(s["keyframes"].get<size_t>(), keyframe_maps(dir)) << page["url"];
  EXPECT_EQ(s["gt_poses"].get<size_t>(), with_gt ? trajectory_poses(dir) : 0u) << page["url"];
  EXPECT_EQ(s["errors"].get<int>(), 0) << s.dump();
  EXPECT_TRUE(page["console_errors"].empty()) << page["url"] << page["console_errors"].dump();
  expect_drawn(page["screenshot"].get<std::string>());
}

// One browser (its start is most of the time) for the three ways to see a run:
// - the exported file, with the ground truth: self-contained (no script or request);
// - `flexvo view --port 0`, which then stops on SIGINT;
// - a live run: page_check.py starts it once the browser is up, interrupts it (SIGINT) after a
//   few events, and the page must end up with every pose and point it wrote before it stopped
//   (a run that finishes first sends the same end event: either end is checked the same way).
TEST(CliView, ChromiumShowsTheRunExportedServedAndLive) {
  REQUIRE_CHROMIUM();
  const ViewRun& run = finished_run();
  const fs::path tmp = test::temp_dir("cli_view_browser");
  const fs::path page = tmp / "page.html", live = tmp / "live";
  std::string text;
  ASSERT_EQ(test::run_command(cli() + " view " + run.dir.string() + " --dataset " +
                                  run.dataset.string() + " --export " + page.string(), &text), 0)
      << text;
  const std::string html = read_text(page);
  EXPECT_EQ(html.find("<script src"), std::string::npos);
  EXPECT_EQ(html.find("<img"), std::string::npos);

  const pid_t server = spawn(cli() + " view " + run.dir.string() + " --port 0", tmp / "view.txt");
  const int port = served_port(tmp / "view.txt");
  ASSERT_GT(port, 0) << read_text(tmp / "view.txt");

  const std::string command = std::string("python3 ") + FLEXVO_SOURCE_DIR +
      "/tests/browser/page_check.py --chromium " + chromium() +
      " --live '" + cli() + " run " + run.dataset.string() + " --out " + live.string() +
      " --pairs L2L+S --quiet --view 0' " + (tmp / "live.png").string() + " " +
      (tmp / "live.txt").string() + " --page file://" + page.string() + " " +
      (tmp / "export.png").string() + " --page http://127.0.0.1:" + std::to_string(port) + "/ " +
      (tmp / "served.png").string() + " 2>&1";
  const int rc = test::run_command(command, &text);
  kill(server, SIGINT);
  EXPECT_EQ(wait_exit(server), 0);
  const std::string log = read_text(tmp / "view.txt");
  EXPECT_NE(log.find("flexvo view: stopped (SIGINT)\n"), std::string::npos) << log;
  ASSERT_EQ(rc, 0) << text << (fs::exists(tmp / "live.txt") ? read_text(tmp / "live.txt") : "");
  nlohmann::json report;
  ASSERT_NO_THROW(report = nlohmann::json::parse(text.substr(text.find('{')))) << text;

  ASSERT_EQ(report["pages"].size(), 2u) << text;
  expect_page_matches_run(report["pages"][0], run.dir, true);
  expect_page_matches_run(report["pages"][1], run.dir, false);

  const auto& l = report["live"];
  expect_page_matches_run(l, live, false);
  const auto& s = l["status"];
  const std::string ended = s["ended"].is_string() ? s["ended"].get<std::string>() : "";
  const int exit_status = l["exit_status"].get<int>();
  EXPECT_TRUE((ended == "interrupted (SIGINT)" && exit_status == 130) ||
              (ended == "finished" && exit_status == 0))
      << ended << ", exit status " << exit_status << "\n" << read_text(tmp / "live.txt");
  EXPECT_TRUE(s["live"].get<bool>());
  EXPECT_TRUE(s["synced"].get<bool>());
  EXPECT_GE(s["live_events"].get<int>(), 5);
  EXPECT_EQ(s["dropped"].get<int>(), 0);
}

#endif  // FLEXVO_HAVE_VIEWER

}  // namespace
}  // namespace flexvo
