// Procedural textures: tileable value noise (fBm) plus rectangles, stripes and checkers at
// several frequencies, with a box-filtered mip pyramid.
#include "vo/synth/synth_texture.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <random>

namespace flexvo::synth {
namespace {

uint64_t mix64(uint64_t x) {
  x ^= x >> 30;
  x *= 0xbf58476d1ce4e5b9ULL;
  x ^= x >> 27;
  x *= 0x94d049bb133111ebULL;
  x ^= x >> 31;
  return x;
}

// Lattice value in [-1, 1], periodic with `period` cells so the texture tiles.
double lattice(uint64_t seed, int ix, int iy, int period) {
  ix = ((ix % period) + period) % period;
  iy = ((iy % period) + period) % period;
  uint64_t h = mix64(
      seed ^ mix64(static_cast<uint64_t>(ix) * 0x9E3779B97F4A7C15ULL + static_cast<uint64_t>(iy)));
  return static_cast<double>(h >> 11) * (2.0 / 9007199254740992.0) - 1.0;
}

double smooth(double t) { return t * t * (3.0 - 2.0 * t); }

// One octave of value noise: a periodic lattice of `cells` x `cells` random values, smoothly
// interpolated, added to `out` (size x size) with weight `amp`.
void add_octave(uint64_t seed, int cells, double amp, int size, std::vector<double>& out) {
  std::vector<double> grid(static_cast<size_t>(cells) * cells);
  for (int y = 0; y < cells; ++y)
    for (int x = 0; x < cells; ++x)
      grid[static_cast<size_t>(y) * cells + x] = lattice(seed, x, y, cells);
  for (int y = 0; y < size; ++y) {
    const double fy = (y + 0.5) / size * cells;
    const int iy = static_cast<int>(fy);
    const double ty = smooth(fy - iy);
    const double* r0 = &grid[static_cast<size_t>(iy % cells) * cells];
    const double* r1 = &grid[static_cast<size_t>((iy + 1) % cells) * cells];
    for (int x = 0; x < size; ++x) {
      const double fx = (x + 0.5) / size * cells;
      const int ix = static_cast<int>(fx), ix1 = (ix + 1) % cells;
      const double tx = smooth(fx - ix);
      const double a = r0[ix % cells] + (r0[ix1] - r0[ix % cells]) * tx;
      const double b = r1[ix % cells] + (r1[ix1] - r1[ix % cells]) * tx;
      out[static_cast<size_t>(y) * size + x] += amp * (a + (b - a) * ty);
    }
  }
}

// Octaves from `base_cells` across the tile down to about 2 texels per cell, normalised.
std::vector<double> fbm(uint64_t seed, int size, int base_cells, double gain) {
  std::vector<double> out(static_cast<size_t>(size) * size, 0.0);
  double amp = 1, norm = 0;
  int octave = 0;
  for (int cells = base_cells; cells <= size / 2; cells *= 2, ++octave) {
    add_octave(seed + 7919ULL * octave, cells, amp, size, out);
    norm += amp;
    amp *= gain;
  }
  for (double& v : out) v /= norm;
  return out;
}

struct Rect {
  double x0, y0, w, h, value;
};

}  // namespace

Texture::Texture(int size, std::vector<float> level0) : size_(size) {
  assert(size > 0 && (size & (size - 1)) == 0);
  assert(static_cast<int>(level0.size()) == size * size);
  levels_.push_back(std::move(level0));
  for (int s = size / 2; s >= 1; s /= 2) {
    const auto& prev = levels_.back();
    std::vector<float> next(static_cast<size_t>(s) * s);
    for (int y = 0; y < s; ++y)
      for (int x = 0; x < s; ++x) {
        const size_t p = 2 * s;
        next[y * s + x] =
            0.25f * (prev[(2 * y) * p + 2 * x] + prev[(2 * y) * p + 2 * x + 1] +
                     prev[(2 * y + 1) * p + 2 * x] + prev[(2 * y + 1) * p + 2 * x + 1]);
      }
    levels_.push_back(std::move(next));
  }
}

float Texture::texel(int level, int x, int y) const {
  const int s = size_ >> level;
  return levels_[level][(y & (s - 1)) * s + (x & (s - 1))];
}

float Texture::bilinear(int level, double u, double v) const {
  // Texel centres of level l sit at (i + 0.5) * 2^l in level-0 texel units.
  const double scale = 1.0 / static_cast<double>(1 << level);
  const double x = u * scale - 0.5, y = v * scale - 0.5;
  const double fx = std::floor(x), fy = std::floor(y);
  const int ix = static_cast<int>(static_cast<int64_t>(fx) & 0x7fffffff);
  const int iy = static_cast<int>(static_cast<int64_t>(fy) & 0x7fffffff);
  const float tx = static_cast<float>(x - fx), ty = static_cast<float>(y - fy);
  const int s = size_ >> level, m = s - 1;
  const float* d = levels_[level].data();
  const int x0 = ix & m, x1 = (ix + 1) & m, y0 = (iy & m) * s, y1 = ((iy + 1) & m) * s;
  const float a = d[y0 + x0], b = d[y0 + x1], c = d[y1 + x0], e = d[y1 + x1];
  const float top = a + (b - a) * tx, bottom = c + (e - c) * tx;
  return top + (bottom - top) * ty;
}

float Texture::sample(double u, double v, double footprint) const {
  const int top = num_levels() - 1;
  if (footprint <= 1.0) return bilinear(0, u, v);
  double lod = std::log2(footprint);
  if (lod >= top) return levels_[top][0];
  const int l = static_cast<int>(lod);
  const float t = static_cast<float>(lod - l);
  const float a = bilinear(l, u, v), b = bilinear(l + 1, u, v);
  return a + (b - a) * t;
}

Texture make_texture(TextureStyle style, uint64_t seed, int size) {
  std::mt19937_64 rng(mix64(seed * 31 + static_cast<uint64_t>(style) + 1));
  std::uniform_real_distribution<double> uni(0.0, 1.0);

  // Rectangles at several sizes give sharp edges at several scales (windows, tiles, posters).
  std::vector<Rect> rects;
  auto add_rects = [&](int count, double min_size, double max_size, double amp) {
    for (int i = 0; i < count; ++i) {
      Rect r;
      r.x0 = uni(rng);
      r.y0 = uni(rng);
      r.w = min_size + (max_size - min_size) * uni(rng);
      r.h = min_size + (max_size - min_size) * uni(rng);
      r.value = amp * (2 * uni(rng) - 1);
      rects.push_back(r);
    }
  };
  double noise_amp = 1.0, rect_scale = 1.0, stripe_amp = 0, checker_amp = 0;
  int base_cells = 4, stripe_k = 8, checker_k = 16;
  switch (style) {
    case TextureStyle::kNoise:
      add_rects(40, 0.01, 0.08, 0.5);
      break;
    case TextureStyle::kFacade:
      // Window-like grid of rectangles plus a few large panels.
      for (int gy = 0; gy < 8; ++gy)
        for (int gx = 0; gx < 8; ++gx)
          rects.push_back({gx / 8.0 + 0.02, gy / 8.0 + 0.03, 0.07 + 0.02 * uni(rng),
                           0.06 + 0.03 * uni(rng), 0.9 * (2 * uni(rng) - 1)});
      add_rects(12, 0.1, 0.3, 0.4);
      noise_amp = 0.7;
      break;
    case TextureStyle::kGround:
      add_rects(150, 0.004, 0.03, 0.6);
      add_rects(10, 0.05, 0.2, 0.3);
      base_cells = 8;
      stripe_amp = 0.25;
      stripe_k = 32;
      break;
    case TextureStyle::kChecker:
      checker_amp = 0.6;
      checker_k = 8 << (rng() % 3);
      add_rects(30, 0.01, 0.05, 0.4);
      noise_amp = 0.6;
      break;
    case TextureStyle::kStripes:
      stripe_amp = 0.6;
      stripe_k = 4 << (rng() % 4);
      add_rects(30, 0.01, 0.06, 0.4);
      noise_amp = 0.6;
      break;
    case TextureStyle::kBlobs:
      add_rects(300, 0.003, 0.02, 0.8);
      base_cells = 2;
      rect_scale = 0.8;
      break;
  }
  const double stripe_angle_x = static_cast<double>(rng() % 3), stripe_angle_y = 1.0;
  const uint64_t noise_seed = rng();
  const double base = 70 + 80 * uni(rng);

  std::vector<float> texels(static_cast<size_t>(size) * size);
  const std::vector<double> noise = fbm(noise_seed, size, base_cells, 0.62);
  const double kTwoPi = 6.283185307179586;
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      const double u = (x + 0.5) / size, v = (y + 0.5) / size;
      double value = noise_amp * noise[static_cast<size_t>(y) * size + x];
      if (stripe_amp > 0)
        value +=
            stripe_amp * std::sin(kTwoPi * stripe_k * (stripe_angle_x * u + stripe_angle_y * v));
      if (checker_amp > 0) {
        int cx = static_cast<int>(u * checker_k), cy = static_cast<int>(v * checker_k);
        value += checker_amp * (((cx + cy) & 1) ? 1 : -1);
      }
      texels[static_cast<size_t>(y) * size + x] = static_cast<float>(value);
    }
  }
  // Rectangles are rasterised directly (wrapping) rather than tested per texel.
  for (const Rect& r : rects) {
    const int x0 = static_cast<int>(std::floor(r.x0 * size));
    const int y0 = static_cast<int>(std::floor(r.y0 * size));
    const int w = std::max(1, static_cast<int>(r.w * size));
    const int h = std::max(1, static_cast<int>(r.h * size));
    for (int dy = 0; dy < h; ++dy)
      for (int dx = 0; dx < w; ++dx) {
        const int x = (x0 + dx) & (size - 1), y = (y0 + dy) & (size - 1);
        texels[static_cast<size_t>(y) * size + x] += static_cast<float>(rect_scale * r.value);
      }
  }
  for (float& t : texels) t = static_cast<float>(std::clamp(base + 60.0 * t, 12.0, 243.0));
  return Texture(size, std::move(texels));
}

}  // namespace flexvo::synth
