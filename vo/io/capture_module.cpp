// libflexvo_capture.so: OpenCV's VideoCapture behind capture::Capture (capture_internal.h). Only
// this module links OpenCV's videoio; nothing may throw out of it.
#include <opencv2/videoio.hpp>
#include <opencv2/videoio/registry.hpp>

#include "vo/io/capture_internal.h"

namespace {

using flexvo::capture::Api;
using flexvo::capture::Prop;

int cv_api(Api api) {
  switch (api) {
    case Api::kFfmpeg:
      return cv::CAP_FFMPEG;
    case Api::kV4l2:
      return cv::CAP_V4L2;
    case Api::kGstreamer:
      return cv::CAP_GSTREAMER;
    case Api::kAny:
      break;
  }
  return cv::CAP_ANY;
}

int cv_prop(Prop p) {
  switch (p) {
    case Prop::kPosMsec:
      return cv::CAP_PROP_POS_MSEC;
    case Prop::kFrameWidth:
      return cv::CAP_PROP_FRAME_WIDTH;
    case Prop::kFrameHeight:
      return cv::CAP_PROP_FRAME_HEIGHT;
    case Prop::kFps:
      return cv::CAP_PROP_FPS;
  }
  return -1;
}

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
