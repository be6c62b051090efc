// What the video and live readers use of OpenCV's VideoCapture, behind an interface. Its one
// implementation (capture_module.cpp) is a module of its own, libflexvo_capture.so, linked with
// OpenCV's videoio and loaded the first time a video file or a camera is opened: videoio (with
// the imgcodecs it needs) loads about 240 shared libraries, 58 MiB of resident memory and 0.15 s
// of start-up, which every other run would pay for nothing (docs/decisions.md, "Image files
// without imgcodecs"). The module is found next to the program's install (LIBDIR/flexvo, also
// relative to the running binary for a moved install) or in the build tree.
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>

namespace flexvo::capture {

enum class Api : int { kAny = 0, kFfmpeg = 1, kV4l2 = 2, kGstreamer = 3 };
enum class Prop : int { kPosMsec = 0, kFrameWidth = 1, kFrameHeight = 2, kFps = 3 };

// cv::VideoCapture's calls; each returns false (get: 0) where OpenCV returns false or throws.
class Capture {
 public:
  virtual ~Capture() = default;
  virtual bool open_file(const std::string& file_or_pipeline, Api api) = 0;
  virtual bool open_index(int index, Api api) = 0;
  virtual bool opened() const = 0;
  virtual bool grab() = 0;
  virtual bool retrieve(cv::Mat& image) = 0;
  virtual double get(Prop p) const = 0;
  virtual bool set(Prop p, double value) = 0;
};

// The module's one exported symbol, flexvo_capture_module(), returns this table. kAbi changes
// whenever Capture or the table does, so a module of another build is refused, not called.
constexpr int kAbi = 1;
struct ModuleTable {
  int abi;
  bool (*has_backend)(Api api);
  Capture* (*create)();
};
using ModuleEntry = const ModuleTable* (*)();
inline constexpr const char* kEntryName = "flexvo_capture_module";

// In flexvo_io (capture.cpp): the module, loaded once and kept for the process (a capture
// thread may outlive its reader). Throws flexvo::Error naming every place it looked and why it
// was not loaded there.
const ModuleTable& module();
inline std::unique_ptr<Capture> create() { return std::unique_ptr<Capture>(module().create()); }
inline bool has_backend(Api api) { return module().has_backend(api); }

}  // namespace flexvo::capture
