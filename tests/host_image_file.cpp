// The image files of vo/io/image_file.h against OpenCV's imgcodecs (which flexvo's libraries do
// not link, the tests do): every layout a camera or a dataset writes decodes to what
// cv::imread(IMREAD_UNCHANGED) gives, pixel for pixel; our PNGs decode in OpenCV to what was
// written; damaged and foreign files are refused with what is wrong.
#include <gtest/gtest.h>
#include <zlib.h>

#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "support/test_support.h"
#include "vo/io/image_file.h"

namespace flexvo {
namespace {

namespace fs = std::filesystem;

cv::Mat noise(int rows, int cols, int type, int seed) {
  cv::Mat m(rows, cols, type);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::UNIFORM, 0, CV_MAT_DEPTH(type) == CV_16U ? 65536 : 256);
  return m;
}

// A smooth image, so that JPEG's blocks and chroma subsampling have something real to code.
cv::Mat smooth(int rows, int cols, int channels) {
  cv::Mat m(rows, cols, CV_8UC(channels));
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols; ++x)
      for (int c = 0; c < channels; ++c)
        m.ptr<uint8_t>(y)[x * channels + c] =
            uint8_t(128 + 100 * std::sin(0.11 * x + 0.07 * y + c) * std::cos(0.05 * y - 0.3 * c));
  return m;
}

void expect_same(const cv::Mat& got, const cv::Mat& want, const std::string& what) {
  ASSERT_FALSE(got.empty()) << what;
  ASSERT_EQ(got.size(), want.size()) << what;
  ASSERT_EQ(got.type(), want.type()) << what;
  EXPECT_EQ(cv::norm(got, want, cv::NORM_INF), 0) << what;
}

std::vector<uint8_t> file_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

class ImageFiles : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = test::temp_dir("host_image_file"); }
  fs::path dir_;
};

// What the readers meet: 8-bit grey and colour, 16-bit grey and colour, grey and colour with
// alpha (dropped, as to_gray8 drops it), in PNG, JPEG (grey and colour) and binary PGM/PPM.
TEST_F(ImageFiles, EveryLayoutReadsAsOpenCvReadsIt) {
  struct Case {
    std::string name;
    cv::Mat image;
    std::vector<int> params;
  };
  const std::vector<Case> cases = {
      {"grey8.png", noise(37, 53, CV_8UC1, 1), {}},
      {"bgr8.png", noise(37, 53, CV_8UC3, 2), {}},
      {"grey16.png", noise(37, 53, CV_16UC1, 3), {}},
      {"bgr16.png", noise(37, 53, CV_16UC3, 4), {}},
      {"bgra8.png", noise(37, 53, CV_8UC4, 5), {cv::IMWRITE_PNG_COMPRESSION, 9}},
      {"bgra16.png", noise(37, 53, CV_16UC4, 6), {}},
      {"bilevel.png", noise(37, 53, CV_8UC1, 7) > 128, {cv::IMWRITE_PNG_BILEVEL, 1}},
      {"grey.jpg", smooth(40, 56, 1), {cv::IMWRITE_JPEG_QUALITY, 90}},
      {"colour.jpg", smooth(40, 56, 3), {cv::IMWRITE_JPEG_QUALITY, 75}},
      {"grey8.pgm", noise(37, 53, CV_8UC1, 8), {}},
      {"grey16.pgm", noise(37, 53, CV_16UC1, 9), {}},
      {"bgr8.ppm", noise(37, 53, CV_8UC3, 10), {}},
  };
  for (const Case& c : cases) {
    const fs::path p = dir_ / c.name;
    ASSERT_TRUE(cv::imwrite(p.string(), c.image, c.params)) << c.name;
    cv::Mat want = cv::imread(p.string(), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(want.empty()) << c.name;
    if (want.channels() == 4) cv::cvtColor(want, want, cv::COLOR_BGRA2BGR);
    std::string why;
    expect_same(image_file::read(p, &why), want, c.name + " " + why);
    const std::vector<uint8_t> bytes = file_bytes(p);
    expect_same(image_file::decode(bytes.data(), bytes.size(), &why), want, c.name + " in memory");
  }
}

// The format is told by the content, not the name (a PNG called .jpg reads as a PNG).
TEST_F(ImageFiles, TheContentNotTheNameTellsTheFormat) {
  const cv::Mat img = noise(20, 30, CV_8UC1, 11);
  std::vector<uint8_t> png;
  ASSERT_TRUE(cv::imencode(".png", img, png));
  const fs::path p = dir_ / "really_a_png.jpg";
  std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(png.data()), png.size());
  std::string why;
  expect_same(image_file::read(p, &why), img, why);
}

// Our PNGs, as the run's previews and the renderer's frames are written: OpenCV reads back
// exactly what was encoded, for every layout, and write_png's file is the same.
TEST_F(ImageFiles, WrittenPngsDecodeInOpenCvToWhatWasWritten) {
  for (int type : {CV_8UC1, CV_8UC3, CV_8UC4, CV_16UC1, CV_16UC3}) {
    const cv::Mat img = noise(29, 41, type, 20 + type);
    for (int level : {0, 1, 9}) {
      const std::vector<uint8_t> png = image_file::encode_png(img, level);
      expect_same(cv::imdecode(png, cv::IMREAD_UNCHANGED), img,
                  "type " + std::to_string(type) + " level " + std::to_string(level));
    }
    const fs::path p = dir_ / ("written_" + std::to_string(type) + ".png");
    image_file::write_png(p, img, 1);
    expect_same(cv::imread(p.string(), cv::IMREAD_UNCHANGED), img, p.string());
  }
  FLEXVO_EXPECT_ERROR(image_file::encode_png(cv::Mat(4, 4, CV_32FC1, cv::Scalar(0)), 1),
                      "PNG: expected an 8- or 16-bit image of 1, 3 or 4 channels");
  FLEXVO_EXPECT_ERROR(image_file::write_png(dir_ / "no_such_folder" / "a.png",
                                            cv::Mat(4, 4, CV_8UC1, cv::Scalar(0)), 1),
                      (dir_ / "no_such_folder" / "a.png").string() +
                          ": cannot write the PNG (folder missing, disk full?)");
}

// Missing, empty, foreign, truncated and corrupted files: an empty image and what is wrong,
// never a crash or garbage.
TEST_F(ImageFiles, BadFilesAreRefusedWithWhatIsWrong) {
  auto why_of = [&](const std::vector<uint8_t>& bytes) {
    std::string why;
    const cv::Mat m = image_file::decode(bytes.data(), bytes.size(), &why);
    EXPECT_TRUE(m.empty()) << why;
    return why;
  };
  std::string why;
  EXPECT_TRUE(image_file::read(dir_ / "missing.png", &why).empty());
  EXPECT_EQ(why, "no such file");
  EXPECT_TRUE(image_file::read(dir_, &why).empty());
  EXPECT_EQ(why, "not a regular file (a folder?)");
  EXPECT_EQ(why_of({}), "empty file");
  EXPECT_EQ(why_of({'G', 'I', 'F', '8', '9', 'a', 1, 0}),
            "not a PNG, JPEG or binary PGM/PPM image");
  EXPECT_EQ(why_of({'P', '2', '\n', '2', ' ', '2', '\n', '2', '5', '5', '\n'}),
            "not a PNG, JPEG or binary PGM/PPM image");  // ASCII PGM

  const cv::Mat img = noise(64, 64, CV_8UC1, 30);
  std::vector<uint8_t> png, jpg;
  ASSERT_TRUE(cv::imencode(".png", img, png));
  ASSERT_TRUE(cv::imencode(".jpg", img, jpg));
  EXPECT_EQ(why_of({png.begin(), png.begin() + png.size() / 2}),
            "damaged PNG: file ends inside the image data (truncated)");
  std::vector<uint8_t> bad_crc = png;
  bad_crc[20] ^= 0x40;  // inside IHDR: its CRC no longer matches
  EXPECT_EQ(why_of(bad_crc), "damaged PNG: IHDR: CRC error");
  const std::string truncated_jpeg = why_of({jpg.begin(), jpg.begin() + 200});
  EXPECT_EQ(truncated_jpeg.rfind("damaged JPEG: ", 0), 0u) << truncated_jpeg;

  // Headers that claim gigabytes (valid otherwise: the PNG's CRCs match, JPEG has none) are
  // refused before anything is allocated.
  std::vector<uint8_t> huge_png = png;
  const uint32_t side = 40000;
  for (int k = 0; k < 4; ++k) huge_png[16 + k] = huge_png[20 + k] = uint8_t(side >> (24 - 8 * k));
  const uint32_t crc = uint32_t(crc32(0, huge_png.data() + 12, 17));  // "IHDR" and its 13 bytes
  for (int k = 0; k < 4; ++k) huge_png[29 + k] = uint8_t(crc >> (24 - 8 * k));
  EXPECT_EQ(why_of(huge_png), "image of 40000x40000 is too large (more than 1 GiB decoded)");
  std::vector<uint8_t> huge_jpg = jpg;
  size_t sof = 2;
  while (sof + 4 < huge_jpg.size() && !(huge_jpg[sof] == 0xff && huge_jpg[sof + 1] == 0xc0))
    sof += 2 + (size_t(huge_jpg[sof + 2]) << 8 | huge_jpg[sof + 3]);
  ASSERT_LT(sof + 9, huge_jpg.size());
  for (size_t k : {sof + 5, sof + 7}) huge_jpg[k] = 0xfd, huge_jpg[k + 1] = 0xe8;  // 65000
  EXPECT_EQ(why_of(huge_jpg), "image of 65000x65000 is too large (more than 1 GiB decoded)");
  const std::string big_pgm = "P5\n40000 40000\n255\n";
  EXPECT_EQ(why_of({big_pgm.begin(), big_pgm.end()}),
            "image of 40000x40000 is too large (more than 1 GiB decoded)");

  // PGM: a size the samples do not fill, and a header that is not one.
  EXPECT_EQ(why_of({'P', '5', '\n', '4', ' ', '3', '\n', '2', '5', '5', '\n', 1, 2, 3}),
            "PGM/PPM holds 3 bytes of samples for 12 (truncated)");
  EXPECT_EQ(why_of({'P', '5', '\n', 'x', ' ', '3', '\n', '2', '5', '5', '\n', 1, 2, 3}),
            "damaged PGM/PPM header");
  EXPECT_EQ(why_of({'P', '5', ' ', '0', ' ', '3', ' ', '2', '5', '5', '\n', 1}),
            "damaged PGM/PPM header (size or maximum value out of range)");
}

}  // namespace
}  // namespace flexvo
