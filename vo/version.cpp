// Library version string (the header is generated from version.h.in).
#include "vo/version.h"

namespace flexvo {
const char* version() { return kVersion; }
}  // namespace flexvo
