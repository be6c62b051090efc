// Fuzzes the options: the input up to the first newline is a --set key=value, the rest a
// config YAML (validated as flexvo run does).
#include "fuzz_util.h"
#include "vo/odometry.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const size_t nl = text.find('\n');
  const std::string set(text.substr(0, nl));
  const auto path =
      flexvo::fuzz::as_file(nl == std::string_view::npos ? "" : text.substr(nl + 1), "config.yaml");
  flexvo::fuzz::expect_only_flexvo_errors([&] {
    flexvo::OdometryOptions o = flexvo::OdometryOptions::from_yaml(path);
    const size_t eq = set.find('=');
    if (eq != std::string::npos) o.set(set.substr(0, eq), set.substr(eq + 1), "--set");
    o.validate("options");
  });
  return 0;
}
