// Fuzzes the rig calibration loaders (flexvo YAML, Kalibr, KITTI, EuRoC, Middlebury, and the
// format detection): the first byte picks the format, the rest is the file.
#include "fuzz_util.h"
#include "rigs/rig.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  using flexvo::RigFormat;
  const RigFormat formats[] = {RigFormat::kAuto,  RigFormat::kFlexvo, RigFormat::kKalibr,
                               RigFormat::kKitti, RigFormat::kEuroc,  RigFormat::kMiddlebury};
  const RigFormat format = formats[data[0] % 6];
  const auto path = flexvo::fuzz::as_file(
      std::string_view(reinterpret_cast<const char*>(data) + 1, size - 1), "calib.txt");
  flexvo::fuzz::expect_only_flexvo_errors([&] { flexvo::load_rig(path, format); });
  return 0;
}
