// PFM (portable float map) images: 32-bit float, one ("Pf") or three ("PF") channels. Files
// are written little-endian (negative scale) with rows bottom to top, as the format defines.
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <string>

namespace flexvo {

// Returns CV_32FC1 ("Pf") or CV_32FC3 ("PF"), top row first. Reads either endianness. Throws
// flexvo::Error naming the file when it is missing, truncated or not a PFM.
cv::Mat read_pfm(const std::filesystem::path& path);

// Writes a CV_32FC1 or CV_32FC3 image. Throws flexvo::Error naming the file and the system's
// reason when it cannot be written.
void write_pfm(const std::filesystem::path& path, const cv::Mat& image);
// The bytes write_pfm writes. Throws flexvo::Error for other image types.
std::string encode_pfm(const cv::Mat& image);

}  // namespace flexvo
