// The viewer's document of a run folder (see run_view.h).
#include "tools/view/run_view.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>

#include "runtime/error.h"
#include "vo/io/dataset.h"
#include "vo/io/pfm.h"

namespace flexvo::view {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr double kDegToRad = M_PI / 180.0;
constexpr size_t kPointBytes = 13;  // float x, y, z + uchar intensity (tools/run_outputs.cpp)

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot read (missing or unreadable)");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The file's lines; in a live run a last line without its newline is still being written.
std::vector<std::string> lines_of(const std::string& text, bool live) {
  std::vector<std::string> lines;
  size_t b = 0;
  while (b < text.size()) {
    const size_t e = text.find('\n', b);
    if (e == std::string::npos) {
      if (!live) lines.push_back(text.substr(b));
      break;
    }
    lines.push_back(text.substr(b, e - b));
    b = e + 1;
  }
  return lines;
}

std::string at(const fs::path& path, size_t line) {
  return path.string() + ":" + std::to_string(line);
}

double number(const std::string& token, const std::string& where) {
  char* end = nullptr;
  const double v = std::strtod(token.c_str(), &end);
  if (token.empty() || end != token.c_str() + token.size() || !std::isfinite(v))
    throw Error(where + ": expected a number, found '" + token.substr(0, 40) + "'");
  return v;
}

struct TumPose {
  double t;
  Eigen::Isometry3d T;
};

std::vector<TumPose> read_tum(const fs::path& path, bool live) {
  std::vector<TumPose> poses;
  const auto lines = lines_of(read_text(path), live);
  for (size_t i = 0; i < lines.size(); ++i) {
    if (lines[i].empty() || lines[i][0] == '#') continue;
    std::istringstream in(lines[i]);
    std::vector<std::string> tok;
    for (std::string t; in >> t;) tok.push_back(t);
    if (tok.size() != 8)
      throw Error(at(path, i + 1) + ": expected 'timestamp tx ty tz qx qy qz qw', found " +
                  std::to_string(tok.size()) + " value(s)");
    double v[8];
    for (int k = 0; k < 8; ++k) v[k] = number(tok[k], at(path, i + 1));
    Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (q.norm() < 1e-6) throw Error(at(path, i + 1) + ": the quaternion is zero");
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = q.normalized().toRotationMatrix();
    T.translation() = Eigen::Vector3d(v[1], v[2], v[3]);
    poses.push_back({v[0], T});
  }
  return poses;
}

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  size_t b = 0;
  while (true) {
    const size_t e = line.find(',', b);
    out.push_back(line.substr(b, e == std::string::npos ? std::string::npos : e - b));
    if (e == std::string::npos) return out;
    b = e + 1;
  }
}

struct Params {
  std::vector<std::string> names;
  bool with_sigma = false;
  std::vector<std::vector<double>> values;          // degrees
  std::vector<std::vector<double>> sigma;           // degrees; empty for a row without
};

Params read_params(const fs::path& path, bool live) {
  Params p;
  const auto lines = lines_of(read_text(path), live);
  if (lines.empty()) {
    if (live) return p;
    throw Error(path.string() + ": empty (expected the header 'timestamp,<parameter names>')");
  }
  const auto header = split_csv(lines[0]);
  if (header[0] != "timestamp")
    throw Error(at(path, 1) + ": expected the header 'timestamp,<parameter names>', found '" +
                lines[0].substr(0, 60) + "'");
  std::vector<std::string> cols(header.begin() + 1, header.end());
  if (cols.size() == 1 && cols[0].empty()) cols.clear();
  size_t k = cols.size();
  if (k % 2 == 0 && k > 0) {
    bool sig = true;
    for (size_t i = 0; i < k / 2; ++i) sig &= cols[k / 2 + i] == cols[i] + "_sigma";
    if (sig) {
      p.with_sigma = true;
      k /= 2;
    }
  }
  p.names.assign(cols.begin(), cols.begin() + k);
  const size_t expected = 1 + k * (p.with_sigma ? 2 : 1);
  for (size_t i = 1; i < lines.size(); ++i) {
    const auto tok = split_csv(lines[i]);
    if (tok.size() != expected)
      throw Error(at(path, i + 1) + ": expected " + std::to_string(expected) +
                  " comma-separated values, found " + std::to_string(tok.size()));
    std::vector<double> v, s;
    for (size_t j = 0; j < k; ++j) v.push_back(number(tok[1 + j], at(path, i + 1)));
    if (p.with_sigma && !tok[1 + k].empty())
      for (size_t j = 0; j < k; ++j) s.push_back(number(tok[1 + k + j], at(path, i + 1)));
    p.values.push_back(std::move(v));
    p.sigma.push_back(std::move(s));
  }
  return p;
}

std::vector<json> read_frames(const fs::path& path, bool live) {
  std::vector<json> frames;
  const auto lines = lines_of(read_text(path), live);
  for (size_t i = 0; i < lines.size(); ++i) {
    json j;
    try {
      j = json::parse(lines[i]);
    } catch (const json::exception& e) {
      throw Error(at(path, i + 1) + ": not valid JSON (" + e.what() + ")");
    }
    for (const char* field : {"frame", "status", "keyframe", "timestamp"})
      if (!j.is_object() || !j.contains(field))
        throw Error(at(path, i + 1) + ": expected a field \"" + field + "\"");
    if (!j["frame"].is_number_integer() || j["frame"].get<long long>() < 0)
      throw Error(at(path, i + 1) + ": \"frame\": expected a frame index >= 0");
    frames.push_back(std::move(j));
  }
  return frames;
}

struct CloudFile {
  size_t count = 0;
  size_t data_offset = 0;
};

CloudFile read_cloud_header(const fs::path& path, std::ifstream& in) {
  in.open(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot read (missing or unreadable)");
  CloudFile c;
  std::string line, header;
  bool vertex = false, end = false;
  for (int n = 0; n < 32 && std::getline(in, line); ++n) {
    header += line + "\n";
    if (n == 0 && line != "ply") break;
    if (line.rfind("element vertex ", 0) == 0) {
      try {
        c.count = std::stoull(line.substr(15));
        vertex = true;
      } catch (const std::exception&) {
        break;
      }
    }
    if (line == "end_header") {
      end = true;
      break;
    }
  }
  const bool layout = header.find("format binary_little_endian 1.0\n") != std::string::npos &&
                      header.find("property float x\nproperty float y\nproperty float z\n"
                                  "property uchar intensity\nend_header\n") != std::string::npos;
  if (!vertex || !end || !layout)
    throw Error(path.string() +
                ": not a cloud.ply of flexvo run (expected a binary PLY with float x, y, z and "
                "uchar intensity)");
  c.data_offset = size_t(in.tellg());
  in.seekg(0, std::ios::end);
  const size_t bytes = size_t(in.tellg()) - c.data_offset;
  if (bytes < c.count * kPointBytes)
    throw Error(path.string() + ": truncated: the header counts " + std::to_string(c.count) +
                " points, the file holds " + std::to_string(bytes / kPointBytes));
  return c;
}

std::string cloud_range(const fs::path& path, std::ifstream& in, const CloudFile& c, size_t begin,
                        size_t end) {
  end = std::min(end, c.count);
  begin = std::min(begin, end);
  const size_t n = end - begin;
  std::string raw(n * kPointBytes, '\0');
  in.clear();
  in.seekg(std::streamoff(c.data_offset + begin * kPointBytes));
  if (!in.read(raw.data(), std::streamsize(raw.size())))
    throw Error(path.string() + ": cannot read its points");
  std::string out(n * kPointBytes, '\0');
  for (size_t i = 0; i < n; ++i) {
    std::memcpy(&out[i * 12], &raw[i * kPointBytes], 12);
    out[n * 12 + i] = raw[i * kPointBytes + 12];
  }
  return out;
}

// Pixels with depth on the grid cloud.ply takes (every step-th pixel of every step-th row).
int64_t pixels_with_depth(const cv::Mat& d, int step) {
  int64_t n = 0;
  for (int y = 0; y < d.rows; y += step)
    for (int x = 0; x < d.cols; x += step) {
      const float v = d.at<float>(y, x);
      n += std::isfinite(v) && v > 0;
    }
  return n;
}

std::string frame_name(long long index) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%06lld", index);
  return buf;
}

}  // namespace

std::string base64(std::string_view bytes) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const uint32_t v = uint32_t(uint8_t(bytes[i])) << 16 | uint32_t(uint8_t(bytes[i + 1])) << 8 |
                       uint8_t(bytes[i + 2]);
    out += k[v >> 18];
    out += k[(v >> 12) & 63];
    out += k[(v >> 6) & 63];
    out += k[v & 63];
  }
  if (i < bytes.size()) {
    uint32_t v = uint32_t(uint8_t(bytes[i])) << 16;
    if (i + 1 < bytes.size()) v |= uint32_t(uint8_t(bytes[i + 1])) << 8;
    out += k[v >> 18];
    out += k[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? k[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

json pose_json(const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.rotation());
  const Eigen::Vector3d t = T.translation();
  return json::array({t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()});
}

json cameras_json(const Rig& rig, const RigModel& model, const Eigen::VectorXd& params) {
  json cams = json::array();
  for (int c = 0; c < rig.num_cameras(); ++c)
    cams.push_back({{"rest", pose_json(rig.cameras[c].rig_from_cam)},
                    {"est", pose_json(model.cam_from_rig(c, params).inverse())}});
  return cams;
}

std::string read_cloud_range(const fs::path& cloud_ply, size_t begin, size_t end) {
  std::ifstream in;
  const CloudFile c = read_cloud_header(cloud_ply, in);
  return cloud_range(cloud_ply, in, c, begin, end);
}

json load_run(const fs::path& dir, const LoadOptions& o) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw Error(dir.string() + (fs::exists(dir, ec) ? ": not a folder (expected the --out folder of flexvo run)"
                                                    : ": no such run folder"));
  const bool live = o.live;
  json doc;
  doc["name"] = dir.filename().empty() ? dir.parent_path().filename().string()
                                       : dir.filename().string();
  doc["live"] = live;

  json summary = nullptr;
  const fs::path summary_path = dir / "summary.json";
  if (!live || fs::exists(summary_path, ec)) {
    try {
      summary = json::parse(read_text(summary_path));
    } catch (const json::exception& e) {
      throw Error(summary_path.string() + ": not valid JSON (" + e.what() + ")");
    }
    if (!summary.is_object() || !summary.contains("rig_model") || !summary["rig_model"].is_string())
      throw Error(summary_path.string() + ": expected a string field \"rig_model\"");
  }
  doc["summary"] = summary;

  const auto poses = read_tum(dir / "trajectory_tum.txt", live);
  const auto frames = read_frames(dir / "frames.jsonl", live);
  const Params params = read_params(dir / "rig_params.csv", live);
  size_t n = std::min({poses.size(), frames.size(), params.values.size()});
  if (!live && (poses.size() != n || frames.size() != n || params.values.size() != n))
    throw Error(dir.string() + ": trajectory_tum.txt holds " + std::to_string(poses.size()) +
                " poses, frames.jsonl " + std::to_string(frames.size()) + " frames, rig_params.csv " +
                std::to_string(params.values.size()) + " rows (files of different runs?)");

  // The rig as the run used it; a run of an older flexvo has none, then the dataset's.
  Rig rig;
  const fs::path rig_path = dir / "run_rig.yaml";
  if (fs::exists(rig_path, ec) || !o.dataset) {
    if (!fs::exists(rig_path, ec))
      throw Error(rig_path.string() + ": cannot read (missing or unreadable; for a run of an older "
                                      "flexvo give --dataset for the rig)");
    rig = load_rig(rig_path, RigFormat::kFlexvo);
  } else {
    rig = o.dataset->rig();
  }
  const std::string model_name = summary.is_object() ? summary["rig_model"].get<std::string>()
                                                     : std::string("rigid");
  std::unique_ptr<RigModel> model;
  try {
    model = make_rig_model(model_name, rig);
  } catch (const Error& e) {
    throw Error(summary_path.string() + ": rig_model: " + e.what());
  }
  if (n > 0 && params.names.size() != size_t(model->num_params()))
    throw Error((dir / "rig_params.csv").string() + ": expected the " +
                std::to_string(model->num_params()) + " parameter(s) of the rig model " +
                model_name + ", found " + std::to_string(params.names.size()));
  doc["param_names"] = params.names;
  doc["has_sigma"] = params.with_sigma;
  json cams = json::array();
  for (const auto& c : rig.cameras)
    cams.push_back({{"name", c.name}, {"width", c.width}, {"height", c.height}, {"fx", c.fx},
                    {"fy", c.fy}, {"cx", c.cx}, {"cy", c.cy}});
  doc["rig"] = {{"model", model_name}, {"cameras", cams}};

  auto params_rad = [&](size_t i) {
    Eigen::VectorXd v(model->num_params());
    for (Eigen::Index k = 0; k < v.size(); ++k) v[k] = params.values[i][k] * kDegToRad;
    return v;
  };

  json jf = json::array();
  std::map<long long, size_t> row_of_frame;
  for (size_t i = 0; i < n; ++i) {
    const json& f = frames[i];
    json r;
    r["frame"] = f["frame"];
    r["t"] = f["timestamp"];
    r["status"] = f["status"];
    r["keyframe"] = f["keyframe"];
    r["ms"] = f.contains("ms") && f["ms"].contains("total") ? f["ms"]["total"] : json(nullptr);
    for (const char* k : {"iterations", "residual_rms", "valid_share"})
      r[k] = f.contains(k) ? f[k] : json(nullptr);
    r["p"] = pose_json(poses[i].T);
    r["params"] = params.values[i];
    r["sigma"] = params.sigma[i].empty() ? json(nullptr) : json(params.sigma[i]);
    row_of_frame[f["frame"].get<long long>()] = i;
    jf.push_back(std::move(r));
  }
  doc["frames"] = std::move(jf);

  json gt = nullptr;
  if (o.dataset) {
    if (!o.dataset->has_gt_poses())
      throw Error("--dataset: " + o.dataset->root().string() + " has no ground-truth poses");
    gt = json::array();
    for (size_t i = 0; i < n; ++i) {
      const long long f = frames[i]["frame"].get<long long>();
      if (size_t(f) >= o.dataset->size())
        throw Error("--dataset: the run has frame " + std::to_string(f) + ", the dataset " +
                    o.dataset->root().string() + " " + std::to_string(o.dataset->size()) +
                    " frames (another dataset?)");
      gt.push_back(pose_json(o.dataset->gt_world_from_rig(size_t(f))));
    }
  }
  doc["gt"] = gt;

  // Keyframes: their maps in keyframes/, in frame order; each one's points follow the earlier
  // ones' in cloud.ply (tools/run_outputs.cpp writes them so).
  // A run with --cloud-step N (summary.json's cloud_step; runs before it have none: 1).
  int cloud_step = 1;
  if (summary.is_object() && summary.contains("cloud_step")) {
    const json& st = summary["cloud_step"];
    if (!st.is_number_integer() || st.get<int64_t>() < 1 || st.get<int64_t>() > 1000000)
      throw Error(summary_path.string() + ": cloud_step: expected an integer >= 1, found " +
                  st.dump());
    cloud_step = int(st.get<int64_t>());
  }
  std::ifstream cloud_in;
  const fs::path cloud_path = dir / "cloud.ply";
  const CloudFile cloud = read_cloud_header(cloud_path, cloud_in);
  std::vector<long long> kf_frames;
  const std::string suffix = "_cam0_invdepth.pfm";
  for (const auto& e : fs::directory_iterator(dir / "keyframes", ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() == 6 + suffix.size() && name.ends_with(suffix) &&
        name.find_first_not_of("0123456789") == 6)
      kf_frames.push_back(std::stoll(name.substr(0, 6)));
  }
  if (ec) throw Error((dir / "keyframes").string() + ": cannot list: " + ec.message());
  std::sort(kf_frames.begin(), kf_frames.end());
  json kfs = json::array();
  size_t points = 0;
  for (long long f : kf_frames) {
    const auto row = row_of_frame.find(f);
    if (row == row_of_frame.end()) {
      if (live) continue;  // its frame line is not written yet
      throw Error((dir / "keyframes" / (frame_name(f) + suffix)).string() +
                  ": a keyframe of frame " + std::to_string(f) +
                  ", which frames.jsonl does not hold (files of different runs?)");
    }
    json k;
    k["frame"] = f;
    k["p"] = pose_json(poses[row->second].T);
    k["cams"] = cameras_json(rig, *model, params_rad(row->second));
    int64_t with_depth = 0;
    json images = json::array();
    bool complete = true;
    for (int c = 0; c < rig.num_cameras(); ++c) {
      const std::string stem = frame_name(f) + "_cam" + std::to_string(c) + "_invdepth";
      const fs::path pfm = dir / "keyframes" / (stem + ".pfm");
      const fs::path png = dir / "keyframes" / (stem + ".png");
      if (live && !(fs::exists(pfm, ec) && fs::exists(png, ec))) {
        complete = false;
        break;
      }
      with_depth += pixels_with_depth(read_pfm(pfm), cloud_step);
      images.push_back(o.inline_data ? "data:image/png;base64," + base64(read_text(png))
                                     : "api/file/keyframes/" + stem + ".png");
    }
    if (!complete) break;
    const size_t begin = std::min(points, cloud.count);
    points += size_t(with_depth);
    k["points"] = {begin, std::min(points, cloud.count)};
    k["images"] = std::move(images);
    kfs.push_back(std::move(k));
  }
  const bool complete_run = summary.is_object() && summary.value("complete", false);
  if (!live && complete_run && points != cloud.count)
    throw Error(cloud_path.string() + ": holds " + std::to_string(cloud.count) +
                " points, the keyframe maps in keyframes/ " + std::to_string(points) +
                " (files of different runs?)");
  doc["keyframes"] = std::move(kfs);
  doc["cloud"] = {{"count", cloud.count}};
  if (o.inline_data)
    doc["cloud"]["data"] = base64(cloud_range(cloud_path, cloud_in, cloud, 0, cloud.count));
  return doc;
}

}  // namespace flexvo::view
