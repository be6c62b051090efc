// Fuzzes the dataset readers' text files: a KITTI times.txt, or an EuRoC mav0/cam0/data.csv,
// in a tiny dataset (3 frames of 8x6 pixels) made once. The first byte picks the file.
#include <opencv2/imgcodecs.hpp>

#include "fuzz_util.h"
#include "vo/io/dataset.h"

namespace {

namespace fs = std::filesystem;

const fs::path& tiny(bool euroc) {
  static const fs::path kitti = [] {
    const fs::path d = flexvo::fuzz::scratch() / "kitti";
    fs::create_directories(d / "image_0");
    std::ofstream(d / "calib.txt") << "P0: 10 0 3.5 0 0 10 2.5 0 0 0 1 0\n";
    for (int i = 0; i < 3; ++i)
      cv::imwrite((d / "image_0" / ("00000" + std::to_string(i) + ".png")).string(),
                  cv::Mat(6, 8, CV_8UC1, cv::Scalar(i)));
    return d;
  }();
  static const fs::path eu = [] {
    const fs::path d = flexvo::fuzz::scratch() / "euroc";
    fs::create_directories(d / "mav0" / "cam0" / "data");
    std::ofstream(d / "mav0" / "cam0" / "sensor.yaml")
        << "%YAML:1.0\nT_BS:\n  rows: 4\n  cols: 4\n  data: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, "
           "0, 0, 0, 1]\nresolution: [8, 6]\nintrinsics: [10, 10, 3.5, 2.5]\n";
    for (int i = 0; i < 3; ++i)
      cv::imwrite((d / "mav0" / "cam0" / "data" / (std::to_string(i) + ".png")).string(),
                  cv::Mat(6, 8, CV_8UC1, cv::Scalar(i)));
    return d;
  }();
  return euroc ? eu : kitti;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const bool euroc = data[0] & 1;
  const fs::path root = tiny(euroc);
  const fs::path file = euroc ? root / "mav0" / "cam0" / "data.csv" : root / "times.txt";
  std::ofstream(file, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data) + 1, std::streamsize(size - 1));
  flexvo::DatasetOptions options;
  options.warn = [](const std::string&) {};
  flexvo::fuzz::expect_only_flexvo_errors([&] {
    const auto ds = flexvo::open_dataset(root, flexvo::DatasetFormat::kAuto, options);
    if (ds->size() > 0) ds->frame(ds->size() - 1);
  });
  return 0;
}
