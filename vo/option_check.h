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

}  // namespace flexvo
