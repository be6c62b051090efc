// Fuzzes the PFM reader (headers that lie about the size, truncated data, either endianness).
#include "fuzz_util.h"
#include "vo/io/pfm.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path =
      flexvo::fuzz::as_file(std::string_view(reinterpret_cast<const char*>(data), size), "map.pfm");
  flexvo::fuzz::expect_only_flexvo_errors([&] { flexvo::read_pfm(path); });
  return 0;
}
