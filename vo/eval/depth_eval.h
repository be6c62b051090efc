// Depth evaluation against ground truth (§4, Fig. 1): accuracy@x, coverage and recall@x of an
// inverse depth map, and the depth_eval.json writer.
#pragma once

#include <opencv2/core.hpp>

#include <array>
#include <filesystem>
#include <string>
#include <vector>

namespace flexvo {

// Pixels whose image gradient magnitude (central differences, as gradients.comp) is at least
// this count as textured: a fixed rule, independent of the mapper's own thresholds.
constexpr double kEvalMinGradient = 5.0;

struct DepthEval {
  std::array<double, 10> accuracy{};  // [x-1]: share of estimates within x% depth error
  std::array<double, 10> recall{};    // [x-1]: textured GT pixels with an estimate within x%
  double coverage = 0;                // textured GT pixels that have an estimate
  size_t estimates = 0;               // estimates where the truth is known
  size_t textured = 0;                // textured pixels with known truth
  size_t covered = 0;
};

// `estimate` and `truth`: CV_32F inverse depth, NaN (or <= 0) where none / unknown.
// `image`: the camera's image (CV_8UC1 or CV_32F) for the texture rule.
DepthEval evaluate_depth(const cv::Mat& estimate, const cv::Mat& truth, const cv::Mat& image);

// Sums of several evaluations (counts weighted, shares recomputed).
DepthEval combine(const std::vector<DepthEval>& evals);

// {"accuracy": {"1": ...}, "recall": {...}, "coverage": ..., counts...}; `per_keyframe` named.
void write_depth_eval_json(const std::filesystem::path& path, const DepthEval& total,
                           const std::vector<std::pair<std::string, DepthEval>>& per_keyframe);

}  // namespace flexvo
