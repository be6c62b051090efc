// The one error type for user-caused problems (missing file, bad field, unusable device).
// Its message names the file or field, what was found and what was expected.
#pragma once

#include <stdexcept>
#include <string>

namespace flexvo {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace flexvo
