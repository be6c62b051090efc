// Procedural, tileable, multi-scale textures for the synthetic renderer, stored as mip pyramids
// so that a lookup can be filtered by the pixel footprint (trilinear) and stays cheap.
#pragma once

#include <cstdint>
#include <vector>

namespace flexvo::synth {

class Texture {
 public:
  // size must be a power of two; the texture wraps in both directions.
  Texture(int size, std::vector<float> level0);
  int size() const { return size_; }
  int num_levels() const { return static_cast<int>(levels_.size()); }
  // u, v in texels of level 0 (any real value, wraps); footprint in level-0 texels.
  float sample(double u, double v, double footprint) const;
  float texel(int level, int x, int y) const;

 private:
  float bilinear(int level, double u, double v) const;
  int size_;
  std::vector<std::vector<float>> levels_;
};

// Texture styles mix noise octaves, edges and periodic patterns differently, so that surfaces
// look distinct (a façade is not the road) while all of them have detail at every scale.
enum class TextureStyle { kNoise, kFacade, kGround, kChecker, kStripes, kBlobs };

// Deterministic in (style, seed): the same arguments give bit-identical texels.
Texture make_texture(TextureStyle style, uint64_t seed, int size);

}  // namespace flexvo::synth
