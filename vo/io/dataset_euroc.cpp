// Reader of the EuRoC ASL layout (mav0/camK/{sensor.yaml,data.csv,data/}, optional ground truth).
#include <cstdlib>
#include <fstream>
#include <utility>

#include "runtime/error.h"
#include "vo/io/dataset_internal.h"

namespace fs = std::filesystem;

namespace flexvo::dataset_detail {
namespace {

// EuRoC ASL: mav0/camK/{sensor.yaml,data.csv,data/}; bundles matched by timestamp.
class EurocDataset final : public ImageDataset {
 public:
  EurocDataset(const fs::path& root, const DatasetOptions& options) {
    const auto warn = warner(options);
    root_ = root;
    format_ = DatasetFormat::kEuroc;
    require_dir(root, "EuRoC dataset");
    const fs::path mav = fs::is_directory(root / "mav0") ? root / "mav0" : root;
    require_dir(mav / "cam0", "EuRoC camera 0");
    std::vector<fs::path> sensors;
    std::vector<std::vector<std::pair<int64_t, fs::path>>> lists;
    for (int c = 0; fs::is_directory(mav / ("cam" + std::to_string(c))); ++c) {
      const fs::path dir = mav / ("cam" + std::to_string(c));
      require_file(dir / "sensor.yaml", "EuRoC camera calibration");
      sensors.push_back(dir / "sensor.yaml");
      lists.push_back(read_csv(dir));
    }
    rig_ = load_rig(sensors, RigFormat::kEuroc);
    if (rig_.num_cameras() != static_cast<int>(lists.size())) {
      throw Error(mav.string() + ": mismatched camera counts: " + std::to_string(lists.size()) +
                  " camera folders, calibration gives " + std::to_string(rig_.num_cameras()));
    }
    // Bundles: every cam0 image with a partner within max_time_diff in every other camera.
    std::vector<size_t> cursor(lists.size(), 0);
    std::vector<size_t> used(lists.size(), 0);
    for (const auto& [t0, path0] : lists[0]) {
      std::vector<fs::path> bundle = {path0};
      for (size_t c = 1; c < lists.size(); ++c) {
        auto& l = lists[c];
        size_t& k = cursor[c];
        while (k < l.size() && l[k].first < t0 - options.max_time_diff_ns) ++k;
        if (k < l.size() && std::llabs(l[k].first - t0) <= options.max_time_diff_ns)
          bundle.push_back(l[k].second);
        else
          break;
      }
      if (bundle.size() != lists.size()) continue;
      for (size_t c = 0; c < lists.size(); ++c) {
        ++used[c];
        if (c > 0) ++cursor[c];
      }
      times_.push_back(t0);
      files_.push_back(std::move(bundle));
    }
    size_t dropped = 0;
    std::string per_cam;
    for (size_t c = 0; c < lists.size(); ++c) {
      dropped += lists[c].size() - used[c];
      per_cam += (c ? ", cam" : "cam") + std::to_string(c) + ": " +
                 std::to_string(lists[c].size() - used[c]);
    }
    if (dropped > 0) {
      warn(mav.string() + ": dropped " + std::to_string(dropped) +
           " images without a partner in every camera (" + per_cam + ")");
    }
    check_not_empty();
    for (const auto& bundle : files_)
      for (const auto& p : bundle)
        if (!fs::exists(p)) throw Error(p.string() + ": missing image (listed in data.csv)");
    if (!options.gt_poses.empty())
      load_gt(options.gt_poses, warn);
    else if (fs::exists(root / "groundtruth_tum.txt"))
      load_gt(root / "groundtruth_tum.txt", warn);
    else if (fs::exists(mav / "state_groundtruth_estimate0" / "data.csv"))
      load_gt(mav / "state_groundtruth_estimate0" / "data.csv", warn);
  }

 private:
  static std::vector<std::pair<int64_t, fs::path>> read_csv(const fs::path& dir) {
    const fs::path csv = dir / "data.csv";
    std::ifstream in(csv);
    if (!in) throw Error(csv.string() + ": cannot open image list (missing or unreadable)");
    std::vector<std::pair<int64_t, fs::path>> out;
    std::string line;
    for (int n = 1; std::getline(in, line); ++n) {
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.empty() || line[0] == '#') continue;
      const size_t comma = line.find(',');
      const std::string at = csv.string() + ":" + std::to_string(n);
      if (comma == std::string::npos)
        throw Error(at + ": expected 'timestamp_ns,filename', found '" + line + "'");
      char* end = nullptr;
      const std::string ts = line.substr(0, comma);
      const long long t = std::strtoll(ts.c_str(), &end, 10);
      if (end == ts.c_str() || *end != '\0')
        throw Error(at + ": expected a timestamp in ns, found '" + ts + "'");
      std::string name = line.substr(comma + 1);
      name.erase(0, name.find_first_not_of(' '));
      if (!out.empty() && t <= out.back().first) {
        throw Error(at + ": timestamp " + ts + " goes backwards or repeats (previous " +
                    std::to_string(out.back().first) + "; expected increasing timestamps)");
      }
      out.emplace_back(t, dir / "data" / name);
    }
    return out;
  }
};

}  // namespace

std::unique_ptr<Dataset> open_euroc(const fs::path& root, const DatasetOptions& options) {
  return std::make_unique<EurocDataset>(root, options);
}

}  // namespace flexvo::dataset_detail
