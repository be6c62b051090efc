// The one idiom of option validation: every options struct's validate(prefix) checks its fields
// through check_option, whose message names the prefixed field and what was expected.
#pragma once

#include <string>

#include "runtime/error.h"

namespace flexvo {

// Throws flexvo::Error("<name>: <what>") unless ok. `name` is the field behind its prefix, which
// names the source and the group ("options: tracker.levels", "tracker options: levels").
inline void check_option(bool ok, const std::string& name, const std::string& what) {
  if (!ok) throw Error(name + ": " + what);
}

// An option whose 0 means "the device's choice": `option` when it is >= 1, else `on_cpu` on a
// CPU device (device type "cpu", see vk::DeviceInfo::type) and `otherwise` on any other.
inline int device_choice(int option, const std::string& device_type, int on_cpu, int otherwise) {
  if (option >= 1) return option;
  return device_type == "cpu" ? on_cpu : otherwise;
}

}  // namespace flexvo
