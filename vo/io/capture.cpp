// Loads libflexvo_capture.so (capture_internal.h) once, from the first place that has a module
// of this build's ABI.
#include <dlfcn.h>

#include <algorithm>
#include <filesystem>
#include <mutex>
#include <vector>

#include "runtime/error.h"
#include "vo/io/capture_internal.h"

namespace fs = std::filesystem;

namespace flexvo::capture {

#ifndef FLEXVO_HAVE_VIDEOIO

const ModuleTable& module() {
  throw Error("flexvo was built without video input (OpenCV videoio not found)");
}

#else

namespace {

// Where the module may be, in order: relative to the running program (an install moved to
// another prefix: BINDIR/FLEXVO_CAPTURE_MODULE_FROM_BINDIR, from /proc/self/exe, since a program
// started through PATH has no directory in its own name), beside a shared flexvo library that
// holds this code (LIBDIR/flexvo/), the build tree, the install prefix configured at build time.
std::vector<fs::path> candidates() {
  std::vector<fs::path> out;
  const fs::path file = fs::path(FLEXVO_CAPTURE_MODULE_BUILD).filename();
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec && exe.is_absolute())
    out.push_back(exe.parent_path() / FLEXVO_CAPTURE_MODULE_FROM_BINDIR);
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&module), &info) && info.dli_fname) {
    const fs::path self(info.dli_fname);
    if (self.is_absolute() && self != exe) out.push_back(self.parent_path() / "flexvo" / file);
  }
  out.emplace_back(FLEXVO_CAPTURE_MODULE_BUILD);
  out.emplace_back(FLEXVO_CAPTURE_MODULE_INSTALL);
  // Each place once (an install in its configured prefix is found both ways).
  std::vector<fs::path> unique;
  for (const fs::path& p : out) {
    const fs::path n = p.lexically_normal();
    if (std::find(unique.begin(), unique.end(), n) == unique.end()) unique.push_back(n);
  }
  return unique;
}

const ModuleTable* load(std::string* tried) {
  for (const fs::path& p : candidates()) {
    std::error_code ec;
    if (!fs::is_regular_file(p, ec)) {
      *tried += "\n  " + p.string() + ": not there";
      continue;
    }
    // Never closed: a capture thread may outlive its reader (dataset_live.cpp).
    void* handle = dlopen(p.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      const char* e = dlerror();
      *tried += "\n  " + p.string() + ": " + (e ? e : "cannot be loaded");
      continue;
    }
    auto entry = reinterpret_cast<ModuleEntry>(dlsym(handle, kEntryName));
    const ModuleTable* table = entry ? entry() : nullptr;
    if (!table || table->abi != kAbi) {
      *tried += "\n  " + p.string() + ": a module of another flexvo build";
      continue;
    }
    return table;
  }
  return nullptr;
}

}  // namespace

const ModuleTable& module() {
  static std::once_flag once;
  static const ModuleTable* table = nullptr;
  static std::string tried;
  std::call_once(once, [] { table = load(&tried); });
  if (!table) {
    throw Error("video input needs flexvo's capture module, " +
                fs::path(FLEXVO_CAPTURE_MODULE_BUILD).filename().string() +
                " (OpenCV videoio), which could not be loaded; tried:" + tried);
  }
  return *table;
}

#endif

}  // namespace flexvo::capture
