// Analytic ray-shape intersections, shading and the two procedural scenes (street, room).
#include "vo/synth/synth_scene.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <future>
#include <random>

namespace flexvo::synth {
namespace {

constexpr double kEps = 1e-9;
constexpr double kTMin = 1e-4;  // metres: ignore hits at the ray origin

Aabb bounds_of(const Shape& s) {
  Aabb b;
  switch (s.kind) {
    case ShapeKind::kQuad: {
      Eigen::Vector3d p[4] = {s.a, s.a + s.b, s.a + s.c, s.a + s.b + s.c};
      b.lo = b.hi = p[0];
      for (const auto& q : p) {
        b.lo = b.lo.cwiseMin(q);
        b.hi = b.hi.cwiseMax(q);
      }
      break;
    }
    case ShapeKind::kBox:
      b.lo = s.a;
      b.hi = s.b;
      break;
    case ShapeKind::kSphere:
      b.lo = s.a - Eigen::Vector3d::Constant(s.radius);
      b.hi = s.a + Eigen::Vector3d::Constant(s.radius);
      break;
    case ShapeKind::kCylinder:
      b.lo = s.a - Eigen::Vector3d(s.radius, s.radius, 0);
      b.hi = s.a + Eigen::Vector3d(s.radius, s.radius, s.height);
      break;
  }
  b.lo -= Eigen::Vector3d::Constant(1e-6);
  b.hi += Eigen::Vector3d::Constant(1e-6);
  return b;
}

void hit_quad(const Shape& s, int id, const Eigen::Vector3d& o, const Eigen::Vector3d& d, Hit& h) {
  const Eigen::Vector3d n = s.b.cross(s.c);
  const double dn = d.dot(n);
  if (std::abs(dn) < kEps) return;
  const double t = (s.a - o).dot(n) / dn;
  if (t <= kTMin || t >= h.t) return;
  const Eigen::Vector3d p = o + t * d - s.a;
  const double bb = s.b.squaredNorm(), cc = s.c.squaredNorm();
  const double u = p.dot(s.b) / bb, v = p.dot(s.c) / cc;
  if (u < 0 || u > 1 || v < 0 || v > 1) return;
  h.t = t;
  h.shape = id;
  h.normal = n.normalized();
  h.uv_m = {u * std::sqrt(bb), v * std::sqrt(cc)};
}

void hit_box(const Shape& s, int id, const Eigen::Vector3d& o, const Eigen::Vector3d& d, Hit& h) {
  double t0 = -std::numeric_limits<double>::infinity(), t1 = h.t;
  int axis = -1;
  double sign = 0;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(d[k]) < kEps) {
      if (o[k] < s.a[k] || o[k] > s.b[k]) return;
      continue;
    }
    const double inv = 1.0 / d[k];
    double ta = (s.a[k] - o[k]) * inv, tb = (s.b[k] - o[k]) * inv;
    double sg = -1;
    if (ta > tb) {
      std::swap(ta, tb);
      sg = 1;
    }
    if (ta > t0) {
      t0 = ta;
      axis = k;
      sign = sg;
    }
    t1 = std::min(t1, tb);
    if (t0 > t1) return;
  }
  if (axis < 0 || t0 <= kTMin || t0 >= h.t) return;  // origin inside: not a visible face
  const Eigen::Vector3d p = o + t0 * d;
  h.t = t0;
  h.shape = id;
  h.normal = Eigen::Vector3d::Zero();
  h.normal[axis] = sign;
  const int ua = axis == 0 ? 1 : 0, va = axis == 2 ? 1 : 2;
  h.uv_m = {p[ua] - s.a[ua] + 3.1 * axis, p[va] - s.a[va]};
}

void hit_sphere(const Shape& s, int id, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                Hit& h) {
  const Eigen::Vector3d oc = o - s.a;
  const double a = d.squaredNorm(), b = oc.dot(d), c = oc.squaredNorm() - s.radius * s.radius;
  const double disc = b * b - a * c;
  if (disc < 0) return;
  const double sq = std::sqrt(disc);
  double t = (-b - sq) / a;
  if (t <= kTMin) return;  // camera inside or behind: not visible from outside
  if (t >= h.t) return;
  const Eigen::Vector3d n = (oc + t * d) / s.radius;
  h.t = t;
  h.shape = id;
  h.normal = n;
  h.uv_m = {std::atan2(n.y(), n.x()) * s.radius,
            std::asin(std::clamp(n.z(), -1.0, 1.0)) * s.radius};
}

void hit_cylinder(const Shape& s, int id, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                  Hit& h) {
  const double ox = o.x() - s.a.x(), oy = o.y() - s.a.y();
  const double a = d.x() * d.x() + d.y() * d.y();
  if (a > kEps) {
    const double b = ox * d.x() + oy * d.y(), c = ox * ox + oy * oy - s.radius * s.radius;
    const double disc = b * b - a * c;
    if (disc >= 0) {
      const double t = (-b - std::sqrt(disc)) / a;
      if (t > kTMin && t < h.t) {
        const double z = o.z() + t * d.z() - s.a.z();
        if (z >= 0 && z <= s.height) {
          const double nx = (ox + t * d.x()) / s.radius, ny = (oy + t * d.y()) / s.radius;
          h.t = t;
          h.shape = id;
          h.normal = {nx, ny, 0};
          h.uv_m = {std::atan2(ny, nx) * s.radius, z};
        }
      }
    }
  }
  // Top cap (the bottom stands on something).
  if (std::abs(d.z()) > kEps) {
    const double t = (s.a.z() + s.height - o.z()) / d.z();
    if (t > kTMin && t < h.t) {
      const double px = ox + t * d.x(), py = oy + t * d.y();
      if (px * px + py * py <= s.radius * s.radius) {
        h.t = t;
        h.shape = id;
        h.normal = {0, 0, 1};
        h.uv_m = {px + 5.0, py};
      }
    }
  }
}

}  // namespace

int Scene::add(Shape shape) {
  shape.bounds = bounds_of(shape);
  shapes_.push_back(shape);
  return static_cast<int>(shapes_.size()) - 1;
}

void Scene::intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                      const std::vector<Candidate>& candidates, Hit& hit) const {
  const double dn = d.norm();
  for (const Candidate& cand : candidates) {
    if (hit.t * dn < cand.distance) break;
    const int id = cand.shape;
    const Shape& s = shapes_[id];
    switch (s.kind) {
      case ShapeKind::kQuad:
        hit_quad(s, id, o, d, hit);
        break;
      case ShapeKind::kBox:
        hit_box(s, id, o, d, hit);
        break;
      case ShapeKind::kSphere:
        hit_sphere(s, id, o, d, hit);
        break;
      case ShapeKind::kCylinder:
        hit_cylinder(s, id, o, d, hit);
        break;
    }
  }
}

float Scene::shade(const Hit& hit, const Eigen::Vector3d& dir, double footprint_m) const {
  const Shape& s = shapes_[hit.shape];
  // A fixed directional light, view independent, so brightness constancy holds exactly.
  static constexpr double kLx = 0.40, kLy = 0.30, kLz = 0.866;
  const double lambert =
      std::abs(hit.normal.x() * kLx + hit.normal.y() * kLy + hit.normal.z() * kLz);
  // Isotropic mip level from the geometric mean of the footprint's two axes: sharper than the
  // long axis at grazing angles, supersampling takes care of the remaining aliasing.
  const double cos_inc = std::max(std::abs(hit.normal.dot(dir)) / dir.norm(), 0.02);
  const double footprint = footprint_m / std::sqrt(cos_inc) / s.texel_m;
  const float tex =
      textures_[s.texture].sample(hit.uv_m.x() / s.texel_m + s.uv_offset.x(),
                                  hit.uv_m.y() / s.texel_m + s.uv_offset.y(), footprint);
  return std::min(255.0f, s.albedo * tex * static_cast<float>(0.6 + 0.4 * lambert));
}

float Scene::sky(const Eigen::Vector3d& dir) {
  const double elevation = dir.z() / dir.norm();
  return static_cast<float>(200.0 + 30.0 * elevation);
}

namespace {

struct Rng {
  explicit Rng(uint64_t seed) : gen(seed) {}
  double uni(double a, double b) { return std::uniform_real_distribution<double>(a, b)(gen); }
  int pick(int n) { return static_cast<int>(gen() % static_cast<uint64_t>(n)); }
  std::mt19937_64 gen;
};

void add_textures(Scene& scene, uint64_t seed) {
  // Index: 0 ground, 1-3 façades, 4 checker, 5 stripes, 6 blobs, 7 noise.
  const TextureStyle styles[] = {
      TextureStyle::kGround,  TextureStyle::kFacade,  TextureStyle::kFacade, TextureStyle::kFacade,
      TextureStyle::kChecker, TextureStyle::kStripes, TextureStyle::kBlobs,  TextureStyle::kNoise};
  // Generated in parallel: each texture depends only on its own (style, seed).
  std::vector<std::future<Texture>> futures;
  for (int i = 0; i < 8; ++i)
    futures.push_back(
        std::async(std::launch::async, make_texture, styles[i], seed * 100 + i, 1024));
  for (auto& f : futures) scene.add_texture(f.get());
}

Shape textured(Shape s, Rng& rng, int texture, double texel_m) {
  s.texture = texture;
  s.texel_m = texel_m;
  s.uv_offset = {rng.uni(0, 1024), rng.uni(0, 1024)};
  s.albedo = static_cast<float>(rng.uni(0.8, 1.1));
  return s;
}

Shape box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  Shape s;
  s.kind = ShapeKind::kBox;
  s.a = lo;
  s.b = hi;
  return s;
}

Shape quad(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  Shape s;
  s.kind = ShapeKind::kQuad;
  s.a = a;
  s.b = b;
  s.c = c;
  return s;
}

Shape sphere(const Eigen::Vector3d& centre, double r) {
  Shape s;
  s.kind = ShapeKind::kSphere;
  s.a = centre;
  s.radius = r;
  return s;
}

Shape cylinder(const Eigen::Vector3d& base, double r, double h) {
  Shape s;
  s.kind = ShapeKind::kCylinder;
  s.a = base;
  s.radius = r;
  s.height = h;
  return s;
}

// Objects along one side of a road segment: `along` is the road direction (unit x or y),
// `side` the unit normal pointing from the road axis to this side.
void add_roadside(Scene& scene, Rng& rng, const Eigen::Vector2d& start,
                  const Eigen::Vector2d& along, const Eigen::Vector2d& side, double length) {
  auto at = [&](double s, double off) { return Eigen::Vector2d(start + s * along + off * side); };
  // Parked cars in the parking lane.
  for (double s = 2 + rng.uni(0, 4); s < length - 6; s += rng.uni(6, 14)) {
    if (rng.uni(0, 1) < 0.35) continue;
    const Eigen::Vector2d c = at(s + 2.1, 4.1);
    const Eigen::Vector2d half = 2.1 * along.cwiseAbs() + 0.9 * side.cwiseAbs();
    const Eigen::Vector2d cab = 1.1 * along.cwiseAbs() + 0.8 * side.cwiseAbs();
    const int tex = 4 + rng.pick(4);
    scene.add(textured(
        box({c.x() - half.x(), c.y() - half.y(), 0.2}, {c.x() + half.x(), c.y() + half.y(), 1.0}),
        rng, tex, 0.004));
    scene.add(textured(
        box({c.x() - cab.x(), c.y() - cab.y(), 1.0}, {c.x() + cab.x(), c.y() + cab.y(), 1.5}), rng,
        4 + rng.pick(4), 0.004));
  }
  // Poles, trees and balls on the sidewalk.
  for (double s = 3 + rng.uni(0, 8); s < length - 3; s += rng.uni(7, 16)) {
    const Eigen::Vector2d p = at(s, 6.0);
    const int kind = rng.pick(3);
    if (kind == 0) {
      scene.add(textured(cylinder({p.x(), p.y(), 0.15}, 0.12, rng.uni(3.5, 6)), rng, 5, 0.002));
    } else if (kind == 1) {
      scene.add(textured(cylinder({p.x(), p.y(), 0.15}, 0.2, 2.6), rng, 7, 0.003));
      scene.add(textured(sphere({p.x(), p.y(), 3.6}, rng.uni(1.0, 1.4)), rng, 6, 0.004));
    } else {
      const double r = rng.uni(0.3, 0.6);
      scene.add(textured(sphere({p.x(), p.y(), 0.15 + r}, r), rng, 4 + rng.pick(4), 0.002));
    }
  }
}

}  // namespace

Scene make_street_scene(uint64_t seed, double x0, double x1, double y0, double y1) {
  Scene scene;
  add_textures(scene, seed);
  Rng rng(seed * 7 + 3);
  const double P = kBlockPeriod, R = kRoadHalfWidth;
  const double margin = 2 * P;
  scene.add(textured(quad({x0 - margin, y0 - margin, 0}, {x1 - x0 + 2 * margin, 0, 0},
                          {0, y1 - y0 + 2 * margin, 0}),
                     rng, 0, 0.008));
  const int kx0 = static_cast<int>(std::floor((x0 - P) / P)),
            kx1 = static_cast<int>(std::ceil((x1 + P) / P));
  const int ky0 = static_cast<int>(std::floor((y0 - P) / P)),
            ky1 = static_cast<int>(std::ceil((y1 + P) / P));
  for (int kx = kx0; kx < kx1; ++kx) {
    for (int ky = ky0; ky < ky1; ++ky) {
      const double bx0 = kx * P + R, bx1 = (kx + 1) * P - R, by0 = ky * P + R,
                   by1 = (ky + 1) * P - R;
      // Sidewalk plinth with a kerb: 2 m wider than the building line on every side.
      scene.add(textured(box({bx0 - 2, by0 - 2, 0}, {bx1 + 2, by1 + 2, 0.15}), rng, 7, 0.006));
      // Buildings along the four edges of the block, facing the roads.
      for (int edge = 0; edge < 4; ++edge) {
        const bool along_x = edge < 2;
        const double len = along_x ? bx1 - bx0 : by1 - by0;
        for (double s = 0; s < len - 3;) {
          const double w = std::min(rng.uni(6, 15), len - s);
          const double depth = rng.uni(8, 15), height = rng.uni(5, 24), setback = rng.uni(0, 1.2);
          Eigen::Vector3d lo, hi;
          if (along_x) {
            const double y_face = edge == 0 ? by0 + setback : by1 - setback;
            lo = {bx0 + s, edge == 0 ? y_face : y_face - depth, 0.15};
            hi = {bx0 + s + w, edge == 0 ? y_face + depth : y_face, 0.15 + height};
          } else {
            const double x_face = edge == 2 ? bx0 + setback : bx1 - setback;
            lo = {edge == 2 ? x_face : x_face - depth, by0 + s, 0.15};
            hi = {edge == 2 ? x_face + depth : x_face, by0 + s + w, 0.15 + height};
          }
          scene.add(textured(box(lo, hi), rng, 1 + rng.pick(3), rng.uni(0.012, 0.02)));
          s += w + (rng.uni(0, 1) < 0.3 ? rng.uni(1, 3) : 0);
        }
      }
    }
  }
  // Roadside objects along every road segment that borders a block in the area.
  for (int kx = kx0; kx < kx1; ++kx) {
    for (int ky = ky0; ky <= ky1; ++ky) {
      // Road along x at y = ky * P, between intersections kx and kx + 1.
      const Eigen::Vector2d sx(kx * P + R, ky * P);
      add_roadside(scene, rng, sx, {1, 0}, {0, 1}, P - 2 * R);
      add_roadside(scene, rng, sx, {1, 0}, {0, -1}, P - 2 * R);
    }
  }
  for (int kx = kx0; kx <= kx1; ++kx) {
    for (int ky = ky0; ky < ky1; ++ky) {
      const Eigen::Vector2d sy(kx * P, ky * P + R);
      add_roadside(scene, rng, sy, {0, 1}, {1, 0}, P - 2 * R);
      add_roadside(scene, rng, sy, {0, 1}, {-1, 0}, P - 2 * R);
    }
  }
  return scene;
}

Scene make_room_scene(uint64_t seed, double hx, double hy, double hz,
                      const std::vector<Eigen::Vector2d>& keep_clear) {
  Scene scene;
  add_textures(scene, seed);
  Rng rng(seed * 11 + 5);
  scene.add(textured(quad({-hx, -hy, 0}, {2 * hx, 0, 0}, {0, 2 * hy, 0}), rng, 0, 0.006));
  scene.add(textured(quad({-hx, -hy, hz}, {2 * hx, 0, 0}, {0, 2 * hy, 0}), rng, 7, 0.008));
  scene.add(textured(quad({-hx, -hy, 0}, {2 * hx, 0, 0}, {0, 0, hz}), rng, 1, 0.008));
  scene.add(textured(quad({-hx, hy, 0}, {2 * hx, 0, 0}, {0, 0, hz}), rng, 2, 0.008));
  scene.add(textured(quad({-hx, -hy, 0}, {0, 2 * hy, 0}, {0, 0, hz}), rng, 4, 0.006));
  scene.add(textured(quad({hx, -hy, 0}, {0, 2 * hy, 0}, {0, 0, hz}), rng, 5, 0.006));
  // Keeps objects away from the camera path so the cameras never enter them.
  auto clear_of_path = [&](double x, double y, double r) {
    for (const auto& p : keep_clear)
      if (std::hypot(x - p.x(), y - p.y()) < r + 0.9) return false;
    return std::abs(x) + r < hx - 0.05 && std::abs(y) + r < hy - 0.05;
  };
  int placed = 0;
  for (int attempt = 0; attempt < 400 && placed < 26; ++attempt) {
    const double x = rng.uni(-hx, hx), y = rng.uni(-hy, hy);
    const int kind = rng.pick(4);
    if (kind == 0 || kind == 1) {
      const double sx = rng.uni(0.3, 1.0), sy = rng.uni(0.3, 1.0), h = rng.uni(0.4, 2.2);
      if (!clear_of_path(x, y, std::hypot(sx, sy))) continue;
      scene.add(
          textured(box({x - sx, y - sy, 0}, {x + sx, y + sy, h}), rng, 1 + rng.pick(7), 0.003));
      if (rng.uni(0, 1) < 0.5) {
        const double r = rng.uni(0.15, 0.35);
        scene.add(textured(sphere({x, y, h + r}, r), rng, 4 + rng.pick(4), 0.002));
      }
    } else if (kind == 2) {
      const double r = rng.uni(0.15, 0.4);
      if (!clear_of_path(x, y, r)) continue;
      scene.add(textured(cylinder({x, y, 0}, r, hz), rng, 4 + rng.pick(4), 0.003));
    } else {
      const double r = rng.uni(0.25, 0.7);
      if (!clear_of_path(x, y, r)) continue;
      scene.add(textured(sphere({x, y, r}, r), rng, 4 + rng.pick(4), 0.003));
    }
    ++placed;
  }
  return scene;
}

}  // namespace flexvo::synth
