// Writers for the outputs of `flexvo run`: each frame's lines appended and flushed as it
// finishes, keyframes streamed to disk, summary.json replaced atomically (see run_outputs.h).
#include "tools/run_outputs.h"

#include <fcntl.h>
#include <sys/resource.h>
#include <unistd.h>

#include <opencv2/imgproc.hpp>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <iostream>
#include <nlohmann/json.hpp>

#include "runtime/error.h"
#include "tools/bench_util.h"
#include "vo/io/image_file.h"
#include "vo/io/pfm.h"
#include "vo/io/trajectory_io.h"

namespace flexvo::cli {
namespace {

namespace fs = std::filesystem;

std::string frame_name(int index) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%06d", index);
  return buf;
}

// Resident memory of this process now (Linux /proc/self/statm; -1 elsewhere), MiB.
double resident_mib() {
  std::ifstream statm("/proc/self/statm");
  long pages_total = 0, pages_resident = 0;
  if (!(statm >> pages_total >> pages_resident)) return -1;
  return double(pages_resident) * double(sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

// Peak resident memory of this process so far, MiB.
double peak_resident_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB on Linux
}

// Colour preview of an inverse depth map: near = warm, far = cool, no estimate = black.
cv::Mat preview(const cv::Mat& idepth) {
  std::vector<float> vals;
  for (int y = 0; y < idepth.rows; ++y)
    for (int x = 0; x < idepth.cols; ++x) {
      const float v = idepth.at<float>(y, x);
      if (std::isfinite(v) && v > 0) vals.push_back(v);
    }
  float hi = 1.0f;
  if (!vals.empty()) {
    std::nth_element(vals.begin(), vals.begin() + vals.size() * 98 / 100, vals.end());
    hi = vals[vals.size() * 98 / 100];
  }
  cv::Mat grey(idepth.size(), CV_8UC1, cv::Scalar(0)), mask(idepth.size(), CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < idepth.rows; ++y)
    for (int x = 0; x < idepth.cols; ++x) {
      const float v = idepth.at<float>(y, x);
      if (std::isfinite(v) && v > 0) {
        grey.at<uint8_t>(y, x) = uint8_t(std::clamp(v / hi, 0.0f, 1.0f) * 255.0f);
        mask.at<uint8_t>(y, x) = 255;
      }
    }
  cv::Mat colour;
  cv::applyColorMap(grey, colour, cv::COLORMAP_TURBO);
  cv::Mat out(idepth.size(), CV_8UC3, cv::Scalar(0, 0, 0));
  colour.copyTo(out, mask);
  return out;
}

constexpr double kRadToDeg = 180.0 / M_PI;

// The vertex count of cloud.ply is patched in place after every keyframe: a fixed-width field.
constexpr int kCountWidth = 12;

std::string padded_count(size_t n) {
  std::string s = std::to_string(n);
  return s + std::string(kCountWidth - s.size(), ' ');
}

}  // namespace

// ---- OutputFile ----------------------------------------------------------------------------

OutputFile::~OutputFile() {
  if (f_) std::fclose(f_);
}

void OutputFile::open(const fs::path& path, const char* mode) {
  close();
  path_ = path;
  f_ = std::fopen(path.string().c_str(), mode);
  if (!f_) throw Error(path.string() + ": cannot create: " + std::strerror(errno));
}

void OutputFile::fail(const char* what) const {
  throw Error(path_.string() + ": " + what + ": " + std::strerror(errno));
}

void OutputFile::write(std::string_view bytes) {
  if (std::fwrite(bytes.data(), 1, bytes.size(), f_) != bytes.size()) fail("write failed");
}

void OutputFile::write_at(long offset, std::string_view bytes) {
  if (std::fseek(f_, offset, SEEK_SET) != 0) fail("seek failed");
  write(bytes);
  if (std::fseek(f_, 0, SEEK_END) != 0) fail("seek failed");
}

long OutputFile::tell() const {
  const long pos = std::ftell(f_);
  if (pos < 0) fail("tell failed");
  return pos;
}

void OutputFile::flush() {
  if (std::fflush(f_) != 0) fail("write failed");
}

void OutputFile::sync() {
  flush();
  if (::fsync(::fileno(f_)) != 0) fail("write failed (fsync)");
}

void OutputFile::close() {
  if (!f_) return;
  std::FILE* f = f_;
  f_ = nullptr;
  if (std::fclose(f) != 0) fail("write failed");
}

void write_file_atomic(const fs::path& path, std::string_view text) {
  const fs::path tmp = path.string() + ".tmp";
  {
    OutputFile f;
    f.open(tmp);
    f.write(text);
    f.sync();
    f.close();
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw Error(path.string() + ": cannot rename " + tmp.filename().string() + " to it: " +
                std::strerror(errno));
}

const std::vector<std::string>& run_output_files() {
  static const std::vector<std::string> files = {
      "trajectory_tum.txt", "trajectory_kitti.txt", "rig_params.csv", "frames.jsonl",
      "summary.json", "summary.json.tmp", "cloud.ply", "run_rig.yaml",
      // flexvo eval --run / eval depth
      "eval.json", "eval_series.json", "depth_eval.json", "plots/trajectory_top.png",
      "plots/translation_error.png", "plots/rig_params.png", "plots/depth_roc.png"};
  return files;
}

bool is_keyframe_output(const std::string& name) {
  for (const char* end : {"_invdepth.pfm", "_invdepth.png", "_invdepth.pfm.tmp", "_invdepth.png.tmp"})
    if (name.ends_with(end)) return true;
  return false;
}

void apply_set_options(OdometryOptions& options, const std::vector<std::string>& sets) {
  for (const auto& kv : sets) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos) throw Error("--set: expected key=value, found '" + kv + "'");
    options.set(kv.substr(0, eq), kv.substr(eq + 1), "--set");
  }
}

// --frames A:B[:S]: every S-th frame of [A, B), A and B may be empty (0 and the end).
std::vector<size_t> parse_frames(const std::string& spec, size_t n) {
  std::vector<size_t> frames;
  if (spec.empty()) {
    for (size_t i = 0; i < n; ++i) frames.push_back(i);
    return frames;
  }
  std::vector<std::string> parts;
  for (size_t b = 0;;) {
    const size_t colon = spec.find(':', b);
    parts.push_back(spec.substr(b, colon == std::string::npos ? std::string::npos : colon - b));
    if (colon == std::string::npos) break;
    b = colon + 1;
  }
  if (parts.size() < 2 || parts.size() > 3)
    throw Error("--frames: expected A:B or A:B:S (B exclusive, A and B may be empty), found '" +
                spec + "'");
  auto integer = [](const std::string& t, long long* v) {
    if (t.empty() || t.find_first_not_of("0123456789") != std::string::npos) return false;
    try {
      size_t used = 0;
      *v = std::stoll(t, &used);
      return used == t.size();
    } catch (const std::exception&) {
      return false;
    }
  };
  auto index = [&](const std::string& t, size_t def) -> size_t {
    if (t.empty()) return def;
    long long v = 0;
    if (!integer(t, &v))
      throw Error("--frames: expected non-negative frame indices A:B, found '" + spec + "'");
    return static_cast<size_t>(v);
  };
  const size_t a = index(parts[0], 0);
  const size_t b = std::min(index(parts[1], n), n);
  size_t step = 1;
  if (parts.size() == 3) {
    long long v = 0;
    if (!integer(parts[2], &v) || v < 1)
      throw Error("--frames: expected a step S >= 1 in A:B:S, found '" + parts[2] + "'");
    step = static_cast<size_t>(v);
  }
  if (a >= b)
    throw Error("--frames: range '" + spec + "' selects no frame of the " + std::to_string(n) +
                " in the dataset");
  for (size_t i = a; i < b; i += step) frames.push_back(i);
  return frames;
}

// ---- RunWriter -----------------------------------------------------------------------------

RunWriter::RunWriter(const fs::path& dir) : dir_(dir) {}

RunWriter::~RunWriter() { stop_writing(); }

size_t RunWriter::cloud_points() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return cloud_points_;
}

void RunWriter::start() {
  std::error_code ec;
  fs::create_directories(dir_ / "keyframes", ec);
  if (ec) throw Error(dir_.string() + ": cannot create the output folder: " + ec.message());
  // Files of an earlier run into the same folder would be read as this run's (a trajectory
  // longer than this one, keyframe maps, an old eval.json): remove them, and only them.
  size_t stale = 0;
  auto remove = [&](const fs::path& p) {
    if (!fs::is_regular_file(fs::symlink_status(p)) && !fs::is_symlink(fs::symlink_status(p))) return;
    if (!fs::remove(p, ec) || ec)
      throw Error(p.string() + ": cannot remove this file of an earlier run: " + ec.message());
    ++stale;
  };
  for (const auto& name : run_output_files()) remove(dir_ / name);
  std::vector<fs::path> maps;
  for (const auto& entry : fs::directory_iterator(dir_ / "keyframes", ec))
    if (is_keyframe_output(entry.path().filename().string())) maps.push_back(entry.path());
  if (ec) throw Error((dir_ / "keyframes").string() + ": cannot list: " + ec.message());
  for (const auto& p : maps) remove(p);
  if (stale > 0)
    std::cerr << "note: removed " << stale << " file(s) of an earlier run from " << dir_.string()
              << "\n";

  tum_.open(dir_ / "trajectory_tum.txt");
  tum_.write(kTumHeader);
  tum_.flush();
  kitti_.open(dir_ / "trajectory_kitti.txt");
  params_.open(dir_ / "rig_params.csv");
  frames_jsonl_.open(dir_ / "frames.jsonl");
  cloud_.open(dir_ / "cloud.ply");
  cloud_.write("ply\nformat binary_little_endian 1.0\n"
               "comment flexvo semi-dense keyframe points (world frame)\nelement vertex ");
  cloud_count_offset_ = cloud_.tell();
  cloud_.write(padded_count(0) +
               "\nproperty float x\nproperty float y\nproperty float z\n"
               "property uchar intensity\nend_header\n");
  cloud_.flush();
  // The pinhole rig the keyframe maps and the cloud refer to: `flexvo view` draws its cameras.
  // (A writer without a rig, as in the host tests of the other files, writes none.)
  if (rig_.num_cameras() > 0) save_rig(rig_, dir_ / "run_rig.yaml");
  started_ = true;
  write_summary(false, nullptr);
  if (background_) writer_thread_ = std::thread(&RunWriter::write_loop, this);
}

void RunWriter::rethrow_pending() {
  std::exception_ptr e;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    e = pending_;
  }
  if (e) {
    failed_ = true;
    std::rethrow_exception(e);
  }
}

void RunWriter::write_loop() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    changed_.wait(lock, [&] { return stop_ || !queue_.empty(); });
    if (queue_.empty()) return;  // stopped, and every queued keyframe written
    KeyframeEvent e = std::move(queue_.front());
    queue_.pop_front();
    write_counted(lock, e);
  }
}

void RunWriter::write_counted(std::unique_lock<std::mutex>& lock, const KeyframeEvent& e) {
  writing_ = true;
  const size_t from = cloud_points_;
  lock.unlock();
  std::exception_ptr failure;
  size_t to = from;
  try {
    to = write_keyframe(e);
    if (on_written_) on_written_(e, from, to);
  } catch (...) {
    failure = std::current_exception();
  }
  lock.lock();
  writing_ = false;
  if (failure) {
    // The first failure is the one reported; nothing after it is written.
    if (!pending_) pending_ = failure;
    queue_.clear();
  } else {
    cloud_points_ = to;
    ++keyframes_written_;
  }
  changed_.notify_all();
}

void RunWriter::stop_writing() noexcept {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  if (writer_thread_.joinable()) writer_thread_.join();
}

void RunWriter::flush() {
  {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [&] { return (queue_.empty() && !writing_) || pending_; });
  }
  rethrow_pending();
}

void RunWriter::write_param_header(const OdometryResult& first) {
  with_sigma_ = first.rig_params_sigma.size() > 0 &&
                first.rig_params_sigma.size() == static_cast<Eigen::Index>(param_names_.size());
  std::string header = "timestamp";
  for (const auto& n : param_names_) header += "," + n;
  if (with_sigma_)
    for (const auto& n : param_names_) header += "," + n + "_sigma";
  params_.write(header + "\n");
  param_header_ = true;
}

void RunWriter::write_pose(const RevisedEstimate& e) {
  const Eigen::Isometry3d T = world_from_start_ * e.world_from_rig;
  tum_.write(tum_pose_line({e.timestamp_ns, T}));
  tum_.flush();
  kitti_.write(kitti_pose_line(T));
  kitti_.flush();

  std::string row = format_seconds(e.timestamp_ns);
  char buf[64];
  for (Eigen::Index i = 0; i < e.rig_params.size(); ++i) {
    std::snprintf(buf, sizeof(buf), ",%.9g", e.rig_params[i] * kRadToDeg);
    row += buf;
  }
  if (with_sigma_) {
    const bool have = e.rig_params_sigma.size() == static_cast<Eigen::Index>(param_names_.size());
    for (size_t i = 0; i < param_names_.size(); ++i) {
      if (have) {
        std::snprintf(buf, sizeof(buf), ",%.6g", e.rig_params_sigma[i] * kRadToDeg);
        row += buf;
      } else {
        row += ",";  // this frame has no posterior (e.g. a re-initialisation)
      }
    }
  }
  params_.write(row + "\n");
  params_.flush();
}

void RunWriter::write_held() {
  for (const auto& h : held_) write_pose(h.estimate);
  held_.clear();
}

void RunWriter::add_frame(int index, const OdometryResult& r) {
  rethrow_pending();
  try {
    if (!param_header_) write_param_header(r);
    // Provisional frames' lines wait for the frame that revises or confirms them; every line
    // goes out in time order.
    for (const auto& rv : r.revised)
      for (auto& h : held_)
        if (h.estimate.timestamp_ns == rv.timestamp_ns) h = {rv, true};
    while (!held_.empty() && held_.front().final) {
      write_pose(held_.front().estimate);
      held_.pop_front();
    }
    RevisedEstimate own;
    own.timestamp_ns = r.timestamp_ns;
    own.world_from_rig = r.world_from_rig;
    own.rig_params = r.rig_params;
    own.rig_params_sigma = r.rig_params_sigma;
    if (r.provisional) {
      held_.push_back({own, false});
    } else {
      write_held();  // (none: the odometry lists every provisional frame before such a result)
      write_pose(own);
    }

    nlohmann::json j;
    j["frame"] = index;
    j["timestamp"] = double(r.timestamp_ns) * 1e-9;
    j["status"] = odometry_status_name(r.status);
    j["keyframe"] = r.is_keyframe;
    j["keyframe_id"] = r.keyframe_id;
    j["iterations"] = r.iterations;
    j["residual_rms"] = r.residual_rms;
    j["valid_share"] = r.valid_share;
    if (r.provisional) j["provisional"] = true;
    if (!r.revised.empty()) {
      int changed = 0;
      for (const auto& rv : r.revised) changed += rv.changed;
      j["revised_frames"] = changed;
    }
    j["ms"] = r.times.ms;
    j["ms"]["total"] = r.total_ms;
    j["rss_mib"] = resident_mib();
    j["counters"] = nlohmann::json::object();
    for (const auto& [k, v] : r.counters) j["counters"][k] = v;
    if (live_) {
      j["dropped"] = {{"queue_full", frame_queue_full_}, {"unpaired", frame_unpaired_}};
      queue_full_ += frame_queue_full_;
      unpaired_ += frame_unpaired_;
      frame_queue_full_ = frame_unpaired_ = 0;
    }
    frames_jsonl_.write(j.dump() + "\n");
    frames_jsonl_.flush();

    ++frames_;
    keyframes_ += r.is_keyframe;
    lost_ += r.status == OdometryStatus::kLost;
    reinit_ += r.status == OdometryStatus::kReinitialised;
    weak_ += r.status == OdometryStatus::kWeak;
    total_ms_.push_back(r.total_ms);
    for (const auto& [k, v] : r.times.ms) stage_ms_[k].push_back(v);
    for (const auto& [k, v] : r.counters) counters_total_[k] += v;
    if (frames_ == 1 || r.is_keyframe || ++since_summary_ >= kSummaryEveryFrames) {
      write_summary(false, nullptr);
      since_summary_ = 0;
    }
  } catch (...) {
    failed_ = true;
    throw;
  }
}

void RunWriter::on_keyframe(const KeyframeEvent& e) {
  // Called from inside Odometry::track: a failure waits for add_frame, flush or finish, so
  // that it is not thrown through the pipeline.
  if (failed_ || !started_ || finished_) return;
  std::unique_lock<std::mutex> lock(mutex_);
  if (!background_) {
    if (!pending_) write_counted(lock, e);
    return;
  }
  // What the files need, for the writer's thread; the maps are shared, not copied
  // (OdometryObserver's contract).
  KeyframeEvent copy = e;
  copy.variance.clear();
  changed_.wait(lock, [&] { return queue_.size() < kKeyframesQueued || pending_; });
  if (pending_) return;
  queue_.push_back(std::move(copy));
  changed_.notify_all();
}

void RunWriter::set_cloud_step(int step) {
  if (step < 1) throw Error("--cloud-step: expected an integer >= 1, found " + std::to_string(step));
  cloud_step_ = step;
}

size_t RunWriter::write_keyframe(const KeyframeEvent& e) {
  size_t points = cloud_points_;  // only this thread changes it
  const Eigen::Isometry3d world_from_rig = world_from_start_ * e.world_from_rig;
  std::string vertices;
  for (int c = 0; c < rig_.num_cameras(); ++c) {
    const std::string stem = frame_name(e.frame_index) + "_cam" + std::to_string(c);
    write_file_atomic(dir_ / "keyframes" / (stem + "_invdepth.pfm"), encode_pfm(e.inverse_depth[c]));
    const std::vector<uint8_t> png = image_file::encode_png(preview(e.inverse_depth[c]), 1);
    write_file_atomic(dir_ / "keyframes" / (stem + "_invdepth.png"),
                      std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
    const auto& cam = rig_.cameras[c];
    const Eigen::Isometry3d world_from_cam = world_from_rig * e.cam_from_rig[c].inverse();
    const cv::Mat& d = e.inverse_depth[c];
    for (int y = 0; y < d.rows; y += cloud_step_)
      for (int x = 0; x < d.cols; x += cloud_step_) {
        const float v = d.at<float>(y, x);
        if (!(std::isfinite(v) && v > 0)) continue;
        const double z = 1.0 / v;
        const Eigen::Vector3d p = world_from_cam * Eigen::Vector3d((x - cam.cx) / cam.fx * z,
                                                                   (y - cam.cy) / cam.fy * z, z);
        const float xyz[3] = {float(p.x()), float(p.y()), float(p.z())};
        vertices.append(reinterpret_cast<const char*>(xyz), sizeof(xyz));
        vertices.push_back(static_cast<char>(e.images[c].at<uint8_t>(y, x)));
        ++points;
      }
  }
  // Points first, then the count that makes them visible: a kill in between leaves a valid
  // file with a few trailing bytes.
  cloud_.write(vertices);
  cloud_.flush();
  cloud_.write_at(cloud_count_offset_, padded_count(points));
  cloud_.flush();
  return points;
}

void RunWriter::write_summary(bool complete, const std::string* stopped) {
  nlohmann::json s;
  s["complete"] = complete;
  // null while the run goes on: a summary that stays so belongs to a killed run.
  s["stopped"] = stopped ? nlohmann::json(*stopped) : nlohmann::json(nullptr);
  s["frames"] = frames_;
  // A live run without --frames has no planned count.
  s["frames_planned"] =
      live_ && frames_planned_ == 0 ? nlohmann::json(nullptr) : nlohmann::json(frames_planned_);
  s["keyframes"] = keyframes_;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    s["keyframes_written"] = keyframes_written_;
    s["cloud_points"] = cloud_points_;
  }
  s["cloud_step"] = cloud_step_;
  s["lost"] = lost_ + reinit_;
  s["reinitialised"] = reinit_;
  s["weak"] = weak_;
  s["device"] = device_;
  s["rig_model"] = rig_model_;
  s["rig_params"] = param_names_;
  s["peak_rss_mib"] = peak_resident_mib();
  s["validation_messages"] =
      validation_count_ ? nlohmann::json(validation_count_()) : nlohmann::json(nullptr);
  const auto t = stats_of(total_ms_);
  s["ms_per_frame"] = {{"median", t.median}, {"p95", t.p95}};
  s["ms_per_stage"] = nlohmann::json::object();
  for (const auto& [k, v] : stage_ms_) {
    const auto st = stats_of(v);
    s["ms_per_stage"][k] = {{"median", st.median}, {"p95", st.p95}};
  }
  s["counters_total"] = nlohmann::json::object();
  for (const auto& [k, v] : counters_total_) s["counters_total"][k] = v;
  if (live_) {
    s["dropped"] = {{"queue_full", queue_full_}, {"unpaired", unpaired_}};
    s["cameras"] = nlohmann::json::array();
    for (size_t c = 0; c < cam_captured_.size(); ++c) {
      s["cameras"].push_back({{"captured", cam_captured_[c]},
                              {"queue_full", cam_queue_full_[c]},
                              {"unpaired", cam_unpaired_[c]}});
    }
  }
  write_file_atomic(dir_ / "summary.json", s.dump(2) + "\n");
}

void RunWriter::set_drop_totals(const std::vector<int64_t>& queue_full,
                                const std::vector<int64_t>& unpaired,
                                const std::vector<int64_t>& captured) {
  cam_queue_full_ = queue_full;
  cam_unpaired_ = unpaired;
  cam_captured_ = captured;
  cam_queue_full_.resize(captured.size(), 0);
  cam_unpaired_.resize(captured.size(), 0);
  queue_full_ = unpaired_ = 0;
  for (int64_t v : queue_full) queue_full_ += v;
  for (int64_t v : unpaired) unpaired_ += v;
}

void RunWriter::finish(const std::string& stopped) {
  if (!started_ || finished_) return;
  flush();
  stop_writing();
  rethrow_pending();
  try {
    if (!param_header_) write_param_header(OdometryResult{});
    write_held();  // the run ended before the frames that would have revised them
    for (OutputFile* f : {&tum_, &kitti_, &params_, &frames_jsonl_, &cloud_}) f->close();
    write_summary(stopped == "finished", &stopped);
  } catch (...) {
    failed_ = true;
    throw;
  }
  finished_ = true;
}

void RunWriter::abandon(const std::string& message) noexcept {
  if (!started_ || finished_) return;
  // The keyframes finished before the error are written (or their failure is dropped).
  stop_writing();
  finished_ = true;
  try {
    write_held();
  } catch (...) {
  }
  try {
    const std::string stopped = "error: " + message;
    write_summary(false, &stopped);
  } catch (...) {
    // The first failure is the one the caller reports.
  }
}

Progress::Progress(size_t total, bool terminal, bool quiet)
    : total_(total), terminal_(terminal), quiet_(quiet), start_ms_(now_ms()) {}

void Progress::update(size_t done, const char* status) {
  ++statuses_[status];
  if (quiet_) return;
  const double t = now_ms();
  const bool last = done == total_;
  if (!terminal_ && !last && t - last_ms_ < 5000) return;
  if (terminal_ && !last && t - last_ms_ < 100) return;
  last_ms_ = t;
  const double fps = done / std::max(1e-3, (t - start_ms_) / 1000.0);
  const double eta = fps > 0 ? (total_ - done) / fps : 0;
  if (total_ == 0) {
    if (terminal_)
      std::fprintf(stderr, "\rframe %zu  %.1f fps  %-14s %s  ", done, fps, status, note_.c_str());
    else
      std::fprintf(stderr, "frame %zu  %.1f fps  status %s  %s\n", done, fps, status,
                   note_.c_str());
  } else if (terminal_) {
    const int width = 30;
    const int filled = int(width * double(done) / std::max<size_t>(1, total_));
    std::fprintf(stderr, "\r[%.*s%*s] %zu/%zu  %.1f fps  ETA %.0f s  %-14s", filled,
                 "##############################", width - filled, "", done, total_, fps, eta,
                 status);
  } else {
    std::fprintf(stderr, "frame %zu/%zu  %.1f fps  ETA %.0f s  status %s\n", done, total_, fps, eta,
                 status);
  }
  std::fflush(stderr);
}

void Progress::done() {
  if (quiet_) return;
  if (terminal_) std::fprintf(stderr, "\n");
  std::string line;
  for (const auto& [k, v] : statuses_) line += (line.empty() ? "" : ", ") + k + " " + std::to_string(v);
  std::fprintf(stderr, "statuses: %s\n", line.c_str());
}

}  // namespace flexvo::cli
