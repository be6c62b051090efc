// Fuzzes the trajectory and table readers: KITTI poses, TUM, EuRoC ground-truth CSV, the
// detecting reader, rig_params.csv, and the seconds parser. The first byte picks the reader.
#include "fuzz_util.h"
#include "vo/eval/eval.h"
#include "vo/io/trajectory_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data) + 1, size - 1);
  const auto path = flexvo::fuzz::as_file(text, "trajectory.txt");
  flexvo::fuzz::expect_only_flexvo_errors([&] {
    switch (data[0] % 6) {
      case 0: flexvo::read_kitti_poses(path); break;
      case 1: flexvo::read_tum_trajectory(path); break;
      case 2: flexvo::read_euroc_trajectory(path); break;
      case 3: flexvo::read_trajectory(path); break;
      case 4: flexvo::read_param_table(path); break;
      default: flexvo::parse_seconds_ns(std::string(text), "time"); break;
    }
  });
  return 0;
}
