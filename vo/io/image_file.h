// Image files: PNG (libpng), JPEG (libjpeg-turbo) and binary PGM/PPM read, PNG written. The
// product's only image codecs: OpenCV's imgcodecs (and videoio, which needs it) are not linked
// into flexvo's libraries, since on Debian they load about 240 shared libraries (GDAL, Poppler,
// FFmpeg, GStreamer, ...) that cost every flexvo process about 58 MiB of resident memory and
// 0.15 s of start-up (docs/decisions.md, "Image files without imgcodecs"). Video input loads
// OpenCV's videoio in a module of its own, only when it is asked for (vo/io/capture_internal.h).
#pragma once

#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace flexvo::image_file {

// The image as the file stores it, as cv::imread(IMREAD_UNCHANGED) holds it: 8 or 16 bits per
// sample, 1 channel (grey) or 3 (BGR order); an alpha channel is dropped, a palette expanded.
// The format is told by the file's first bytes, not its name. On failure: an empty Mat and, in
// *why, what went wrong ("no such file", "not a PNG, JPEG or PGM/PPM image", "damaged PNG: ...").
cv::Mat read(const std::filesystem::path& path, std::string* why);
// The same for an image held in memory (a ROS CompressedImage).
cv::Mat decode(const uint8_t* data, size_t size, std::string* why);

// A PNG of an 8- or 16-bit image of 1, 3 (BGR) or 4 (BGRA) channels, zlib level `compression`
// (0-9). write_png throws flexvo::Error naming the path if it cannot be written.
std::vector<uint8_t> encode_png(const cv::Mat& image, int compression);
void write_png(const std::filesystem::path& path, const cv::Mat& image, int compression);

}  // namespace flexvo::image_file
