// `flexvo run` end to end through the command line: outputs, frame steps, stopping by signal,
// kill -9 and full disks, oracle modes and bad input.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <tuple>

#include "support/test_support.h"
#include "vo/eval/eval.h"
#include "vo/io/dataset.h"
#include "vo/io/pfm.h"
#include "vo/io/trajectory_io.h"

namespace flexvo {
namespace {

using test::cli;

nlohmann::json read_json(const std::filesystem::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

// cloud.ply: the vertex count in its header and the bytes after the header.
std::pair<size_t, size_t> ply_counts(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  const size_t at = text.find("element vertex "), end = text.find("end_header\n");
  if (at == std::string::npos || end == std::string::npos) {
    ADD_FAILURE() << path << ": no PLY header";
    return {0, 0};
  }
  return {std::stoul(text.substr(at + 15)), text.size() - end - 11};
}

const std::filesystem::path& dataset() {
  static const std::filesystem::path dir = [] {
    auto d = test::temp_dir("cli_run_data");
    std::string out;
    const int rc = test::run_command(cli() + " synth --preset kitti-like --frames 8 --size 310x94 --quiet --out " +
                                         d.string(), &out);
    EXPECT_EQ(rc, 0) << out;
    return d;
  }();
  return dir;
}

// 60 frames: long enough to be stopped from outside after a few.
const std::filesystem::path& long_dataset() {
  static const std::filesystem::path dir = [] {
    auto d = test::temp_dir("cli_run_long_data");
    std::string out;
    const int rc = test::run_command(cli() + " synth --preset kitti-like --frames 60 --size 310x94 --quiet --out " +
                                         d.string(), &out);
    EXPECT_EQ(rc, 0) << out;
    return d;
  }();
  return dir;
}

TEST(CliRun, WritesEveryOutput) {
  const auto out = test::temp_dir("cli_run_out");
  // Files an earlier run (and its evaluation) left in the same folder are removed (and said
  // so), so flexvo eval never scores them with this run's; other files stay.
  std::filesystem::create_directories(out / "keyframes");
  std::filesystem::create_directories(out / "plots");
  for (const char* f : {"keyframes/000999_cam0_invdepth.pfm", "eval.json", "plots/rig_params.png"})
    std::ofstream(out / f) << "stale";
  std::ofstream(out / "keyframes" / "notes.txt") << "kept";
  std::string text;
  ASSERT_EQ(test::run_command(cli() + " run " + dataset().string() + " --out " + out.string() +
                                  " --pairs L2L+S --rig-model rigid",
                              &text),
            0)
      << text;
  for (const char* f : {"keyframes/000999_cam0_invdepth.pfm", "eval.json", "plots/rig_params.png"})
    EXPECT_FALSE(std::filesystem::exists(out / f)) << f;
  EXPECT_TRUE(std::filesystem::exists(out / "keyframes" / "notes.txt"));
  EXPECT_NE(text.find("note: removed 3 file(s) of an earlier run from " + out.string()),
            std::string::npos)
      << text;
  for (const char* f : {"trajectory_tum.txt", "trajectory_kitti.txt", "rig_params.csv",
                        "frames.jsonl", "cloud.ply", "summary.json", "run_rig.yaml",
                        "keyframes/000000_cam0_invdepth.pfm", "keyframes/000000_cam1_invdepth.png"})
    EXPECT_TRUE(std::filesystem::exists(out / f)) << f;
  const auto summary = read_json(out / "summary.json");
  EXPECT_EQ(summary["frames"], 8);
  EXPECT_EQ(summary["complete"], true);
  EXPECT_EQ(summary["stopped"], "finished");
  EXPECT_TRUE(summary["counters_total"].is_object());
  // The work counters are filled: static stereo at the first keyframe, tracking after it.
  EXPECT_GT(summary["counters_total"].value("map_static_pixels_searched", 0.0), 0.0);
  EXPECT_GT(summary["counters_total"].value("map_static_ssd_terms", 0.0), 0.0);
  EXPECT_GT(summary["counters_total"].value("track_points_evaluated", 0.0), 0.0);
  EXPECT_GT(summary["counters_total"].value("lm_iterations_level0", 0.0), 0.0);
  EXPECT_GT(summary["counters_total"].value("bytes_uploaded", 0.0), 0.0);
  EXPECT_GE(summary["keyframes"].get<int>(), 1);
  EXPECT_EQ(summary["keyframes_written"], summary["keyframes"]);
  EXPECT_FALSE(summary["device"].get<std::string>().empty());
  // One TUM line per frame; the first pose is the ground truth's first (identity here).
  EXPECT_EQ(read_tum_trajectory(out / "trajectory_tum.txt").size(), 8u);
  std::ifstream jl(out / "frames.jsonl");
  std::string first;
  std::getline(jl, first);
  EXPECT_EQ(nlohmann::json::parse(first)["status"], "initialising");
  EXPECT_TRUE(nlohmann::json::parse(first)["counters"].is_object());
  // The first frame's static stereo has its GPU time as a map stage (lavapipe has timestamps).
  EXPECT_GT(nlohmann::json::parse(first)["ms"].value("map.static_stereo_search", -1.0), 0.0) << first;
  // Resident memory per frame, and the peak in the summary (Linux /proc and getrusage).
  const double rss = nlohmann::json::parse(first).value("rss_mib", -1.0);
  EXPECT_GT(rss, 10.0) << first;
  EXPECT_GE(summary.value("peak_rss_mib", -1.0), rss);
  // The validation layer's messages are counted (the tests run with it on: none).
  if (std::getenv("FLEXVO_VALIDATION") && std::string(std::getenv("FLEXVO_VALIDATION")) == "1")
    EXPECT_EQ(summary["validation_messages"], 0);
  else
    EXPECT_TRUE(summary["validation_messages"].is_null());
  EXPECT_NE(text.find("options as used:"), std::string::npos);
  // The cloud's vertex count matches its body (13 bytes a vertex).
  const auto [count, body] = ply_counts(out / "cloud.ply");
  EXPECT_EQ(count, summary["cloud_points"].get<size_t>());
  EXPECT_EQ(body, 13 * count);
}

// flexvo bench run --dataset: the stage table and the work counters for the user's own data.
TEST(CliBench, RunTimesAGivenDataset) {
  std::string text;
  ASSERT_EQ(test::run_command(cli() + " bench run --dataset " + dataset().string() +
                                  " --frames 0:5 --pairs L2L+S",
                              &text),
            0)
      << text;
  for (const char* want : {"device: ", " frame ", " track ", " map ", " map.search ", "work per frame",
                           "track_points_evaluated", "map_temporal_pixels_searched",
                           "map_temporal_pixels_without_prior", "submissions"})
    EXPECT_NE(text.find(want), std::string::npos) << want << "\n" << text;
  ASSERT_NE(test::run_command(cli() + " bench run --dataset " + dataset().string() + " --frames 0:1",
                              &text),
            0);
  EXPECT_NE(text.find("error: --frames: a benchmark needs at least 2 frames"), std::string::npos)
      << text;
  // --set as in flexvo run: the table names the processing size.
  ASSERT_EQ(test::run_command(cli() + " bench run --dataset " + dataset().string() +
                                  " --frames 0:3 --pairs L2L+S --set image_scale=0.5",
                              &text),
            0)
      << text;
  EXPECT_NE(text.find(" L2L+S   155x47 "), std::string::npos) << text;
  ASSERT_NE(test::run_command(cli() + " bench run --dataset " + dataset().string() +
                                  " --frames 0:3 --set image_scale=2",
                              &text),
            0);
  EXPECT_NE(text.find("error: --set: image_scale: expected a number in (0, 1], found 2"),
            std::string::npos)
      << text;
}

// flexvo bench map at a size the device cannot hold (2048x2048 with all+S on lavapipe: the
// observations exceed its storage-buffer range) says so and still times the other sizes, and
// its JSON has both; on a device that holds it, the size is timed like any other.
TEST(CliBench, MapReportsASizeTheDeviceRefusesAndTimesTheRest) {
  const auto dir = test::temp_dir("cli_bench_map");
  const auto json = dir / "map.json";
  std::string text;
  ASSERT_EQ(test::run_command(cli() + " bench map --size 2048x2048 --size 64x48 --repeats 1 " +
                                  "--work-dir " + (dir / "work").string() + " --json " +
                                  json.string(),
                              &text),
            0)
      << text;
  EXPECT_NE(text.find("64x48      update/search "), std::string::npos) << text;
  std::ifstream in(json);
  const auto j = nlohmann::json::parse(in);
  bool small = false, big = false;
  std::string refused;
  for (const auto& r : j["results"]) {
    if (r["size"] == "64x48" && r.contains("gpu_median_ms")) small = true;
    if (r["size"] == "2048x2048" && r.contains("gpu_median_ms")) big = true;
    if (r["size"] == "2048x2048" && r.contains("refused"))
      refused = r["refused"].get<std::string>();
  }
  EXPECT_TRUE(small) << j.dump(1);
  if (!big) {
    const std::string want =
        "2048x2048: cameras: 8388608 pixels in 2 camera(s) with the mapping pairs all+S need a "
        "storage buffer of 268435456 bytes for the depth observations (16777216 records), beyond "
        "the device's maxStorageBufferRange of ";
    EXPECT_EQ(refused.substr(0, want.size()), want) << j.dump(1);
    EXPECT_NE(text.find("2048x2048  refused by the device: " + want), std::string::npos) << text;
  }
}

// --frames A:B:S: every S-th frame, with the dataset's timestamps.
TEST(CliRun, FrameStepKeepsTimestamps) {
  const auto out = test::temp_dir("cli_run_step");
  std::string text;
  ASSERT_EQ(test::run_command(cli() + " run " + dataset().string() + " --out " + out.string() +
                                  " --pairs L2L+S --rig-model rigid --quiet --frames 1:8:3",
                              &text),
            0)
      << text;
  const auto ds = open_dataset(dataset());
  const auto est = read_tum_trajectory(out / "trajectory_tum.txt");
  ASSERT_EQ(est.size(), 3u);
  for (size_t k = 0; k < 3; ++k) EXPECT_EQ(est[k].timestamp_ns, ds->timestamp_ns(1 + 3 * k));
  EXPECT_EQ(read_json(out / "summary.json")["frames_planned"], 3);
  std::ifstream jl(out / "frames.jsonl");
  std::string line;
  std::getline(jl, line);
  EXPECT_EQ(nlohmann::json::parse(line)["frame"], 1);
}

// A run of 60 frames, stopped from outside once `frames` are written; returns the exit status.
int run_and_signal(const std::filesystem::path& out, const std::string& signal, int frames) {
  const std::string jl = (out / "frames.jsonl").string();
  const std::string script =
      cli() + " run " + long_dataset().string() + " --out " + out.string() +
      " --pairs L2L+S --rig-model rigid --quiet & pid=$!; for i in $(seq 1200); do "
      "n=$(cat " + jl + " 2>/dev/null | wc -l); [ \"$n\" -ge " + std::to_string(frames) +
      " ] && break; sleep 0.05; done; kill -" + signal + " $pid; wait $pid; echo \"rc=$?\"";
  std::string text;
  test::run_command("bash -c '" + script + "'", &text);
  const size_t at = text.rfind("rc=");
  EXPECT_NE(at, std::string::npos) << text;
  return at == std::string::npos ? -1 : std::stoi(text.substr(at + 3));
}

TEST(CliRun, SigintAndSigtermStopAfterTheFrame) {
  for (const auto& [signal, code, stopped] :
       {std::tuple<std::string, int, std::string>{"INT", 130, "interrupted (SIGINT)"},
        {"TERM", 143, "terminated (SIGTERM)"}}) {
    const auto out = test::temp_dir("cli_run_sig" + signal);
    EXPECT_EQ(run_and_signal(out, signal, 3), code) << signal;
    const auto summary = read_json(out / "summary.json");
    EXPECT_EQ(summary["complete"], false);
    EXPECT_EQ(summary["stopped"], stopped);
    const size_t frames = summary["frames"].get<size_t>();
    EXPECT_GE(frames, 3u);
    EXPECT_LT(frames, 60u);
    EXPECT_EQ(read_tum_trajectory(out / "trajectory_tum.txt").size(), frames);
    EXPECT_EQ(read_kitti_poses(out / "trajectory_kitti.txt").size(), frames);
  }
}

// kill -9 in the middle: every file is valid for the frames written, and flexvo eval says the
// run is incomplete while it scores those frames.
TEST(CliRun, KillNineLeavesValidFiles) {
  const auto out = test::temp_dir("cli_run_kill9");
  EXPECT_EQ(run_and_signal(out, "KILL", 12), 137);
  const auto summary = read_json(out / "summary.json");
  EXPECT_EQ(summary["complete"], false);
  EXPECT_TRUE(summary["stopped"].is_null());
  const size_t poses = read_tum_trajectory(out / "trajectory_tum.txt").size();
  EXPECT_GE(poses, summary["frames"].get<size_t>());
  EXPECT_GE(poses, 12u);
  EXPECT_LT(poses, 60u);
  const size_t kitti = read_kitti_poses(out / "trajectory_kitti.txt").size();
  EXPECT_TRUE(kitti == poses || kitti + 1 == poses) << kitti << " " << poses;
  read_param_table(out / "rig_params.csv");
  std::ifstream jl(out / "frames.jsonl");
  for (std::string line; std::getline(jl, line);) EXPECT_NO_THROW(nlohmann::json::parse(line));
  const auto [count, body] = ply_counts(out / "cloud.ply");
  EXPECT_GE(body, 13 * count);
  EXPECT_GE(summary["keyframes_written"].get<size_t>(), 1u);
  for (const auto& e : std::filesystem::directory_iterator(out / "keyframes"))
    if (e.path().extension() == ".pfm") {
      EXPECT_NO_THROW(read_pfm(e.path())) << e.path();
    }

  std::string text;
  ASSERT_EQ(test::run_command(cli() + " eval --run " + out.string() + " --dataset " +
                                  long_dataset().string(), &text),
            0)
      << text;
  EXPECT_NE(text.find("note: " + out.string() + ": the run is incomplete (killed, or still "
                      "running; " + std::to_string(poses) + " frames of 60 planned written); "
                      "scoring the frames it holds"),
            std::string::npos)
      << text;
  const auto ev = read_json(out / "eval.json");
  EXPECT_EQ(ev["run_complete"], false);
  EXPECT_EQ(ev["frames_est"], poses);
  // A trajectory shorter than the summary says is a mix of runs: refused.
  std::ofstream(out / "trajectory_tum.txt") << "0.0 0 0 0 0 0 0 1\n";
  EXPECT_EQ(test::run_command(cli() + " eval --run " + out.string() + " --dataset " +
                                  long_dataset().string(), &text),
            1);
  EXPECT_NE(text.find("error: " + (out / "trajectory_tum.txt").string() + ": holds 1 poses but "
                      "summary.json says the run wrote "),
            std::string::npos)
      << text;
}

// A full disk (here a file-size limit): the run stops with the first failed write, naming the
// file, exit status 1; summary.json says why.
TEST(CliRun, WriteFailureStopsTheRun) {
  const auto out = test::temp_dir("cli_run_full");
  std::string text;
  EXPECT_EQ(test::run_command("bash -c 'trap \"\" XFSZ; ulimit -f 64; exec " + cli() + " run " +
                                  dataset().string() + " --out " + out.string() +
                                  " --pairs L2L+S --rig-model rigid --quiet'",
                              &text),
            1)
      << text;
  // The first keyframe map (310x94 floats, 117 kB) is the first file over 64 kB.
  EXPECT_NE(text.find("error: " + (out / "keyframes" / "000000_cam0_invdepth.pfm.tmp").string() +
                      ": write failed: File too large"),
            std::string::npos)
      << text;
  const auto summary = read_json(out / "summary.json");
  EXPECT_EQ(summary["complete"], false);
  EXPECT_EQ(summary["stopped"].get<std::string>().rfind("error: ", 0), 0u) << summary;
}

// Every option, the device and the dataset are checked before --out is touched.
TEST(CliRun, ChecksComeBeforeTheOutputFolder) {
  const auto base = test::temp_dir("cli_run_checks");
  const auto old = base / "old_run";
  std::filesystem::create_directories(old);
  std::ofstream(old / "trajectory_tum.txt") << "0.0 0 0 0 0 0 0 1\n";
  const std::string d = dataset().string();
  struct Case {
    std::string args, message;
  };
  const std::vector<Case> cases = {
      {" run " + d + " --out ''", "error: --out: must not be empty"},
      {" run " + d + " --out " + old.string() + " --set tracker.huber_k=x",
       "error: --set: tracker.huber_k: expected a number, found 'x'"},
      {" run " + d + " --out " + old.string() + " --frames 0:5:0",
       "error: --frames: expected a step S >= 1 in A:B:S, found '0'"},
      {" run " + d + " --out " + old.string() + " --cloud-step 0",
       "error: --cloud-step: expected an integer >= 1, found 0"},
      {" run /nonexistent/data --out " + old.string(), "/nonexistent/data"},
      {" run " + d + " --out " + (base / "new").string() + " --pairs 0-3", "tracking_pairs"},
      {" run " + d + " --out " + old.string() + " --config " + base.string(),
       "error: " + base.string() + ": expected a config file, found a folder\n"},
      {" run " + d + " --out " + (old / "trajectory_tum.txt").string(),
       "error: " + (old / "trajectory_tum.txt").string() + ": expected an output folder, found a file"},
  };
  for (const auto& c : cases) {
    std::string text;
    EXPECT_EQ(test::run_command(cli() + c.args, &text), 1) << c.args << "\n" << text;
    EXPECT_NE(text.find(c.message), std::string::npos) << c.args << "\n" << text;
    EXPECT_EQ(read_tum_trajectory(old / "trajectory_tum.txt").size(), 1u) << c.args;
    EXPECT_FALSE(std::filesystem::exists(base / "new")) << c.args;
  }
}

TEST(CliRun, OracleDepthAndPoses) {
  const auto data = test::temp_dir("cli_run_oracle_data");
  std::string text;
  ASSERT_EQ(test::run_command(cli() + " synth --preset kitti-like --frames 4 --size 310x94 --quiet --out " +
                                  data.string(), &text), 0) << text;
  const auto a = test::temp_dir("cli_run_oracle_depth");
  ASSERT_EQ(test::run_command(cli() + " run " + data.string() + " --out " + a.string() +
                                  " --oracle-depth --quiet", &text), 0) << text;
  const auto b = test::temp_dir("cli_run_oracle_poses");
  ASSERT_EQ(test::run_command(cli() + " run " + data.string() + " --out " + b.string() +
                                  " --oracle-poses --quiet", &text), 0) << text;
  // With oracle poses the trajectory is the truth exactly.
  ASSERT_EQ(test::run_command(cli() + " eval --run " + b.string() + " --dataset " + data.string(),
                              &text), 0) << text;
  std::ifstream f(b / "eval.json");
  EXPECT_LT(nlohmann::json::parse(f)["ate_rmse_m"].get<double>(), 1e-6);
}

// Images beyond the device's limits are refused before anything is allocated or written.
TEST(CliRun, ImagesBeyondTheDeviceLimitsAreRefused) {
  const auto big = test::temp_dir("cli_run_big_data");
  std::filesystem::copy(dataset(), big, std::filesystem::copy_options::recursive);
  std::string rig;
  {
    std::ifstream in(big / "rig.yaml");
    rig.assign(std::istreambuf_iterator<char>(in), {});
  }
  for (const auto& [from, to] : {std::pair<std::string, std::string>{"width: 310", "width: 60000"},
                                 {"height: 94", "height: 60000"}})
    for (size_t at; (at = rig.find(from)) != std::string::npos;) rig.replace(at, from.size(), to);
  std::ofstream(big / "rig.yaml") << rig;
  const auto out = test::temp_dir("cli_run_big") / "out";
  std::string text;
  EXPECT_EQ(test::run_command(cli() + " run " + big.string() + " --out " + out.string(), &text), 1)
      << text;
  // lavapipe: 65535 workgroups; a GPU with more: 128 MiB to 4 GiB per storage buffer. The
  // tracker's workgroups hold 128 invocations of 16 points on a CPU device, of 4 on a GPU
  // (tracker.points_per_invocation: 0, the device's choice).
  auto groups_of = [&](const std::string& count, const std::string& points) {
    return text.find("error: " + big.string() + ": cameras[0] (cam0): 60000x60000 pixels need "
                     "up to " + count + " tracker workgroups of " + points +
                     " points, beyond the device's maxComputeWorkGroupCount[0] of ") !=
           std::string::npos;
  };
  const bool groups = groups_of("1757813", "2048") || groups_of("7031250", "512");
  const bool buffer =
      text.find("error: " + big.string() + ": cameras: 7200000000 pixels in 2 camera(s) with the "
                "mapping pairs all+S need a storage buffer of 288000000000 bytes for the depth "
                "observations (14400000000 records), beyond the device's maxStorageBufferRange "
                "of ") != std::string::npos;
  EXPECT_TRUE(groups || buffer) << text;
  EXPECT_FALSE(std::filesystem::exists(out));
}

struct BadCase {
  const char* name;
  std::string args;
  std::string message;
};

TEST(CliRun, BadInputGivesClearErrors) {
  const auto out = test::temp_dir("cli_run_bad");
  const auto cfg = out / "bad.yaml";
  std::ofstream(cfg) << "tracker:\n  huber: 2\n";
  const auto wrong = test::temp_dir("cli_run_wrong_size");
  std::filesystem::copy(dataset(), wrong, std::filesystem::copy_options::recursive);
  // An image whose size differs from the calibration.
  std::ofstream(wrong / "image_1" / "000003.png") << "not a png";
  const std::string d = dataset().string();
  const std::vector<BadCase> cases = {
      {"missing dataset", " run /nonexistent/data --out " + out.string(), "/nonexistent/data"},
      {"unknown option", " run " + d + " --out " + out.string() + " --bogus", "--bogus"},
      {"unknown config key", " run " + d + " --out " + out.string() + " --config " + cfg.string(),
       "unknown option 'tracker.huber'"},
      {"pair names a missing camera", " run " + d + " --out " + out.string() + " --pairs 0-3",
       "error: tracking_pairs: '0-3' names camera 3 but the rig has 2 camera(s) (0..1)"},
      {"bad frame range", " run " + d + " --out " + out.string() + " --frames 9:3",
       "error: --frames: range '9:3' selects no frame of the 8 in the dataset"},
      {"unwritable output", " run " + d + " --out /proc/flexvo_out",
       "error: /proc/flexvo_out: cannot create the output folder"},
      {"bad --set", " run " + d + " --out " + out.string() + " --set tracker.huber_k=x",
       "error: --set: tracker.huber_k: expected a number, found 'x'"},
      {"corrupt image", " run " + wrong.string() + " --out " + out.string() + " --quiet",
       "000003.png"},
  };
  for (const auto& c : cases) {
    std::string text;
    const int rc = test::run_command(cli() + c.args, &text);
    EXPECT_NE(rc, 0) << c.name;
    EXPECT_LT(rc, 128) << c.name << ": killed by a signal? " << text;
    EXPECT_NE(text.find(c.message), std::string::npos) << c.name << ": " << text;
  }
}

}  // namespace
}  // namespace flexvo
