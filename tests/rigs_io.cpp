// Calibration loaders and writers: the shared real calibrations, round trips of the own format,
// Kalibr chaining, and one test per kind of bad input asserting on the message.
#include <gtest/gtest.h>

#include <fstream>

#include "rigs/rig.h"
#include "rigs/se3.h"
#include "runtime/error.h"
#include "support/test_support.h"

namespace flexvo {
namespace {

namespace fs = std::filesystem;

double centre_distance(const Rig& rig, int a, int b) {
  return (rig.cameras[a].rig_from_cam.translation() - rig.cameras[b].rig_from_cam.translation())
      .norm();
}

fs::path write(const fs::path& dir, const std::string& name, const std::string& text) {
  const fs::path p = dir / name;
  std::ofstream(p) << text;
  return p;
}

// The message of the flexvo::Error that loading throws ("(no error)" when none).
std::string load_error(const std::vector<fs::path>& paths, RigFormat f = RigFormat::kAuto) {
  return test::error_of([&] { load_rig(paths, f); });
}

const char* kRigYaml = R"(flexvo_rig: 1
rig_frame: cam0
cameras:
  - name: cam0
    model: radtan
    width: 640
    height: 480
    fx: 500
    fy: 501
    cx: 319.5
    cy: 239.5
    distortion: [-0.28, 0.07, 0.0002, 0.00002]
    rig_from_cam: [1, 0, 0, 0,  0, 1, 0, 0,  0, 0, 1, 0,  0, 0, 0, 1]
  - name: cam1
    model: pinhole
    width: 640
    height: 480
    fx: 500
    fy: 500
    cx: 320
    cy: 240
    rig_from_cam:
      translation: [0.12, 0, 0]
      quaternion: [1, 0, 0, 0]
)";

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

TEST(RigIo, KittiCalibration) {
  FLEXVO_REQUIRE_DATA(dir, "kitti06_f0-50");
  const Rig rig = load_rig(dir / "calib.txt");
  ASSERT_EQ(rig.num_cameras(), 2);
  EXPECT_EQ(detect_rig_format(dir / "calib.txt"), RigFormat::kKitti);
  EXPECT_EQ(rig.rig_frame, "cam0");
  EXPECT_EQ(rig.cameras[1].name, "cam1");
  EXPECT_EQ(rig.cameras[0].width, 1226);  // from image_0/, calib.txt has no size
  EXPECT_EQ(rig.cameras[0].height, 370);
  EXPECT_DOUBLE_EQ(rig.cameras[0].fx, 707.0912);
  EXPECT_DOUBLE_EQ(rig.cameras[0].cy, 183.1104);
  EXPECT_NEAR(rig.cameras[1].rig_from_cam.translation().x(), 379.8145 / 707.0912, 1e-12);
  EXPECT_NEAR(centre_distance(rig, 0, 1), 0.537, 5e-4);
}

TEST(RigIo, EurocTwoSensorFilesFormOneRig) {
  FLEXVO_REQUIRE_DATA(dir, "euroc_v101_static");
  const Rig rig = load_rig({dir / "mav0/cam0/sensor.yaml", dir / "mav0/cam1/sensor.yaml"});
  ASSERT_EQ(rig.num_cameras(), 2);
  EXPECT_EQ(rig.rig_frame, "body");
  EXPECT_EQ(rig.cameras[0].name, "cam0");
  EXPECT_EQ(rig.cameras[1].name, "cam1");
  EXPECT_EQ(rig.cameras[0].model, CameraModel::kRadTan);
  EXPECT_EQ(rig.cameras[0].distortion.size(), 4u);
  EXPECT_DOUBLE_EQ(rig.cameras[0].distortion[0], -0.28340811);
  EXPECT_EQ(rig.cameras[1].width, 752);
  EXPECT_DOUBLE_EQ(rig.cameras[0].fx, 458.654);
  EXPECT_NEAR(rig.cameras[0].rig_from_cam.translation().x(), -0.0216401454975, 1e-9);
  EXPECT_NEAR(centre_distance(rig, 0, 1), 0.110, 1e-3);
}

TEST(RigIo, MiddleburyCalibration) {
  FLEXVO_REQUIRE_DATA(dir, "middlebury2014_motorcycle_q");
  const Rig rig = load_rig(dir / "calib.txt");
  ASSERT_EQ(rig.num_cameras(), 2);
  EXPECT_EQ(rig.cameras[0].width, 741);
  EXPECT_EQ(rig.cameras[0].height, 500);
  EXPECT_NEAR(rig.cameras[1].cx - rig.cameras[0].cx, 31.086, 1e-9);  // doffs
  EXPECT_NEAR(centre_distance(rig, 0, 1), 0.193001, 1e-12);
}

TEST(RigIo, OwnFormatRoundTrips) {
  const fs::path dir = test::temp_dir("rigs_io_round_trip");
  const Rig a = load_rig(write(dir, "rig.yaml", kRigYaml));
  ASSERT_EQ(a.num_cameras(), 2);
  EXPECT_NEAR(centre_distance(a, 0, 1), 0.12, 1e-15);
  Rig b = a;
  b.rig_frame = "body";
  b.cameras[1].model = CameraModel::kEquidistant;
  b.cameras[1].distortion = {0.01, -0.002, 0.0003, -0.00004};
  Vec6 xi;
  xi << 0.1, -0.2, 0.3, 0.4, -0.5, 0.6;
  b.cameras[1].rig_from_cam = se3_exp(xi);
  b.cameras[0].distortion.push_back(0.001);  // radtan with k3
  save_rig(b, dir / "out.yaml");
  const Rig c = load_rig(dir / "out.yaml");
  EXPECT_EQ(detect_rig_format(dir / "out.yaml"), RigFormat::kFlexvo);
  ASSERT_EQ(c.num_cameras(), 2);
  EXPECT_EQ(c.rig_frame, "body");
  for (int i = 0; i < 2; ++i) {
    const CameraCalibration &x = b.cameras[i], &y = c.cameras[i];
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.model, y.model);
    EXPECT_EQ(x.width, y.width);
    EXPECT_EQ(x.height, y.height);
    EXPECT_EQ(x.fx, y.fx);
    EXPECT_EQ(x.fy, y.fy);
    EXPECT_EQ(x.cx, y.cx);
    EXPECT_EQ(x.cy, y.cy);
    EXPECT_EQ(x.distortion, y.distortion);
    EXPECT_LT((x.rig_from_cam.matrix() - y.rig_from_cam.matrix()).cwiseAbs().maxCoeff(), 1e-15);
  }
}

TEST(RigIo, KittiWriterRoundTrips) {
  const fs::path dir = test::temp_dir("rigs_io_kitti");
  Rig rig = load_rig(write(dir, "rig.yaml", kRigYaml));
  rig.cameras[0].model = CameraModel::kPinhole;
  rig.cameras[0].distortion.clear();
  save_kitti_calib(rig, dir / "calib.txt");
  const Rig back = load_rig(dir / "calib.txt");
  ASSERT_EQ(back.num_cameras(), 2);
  EXPECT_NEAR(back.cameras[1].rig_from_cam.translation().x(), 0.12, 1e-12);
  EXPECT_NEAR(back.cameras[0].fy, 501, 1e-9);
  EXPECT_EQ(back.cameras[1].width, 641);  // no images beside it: estimated as 2 cx + 1
  // Non-parallel cameras cannot be written as KITTI.
  rig.cameras[1].rig_from_cam.linear() = so3_exp(Eigen::Vector3d(0, 0.1, 0));
  FLEXVO_EXPECT_ERROR(save_kitti_calib(rig, dir / "bad.txt"),
                      (dir / "bad.txt").string() +
                          ": cameras[1].rig_from_cam: expected a camera parallel to camera 0 and "
                          "displaced only along x (KITTI's rectified layout), found another pose");
}

TEST(RigIo, KalibrCamchainChainsTransforms) {
  const fs::path dir = test::temp_dir("rigs_io_kalibr");
  const std::string text = R"(cam0:
  camera_model: pinhole
  intrinsics: [461.6, 460.3, 366.3, 249.2]
  distortion_model: equidistant
  distortion_coeffs: [-0.01, 0.02, -0.03, 0.004]
  resolution: [752, 480]
  rostopic: /cam0/image_raw
cam1:
  T_cn_cnm1:
  - [0.0, 0.0, 1.0, 0.0]
  - [0.0, 1.0, 0.0, 0.0]
  - [-1.0, 0.0, 0.0, -0.1]
  - [0.0, 0.0, 0.0, 1.0]
  camera_model: pinhole
  intrinsics: [460, 459, 370, 250]
  distortion_model: radtan
  distortion_coeffs: [-0.28, 0.07, 0.0001, 0.00002]
  resolution: [752, 480]
cam2:
  T_cn_cnm1:
  - [1.0, 0.0, 0.0, -0.2]
  - [0.0, 1.0, 0.0, 0.0]
  - [0.0, 0.0, 1.0, 0.0]
  - [0.0, 0.0, 0.0, 1.0]
  camera_model: pinhole
  intrinsics: [460, 459, 370, 250]
  distortion_model: none
  resolution: [640, 480]
)";
  const fs::path p = write(dir, "camchain.yaml", text);
  EXPECT_EQ(detect_rig_format(p), RigFormat::kKalibr);
  const Rig rig = load_rig(p);
  ASSERT_EQ(rig.num_cameras(), 3);
  EXPECT_EQ(rig.cameras[0].model, CameraModel::kEquidistant);
  EXPECT_EQ(rig.cameras[1].model, CameraModel::kRadTan);
  EXPECT_EQ(rig.cameras[2].model, CameraModel::kPinhole);
  EXPECT_EQ(rig.cameras[2].width, 640);
  // cam1_from_cam0 has translation (0, 0, -0.1) and turns x to -z: cam1's centre in cam0 is
  // -R^T t = (-0.1, 0, 0)... R^T (0,0,0.1) = (-0.1, 0, 0).
  EXPECT_LT((rig.cameras[1].rig_from_cam.translation() - Eigen::Vector3d(-0.1, 0, 0)).norm(),
            1e-15);
  // cam2 sits 0.2 along cam1's x axis, which is cam0's +z: (-0.1, 0, 0.2).
  EXPECT_LT((rig.cameras[2].rig_from_cam.translation() - Eigen::Vector3d(-0.1, 0, 0.2)).norm(),
            1e-15);
}

// ---- bad input: each message names the file and the field and says what was expected ----

class RigBadInput : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = test::temp_dir("rigs_io_bad"); }
  // Loads `text` written to `name` and returns the error message with the path stripped.
  std::string error_of(const std::string& text, const std::string& name = "rig.yaml") {
    const fs::path p = write(dir_, name, text);
    const std::string m = load_error({p});
    const std::string prefix = p.string() + ": ";
    if (m.rfind(prefix, 0) != 0) return "message does not start with the path: " + m;
    return name + ": " + m.substr(prefix.size());
  }
  fs::path dir_;
};

TEST_F(RigBadInput, MissingFile) {
  const fs::path p = dir_ / "nope.yaml";
  EXPECT_EQ(load_error({p}), p.string() + ": no such file");
}

TEST_F(RigBadInput, NegativeFocalLength) {
  EXPECT_EQ(error_of(replaced(kRigYaml, "fx: 500\n    fy: 500", "fx: -3\n    fy: 500")),
            "rig.yaml: cameras[1].fx: expected a positive number, found -3");
}

TEST_F(RigBadInput, MissingKey) {
  EXPECT_EQ(error_of(replaced(kRigYaml, "    cy: 240\n", "")),
            "rig.yaml: cameras[1].cy: expected a number, found nothing (missing key)");
  EXPECT_EQ(error_of("flexvo_rig: 1\n"),
            "rig.yaml: (top level).cameras: expected a list of cameras, found nothing (missing "
            "key)");
}

TEST_F(RigBadInput, WrongMatrixSize) {
  EXPECT_EQ(error_of(replaced(kRigYaml, "0, 0, 1, 0,  0, 0, 0, 1]", "0, 0, 1, 0,  0, 0, 1]")),
            "rig.yaml: cameras[0].rig_from_cam: expected a 4x4 matrix (16 numbers row-major, or "
            "4 rows of 4), found 15 values");
  EXPECT_EQ(error_of(replaced(kRigYaml, "translation: [0.12, 0, 0]", "translation: [0.12, 0]")),
            "rig.yaml: cameras[1].rig_from_cam.translation: expected 3 numbers, found 2 values");
  EXPECT_EQ(error_of(replaced(kRigYaml, "0, 0, 0, 1]", "0, 0, 0.5, 1]")),
            "rig.yaml: cameras[0].rig_from_cam: expected a last row of 0 0 0 1, found [  0   0 "
            "0.5   1]");
}

TEST_F(RigBadInput, RotationNotOrthonormal) {
  EXPECT_EQ(
      error_of(replaced(kRigYaml, "[1, 0, 0, 0,  0, 1, 0, 0", "[1, 0.001, 0, 0,  0, 1, 0, 0")),
      "rig.yaml: cameras[0].rig_from_cam: expected a rotation in the top-left 3x3 "
      "(max|R^T R - I| <= 1e-06, det +1), found max|R^T R - I| = 0.001, det 1");
  // Within the stated tolerance it loads (and is re-orthonormalised).
  EXPECT_EQ(error_of(replaced(kRigYaml, "[1, 0, 0, 0,  0, 1, 0, 0", "[1, 4e-7, 0, 0,  0, 1, 0, 0")),
            "message does not start with the path: (no error)");
  EXPECT_EQ(error_of(replaced(kRigYaml, "[1, 0, 0, 0,", "[-1, 0, 0, 0,")),
            "rig.yaml: cameras[0].rig_from_cam: expected a rotation in the top-left 3x3 "
            "(max|R^T R - I| <= 1e-06, det +1), found max|R^T R - I| = 0, det -1");
  EXPECT_EQ(error_of(replaced(kRigYaml, "quaternion: [1, 0, 0, 0]", "quaternion: [1, 0.1, 0, 0]")),
            "rig.yaml: cameras[1].rig_from_cam.quaternion: expected a unit quaternion (|norm - 1| "
            "<= 1e-6), found norm 1.004987562");
}

TEST_F(RigBadInput, NanAndInf) {
  EXPECT_EQ(error_of(replaced(kRigYaml, "cx: 319.5", "cx: .nan")),
            "rig.yaml: cameras[0].cx: expected a finite number, found .nan");
  EXPECT_EQ(error_of(replaced(kRigYaml, "cx: 319.5", "cx: nan")),
            "rig.yaml: cameras[0].cx: expected a finite number, found nan");
  EXPECT_EQ(error_of(replaced(kRigYaml, "fy: 501", "fy: .inf")),
            "rig.yaml: cameras[0].fy: expected a finite number, found .inf");
  EXPECT_EQ(error_of(replaced(kRigYaml, "0.0002, 0.00002]", "inf, 0.00002]")),
            "rig.yaml: cameras[0].distortion[2]: expected a finite number, found inf");
  EXPECT_EQ(error_of(replaced(kRigYaml, "[0.12, 0, 0]", "[0.12, -.inf, 0]")),
            "rig.yaml: cameras[1].rig_from_cam.translation[1]: expected a finite number, found "
            "-.inf");
}

TEST_F(RigBadInput, NonPositiveSize) {
  EXPECT_EQ(error_of(replaced(kRigYaml, "width: 640", "width: 0")),
            "rig.yaml: cameras[0].width: expected a positive integer, found 0");
  EXPECT_EQ(error_of(replaced(kRigYaml, "height: 480", "height: 47.5")),
            "rig.yaml: cameras[0].height: expected a positive integer, found 47.5");
}

TEST_F(RigBadInput, UnknownModel) {
  EXPECT_EQ(error_of(replaced(kRigYaml, "model: pinhole", "model: fisheye")),
            "rig.yaml: cameras[1].model: expected one of pinhole, radtan, equidistant, found "
            "'fisheye'");
  EXPECT_EQ(error_of(replaced(kRigYaml, "-0.28, 0.07, 0.0002, 0.00002", "-0.28, 0.07")),
            "rig.yaml: cameras[0].distortion: expected 4 or 5 numbers (k1 k2 p1 p2 [k3]) for "
            "model radtan, found 2 values");
}

TEST_F(RigBadInput, DuplicateCameraNames) {
  EXPECT_EQ(error_of(replaced(kRigYaml, "name: cam1", "name: cam0")),
            "rig.yaml: cameras[1].name: expected a name no other camera has, found 'cam0', also "
            "the name of cameras[0]");
  Rig rig = load_rig(write(dir_, "ok.yaml", kRigYaml));
  rig.cameras[1].name = "cam0";
  FLEXVO_EXPECT_ERROR(rig.validate("built in code"),
                      "built in code: cameras[1].name: expected a name no other camera has, found "
                      "a second 'cam0'");
}

TEST_F(RigBadInput, YamlSyntaxAndUnknownFormat) {
  EXPECT_EQ(error_of("cameras: [\n  - name: x\n"),
            "rig.yaml: line 2: expected valid YAML, found a syntax error (illegal block entry)");
  EXPECT_EQ(error_of("hello: world\n", "what.yaml"),
            "what.yaml: expected a rig calibration (flexvo YAML, Kalibr camchain, KITTI "
            "calib.txt, EuRoC sensor.yaml or Middlebury calib.txt), found none of them; name one "
            "with --format");
}

TEST_F(RigBadInput, Kitti) {
  const std::string p0 = "P0: 700 0 600 0 0 700 180 0 0 0 1 0\n";
  EXPECT_EQ(error_of(p0 + "P1: 700 0 600 -380 0 700 180 0 0 0 1\n", "calib.txt"),
            "calib.txt: P1: expected 12 numbers (3x4 row-major), found 11");
  EXPECT_EQ(error_of(p0 + "P1: -700 0 600 -380 0 700 180 0 0 0 1 0\n", "calib.txt"),
            "calib.txt: P1: expected positive focal lengths P[0][0], P[1][1], found -700, 700");
  EXPECT_EQ(error_of(p0 + "P1: 700 0 600 -380 0 700 180 0 0 0 1 nan\n", "calib.txt"),
            "calib.txt: P1[11]: expected a finite number, found nan");
  EXPECT_EQ(error_of("P1: 700 0 600 -380 0 700 180 0 0 0 1 0\n", "calib.txt"),
            "calib.txt: P0: expected a row 'P0: <12 numbers>', found none");
  // Found by fuzz_rig: a size from an absurd principal point overflowed int.
  EXPECT_EQ(error_of("P0: 700 0 6e300 0 0 700 180 0 0 0 1 0\n"
                     "P1: 700 0 6e300 -380 0 700 180 0 0 0 1 0\n",
                     "calib.txt"),
            "calib.txt: P0: expected a principal point in [0, 500000) to take the image size "
            "from (there is no image_0/ beside the file), found cx 6e+300, cy 180");
}

TEST_F(RigBadInput, Middlebury) {
  const std::string cams =
      "cam0=[994.978 0 311.193; 0 994.978 254.877; 0 0 1]\n"
      "cam1=[994.978 0 342.279; 0 994.978 254.877; 0 0 1]\n";
  EXPECT_EQ(error_of(cams + "doffs=31.086\nwidth=741\nheight=500\n", "calib.txt"),
            "calib.txt: baseline: expected a positive number, found nothing (missing key)");
  EXPECT_EQ(error_of(cams + "doffs=31.086\nbaseline=-193\nwidth=741\nheight=500\n", "calib.txt"),
            "calib.txt: baseline: expected a positive number, found -193");
  EXPECT_EQ(error_of("cam0=[994.978 0 311.193; 0 994.978 254.877]\ncam1=[1 0 0; 0 1 0; 0 0 1]\n"
                     "doffs=0\nbaseline=1\nwidth=741\nheight=500\n",
                     "calib.txt"),
            "calib.txt: cam0: expected a 3x3 matrix [f 0 cx; 0 f cy; 0 0 1], found 6 numbers");
  // Found by fuzz_rig: a width beyond int was cast to int.
  EXPECT_EQ(error_of(cams + "doffs=31.086\nbaseline=193\nwidth=7.41333e+127\nheight=500\n",
                     "calib.txt"),
            "calib.txt: width: expected a positive integer up to 1000000, found 7.41333e+127");
}

TEST_F(RigBadInput, Euroc) {
  const std::string body = R"(%YAML:1.0
sensor_type: camera
T_BS:
  cols: 4
  rows: 4
  data: [1, 0, 0, 0.1,  0, 1, 0, 0,  0, 0, 1, 0,  0, 0, 0, 1]
resolution: [752, 480]
camera_model: pinhole
intrinsics: [458.654, 457.296, 367.215, 248.375]
distortion_model: radial-tangential
distortion_coefficients: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
)";
  fs::create_directories(dir_ / "cam0");
  const fs::path good = write(dir_ / "cam0", "sensor.yaml", body);
  EXPECT_EQ(load_rig(good).cameras[0].name, "cam0");
  EXPECT_EQ(error_of(replaced(body, "intrinsics: [458.654,", "intrinsics: [0,"), "sensor.yaml"),
            "sensor.yaml: intrinsics[0]: expected a positive focal length, found 0");
  EXPECT_EQ(error_of(replaced(body, "[1, 0, 0, 0.1,", "[1, 0, 0.5, 0.1,"), "sensor.yaml"),
            "sensor.yaml: T_BS.data: expected a rotation in the top-left 3x3 (max|R^T R - I| <= "
            "1e-06, det +1), found max|R^T R - I| = 0.5, det 1");
  EXPECT_EQ(error_of(replaced(body, "rows: 4", "rows: 3"), "sensor.yaml"),
            "sensor.yaml: T_BS: expected rows: 4, cols: 4, found 3x4");
  EXPECT_EQ(error_of(replaced(body, "distortion_model: radial-tangential",
                              "distortion_model: "
                              "kb4"),
                     "sensor.yaml"),
            "sensor.yaml: distortion_model: expected one of radial-tangential, equidistant, none, "
            "found 'kb4'");
  // Two files from the same folder give two cameras of one name.
  EXPECT_EQ(load_error({good, good}),
            good.string() +
                ": camera name (its folder): expected a name no other camera has, "
                "found 'cam0', also the name of " +
                good.string());
}

TEST_F(RigBadInput, Kalibr) {
  const std::string cam0 =
      "cam0:\n  camera_model: pinhole\n  intrinsics: [1, 1, 0, 0]\n  resolution: [10, 10]\n"
      "  distortion_model: radtan\n  distortion_coeffs: [0, 0, 0, 0]\n";
  EXPECT_EQ(error_of(replaced(cam0, "radtan", "fov"), "camchain.yaml"),
            "camchain.yaml: cam0.distortion_model: expected one of radtan, equidistant, none, "
            "found 'fov'");
  EXPECT_EQ(error_of(cam0 + "cam1:\n  camera_model: pinhole\n  intrinsics: [1, 1, 0, 0]\n"
                            "  resolution: [10, 10]\n",
                     "camchain.yaml"),
            "camchain.yaml: cam1.T_cn_cnm1: expected a 4x4 matrix, found nothing (missing key)");
  EXPECT_EQ(error_of(replaced(cam0, "pinhole", "omni"), "camchain.yaml"),
            "camchain.yaml: cam0.camera_model: expected pinhole, found 'omni'");
}

TEST_F(RigBadInput, KalibrCameraMissingFromTheChain) {
  const std::string cam =
      "  camera_model: pinhole\n  intrinsics: [100, 100, 5, 5]\n  resolution: [10, 10]\n";
  EXPECT_EQ(error_of("cam0:\n" + cam + "cam2:\n" + cam +
                         "  T_cn_cnm1: [[1, 0, 0, 0.1], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n",
                     "camchain.yaml"),
            "camchain.yaml: cam1: expected a camera entry (cameras are cam0..camN in order, and "
            "the file has cam2), found nothing (missing key)");
}

TEST_F(RigBadInput, UnknownAndRepeatedKeys) {
  EXPECT_EQ(error_of(replaced(kRigYaml, "    fy: 501\n", "    fy: 501\n    fxx: 3\n")),
            "rig.yaml: cameras[0].fxx: expected one of the keys name, model, width, height, fx, "
            "fy, cx, cy, distortion, rig_from_cam, found an unknown key at line 10");
  EXPECT_EQ(error_of(replaced(kRigYaml, "rig_frame: cam0", "rig_fram: cam0")),
            "rig.yaml: rig_fram: expected one of the keys flexvo_rig, rig_frame, cameras, found "
            "an unknown key at line 2");
  EXPECT_EQ(error_of(replaced(kRigYaml, "    fy: 501\n", "    fy: 501\n    fx: 600\n")),
            "rig.yaml: cameras[0].fx: expected one value, found a second one at line 10");
  EXPECT_EQ(error_of(replaced(kRigYaml, "quaternion: [1, 0, 0, 0]",
                              "quaternion: [1, 0, 0, 0]\n      scale: 2")),
            "rig.yaml: cameras[1].rig_from_cam.scale: expected one of the keys translation, "
            "quaternion, found an unknown key at line 25");
}

TEST_F(RigBadInput, OversizedFileIsNotParsed) {
  EXPECT_EQ(error_of(std::string(kRigYaml) + "#" + std::string(1 << 20, 'x') + "\n"),
            "rig.yaml: expected a calibration file of at most 1 MiB, found " +
                std::to_string(std::string(kRigYaml).size() + (1 << 20) + 2) + " bytes");
}

TEST_F(RigBadInput, DegenerateCalibrations) {
  EXPECT_EQ(error_of(replaced(kRigYaml, "fx: 500\n    fy: 501", "fx: 1e-300\n    fy: 501")),
            "rig.yaml: cameras[0].fx: expected a focal length in [1, 1000000] pixels, found "
            "1e-300");
  EXPECT_EQ(error_of(replaced(kRigYaml, "cx: 319.5", "cx: 1e12")),
            "rig.yaml: cameras[0].cx: expected a principal point within one image size of the "
            "image, [-640, 1280], found 1e+12");
  EXPECT_EQ(error_of(replaced(kRigYaml, "translation: [0.12, 0, 0]", "translation: [0, 0, 0]")),
            "rig.yaml: cameras[1].rig_from_cam: expected a pose other than cameras[0]'s (the "
            "same pose is a zero baseline), found the same pose");
  const std::string p0 = "P0: 700 0 600 0 0 700 180 0 0 0 1 0\n";
  EXPECT_EQ(error_of(p0 + "P1: 700 0 600 0 0 700 180 0 0 0 1 0\n", "calib.txt"),
            "calib.txt: P1: expected a camera displaced from P0 (a non-zero baseline), found the "
            "same camera centre");
}

TEST_F(RigBadInput, BinaryGarbageIsNotEchoed) {
  const std::string garbage = "\x01\x02\x7f" + std::string(100, 'z');
  EXPECT_EQ(error_of(replaced(kRigYaml, "cx: 319.5", "cx: \"" + garbage + "\"")),
            "rig.yaml: cameras[0].cx: expected a number, found '\\x01\\x02\\x7f" +
                std::string(37, 'z') + "...'");
  const std::string p0 = "P0: 700 0 600 0 0 700 180 0 0 0 1 0\n";
  EXPECT_EQ(error_of(p0 + "P1: 700 0 600 \xff\xfe 0 700 180 0 0 0 1 0\n", "calib.txt"),
            "calib.txt: P1: expected 12 numbers, found '\\xff\\xfe'");
}

TEST_F(RigBadInput, SeveralFilesOnlyForEuroc) {
  const fs::path a = write(dir_, "a.yaml", kRigYaml);
  EXPECT_EQ(load_error({a, a}), a.string() +
                                    ": expected an EuRoC sensor.yaml (several files "
                                    "form one rig only in that format), found another "
                                    "format");
  EXPECT_EQ(load_error({a, a}, RigFormat::kFlexvo),
            a.string() +
                ": expected one calibration file for this format (only EuRoC rigs are "
                "given as one file per camera), found 2 files");
}

}  // namespace
}  // namespace flexvo
