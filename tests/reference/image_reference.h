// Double-precision CPU references of the image kernels (u8_to_float, downsample, gradients).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace flexvo::reference {

struct Image {
  int width = 0, height = 0;
  std::vector<double> pixels;  // row-major
  double at(int x, int y) const { return pixels[size_t(y) * width + x]; }
};

Image from_u8(const std::vector<uint8_t>& pixels, int width, int height, int stride);
// [1 3 3 1]/8 in x and y, centred at 2x + 0.5, clamped borders; size floor(w/2) (at least 1).
Image downsample(const Image& src);
// Central differences, one-sided at borders, 0 along a 1-pixel axis. Interleaved gx, gy.
std::vector<double> gradients(const Image& src);

}  // namespace flexvo::reference
