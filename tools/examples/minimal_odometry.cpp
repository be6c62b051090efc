// Smallest embedding of flexvo: load a rig, feed frame bundles, print poses.
// Usage: flexvo_example DATASET [FRAMES]   (any layout flexvo reads: KITTI, EuRoC, synthetic)
#include <cstdlib>
#include <iostream>

#include "runtime/context.h"
#include "runtime/error.h"
#include "vo/io/dataset.h"
#include "vo/odometry.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: " << argv[0] << " DATASET [FRAMES]\n";
    return 2;
  }
  try {
    auto dataset = flexvo::open_dataset(argv[1]);  // or flexvo::load_rig(...) + your own frames
    const size_t frames = argc > 2 ? std::min<size_t>(std::atoi(argv[2]), dataset->size())
                                   : dataset->size();
    flexvo::vk::Context gpu;                 // best Vulkan device (FLEXVO_DEVICE overrides)
    flexvo::OdometryOptions options;         // defaults; or OdometryOptions::from_yaml(path)
    flexvo::Odometry odometry(gpu, dataset->rig(), options);
    for (size_t i = 0; i < frames; ++i) {
      const flexvo::OdometryResult r = odometry.track(dataset->frame(i));
      const Eigen::Vector3d t = r.world_from_rig.translation();
      std::cout << i << " " << flexvo::odometry_status_name(r.status) << " " << t.x() << " "
                << t.y() << " " << t.z() << "\n";
    }
  } catch (const flexvo::Error& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
