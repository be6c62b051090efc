// Quoting file contents in error messages safely: binary garbage never reaches the terminal.
#pragma once

#include <cstdio>
#include <string>
#include <string_view>

namespace flexvo {

// At most `max` bytes of `text`, every byte outside printable ASCII written as \xNN, "..."
// when cut.
inline std::string printable_excerpt(std::string_view text, size_t max = 40) {
  std::string out;
  for (size_t i = 0; i < text.size() && i < max; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\x%02x", c);
      out += buf;
    }
  }
  if (text.size() > max) out += "...";
  return out;
}

}  // namespace flexvo
