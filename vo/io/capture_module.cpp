// libflexvo_capture.so: OpenCV's VideoCapture behind capture::Capture (capture_internal.h). Only
// this module links OpenCV's videoio; nothing may throw out of it.
#include <iterator>
#include <opencv2/videoio.hpp>
#include <opencv2/videoio/registry.hpp>

#include "vo/io/capture_internal.h"

namespace {

using flexvo::capture::Api;
using flexvo::capture::Prop;

// OpenCV's numbers for capture::Api and capture::Prop, indexed by their values (0..3).
constexpr int kCvApi[] = {cv::CAP_ANY, cv::CAP_FFMPEG, cv::CAP_V4L2, cv::CAP_GSTREAMER};
constexpr int kCvProp[] = {cv::CAP_PROP_POS_MSEC, cv::CAP_PROP_FRAME_WIDTH,
                           cv::CAP_PROP_FRAME_HEIGHT, cv::CAP_PROP_FPS};
static_assert(int(Api::kGstreamer) + 1 == int(std::size(kCvApi)));
static_assert(int(Prop::kFps) + 1 == int(std::size(kCvProp)));
int cv_api(Api api) { return kCvApi[int(api)]; }
int cv_prop(Prop p) { return kCvProp[int(p)]; }

class OpenCvCapture final : public flexvo::capture::Capture {
 public:
  bool open_file(const std::string& what, Api api) override {
    return guarded([&] { return cap_.open(what, cv_api(api)); });
  }
  bool open_index(int index, Api api) override {
    return guarded([&] { return cap_.open(index, cv_api(api)); });
  }
  bool opened() const override { return cap_.isOpened(); }
  bool grab() override {
    return guarded([&] { return cap_.grab(); });
  }
  bool retrieve(cv::Mat& image) override {
    return guarded([&] { return cap_.retrieve(image); });
  }
  double get(Prop p) const override {
    try {
      return cap_.get(cv_prop(p));
    } catch (...) {
      return 0;
    }
  }
  bool set(Prop p, double value) override {
    return guarded([&] { return cap_.set(cv_prop(p), value); });
  }

 private:
  template <class F>
  static bool guarded(F f) {
    try {
      return f();
    } catch (...) {  // cv::Exception and anything else: OpenCV's own text says less than ours
      return false;
    }
  }
  cv::VideoCapture cap_;
};

bool has_backend(Api api) {
  try {
    return cv::videoio_registry::hasBackend(static_cast<cv::VideoCaptureAPIs>(cv_api(api)));
  } catch (...) {
    return false;
  }
}

flexvo::capture::Capture* create() { return new OpenCvCapture(); }

const flexvo::capture::ModuleTable kTable = {flexvo::capture::kAbi, has_backend, create};

}  // namespace

extern "C" __attribute__((visibility("default"))) const flexvo::capture::ModuleTable*
flexvo_capture_module() {
  return &kTable;
}
