// Fuzzes the two command-line specs: --pairs (camera pairs of a rig of 1 to 8 cameras) and
// --frames A:B[:S] (a dataset of up to 255 frames). The first byte picks the spec and size.
#include "fuzz_util.h"
#include "tools/run_outputs.h"
#include "vo/camera_pairs.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const std::string spec(reinterpret_cast<const char*>(data) + 1, size - 1);
  flexvo::fuzz::expect_only_flexvo_errors([&] {
    if (data[0] & 1)
      flexvo::parse_pairs(spec, 1 + (data[0] >> 1) % 8, "pairs");
    else
      flexvo::cli::parse_frames(spec, data[0] >> 1);
  });
  return 0;
}
