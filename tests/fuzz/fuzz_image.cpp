// Fuzzes the image decoders (vo/io/image_file.h): PNG through libpng, JPEG through libjpeg-turbo,
// binary PGM/PPM by hand, from memory as a ROS CompressedImage reaches them. A damaged image is
// an empty result with a reason; anything else (a crash, a leak, an exception) is a finding.
#include <cstdlib>

#include "vo/io/image_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string why;
  const cv::Mat m = flexvo::image_file::decode(data, size, &why);
  if (m.empty() == why.empty()) std::abort();  // a reason exactly when there is no image
  return 0;
}
