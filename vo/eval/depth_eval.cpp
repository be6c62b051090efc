// Depth accuracy / coverage / recall against ground truth inverse depth, and its JSON report.
#include "vo/eval/depth_eval.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>

#include "runtime/error.h"

namespace flexvo {
namespace {

// Counts behind the shares, so several maps combine exactly.
struct Counts {
  std::array<size_t, 10> within{};     // estimates within x%
  std::array<size_t, 10> tex_within{}; // textured pixels with an estimate within x%
};

double gradient_magnitude(const cv::Mat& im, int x, int y) {
  const int x0 = std::max(x - 1, 0), x1 = std::min(x + 1, im.cols - 1);
  const int y0 = std::max(y - 1, 0), y1 = std::min(y + 1, im.rows - 1);
  auto at = [&](int xx, int yy) {
    return im.type() == CV_8UC1 ? double(im.at<uint8_t>(yy, xx)) : double(im.at<float>(yy, xx));
  };
  const double gx = x1 > x0 ? (at(x1, y) - at(x0, y)) / (x1 - x0) : 0.0;
  const double gy = y1 > y0 ? (at(x, y1) - at(x, y0)) / (y1 - y0) : 0.0;
  return std::sqrt(gx * gx + gy * gy);
}

bool known(float v) { return std::isfinite(v) && v > 0; }

nlohmann::json to_json(const DepthEval& e) {
  nlohmann::json j;
  for (int x = 1; x <= 10; ++x) {
    j["accuracy"][std::to_string(x)] = e.accuracy[x - 1];
    j["recall"][std::to_string(x)] = e.recall[x - 1];
  }
  j["coverage"] = e.coverage;
  j["estimates"] = e.estimates;
  j["textured_pixels"] = e.textured;
  j["covered_pixels"] = e.covered;
  return j;
}

}  // namespace

DepthEval evaluate_depth(const cv::Mat& estimate, const cv::Mat& truth, const cv::Mat& image) {
  if (estimate.type() != CV_32F || truth.type() != CV_32F || estimate.size() != truth.size() ||
      image.size() != truth.size() || (image.type() != CV_8UC1 && image.type() != CV_32F))
    throw Error("evaluate_depth: estimate, truth (CV_32F) and image (8-bit or float) must have "
                "the same size");
  DepthEval e;
  Counts n;
  for (int y = 0; y < truth.rows; ++y)
    for (int x = 0; x < truth.cols; ++x) {
      const float g = truth.at<float>(y, x);
      if (!known(g)) continue;
      const float d = estimate.at<float>(y, x);
      const bool textured = gradient_magnitude(image, x, y) >= kEvalMinGradient;
      if (textured) ++e.textured;
      if (!known(d)) continue;
      // Relative depth error |z - z_gt| / z_gt with z = 1 / inverse depth.
      const double err = std::abs(double(g) / double(d) - 1.0);
      ++e.estimates;
      if (textured) ++e.covered;
      for (int k = 0; k < 10; ++k)
        if (err <= 0.01 * (k + 1)) {
          ++n.within[k];
          if (textured) ++n.tex_within[k];
        }
    }
  for (int k = 0; k < 10; ++k) {
    e.accuracy[k] = e.estimates ? double(n.within[k]) / e.estimates : 0.0;
    e.recall[k] = e.textured ? double(n.tex_within[k]) / e.textured : 0.0;
  }
  e.coverage = e.textured ? double(e.covered) / e.textured : 0.0;
  return e;
}

DepthEval combine(const std::vector<DepthEval>& evals) {
  DepthEval t;
  std::array<double, 10> within{}, tex_within{};
  for (const auto& e : evals) {
    t.estimates += e.estimates;
    t.textured += e.textured;
    t.covered += e.covered;
    for (int k = 0; k < 10; ++k) {
      within[k] += e.accuracy[k] * e.estimates;
      tex_within[k] += e.recall[k] * e.textured;
    }
  }
  for (int k = 0; k < 10; ++k) {
    t.accuracy[k] = t.estimates ? within[k] / t.estimates : 0.0;
    t.recall[k] = t.textured ? tex_within[k] / t.textured : 0.0;
  }
  t.coverage = t.textured ? double(t.covered) / t.textured : 0.0;
  return t;
}

void write_depth_eval_json(const std::filesystem::path& path, const DepthEval& total,
                           const std::vector<std::pair<std::string, DepthEval>>& per_keyframe) {
  nlohmann::json j = to_json(total);
  j["texture_rule"] = "gradient magnitude >= 5 (central differences)";
  for (const auto& [name, e] : per_keyframe) j["keyframes"][name] = to_json(e);
  std::ofstream out(path);
  if (!out) throw Error(path.string() + ": cannot open for writing");
  out << j.dump(2) << "\n";
  if (!out) throw Error(path.string() + ": write failed");
}

}  // namespace flexvo
