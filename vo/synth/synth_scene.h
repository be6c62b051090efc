// Synthetic 3D scenes for `flexvo synth`: textured quads, axis-aligned boxes, spheres and
// vertical cylinders, intersected analytically (exact ray casting, no meshes).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <vector>

#include "vo/synth/synth_texture.h"

namespace flexvo::synth {

enum class ShapeKind { kQuad, kBox, kSphere, kCylinder };

struct Aabb {
  Eigen::Vector3d lo, hi;
};

struct Shape {
  ShapeKind kind = ShapeKind::kQuad;
  // kQuad: corner a, edges b and c (orthogonal). kBox: a = min corner, b = max corner.
  // kSphere: a = centre, radius. kCylinder: a = base centre (axis +z), radius, height.
  Eigen::Vector3d a = Eigen::Vector3d::Zero(), b = Eigen::Vector3d::Zero(),
                  c = Eigen::Vector3d::Zero();
  double radius = 0, height = 0;
  int texture = 0;
  double texel_m = 0.01;                                // metres per level-0 texel
  Eigen::Vector2d uv_offset = Eigen::Vector2d::Zero();  // in texels, decorrelates repeats
  float albedo = 1.0f;
  Aabb bounds;
};

struct Hit {
  double t = std::numeric_limits<double>::infinity();  // ray parameter
  int shape = -1;
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  Eigen::Vector2d uv_m = Eigen::Vector2d::Zero();  // surface coordinates in metres
};

class Scene {
 public:
  int add(Shape shape);  // computes bounds
  void add_texture(Texture texture) { textures_.push_back(std::move(texture)); }
  const std::vector<Shape>& shapes() const { return shapes_; }
  const Texture& texture(int i) const { return textures_[i]; }
  int num_textures() const { return static_cast<int>(textures_.size()); }

  // Closest hit among `candidates`, which are sorted by `distance` (from the ray origin to the
  // shape's bounds): the search stops once the hit is nearer than the next candidate.
  struct Candidate {
    int shape;
    double distance;
  };
  void intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                 const std::vector<Candidate>& candidates, Hit& hit) const;
  // Shaded intensity in [0,255] of a hit; footprint_m is the sample's footprint in metres.
  float shade(const Hit& hit, const Eigen::Vector3d& dir, double footprint_m) const;
  // Intensity of rays that hit nothing (a smooth sky gradient).
  static float sky(const Eigen::Vector3d& dir);

 private:
  std::vector<Shape> shapes_;
  std::vector<Texture> textures_;
};

// Street scene: a grid city (blocks of buildings along roads, sidewalks, cars, poles, trees,
// balls) covering the rectangle [x0, x1] x [y0, y1] of road-axis coordinates; roads run along
// x = k * kBlockPeriod and y = m * kBlockPeriod. z is up, ground at z = 0.
constexpr double kBlockPeriod = 60.0;
constexpr double kRoadHalfWidth = 7.0;  // road + sidewalk, kerb to façade line
Scene make_street_scene(uint64_t seed, double x0, double x1, double y0, double y1);

// Room scene: a closed box room [-hx, hx] x [-hy, hy] x [0, hz] with furniture-like boxes,
// pillars (cylinders) and spheres, kept at least 0.9 m away from the camera path `keep_clear`.
Scene make_room_scene(uint64_t seed, double hx, double hy, double hz,
                      const std::vector<Eigen::Vector2d>& keep_clear);

}  // namespace flexvo::synth
