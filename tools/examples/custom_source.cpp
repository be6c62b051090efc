// Feeding flexvo from a source of the embedding program's own (a camera driver, a message bus,
// a recording format flexvo does not read): all the odometry needs is the rig and, per frame, a
// FrameBundle of one 8-bit grey image per camera with a timestamp. This source reads a list
// file of lines "TIMESTAMP_SECONDS IMAGE_CAM0 IMAGE_CAM1 ..." (paths relative to the list).
// Usage: flexvo_custom_source RIG_FILE LIST_FILE
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <opencv2/imgcodecs.hpp>

#include "rigs/rig.h"
#include "runtime/context.h"
#include "runtime/error.h"
#include "vo/odometry.h"

// The program's own source: next() gives the following bundle, or nothing at the end.
class ImageListSource {
 public:
  ImageListSource(const std::filesystem::path& list, int cameras)
      : in_(list), dir_(list.parent_path()), cameras_(cameras) {
    if (!in_) throw flexvo::Error(list.string() + ": cannot open");
  }
  std::optional<flexvo::FrameBundle> next() {
    std::string line;
    if (!std::getline(in_, line)) return std::nullopt;
    std::istringstream fields(line);
    double seconds = 0;
    fields >> seconds;
    flexvo::FrameBundle bundle;
    bundle.index = index_++;
    bundle.timestamp_ns = std::llround(seconds * 1e9);
    std::string name;
    while (fields >> name) bundle.images.push_back(cv::imread((dir_ / name).string(), cv::IMREAD_GRAYSCALE));
    if (int(bundle.images.size()) != cameras_)
      throw flexvo::Error("line " + std::to_string(index_) + ": expected a timestamp and " +
                          std::to_string(cameras_) + " image paths");
    for (const auto& image : bundle.images)
      if (image.empty()) throw flexvo::Error("line " + std::to_string(index_) + ": unreadable image");
    return bundle;
  }

 private:
  std::ifstream in_;
  std::filesystem::path dir_;
  int cameras_;
  int index_ = 0;
};

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: " << argv[0] << " RIG_FILE LIST_FILE\n";
    return 2;
  }
  try {
    const flexvo::Rig rig = flexvo::load_rig(argv[1]);  // any format `flexvo rig show` reads
    ImageListSource source(argv[2], rig.num_cameras());
    flexvo::vk::Context gpu;
    flexvo::Odometry odometry(gpu, rig, flexvo::OdometryOptions{});
    while (const auto bundle = source.next()) {
      const flexvo::OdometryResult r = odometry.track(*bundle);  // throws on a bad bundle
      const Eigen::Vector3d t = r.world_from_rig.translation();
      std::cout << bundle->index << " " << flexvo::odometry_status_name(r.status) << " " << t.x()
                << " " << t.y() << " " << t.z() << "\n";
    }
  } catch (const flexvo::Error& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
