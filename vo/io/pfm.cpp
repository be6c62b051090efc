// PFM read/write (see pfm.h for the conventions).
#include "vo/io/pfm.h"

#include <bit>
#include <cmath>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#include "runtime/error.h"
#include "runtime/excerpt.h"

namespace flexvo {
namespace {

uint32_t byteswap32(uint32_t v) {
  return (v >> 24) | ((v >> 8) & 0xff00u) | ((v << 8) & 0xff0000u) | (v << 24);
}

}  // namespace

cv::Mat read_pfm(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open PFM file (missing or unreadable)");
  std::string magic;
  int width = 0, height = 0;
  double scale = 0;
  in >> magic >> width >> height >> scale;
  if (!in || (magic != "Pf" && magic != "PF")) {
    throw Error(path.string() + ": not a PFM file (expected a 'Pf' or 'PF' header, found '" +
                printable_excerpt(magic) + "')");
  }
  if (width <= 0 || height <= 0 || scale == 0 || !std::isfinite(scale)) {
    std::ostringstream s;
    s << path.string() << ": bad PFM header: size " << width << "x" << height << ", scale " << scale
      << " (expected positive size and non-zero scale)";
    throw Error(s.str());
  }
  in.get();  // the single whitespace character after the scale
  const int channels = magic == "PF" ? 3 : 1;
  const size_t row_values = static_cast<size_t>(width) * channels;
  // The header's size is checked against the file before anything that size is allocated.
  const std::streamoff data_start = in.tellg();
  in.seekg(0, std::ios::end);
  const std::streamoff file_end = in.tellg();
  in.seekg(data_start);
  const size_t needed = row_values * static_cast<size_t>(height) * 4;
  const size_t present = data_start >= 0 && file_end >= data_start
                             ? static_cast<size_t>(file_end - data_start)
                             : 0;
  if (present < needed) {
    std::ostringstream s;
    s << path.string() << ": truncated PFM: expected " << needed << " bytes of data for "
      << width << "x" << height << "x" << channels << ", found " << present;
    throw Error(s.str());
  }
  std::vector<float> data(row_values * height);
  in.read(reinterpret_cast<char*>(data.data()), static_cast<std::streamsize>(data.size() * 4));
  if (static_cast<size_t>(in.gcount()) != data.size() * 4) {
    std::ostringstream s;
    s << path.string() << ": truncated PFM: expected " << data.size() * 4 << " bytes of data for "
      << width << "x" << height << "x" << channels << ", found " << in.gcount();
    throw Error(s.str());
  }
  const bool file_little = scale < 0;
  const bool host_little = std::endian::native == std::endian::little;
  if (file_little != host_little) {
    for (float& f : data) {
      uint32_t u;
      std::memcpy(&u, &f, 4);
      u = byteswap32(u);
      std::memcpy(&f, &u, 4);
    }
  }
  cv::Mat image(height, width, channels == 3 ? CV_32FC3 : CV_32FC1);
  for (int y = 0; y < height; ++y) {
    // PFM stores the bottom row first.
    std::memcpy(image.ptr<float>(height - 1 - y), data.data() + y * row_values, row_values * 4);
  }
  return image;
}

std::string encode_pfm(const cv::Mat& image) {
  if (image.type() != CV_32FC1 && image.type() != CV_32FC3)
    throw Error("PFM: expected a CV_32FC1 or CV_32FC3 image");
  const bool host_little = std::endian::native == std::endian::little;
  std::string out = std::string(image.channels() == 3 ? "PF" : "Pf") + "\n" +
                    std::to_string(image.cols) + " " + std::to_string(image.rows) + "\n" +
                    (host_little ? "-1.0" : "1.0") + "\n";
  const size_t row_bytes = static_cast<size_t>(image.cols) * image.channels() * 4;
  out.reserve(out.size() + row_bytes * image.rows);
  for (int y = image.rows - 1; y >= 0; --y)
    out.append(reinterpret_cast<const char*>(image.ptr<float>(y)), row_bytes);
  return out;
}

void write_pfm(const std::filesystem::path& path, const cv::Mat& image) {
  if (image.type() != CV_32FC1 && image.type() != CV_32FC3)
    throw Error(path.string() + ": write_pfm expects a CV_32FC1 or CV_32FC3 image");
  const std::string bytes = encode_pfm(image);
  std::FILE* f = std::fopen(path.string().c_str(), "wb");
  if (!f) throw Error(path.string() + ": cannot create PFM file: " + std::strerror(errno));
  const bool written = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  const int err = errno;
  if (std::fclose(f) != 0 || !written)
    throw Error(path.string() + ": write failed: " + std::strerror(written ? errno : err));
}

}  // namespace flexvo
