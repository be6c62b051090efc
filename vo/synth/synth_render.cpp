// Tile-based ray casting: shapes are culled per image, per 32x32 and per 8x8 tile against the
// tile's frustum, so each ray is tested against a handful of analytic shapes only.
#include "vo/synth/synth_render.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <thread>
#include <vector>

namespace flexvo::synth {
namespace {

// Four side planes through the camera centre plus the image plane direction (behind test).
struct Frustum {
  Eigen::Vector3d n[5];
};

Frustum tile_frustum(const PinholeView& v, const Eigen::Matrix3d& R, double x0, double y0,
                     double x1, double y1) {
  auto ray = [&](double x, double y) {
    return Eigen::Vector3d(R * Eigen::Vector3d((x - v.cx) / v.fx, (y - v.cy) / v.fy, 1.0));
  };
  const Eigen::Vector3d c[4] = {ray(x0, y0), ray(x1, y0), ray(x1, y1), ray(x0, y1)};
  const Eigen::Vector3d centre = ray(0.5 * (x0 + x1), 0.5 * (y0 + y1));
  Frustum f;
  for (int i = 0; i < 4; ++i) {
    Eigen::Vector3d n = c[i].cross(c[(i + 1) % 4]);
    if (n.dot(centre) < 0) n = -n;
    f.n[i] = n;
  }
  f.n[4] = R.col(2);
  return f;
}

bool may_intersect(const Frustum& f, const Eigen::Vector3d& origin, const Aabb& b) {
  for (const auto& n : f.n) {
    // The box corner furthest along n: if even that is behind the plane, the box is outside.
    const Eigen::Vector3d p(n.x() > 0 ? b.hi.x() : b.lo.x(), n.y() > 0 ? b.hi.y() : b.lo.y(),
                            n.z() > 0 ? b.hi.z() : b.lo.z());
    if (n.dot(p - origin) < 0) return false;
  }
  return true;
}

void cull(const Scene& scene, const Frustum& f, const Eigen::Vector3d& origin,
          const std::vector<int>& in, std::vector<int>& out) {
  out.clear();
  for (int id : in)
    if (may_intersect(f, origin, scene.shapes()[id].bounds)) out.push_back(id);
}

// Fine candidates sorted front to back by the distance from the origin to their bounds, so a
// ray can stop at the first hit nearer than the next candidate.
void cull_sorted(const Scene& scene, const Frustum& f, const Eigen::Vector3d& origin,
                 const std::vector<int>& in, std::vector<Scene::Candidate>& out) {
  out.clear();
  for (int id : in) {
    const Aabb& b = scene.shapes()[id].bounds;
    if (!may_intersect(f, origin, b)) continue;
    const Eigen::Vector3d nearest = origin.cwiseMax(b.lo).cwiseMin(b.hi);
    out.push_back({id, (nearest - origin).norm() * (1 - 1e-9)});
  }
  std::sort(out.begin(), out.end(), [](const Scene::Candidate& a, const Scene::Candidate& b) {
    return a.distance < b.distance || (a.distance == b.distance && a.shape < b.shape);
  });
}

// Rotated-grid supersampling pattern (offsets in pixels).
constexpr double kSamples[4][2] = {
    {0.125, 0.375}, {0.375, -0.125}, {-0.125, -0.375}, {-0.375, 0.125}};
constexpr int kTile = 8, kSuper = 32;
constexpr double kMargin = 0.52;  // half a pixel plus a little: covers all samples of a tile

}  // namespace

void render_view(const Scene& scene, const PinholeView& v, cv::Mat& intensity,
                 cv::Mat& inverse_depth, int threads) {
  intensity.create(v.height, v.width, CV_32FC1);
  inverse_depth.create(v.height, v.width, CV_32FC1);
  const Eigen::Matrix3d R = v.world_from_cam.linear();
  const Eigen::Vector3d o = v.world_from_cam.translation();

  std::vector<int> all(scene.shapes().size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  std::vector<int> visible;
  cull(scene, tile_frustum(v, R, -kMargin, -kMargin, v.width - 1 + kMargin, v.height - 1 + kMargin),
       o, all, visible);

  const int super_x = (v.width + kSuper - 1) / kSuper, super_y = (v.height + kSuper - 1) / kSuper;
  const int num_super = super_x * super_y;
  std::atomic<int> next{0};
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const double footprint_scale = 0.5 / v.fx;  // per sample: 4 samples share a pixel

  auto worker = [&]() {
    std::vector<int> coarse;
    std::vector<Scene::Candidate> fine;
    coarse.reserve(visible.size());
    fine.reserve(visible.size());
    for (int s = next++; s < num_super; s = next++) {
      const int sx0 = (s % super_x) * kSuper, sy0 = (s / super_x) * kSuper;
      const int sx1 = std::min(sx0 + kSuper, v.width), sy1 = std::min(sy0 + kSuper, v.height);
      cull(scene,
           tile_frustum(v, R, sx0 - kMargin, sy0 - kMargin, sx1 - 1 + kMargin, sy1 - 1 + kMargin),
           o, visible, coarse);
      for (int ty = sy0; ty < sy1; ty += kTile) {
        for (int tx = sx0; tx < sx1; tx += kTile) {
          const int tx1 = std::min(tx + kTile, sx1), ty1 = std::min(ty + kTile, sy1);
          cull_sorted(
              scene,
              tile_frustum(v, R, tx - kMargin, ty - kMargin, tx1 - 1 + kMargin, ty1 - 1 + kMargin),
              o, coarse, fine);
          for (int y = ty; y < ty1; ++y) {
            float* out_i = intensity.ptr<float>(y);
            float* out_d = inverse_depth.ptr<float>(y);
            for (int x = tx; x < tx1; ++x) {
              const Eigen::Vector3d d =
                  R * Eigen::Vector3d((x - v.cx) / v.fx, (y - v.cy) / v.fy, 1.0);
              Hit centre;
              scene.intersect(o, d, fine, centre);
              // The ray's z component in the camera is 1, so t is the depth z.
              out_d[x] = centre.shape >= 0 ? static_cast<float>(1.0 / centre.t) : nan;
              float sum = 0;
              for (const auto& off : kSamples) {
                const Eigen::Vector3d ds = R * Eigen::Vector3d((x + off[0] - v.cx) / v.fx,
                                                               (y + off[1] - v.cy) / v.fy, 1.0);
                Hit h;
                scene.intersect(o, ds, fine, h);
                sum += h.shape >= 0 ? scene.shade(h, ds, h.t * footprint_scale) : Scene::sky(ds);
              }
              out_i[x] = 0.25f * sum;
            }
          }
        }
      }
    }
  };
  int n =
      threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  n = std::min(n, num_super);
  std::vector<std::thread> pool;
  for (int i = 1; i < n; ++i) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
}

}  // namespace flexvo::synth
