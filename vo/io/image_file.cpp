// PNG through libpng, JPEG through libjpeg-turbo, binary PGM/PPM by hand (image_file.h).
#include "vo/io/image_file.h"

#include <algorithm>
#include <cctype>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <fstream>

// jpeglib.h needs size_t and FILE declared first.
#include <jpeglib.h>
#include <png.h>
#include <zlib.h>

#include <opencv2/imgproc.hpp>

#include "runtime/error.h"

namespace fs = std::filesystem;

namespace flexvo::image_file {
namespace {

cv::Mat fail(std::string* why, const std::string& what) {
  if (why) *why = what;
  return {};
}

// A header may claim any size (a PNG's IDAT of a few KB inflates to gigabytes of zeros): a
// decoded image above this is refused before anything is allocated.
constexpr double kMaxImageBytes = 1024.0 * 1024.0 * 1024.0;
// True (and the reason in *error) for an image above kMaxImageBytes.
bool too_large(double w, double h, int channels, int bytes_per_sample, std::string* error) {
  if (w * h * channels * bytes_per_sample <= kMaxImageBytes) return false;
  *error = "image of " + std::to_string(int64_t(w)) + "x" + std::to_string(int64_t(h)) +
           " is too large (more than 1 GiB decoded)";
  return true;
}

// Allocates the decoded image; false (and the reason) where memory runs out. No exception may
// cross libpng's or libjpeg's frames.
bool allocate(cv::Mat* image, int rows, int cols, int type, std::string* error) {
  try {
    image->create(rows, cols, type);
    return true;
  } catch (...) {
    *error = "out of memory for an image of " + std::to_string(cols) + "x" + std::to_string(rows);
    return false;
  }
}

// ---- PNG ----

struct PngSource {
  const uint8_t* data;
  size_t size, at;
};

struct PngError {
  std::jmp_buf jump;
  std::string message;
};

void png_error_handler(png_structp png, png_const_charp message) {
  auto* e = static_cast<PngError*>(png_get_error_ptr(png));
  e->message = message;
  std::longjmp(e->jump, 1);
}
void png_warning_handler(png_structp, png_const_charp) {}  // benign chunk oddities

void png_read_from_memory(png_structp png, png_bytep out, png_size_t n) {
  auto* s = static_cast<PngSource*>(png_get_io_ptr(png));
  if (n > s->size - s->at) png_error(png, "file ends inside the image data (truncated)");
  std::memcpy(out, s->data + s->at, n);
  s->at += n;
}

// The decoders' results live outside the functions that call setjmp, so nothing they change
// after it is a local of theirs (whose value a longjmp would leave indeterminate).
struct Decoded {
  cv::Mat image;
  std::vector<uint8_t*> rows;
  std::string error;
};

bool decode_png_into(const uint8_t* data, size_t size, Decoded* out) {
  PngError err;
  PngSource src{data, size, 0};
  png_structp png =
      png_create_read_struct(PNG_LIBPNG_VER_STRING, &err, png_error_handler, png_warning_handler);
  if (!png) {
    out->error = "out of memory reading a PNG";
    return false;
  }
  png_infop info = png_create_info_struct(png);
  if (!info || setjmp(err.jump)) {
    png_destroy_read_struct(&png, info ? &info : nullptr, nullptr);
    out->error =
        "damaged PNG: " + (err.message.empty() ? std::string("out of memory") : err.message);
    return false;
  }
  png_set_read_fn(png, &src, png_read_from_memory);
  png_read_info(png, info);
  const int colour = png_get_color_type(png, info);
  const int depth = png_get_bit_depth(png, info);
  // As cv::imread(IMREAD_UNCHANGED) holds it, less alpha: palettes to BGR, grey below 8 bits to
  // 8, 16 bits kept (little-endian in memory).
  if (colour == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (colour == PNG_COLOR_TYPE_GRAY && depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (colour & PNG_COLOR_MASK_ALPHA) png_set_strip_alpha(png);
  if (depth == 16) png_set_swap(png);
  png_set_bgr(png);
  png_set_interlace_handling(png);  // png_read_image runs every pass
  png_read_update_info(png, info);
  const int channels = png_get_channels(png, info);
  const int out_depth = png_get_bit_depth(png, info);
  const png_uint_32 w = png_get_image_width(png, info), h = png_get_image_height(png, info);
  if ((channels != 1 && channels != 3) || (out_depth != 8 && out_depth != 16))
    png_error(png, "unsupported sample layout");
  // Nothing with a destructor is made in this function after setjmp (a longjmp would skip it).
  if (too_large(w, h, channels, out_depth / 8, &out->error) ||
      !allocate(&out->image, int(h), int(w),
                CV_MAKETYPE(out_depth == 16 ? CV_16U : CV_8U, channels), &out->error)) {
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  out->rows.resize(h);
  for (png_uint_32 y = 0; y < h; ++y) out->rows[y] = out->image.ptr<uint8_t>(int(y));
  png_read_image(png, out->rows.data());
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return true;
}

struct PngSink {
  std::vector<uint8_t> bytes;
  std::vector<uint8_t*> rows;
  std::string error;
};
void png_write_to_memory(png_structp png, png_bytep in, png_size_t n) {
  auto* s = static_cast<PngSink*>(png_get_io_ptr(png));
  s->bytes.insert(s->bytes.end(), in, in + n);
}
void png_flush_memory(png_structp) {}

// ---- JPEG ----

struct JpegError {
  jpeg_error_mgr mgr;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
};

void jpeg_error_exit(j_common_ptr cinfo) {
  auto* e = reinterpret_cast<JpegError*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, e->message);
  std::longjmp(e->jump, 1);
}
void jpeg_quiet(j_common_ptr, int) {}  // warnings (corrupt-data recoveries) are not printed

bool decode_jpeg_into(const uint8_t* data, size_t size, Decoded* out) {
  jpeg_decompress_struct cinfo;
  JpegError err;
  cinfo.err = jpeg_std_error(&err.mgr);
  err.mgr.error_exit = jpeg_error_exit;
  err.mgr.emit_message = jpeg_quiet;
  err.message[0] = '\0';
  if (setjmp(err.jump)) {
    jpeg_destroy_decompress(&cinfo);
    out->error = std::string("damaged JPEG: ") + err.message;
    return false;
  }
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, data, static_cast<unsigned long>(size));
  jpeg_read_header(&cinfo, TRUE);
  if (cinfo.jpeg_color_space == JCS_CMYK || cinfo.jpeg_color_space == JCS_YCCK) {
    jpeg_destroy_decompress(&cinfo);
    out->error = "CMYK JPEG (expected grey or colour)";
    return false;
  }
  // Grey stays grey; colour comes as BGR, as cv::imread gives it.
  cinfo.out_color_space = cinfo.jpeg_color_space == JCS_GRAYSCALE ? JCS_GRAYSCALE : JCS_EXT_BGR;
  jpeg_calc_output_dimensions(&cinfo);
  if (too_large(cinfo.output_width, cinfo.output_height, cinfo.output_components, 1, &out->error) ||
      !allocate(&out->image, int(cinfo.output_height), int(cinfo.output_width),
                CV_8UC(int(cinfo.output_components)), &out->error)) {
    jpeg_destroy_decompress(&cinfo);
    return false;
  }
  jpeg_start_decompress(&cinfo);
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW row = out->image.ptr<JSAMPLE>(int(cinfo.output_scanline));
    jpeg_read_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  return true;
}

// ---- PGM (P5) / PPM (P6) ----

cv::Mat decode_pnm(const uint8_t* data, size_t size, std::string* why) {
  const bool colour = data[1] == '6';
  size_t at = 2;
  long fields[3] = {0, 0, 0};  // width, height, maxval
  for (long& f : fields) {
    // Whitespace and # comments, then a decimal number.
    while (at < size && (std::isspace(data[at]) || data[at] == '#')) {
      if (data[at] == '#')
        while (at < size && data[at] != '\n') ++at;
      else
        ++at;
    }
    if (at >= size || !std::isdigit(data[at])) return fail(why, "damaged PGM/PPM header");
    while (at < size && std::isdigit(data[at]) && f <= 1'000'000) f = f * 10 + (data[at++] - '0');
  }
  if (at >= size || !std::isspace(data[at])) return fail(why, "damaged PGM/PPM header");
  ++at;  // the one whitespace byte before the samples
  const long w = fields[0], h = fields[1], maxval = fields[2];
  if (w <= 0 || h <= 0 || w > 1'000'000 || h > 1'000'000 || maxval <= 0 || maxval > 65535)
    return fail(why, "damaged PGM/PPM header (size or maximum value out of range)");
  const int channels = colour ? 3 : 1;
  const bool wide = maxval > 255;
  std::string large;
  if (too_large(double(w), double(h), channels, wide ? 2 : 1, &large)) return fail(why, large);
  const size_t need = size_t(w) * size_t(h) * channels * (wide ? 2 : 1);
  if (size - at < need)
    return fail(why, "PGM/PPM holds " + std::to_string(size - at) + " bytes of samples for " +
                         std::to_string(need) + " (truncated)");
  cv::Mat image;
  std::string no_memory;
  if (!allocate(&image, int(h), int(w), CV_MAKETYPE(wide ? CV_16U : CV_8U, channels), &no_memory))
    return fail(why, no_memory);
  const uint8_t* p = data + at;
  for (int y = 0; y < image.rows; ++y) {
    if (wide) {
      auto* row = image.ptr<uint16_t>(y);
      for (long i = 0; i < w * channels; ++i, p += 2) row[i] = uint16_t(p[0] << 8 | p[1]);
    } else {
      std::memcpy(image.ptr<uint8_t>(y), p, size_t(w) * channels);
      p += size_t(w) * channels;
    }
  }
  if (colour) cv::cvtColor(image, image, cv::COLOR_RGB2BGR);
  return image;
}

}  // namespace

cv::Mat decode(const uint8_t* data, size_t size, std::string* why) {
  static const uint8_t kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  const bool png = size >= 8 && std::memcmp(data, kPng, 8) == 0;
  if (png || (size >= 3 && data[0] == 0xff && data[1] == 0xd8 && data[2] == 0xff)) {
    Decoded d;
    if (!(png ? decode_png_into(data, size, &d) : decode_jpeg_into(data, size, &d)))
      return fail(why, d.error);
    return d.image;
  }
  if (size >= 3 && data[0] == 'P' && (data[1] == '5' || data[1] == '6') && std::isspace(data[2]))
    return decode_pnm(data, size, why);
  return fail(why, size == 0 ? "empty file" : "not a PNG, JPEG or binary PGM/PPM image");
}

cv::Mat read(const fs::path& path, std::string* why) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (!fs::exists(st)) return fail(why, "no such file");
  if (!fs::is_regular_file(st)) return fail(why, "not a regular file (a folder?)");
  // stdio rather than a stream: libstdc++'s filebuf throws on a read error.
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return fail(why, "cannot open the file (permissions?)");
  std::vector<uint8_t> bytes;
  const uintmax_t known = fs::file_size(path, ec);
  if (!ec && known < (uintmax_t(1) << 32)) bytes.reserve(size_t(known));  // else it grows
  uint8_t chunk[65536];
  for (size_t n; (n = std::fread(chunk, 1, sizeof chunk, f)) > 0;)
    bytes.insert(bytes.end(), chunk, chunk + n);
  const bool failed = std::ferror(f) != 0;
  std::fclose(f);
  if (failed) return fail(why, "cannot read the file");
  return decode(bytes.data(), bytes.size(), why);
}

namespace {

// As the decoders: what changes after setjmp lives in *out.
bool encode_png_into(const cv::Mat& image, int compression, PngSink* out) {
  PngError err;
  png_structp png =
      png_create_write_struct(PNG_LIBPNG_VER_STRING, &err, png_error_handler, png_warning_handler);
  if (!png) {
    out->error = "out of memory";
    return false;
  }
  png_infop info = png_create_info_struct(png);
  if (!info || setjmp(err.jump)) {
    png_destroy_write_struct(&png, info ? &info : nullptr);
    out->error = err.message.empty() ? std::string("out of memory") : err.message;
    return false;
  }
  png_set_write_fn(png, out, png_write_to_memory, png_flush_memory);
  // Tuned for speed (a keyframe's previews are written while the run goes on): the Sub filter
  // only and run-length matching, the choice OpenCV's encoder makes for the same purpose.
  png_set_compression_level(png, std::clamp(compression, 0, 9));
  png_set_compression_strategy(png, Z_RLE);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_SUB);
  const int channels = image.channels();
  const int type = channels == 1   ? PNG_COLOR_TYPE_GRAY
                   : channels == 3 ? PNG_COLOR_TYPE_RGB
                                   : PNG_COLOR_TYPE_RGB_ALPHA;
  png_set_IHDR(png, info, png_uint_32(image.cols), png_uint_32(image.rows),
               image.depth() == CV_16U ? 16 : 8, type, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  if (channels > 1) png_set_bgr(png);
  if (image.depth() == CV_16U) png_set_swap(png);
  out->rows.resize(size_t(image.rows));
  for (int y = 0; y < image.rows; ++y)
    out->rows[size_t(y)] = const_cast<uint8_t*>(image.ptr<uint8_t>(y));
  png_write_image(png, out->rows.data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return true;
}

}  // namespace

std::vector<uint8_t> encode_png(const cv::Mat& image, int compression) {
  const int channels = image.channels();
  if (image.empty() || (image.depth() != CV_8U && image.depth() != CV_16U) ||
      (channels != 1 && channels != 3 && channels != 4))
    throw Error("PNG: expected an 8- or 16-bit image of 1, 3 or 4 channels");
  PngSink sink;
  if (!encode_png_into(image, compression, &sink)) throw Error("PNG: " + sink.error);
  return std::move(sink.bytes);
}

void write_png(const fs::path& path, const cv::Mat& image, int compression) {
  const std::vector<uint8_t> bytes = encode_png(image, compression);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  out.close();
  if (!out) throw Error(path.string() + ": cannot write the PNG (folder missing, disk full?)");
}

}  // namespace flexvo::image_file
