// The one packing of a pose for the kernels: Eigen's double a_from_b to gpu::PackedPose
// (layouts.h), which the GLSL side reads with pose_rotation() / pose_translation().
#pragma once

#include <Eigen/Geometry>

#include <array>
#include <cstring>

#include "layouts.h"

namespace flexvo {

static_assert(sizeof(gpu::PackedPose) == 12 * sizeof(float), "PackedPose: layouts.h");

inline gpu::PackedPose pack_pose(const Eigen::Isometry3d& a_from_b) {
  std::array<float, 12> v{};  // rotation row-major, then translation
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) v[3 * i + j] = static_cast<float>(a_from_b.linear()(i, j));
    v[9 + i] = static_cast<float>(a_from_b.translation()(i));
  }
  gpu::PackedPose p;
  std::memcpy(&p, v.data(), sizeof(p));
  return p;
}

}  // namespace flexvo
