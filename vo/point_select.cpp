// Adaptive-threshold semi-dense point selection and inverse depth pooling.
#include "vo/point_select.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

namespace flexvo {

void pool_inverse_depth(const cv::Mat& inv_depth, const cv::Mat& var, double max_spread,
                        cv::Mat* depth_out, cv::Mat* var_out) {
  assert(inv_depth.type() == CV_32F);
  assert(var.empty() || (var.type() == CV_32F && var.size() == inv_depth.size()));
  const int w = std::max(1, inv_depth.cols / 2), h = std::max(1, inv_depth.rows / 2);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cv::Mat out(h, w, CV_32F, cv::Scalar(nan));
  cv::Mat out_var;
  if (var_out) out_var = cv::Mat(h, w, CV_32F, cv::Scalar(nan));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double sum = 0, sum_var = 0, lo = std::numeric_limits<double>::infinity(), hi = 0;
      int n = 0;
      for (int dy = 0; dy < 2; ++dy)
        for (int dx = 0; dx < 2; ++dx) {
          const int sx = std::min(2 * x + dx, inv_depth.cols - 1);
          const int sy = std::min(2 * y + dy, inv_depth.rows - 1);
          const float d = inv_depth.at<float>(sy, sx);
          if (!(d > 0) || !std::isfinite(d)) continue;
          sum += d;
          if (!var.empty()) sum_var += var.at<float>(sy, sx);
          lo = std::min<double>(lo, d);
          hi = std::max<double>(hi, d);
          ++n;
        }
      if (n > 0 && hi - lo <= max_spread * hi) {
        out.at<float>(y, x) = static_cast<float>(sum / n);
        if (var_out) out_var.at<float>(y, x) = static_cast<float>(sum_var / n);
      }
    }
  *depth_out = out;
  if (var_out) *var_out = out_var;
}

cv::Mat pool_inverse_depth(const cv::Mat& inv_depth, double max_spread) {
  cv::Mat out;
  pool_inverse_depth(inv_depth, cv::Mat(), max_spread, &out, nullptr);
  return out;
}

SelectionGrid selection_grid(const float* gradient, int width, int height,
                             const PointSelectOptions& options) {
  SelectionGrid g;
  g.width = width;
  g.height = height;
  const int bs = options.block_size;
  const int bw = (width + bs - 1) / bs, bh = (height + bs - 1) / bs;
  g.blocks_x = bw;
  g.blocks_y = bh;
  std::vector<float>& mag = g.mag;
  mag.resize(size_t(width) * height);
  // sqrt in double of squares exact in double, rounded once: the same value as hypotf (glibc
  // computes it so), but inlined and vectorised instead of a call per pixel.
  for (size_t i = 0; i < mag.size(); ++i) {
    const double gx = gradient[2 * i], gy = gradient[2 * i + 1];
    mag[i] = static_cast<float>(std::sqrt(gx * gx + gy * gy));
  }

  // Median |grad| per block, then a 3x3 box over blocks so thresholds do not jump at block
  // edges (DSO's smoothed threshold map).
  std::vector<double> median(size_t(bw) * bh, 0.0);
  std::vector<float> values;
  for (int by = 0; by < bh; ++by)
    for (int bx = 0; bx < bw; ++bx) {
      values.clear();
      for (int y = by * bs; y < std::min(height, (by + 1) * bs); ++y)
        for (int x = bx * bs; x < std::min(width, (bx + 1) * bs); ++x)
          values.push_back(mag[size_t(y) * width + x]);
      auto mid = values.begin() + values.size() / 2;
      std::nth_element(values.begin(), mid, values.end());
      median[size_t(by) * bw + bx] = *mid;
    }
  g.threshold.resize(median.size());
  for (int by = 0; by < bh; ++by)
    for (int bx = 0; bx < bw; ++bx) {
      double s = 0;
      int n = 0;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int x = bx + dx, y = by + dy;
          if (x < 0 || y < 0 || x >= bw || y >= bh) continue;
          s += median[size_t(y) * bw + x];
          ++n;
        }
      g.threshold[size_t(by) * bw + bx] =
          std::max(options.min_gradient, s / n + options.gradient_offset);
    }
  return g;
}

std::vector<SelectedPoint> select_points(const SelectionGrid& grid, const float* intensity,
                                         const cv::Mat& inv_depth,
                                         const PointSelectOptions& options, const cv::Mat& var) {
  const int width = grid.width, height = grid.height, bw = grid.blocks_x;
  assert(inv_depth.cols == width && inv_depth.rows == height && inv_depth.type() == CV_32F);
  assert(var.empty() || (var.type() == CV_32F && var.size() == inv_depth.size()));
  const int bs = options.block_size;
  assert(grid.blocks_x == (width + bs - 1) / bs && grid.blocks_y == (height + bs - 1) / bs);
  const std::vector<float>& mag = grid.mag;
  const std::vector<double>& threshold = grid.threshold;
  std::vector<uint8_t> take(mag.size(), 0);
  std::vector<int> best(threshold.size(), -1);
  for (int y = 1; y < height - 1; ++y)
    for (int x = 1; x < width - 1; ++x) {
      const size_t i = size_t(y) * width + x;
      const float d = inv_depth.at<float>(y, x);
      if (!(d > 0) || !std::isfinite(d)) continue;
      const size_t b = size_t(y / bs) * bw + x / bs;
      if (mag[i] >= threshold[b]) take[i] = 1;
      if (mag[i] >= options.min_gradient && (best[b] < 0 || mag[i] > mag[best[b]]))
        best[b] = static_cast<int>(i);
    }
  if (options.keep_block_best)
    for (size_t b = 0; b < best.size(); ++b)
      if (best[b] >= 0) take[best[b]] = 1;

  std::vector<SelectedPoint> out;
  for (int y = 1; y < height - 1; ++y)
    for (int x = 1; x < width - 1; ++x) {
      const size_t i = size_t(y) * width + x;
      if (!take[i]) continue;
      out.push_back({float(x), float(y), inv_depth.at<float>(y, x), intensity[i],
                     var.empty() ? 0.0f : var.at<float>(y, x)});
    }
  return out;
}

std::vector<SelectedPoint> select_points(const float* intensity, const float* gradient, int width,
                                         int height, const cv::Mat& inv_depth,
                                         const PointSelectOptions& options, const cv::Mat& var) {
  assert(inv_depth.cols == width && inv_depth.rows == height && inv_depth.type() == CV_32F);
  return select_points(selection_grid(gradient, width, height, options), intensity, inv_depth,
                       options, var);
}

}  // namespace flexvo
