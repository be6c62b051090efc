// `flexvo eval`: trajectory, rig parameter and depth figures of a run against ground truth, or
// of any two trajectory files; eval.json, a printed table and (optionally) PNG plots.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <numbers>
#include <nlohmann/json.hpp>
#include <optional>
#include <opencv2/imgproc.hpp>
#include <regex>

#include "rigs/rig_model.h"
#include "runtime/error.h"
#include "tools/commands.h"
#include "vo/eval/depth_eval.h"
#include "vo/eval/eval.h"
#include "vo/io/dataset.h"
#include "vo/io/pfm.h"
#include "vo/io/trajectory_io.h"

namespace flexvo::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Debian's interpreter: a pyenv python3 earlier on PATH usually lacks matplotlib.
constexpr const char* kPython = "/usr/bin/python3";
constexpr double kRadToDeg = 180.0 / std::numbers::pi;

struct EvalArgs {
  std::string gt, est, format = "tum", align, json_out;
  std::string run, dataset, dataset_format = "auto";
  bool plots = false;
  double max_time_diff_s = -1;  // < 0: min(0.02 s, half the median GT frame spacing)
  double rpe_delta_m = 0;
  std::string plot_script;
};

json stats_json(const ErrorStats& s) {
  return {{"rmse", s.rmse}, {"mean", s.mean}, {"median", s.median}, {"max", s.max},
          {"count", s.count}};
}

json optional_json(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

// The trajectory part of eval.json (the keys the issue names, plus detail).
json trajectory_json(const TrajectoryEval& ev, const AssociatedPoses& poses) {
  json j;
  j["alignment"] = alignment_name(ev.alignment);
  j["alignment_scale"] = ev.gt_from_est.scale;
  j["frames_gt"] = poses.gt_count;
  j["frames_est"] = poses.est_count;
  j["frames_matched"] = ev.frames;
  j["path_length_m"] = ev.path_length_m;
  j["ate_rmse_m"] = ev.ate_m.rmse;
  j["ate_m"] = stats_json(ev.ate_m);
  j["ate_percent_of_path"] = ev.path_length_m > 0 ? json(100 * ev.ate_m.rmse / ev.path_length_m)
                                                  : json(nullptr);
  j["rpe_trans_rmse_m"] = ev.rpe_frame.translation_m.rmse;
  j["rpe_rot_rmse_deg"] = ev.rpe_frame.rotation_deg.rmse;
  j["rpe_frame"] = {{"translation_m", stats_json(ev.rpe_frame.translation_m)},
                    {"rotation_deg", stats_json(ev.rpe_frame.rotation_deg)}};
  if (ev.rpe_delta_m > 0 && ev.rpe_distance.translation_m.count > 0) {
    j["rpe_distance"] = {{"delta_m", ev.rpe_delta_m},
                         {"translation_m", stats_json(ev.rpe_distance.translation_m)},
                         {"rotation_deg", stats_json(ev.rpe_distance.rotation_deg)}};
  } else {
    j["rpe_distance"] = nullptr;
  }
  json segs = json::array();
  for (const auto& s : ev.kitti.per_length) {
    segs.push_back({{"length_m", s.length_m}, {"count", s.count}, {"t_err_percent", s.t_err_percent},
                    {"r_err_deg_per_m", s.r_err_deg_per_m}});
  }
  const bool have_kitti = ev.kitti.count > 0;
  j["kitti"] = {{"t_err_percent", have_kitti ? json(ev.kitti.t_err_percent) : json(nullptr)},
                {"r_err_deg_per_m", have_kitti ? json(ev.kitti.r_err_deg_per_m) : json(nullptr)},
                {"segments", ev.kitti.count},
                {"step_frames", ev.kitti.step_frames},
                {"per_length", segs}};
  j["drift_percent"] = ev.drift_percent;
  j["is_loop"] = ev.is_loop;
  j["loop_gap_percent"] = optional_json(ev.loop_gap_percent);
  return j;
}

// Time series for tools/plot.py: positions (aligned), errors, rig parameters.
json series_json(const TrajectoryEval& ev, const AssociatedPoses& poses) {
  json j;
  json t = json::array(), gt = json::array(), est = json::array();
  for (size_t i = 0; i < ev.frames; ++i) {
    t.push_back(static_cast<double>(poses.timestamps_ns[i] - poses.timestamps_ns[0]) * 1e-9);
    const Eigen::Vector3d g = poses.gt[i].translation();
    gt.push_back({g.x(), g.y(), g.z()});
    est.push_back({ev.est_aligned[i].x(), ev.est_aligned[i].y(), ev.est_aligned[i].z()});
  }
  j["time_s"] = t;
  j["gt_xyz"] = gt;
  j["est_aligned_xyz"] = est;
  j["ate_error_m"] = ev.ate_errors_m;
  j["alignment"] = alignment_name(ev.alignment);
  return j;
}

json param_table_json(const ParamTable& table, int64_t t0_ns) {
  json j;
  j["names"] = table.names;
  json t = json::array();
  for (int64_t ns : table.timestamps_ns) t.push_back(static_cast<double>(ns - t0_ns) * 1e-9);
  j["time_s"] = t;
  j["values_deg"] = table.rows;
  // NaN (no posterior in that row) becomes null.
  if (!table.sigma_rows.empty()) j["sigma_deg"] = table.sigma_rows;
  return j;
}

// What a run folder's summary.json says about the run: flexvo run rewrites it atomically with
// "complete": false from the first frame on, so a killed or interrupted run is recognised.
// An incomplete run is scored over the frames its files hold, with a note; files that disagree
// with the summary (fewer poses than it counts) are refused as a mix of runs.
json check_run_summary(const fs::path& run, size_t poses) {
  const fs::path path = run / "summary.json";
  json status = {{"complete", nullptr}, {"stopped", nullptr}, {"frames", nullptr}};
  if (!fs::exists(path)) {
    std::cerr << "note: " << path.string()
              << " is missing: cannot tell whether the run completed; scoring the " << poses
              << " poses of trajectory_tum.txt\n";
    return status;
  }
  json s;
  {
    std::ifstream in(path);
    s = json::parse(in, nullptr, false);
  }
  if (s.is_discarded() || !s.is_object() || !s.contains("complete") || !s["complete"].is_boolean() ||
      !s.contains("frames") || !s["frames"].is_number_unsigned())
    throw Error(path.string() + ": expected the summary.json of flexvo run (with complete and "
                "frames), found something else");
  const size_t frames = s["frames"].get<size_t>();
  status["complete"] = s["complete"];
  status["frames"] = frames;
  if (s.contains("stopped")) status["stopped"] = s["stopped"];
  const bool complete = s["complete"].get<bool>();
  if (poses < frames || (complete && poses != frames))
    throw Error((run / "trajectory_tum.txt").string() + ": holds " + std::to_string(poses) +
                " poses but summary.json says the run wrote " + std::to_string(frames) +
                " frames (files of different runs?)");
  if (!complete) {
    const std::string why = s.contains("stopped") && s["stopped"].is_string()
                                ? s["stopped"].get<std::string>()
                                : std::string("killed, or still running");
    std::string planned;
    if (s.contains("frames_planned") && s["frames_planned"].is_number_unsigned())
      planned = " of " + std::to_string(s["frames_planned"].get<size_t>()) + " planned";
    std::cerr << "note: " << run.string() << ": the run is incomplete (" << why << "; "
              << poses << " frames" << planned << " written); scoring the frames it holds\n";
  }
  return status;
}

void write_json(const fs::path& path, const json& j) {
  std::ofstream out(path);
  if (!out) throw Error(path.string() + ": cannot open for writing");
  out << j.dump(2) << "\n";
  if (!out) throw Error(path.string() + ": write failed");
}

void print_table(const json& j) {
  auto num = [&](const json& v, const char* fmt) -> std::string {
    if (v.is_null()) return "-";
    char buf[64];
    std::snprintf(buf, sizeof(buf), fmt, v.get<double>());
    return buf;
  };
  std::printf("frames            %zu matched (%zu estimated, %zu ground truth)\n",
              j["frames_matched"].get<size_t>(), j["frames_est"].get<size_t>(),
              j["frames_gt"].get<size_t>());
  std::printf("alignment         %s (scale %.4f)\n", j["alignment"].get<std::string>().c_str(),
              j["alignment_scale"].get<double>());
  std::printf("path length       %s m\n", num(j["path_length_m"], "%.3f").c_str());
  std::printf("ATE RMSE          %s m (%s%% of path)\n", num(j["ate_rmse_m"], "%.4f").c_str(),
              num(j["ate_percent_of_path"], "%.3f").c_str());
  std::printf("RPE 1 frame       %s m, %s deg (RMSE)\n", num(j["rpe_trans_rmse_m"], "%.4f").c_str(),
              num(j["rpe_rot_rmse_deg"], "%.4f").c_str());
  if (!j["rpe_distance"].is_null()) {
    const json& r = j["rpe_distance"];
    std::printf("RPE %-13s %s m, %s deg (RMSE)\n", (num(r["delta_m"], "%g") + " m").c_str(),
                num(r["translation_m"]["rmse"], "%.4f").c_str(),
                num(r["rotation_deg"]["rmse"], "%.4f").c_str());
  }
  std::printf("KITTI t_err       %s %% (%zu segments)\n",
              num(j["kitti"]["t_err_percent"], "%.3f").c_str(),
              j["kitti"]["segments"].get<size_t>());
  std::printf("KITTI r_err       %s deg/m\n", num(j["kitti"]["r_err_deg_per_m"], "%.5f").c_str());
  std::printf("end-point drift   %s %% of path\n", num(j["drift_percent"], "%.3f").c_str());
  std::printf("loop gap          %s\n", j["loop_gap_percent"].is_null()
                                            ? "- (not a loop)"
                                            : (num(j["loop_gap_percent"], "%.3f") + " % of path").c_str());
  if (j.contains("rig_param_rmse_deg")) {
    std::vector<std::string> rest;
    if (j.contains("rig_param_assumed_rest"))
      for (const auto& n : j["rig_param_assumed_rest"]) rest.push_back(n.get<std::string>());
    for (const auto& [name, v] : j["rig_param_rmse_deg"].items()) {
      const bool at_rest = std::find(rest.begin(), rest.end(), name) != rest.end();
      std::printf("rig %-13s %s deg RMSE%s\n", name.c_str(), num(v, "%.4f").c_str(),
                  at_rest ? " (not a parameter of the run's model: scored as rest)" : "");
    }
  }
  if (j.contains("rig_relative_rotation_rmse_deg"))
    for (const auto& [name, v] : j["rig_relative_rotation_rmse_deg"].items())
      std::printf("rig %-13s %s deg RMSE of its rotation against camera 0 (%s run)\n", name.c_str(),
                  num(v, "%.4f").c_str(), j["rig_model_estimated"].get<std::string>().c_str());
  if (j.contains("depth_recall_3pct")) {
    std::printf("depth recall@3%%   %s\n", j["depth_recall_3pct"].is_null()
                                              ? "- (no keyframe depth or no ground truth)"
                                              : num(j["depth_recall_3pct"], "%.4f").c_str());
  }
}

int64_t default_max_diff_ns(const std::vector<StampedPose>& gt) {
  std::vector<int64_t> steps;
  for (size_t i = 1; i < gt.size(); ++i) steps.push_back(gt[i].timestamp_ns - gt[i - 1].timestamp_ns);
  int64_t limit = 20'000'000;  // TUM's associate.py default, 0.02 s
  if (!steps.empty()) {
    std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
    limit = std::min(limit, steps[steps.size() / 2] / 2);
  }
  return std::max<int64_t>(limit, 1);
}

int64_t max_diff_ns(const EvalArgs& a, const std::vector<StampedPose>& gt) {
  return a.max_time_diff_s >= 0 ? std::llround(a.max_time_diff_s * 1e9) : default_max_diff_ns(gt);
}

EvalOptions eval_options(const EvalArgs& a, Alignment alignment) {
  EvalOptions o;
  o.alignment = alignment;
  o.rpe_delta_m = a.rpe_delta_m;
  return o;
}

// With --format tum, a ground truth with commas is EuRoC's state_groundtruth_estimate0/data.csv
// (a bag run's --gt, as EuRoC ships it beside its bags); a TUM file never has commas.
std::vector<StampedPose> read_timed_gt(const fs::path& path) {
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line) && (line.empty() || line[0] == '#')) {
  }
  if (line.find(',') != std::string::npos) return read_euroc_trajectory(path);
  return read_tum_trajectory(path);
}

// --gt F --est F --format tum|kitti
void run_files(const EvalArgs& a) {
  if (a.gt.empty() || a.est.empty())
    throw Error("--gt and --est: both required (or --run DIR --dataset DATASET)");
  const Alignment alignment = a.align.empty() ? Alignment::kSe3 : parse_alignment(a.align);
  AssociatedPoses poses;
  if (a.format == "tum") {
    const auto gt = read_timed_gt(a.gt);
    const auto est = read_tum_trajectory(a.est);
    poses = associate_by_time(gt, est, max_diff_ns(a, gt), a.gt, a.est);
  } else if (a.format == "kitti") {
    auto stamp = [](const std::vector<Eigen::Isometry3d>& p) {
      std::vector<StampedPose> out;
      for (size_t i = 0; i < p.size(); ++i) out.push_back({static_cast<int64_t>(i) * 100'000'000, p[i]});
      return out;
    };
    poses = associate_by_index(stamp(read_kitti_poses(a.gt)), stamp(read_kitti_poses(a.est)), a.gt,
                               a.est);
  } else {
    throw Error("--format: unknown trajectory format '" + a.format + "' (expected tum or kitti)");
  }
  const TrajectoryEval ev = evaluate_trajectory(poses, eval_options(a, alignment));
  json j = trajectory_json(ev, poses);
  j["gt"] = a.gt;
  j["est"] = a.est;
  if (!a.json_out.empty()) write_json(a.json_out, j);
  print_table(j);
}

struct DepthFile {
  size_t frame = 0;
  int cam = 0;
  fs::path path;
};

// keyframes/NNNNNN_camK_invdepth.pfm, NNNNNN the dataset frame index of the keyframe.
std::vector<DepthFile> list_depth_files(const fs::path& dir) {
  std::vector<DepthFile> files;
  if (!fs::is_directory(dir)) return files;
  const std::regex pattern(R"((\d+)_cam(\d+)_invdepth\.pfm)");
  for (const auto& entry : fs::directory_iterator(dir)) {
    std::smatch m;
    const std::string name = entry.path().filename().string();
    if (!std::regex_match(name, m, pattern)) continue;
    files.push_back({std::stoul(m[1]), std::stoi(m[2]), entry.path()});
  }
  std::sort(files.begin(), files.end(),
            [](const DepthFile& x, const DepthFile& y) { return x.path < y.path; });
  return files;
}

struct RunDepth {
  DepthEval total;
  size_t maps = 0;  // keyframe camera maps with ground truth
};

// Every keyframe depth map of the run against the truth; writes DIR/depth_eval.json when there
// is at least one map with ground truth.
std::optional<RunDepth> evaluate_run_depth_maps(const fs::path& run, const Dataset& dataset) {
  const auto files = list_depth_files(run / "keyframes");
  if (files.empty() || !dataset.has_gt_depth()) return std::nullopt;
  std::vector<std::pair<std::string, DepthEval>> per_keyframe;
  std::vector<DepthEval> evals;
  // The rig the run's maps refer to (smaller than the dataset's with image_scale < 1).
  std::optional<Rig> run_rig;
  if (fs::exists(run / "run_rig.yaml")) run_rig = load_rig(run / "run_rig.yaml");
  for (const auto& f : files) {
    if (f.frame >= dataset.size() || f.cam >= dataset.rig().num_cameras()) {
      throw Error(f.path.string() + ": frame " + std::to_string(f.frame) + " camera " +
                  std::to_string(f.cam) + " is not in " + dataset.root().string() + " (" +
                  std::to_string(dataset.size()) + " frames, " +
                  std::to_string(dataset.rig().num_cameras()) + " cameras)");
    }
    cv::Mat truth = dataset.gt_inverse_depth(f.frame, f.cam);
    if (truth.empty()) continue;
    const cv::Mat estimate = read_pfm(f.path);
    cv::Mat image = dataset.frame(f.frame).images.at(f.cam);
    const bool scaled_run = run_rig && f.cam < run_rig->num_cameras() &&
                            run_rig->cameras[f.cam].width == estimate.cols &&
                            run_rig->cameras[f.cam].height == estimate.rows &&
                            estimate.cols < truth.cols && estimate.rows < truth.rows;
    if (scaled_run) {
      // A run at a reduced image_scale is scored at its own resolution: the truth's nearest
      // sample and the image's area average (as the run resampled it).
      cv::resize(truth, truth, estimate.size(), 0, 0, cv::INTER_NEAREST);
      cv::resize(image, image, estimate.size(), 0, 0, cv::INTER_AREA);
    }
    if (estimate.size() != truth.size()) {
      throw Error(f.path.string() + ": " + std::to_string(estimate.cols) + "x" +
                  std::to_string(estimate.rows) + " pixels, but the ground truth is " +
                  std::to_string(truth.cols) + "x" + std::to_string(truth.rows));
    }
    evals.push_back(evaluate_depth(estimate, truth, image));
    per_keyframe.emplace_back(f.path.stem().string(), evals.back());
  }
  if (evals.empty()) return std::nullopt;
  RunDepth r{combine(evals), evals.size()};
  write_depth_eval_json(run / "depth_eval.json", r.total, per_keyframe);
  return r;
}

// Recall@3% over every keyframe depth map of the run, or null.
json evaluate_run_depth(const fs::path& run, const Dataset& dataset) {
  const auto r = evaluate_run_depth_maps(run, dataset);
  return r ? json(r->total.recall[2]) : json(nullptr);
}

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// tools/plot.py beside this source file (build tree), relative to the executable (build and
// install trees), or as given.
fs::path find_plot_script(const std::string& given) {
  if (!given.empty()) {
    if (!fs::exists(given)) throw Error("--plot-script: " + given + " does not exist");
    return given;
  }
  std::vector<fs::path> candidates{fs::path(__FILE__).parent_path() / "plot.py"};
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    candidates.push_back(exe.parent_path() / "../../tools/plot.py");
    candidates.push_back(exe.parent_path() / "../share/flexvo/plot.py");
  }
  for (const auto& c : candidates)
    if (fs::exists(c)) return fs::weakly_canonical(c);
  return {};
}

void make_plots(const fs::path& run, const std::string& given_script, bool depth_only = false) {
  const fs::path script = find_plot_script(given_script);
  if (script.empty()) {
    std::cerr << "warning: tools/plot.py not found (looked beside the sources, the executable and "
                 "share/flexvo); eval.json is written, plots are not\n";
    return;
  }
  if (std::system((std::string(kPython) + " -c 'import matplotlib' >/dev/null 2>&1").c_str()) != 0) {
    std::cerr << "warning: " << kPython
              << " cannot import matplotlib (install python3-matplotlib); eval.json is written, "
                 "plots are not\n";
    return;
  }
  const std::string cmd = std::string(kPython) + " " + shell_quote(script.string()) + " " +
                          shell_quote(run.string()) + (depth_only ? " --depth-only" : "");
  std::fflush(stdout);  // the script's own lines come after ours
  if (std::system(cmd.c_str()) != 0)
    throw Error(script.string() + ": plotting failed for " + run.string() + " (see its output above)");
  std::printf("plots             %s\n", (run / "plots").string().c_str());
}

// --run DIR --dataset DATASET of both `eval --run` and `eval depth`: checks the folder, opens
// the dataset.
std::unique_ptr<Dataset> open_run_dataset(const EvalArgs& a) {
  if (a.dataset.empty()) throw Error("--dataset: required with --run (the dataset the run used)");
  if (!fs::is_directory(a.run))
    throw Error("--run: " + a.run + " is not a folder (expected the --out of flexvo run)");
  return open_dataset(a.dataset, parse_dataset_format(a.dataset_format));
}

// --run DIR --dataset DATASET
void run_run(const EvalArgs& a) {
  const fs::path run = a.run;
  const auto dataset = open_run_dataset(a);
  if (!dataset->has_gt_poses()) {
    throw Error(a.dataset + ": no ground-truth poses (expected poses.txt, groundtruth_tum.txt or "
                "the EuRoC ground-truth CSV)");
  }
  const fs::path est_path = run / "trajectory_tum.txt";
  const auto est = read_tum_trajectory(est_path);
  const json run_status = check_run_summary(run, est.size());
  std::vector<StampedPose> gt;
  for (size_t i = 0; i < dataset->size(); ++i)
    gt.push_back({dataset->timestamp_ns(i), dataset->gt_world_from_rig(i)});
  const int64_t tolerance = max_diff_ns(a, gt);
  const AssociatedPoses poses = associate_by_time(gt, est, tolerance, a.dataset, est_path.string());

  // One camera sees no metric scale.
  const Alignment alignment = !a.align.empty()                    ? parse_alignment(a.align)
                              : dataset->rig().num_cameras() > 1 ? Alignment::kSe3
                                                                  : Alignment::kSim3;
  const TrajectoryEval ev = evaluate_trajectory(poses, eval_options(a, alignment));
  json j = trajectory_json(ev, poses);
  j["run"] = a.run;
  j["dataset"] = a.dataset;
  j["run_complete"] = run_status["complete"];
  j["run_stopped"] = run_status["stopped"];
  json series = series_json(ev, poses);
  const int64_t t0 = poses.timestamps_ns.front();

  // Rig parameters: the dataset's truth in its model's names, degrees.
  j["rig_param_rmse_deg"] = json::object();
  j["rig_param_assumed_rest"] = json::array();
  const fs::path params_path = run / "rig_params.csv";
  ParamTable est_params;
  const bool have_est_params = fs::exists(params_path);
  if (have_est_params) {
    est_params = read_param_table(params_path);
    series["rig_params_est"] = param_table_json(est_params, t0);
  }
  if (dataset->has_gt_rig_params()) {
    ParamTable gt_params;
    gt_params.names = make_rig_model(dataset->gt_rig_model(), dataset->rig())->param_names();
    for (size_t i = 0; i < dataset->size(); ++i) {
      const Eigen::VectorXd theta = dataset->gt_rig_params(i);
      std::vector<double> row;
      for (Eigen::Index k = 0; k < theta.size(); ++k) row.push_back(theta[k] * kRadToDeg);
      gt_params.timestamps_ns.push_back(dataset->timestamp_ns(i));
      gt_params.rows.push_back(std::move(row));
    }
    series["rig_params_gt"] = param_table_json(gt_params, t0);
    if (!have_est_params) {
      std::cerr << "warning: " << params_path.string()
                << " is missing: no rig parameter errors\n";
    } else if (!gt_params.names.empty()) {
      const ParamEval pe = evaluate_rig_params(est_params, gt_params, tolerance);
      for (const auto& [name, v] : pe.rmse_deg) j["rig_param_rmse_deg"][name] = v;
      j["rig_param_assumed_rest"] = pe.assumed_rest;
      j["rig_param_frames"] = pe.frames;
      // The same rig as cameras turned against camera 0: comparable across rig models.
      const RelativeRotationEval rr = evaluate_relative_rotations(
          est_params, gt_params, dataset->gt_rig_model(), dataset->rig(), tolerance);
      j["rig_relative_rotation_rmse_deg"] = json::object();
      for (const auto& [name, v] : rr.rmse_deg) j["rig_relative_rotation_rmse_deg"][name] = v;
      j["rig_model_estimated"] = rr.est_model.empty() ? json() : json(rr.est_model);
    }
  }

  j["depth_recall_3pct"] = evaluate_run_depth(run, *dataset);
  write_json(run / "eval.json", j);
  write_json(run / "eval_series.json", series);
  print_table(j);
  std::printf("written           %s\n", (run / "eval.json").string().c_str());
  if (a.plots) make_plots(run, a.plot_script);
}

// flexvo eval depth --run DIR --dataset DATASET
void run_depth(const EvalArgs& a) {
  if (a.run.empty()) throw Error("--run: required (the --out folder of flexvo run)");
  const fs::path run = a.run;
  const auto dataset = open_run_dataset(a);
  if (!dataset->has_gt_depth())
    throw Error(a.dataset + ": no ground-truth depth (expected depth_K/NNNNNN.pfm or disp0.pfm)");
  if (list_depth_files(run / "keyframes").empty())
    throw Error(run.string() + "/keyframes: no NNNNNN_camK_invdepth.pfm files (run flexvo run "
                "--out " + run.string() + " first)");
  const auto r = evaluate_run_depth_maps(run, *dataset);
  if (!r) throw Error(a.dataset + ": no ground-truth depth for any keyframe of " + run.string());
  const DepthEval& e = r->total;
  std::printf("keyframe maps     %zu (%zu estimates, %zu textured ground-truth pixels)\n", r->maps,
              e.estimates, e.textured);
  std::printf("textured rule     gradient magnitude >= %.0f (central differences)\n",
              kEvalMinGradient);
  std::printf("coverage          %.4f\n", e.coverage);
  std::printf("threshold   accuracy   recall\n");
  for (int k = 0; k < 10; ++k)
    std::printf("  %2d%%       %.4f     %.4f\n", k + 1, e.accuracy[k], e.recall[k]);
  std::printf("written           %s\n", (run / "depth_eval.json").string().c_str());
  if (a.plots) make_plots(run, a.plot_script, true);
}

void run_eval(const EvalArgs& a) {
  const bool files = !a.gt.empty() || !a.est.empty();
  if (files && !a.run.empty()) throw Error("--run and --gt/--est: give one or the other, not both");
  if (!files && a.run.empty())
    throw Error("flexvo eval: expected --gt F --est F or --run DIR --dataset DATASET");
  if (files) {
    if (a.plots) throw Error("--plots: only with --run DIR (plots are written to DIR/plots)");
    run_files(a);
  } else {
    run_run(a);
  }
}

}  // namespace

void register_eval(CLI::App& app) {
  auto args = std::make_shared<EvalArgs>();
  CLI::App* cmd = app.add_subcommand(
      "eval", "Evaluate a trajectory against ground truth: ATE, RPE, KITTI segment errors, drift, "
              "loop gap, rig parameter and depth errors");
  cmd->add_option("--gt", args->gt, "Ground-truth trajectory file (with --est)");
  cmd->add_option("--est", args->est, "Estimated trajectory file (with --gt)");
  cmd->add_option("--format", args->format,
                  "Format of --gt/--est: tum (associate by timestamp; --gt may also be EuRoC's "
                  "data.csv) or kitti (by index)")
      ->capture_default_str();
  cmd->add_option("--json", args->json_out, "Write the figures of --gt/--est here");
  cmd->add_option("--run", args->run, "Output folder of flexvo run (writes DIR/eval.json)");
  cmd->add_option("--dataset", args->dataset, "Dataset folder the run used (with --run)");
  cmd->add_option("--dataset-format", args->dataset_format,
                  "auto, kitti, euroc, synth or middlebury")
      ->capture_default_str();
  cmd->add_option("--align", args->align,
                  "se3, sim3 or none (default: se3; with --run sim3 for a one-camera rig)");
  cmd->add_option("--max-time-diff", args->max_time_diff_s,
                  "Largest timestamp difference (s) of associated poses (default: min(0.02, half "
                  "the median ground-truth frame spacing))");
  cmd->add_option("--rpe-delta", args->rpe_delta_m,
                  "RPE distance (m); default: the largest 1-2-5 value within 10% of the path");
  cmd->add_flag("--plots", args->plots, "Also write PNG plots to DIR/plots (needs matplotlib)");
  cmd->add_option("--plot-script", args->plot_script, "Path of plot.py (default: found)");
  CLI::App* depth = cmd->add_subcommand(
      "depth", "Depth of a run's keyframes against the true inverse depth: accuracy@1..10%, "
               "coverage and recall@1..10%; writes DIR/depth_eval.json (and plots/depth_roc.png)");
  depth->add_option("--run", args->run, "Output folder of flexvo run")->required();
  depth->add_option("--dataset", args->dataset, "Dataset folder the run used")->required();
  depth->add_option("--dataset-format", args->dataset_format,
                    "auto, kitti, euroc, synth or middlebury")
      ->capture_default_str();
  depth->add_flag("--plots", args->plots, "Also write DIR/plots/depth_roc.png (needs matplotlib)");
  depth->add_option("--plot-script", args->plot_script, "Path of plot.py (default: found)");
  depth->callback([args] { run_depth(*args); });
  cmd->callback([args, depth] {
    if (!depth->parsed()) run_eval(*args);
  });
}

}  // namespace flexvo::cli
