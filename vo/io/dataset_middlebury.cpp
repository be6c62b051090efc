// Reader of a Middlebury 2014 stereo pair (im0.png, im1.png, calib.txt, optional disp0GT.pfm).
#include <cmath>
#include <fstream>
#include <limits>

#include "runtime/error.h"
#include "vo/io/dataset_internal.h"
#include "vo/io/pfm.h"

namespace fs = std::filesystem;

namespace flexvo::dataset_detail {
namespace {

// Middlebury 2014: im0.png, im1.png, calib.txt, optional disp0GT.pfm -> inverse depth of cam0.
class MiddleburyDataset final : public ImageDataset {
 public:
  MiddleburyDataset(const fs::path& root, const DatasetOptions&) {
    root_ = root;
    format_ = DatasetFormat::kMiddlebury;
    require_dir(root, "Middlebury dataset");
    require_file(root / "calib.txt", "Middlebury calibration");
    rig_ = load_rig(root / "calib.txt", RigFormat::kMiddlebury);
    if (rig_.num_cameras() != 2) {
      throw Error((root / "calib.txt").string() +
                  ": mismatched camera counts: expected 2 cameras, found " +
                  std::to_string(rig_.num_cameras()));
    }
    require_file(root / "im0.png", "left image");
    require_file(root / "im1.png", "right image");
    times_ = {0};
    files_ = {{root / "im0.png", root / "im1.png"}};
    std::ifstream in(root / "calib.txt");
    std::string line;
    while (std::getline(in, line)) {
      const size_t eq = line.find('=');
      if (eq == std::string::npos) continue;
      const std::string key = line.substr(0, eq);
      if (key == "doffs") doffs_ = std::stod(line.substr(eq + 1));
      if (key == "baseline") baseline_m_ = std::stod(line.substr(eq + 1)) / 1000.0;
    }
    if (!(baseline_m_ > 0))
      throw Error((root / "calib.txt").string() + ": baseline: expected a positive number (mm)");
    has_depth_ = fs::exists(root / "disp0GT.pfm");
  }
  bool has_gt_depth() const override { return has_depth_; }
  cv::Mat gt_inverse_depth(size_t i, int cam) const override {
    if (i != 0 || !has_depth_) return Dataset::gt_inverse_depth(i, cam);
    if (cam != 0) return {};
    const fs::path p = root_ / "disp0GT.pfm";
    cv::Mat d = read_pfm(p);
    if (d.channels() != 1 || d.cols != rig_.cameras[0].width || d.rows != rig_.cameras[0].height) {
      throw Error(p.string() + ": disparity is " + std::to_string(d.cols) + "x" +
                  std::to_string(d.rows) + ", expected " + std::to_string(rig_.cameras[0].width) +
                  "x" + std::to_string(rig_.cameras[0].height));
    }
    // Z = baseline * f / (d + doffs), so 1/Z = (d + doffs) / (baseline * f); inf marks unknown.
    const double scale = 1.0 / (baseline_m_ * rig_.cameras[0].fx);
    cv::Mat inv(d.size(), CV_32FC1);
    for (int y = 0; y < d.rows; ++y)
      for (int x = 0; x < d.cols; ++x) {
        const float v = d.at<float>(y, x);
        inv.at<float>(y, x) = std::isfinite(v) && v + doffs_ > 0
                                  ? static_cast<float>((v + doffs_) * scale)
                                  : std::numeric_limits<float>::quiet_NaN();
      }
    return inv;
  }

 private:
  double doffs_ = 0, baseline_m_ = 0;
  bool has_depth_ = false;
};

}  // namespace

std::unique_ptr<Dataset> open_middlebury(const fs::path& root, const DatasetOptions& options) {
  return std::make_unique<MiddleburyDataset>(root, options);
}

}  // namespace flexvo::dataset_detail
