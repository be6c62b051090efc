// Written for clarity, not speed.
#include "reference/image_reference.h"

#include <algorithm>

namespace flexvo::reference {

Image from_u8(const std::vector<uint8_t>& pixels, int width, int height, int stride) {
  Image im{width, height, std::vector<double>(size_t(width) * height)};
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) im.pixels[size_t(y) * width + x] = pixels[size_t(y) * stride + x];
  return im;
}

Image downsample(const Image& src) {
  const double w[4] = {1.0 / 8, 3.0 / 8, 3.0 / 8, 1.0 / 8};
  Image dst{std::max(1, src.width / 2), std::max(1, src.height / 2), {}};
  dst.pixels.resize(size_t(dst.width) * dst.height);
  for (int y = 0; y < dst.height; ++y)
    for (int x = 0; x < dst.width; ++x) {
      double acc = 0;
      for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 4; ++i) {
          const int sx = std::clamp(2 * x - 1 + i, 0, src.width - 1);
          const int sy = std::clamp(2 * y - 1 + j, 0, src.height - 1);
          acc += w[i] * w[j] * src.at(sx, sy);
        }
      dst.pixels[size_t(y) * dst.width + x] = acc;
    }
  return dst;
}

std::vector<double> gradients(const Image& src) {
  std::vector<double> g(size_t(src.width) * src.height * 2);
  for (int y = 0; y < src.height; ++y)
    for (int x = 0; x < src.width; ++x) {
      const int x0 = std::max(x - 1, 0), x1 = std::min(x + 1, src.width - 1);
      const int y0 = std::max(y - 1, 0), y1 = std::min(y + 1, src.height - 1);
      const size_t i = (size_t(y) * src.width + x) * 2;
      g[i] = x1 > x0 ? (src.at(x1, y) - src.at(x0, y)) / (x1 - x0) : 0.0;
      g[i + 1] = y1 > y0 ? (src.at(x, y1) - src.at(x, y0)) / (y1 - y0) : 0.0;
    }
  return g;
}

}  // namespace flexvo::reference
