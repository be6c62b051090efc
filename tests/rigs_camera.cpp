// Camera models: Jacobians against central differences, unproject(project(p)) round trips,
// agreement with OpenCV's projectPoints / fisheye::projectPoints, and undistortion (no invalid
// border, a blob lands where the pinhole target says).
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "rigs/camera.h"
#include "runtime/error.h"
#include "support/test_support.h"

namespace flexvo {
namespace {

CameraCalibration calib(CameraModel model, std::vector<double> d) {
  CameraCalibration c;
  c.name = "cam";
  c.model = model;
  c.width = 752;
  c.height = 480;
  c.fx = 458.654;
  c.fy = 457.296;
  c.cx = 367.215;
  c.cy = 248.375;
  c.distortion = std::move(d);
  return c;
}

std::vector<CameraCalibration> all_models() {
  return {calib(CameraModel::kPinhole, {}),
          calib(CameraModel::kRadTan, {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05}),
          calib(CameraModel::kRadTan, {-0.2, 0.05, 0.001, -0.0005, 0.01}),
          calib(CameraModel::kEquidistant, {-0.01, 0.02, -0.003, 0.0004})};
}

std::vector<Eigen::Vector3d> sample_points() {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.6, 0.6), z(0.5, 5.0);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 200; ++i) {
    const double d = z(rng);
    pts.emplace_back(u(rng) * d, u(rng) * d, d);
  }
  pts.emplace_back(0, 0, 2);  // on the axis
  return pts;
}

TEST(Camera, JacobianMatchesCentralDifferences) {
  for (const auto& c : all_models()) {
    const Camera cam = make_camera(c);
    for (const Eigen::Vector3d& p : sample_points()) {
      Eigen::Vector2d uv;
      Eigen::Matrix<double, 2, 3> J;
      ASSERT_TRUE(project(cam, p, &uv, &J));
      auto projected = [&](const Eigen::VectorXd& q) -> Eigen::VectorXd {
        Eigen::Vector2d a;
        if (!project(cam, Eigen::Vector3d(q), &a)) {
          ADD_FAILURE() << "project failed at " << q.transpose();
          a.setConstant(NAN);
        }
        return a;
      };
      EXPECT_TRUE(test::jacobian_matches(J, projected, p, 1e-6, 1e-5))
          << camera_model_name(c.model) << " p " << p.transpose();
    }
  }
}

TEST(Camera, UnprojectInvertsProject) {
  for (const auto& c : all_models()) {
    const Camera cam = make_camera(c);
    for (const Eigen::Vector3d& p : sample_points()) {
      Eigen::Vector2d uv;
      ASSERT_TRUE(project(cam, p, &uv));
      const Eigen::Vector3d ray = unproject(cam, uv);
      EXPECT_EQ(ray.z(), 1.0);
      EXPECT_LT((ray - p / p.z()).norm(), 1e-9) << camera_model_name(c.model);
    }
  }
}

TEST(Camera, BehindTheCameraDoesNotProject) {
  Eigen::Vector2d uv;
  EXPECT_EQ(make_camera(all_models()[0]).index(), 0u);  // pinhole alternative
  EXPECT_FALSE(project(make_camera(all_models()[0]), Eigen::Vector3d(0.1, 0, -1), &uv));
  EXPECT_FALSE(project(make_camera(all_models()[1]), Eigen::Vector3d(0.1, 0, 0), &uv));
  // The fisheye model sees past 90 degrees, but a z = 1 ray cannot represent that.
  const Camera fish = make_camera(all_models()[3]);
  ASSERT_TRUE(project(fish, Eigen::Vector3d(1, 0, -0.1), &uv));
  EXPECT_TRUE(std::isnan(unproject(fish, uv).x()));
}

TEST(Camera, AgreesWithOpenCv) {
  std::vector<cv::Point3d> obj;
  for (const Eigen::Vector3d& p : sample_points()) obj.emplace_back(p.x(), p.y(), p.z());
  for (const auto& c : all_models()) {
    if (c.model == CameraModel::kPinhole) continue;
    const cv::Matx33d K(c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
    std::vector<cv::Point2d> ref;
    if (c.model == CameraModel::kRadTan) {
      cv::projectPoints(obj, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, c.distortion, ref);
    } else {
      std::vector<cv::Point3d> o = obj;
      cv::fisheye::projectPoints(
          o, ref, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K,
          cv::Vec4d(c.distortion[0], c.distortion[1], c.distortion[2], c.distortion[3]));
    }
    const Camera cam = make_camera(c);
    for (size_t i = 0; i < obj.size(); ++i) {
      Eigen::Vector2d uv;
      ASSERT_TRUE(project(cam, Eigen::Vector3d(obj[i].x, obj[i].y, obj[i].z), &uv));
      EXPECT_NEAR(uv.x(), ref[i].x, 1e-8) << camera_model_name(c.model);
      EXPECT_NEAR(uv.y(), ref[i].y, 1e-8) << camera_model_name(c.model);
    }
  }
}

TEST(Undistorter, NoInvalidBorderByDefault) {
  for (const auto& c : all_models()) {
    const Undistorter und(c);
    const CameraCalibration t = und.target();
    EXPECT_EQ(t.model, CameraModel::kPinhole);
    EXPECT_TRUE(t.distortion.empty());
    EXPECT_EQ(t.width, c.width);
    const cv::Mat white(c.height, c.width, CV_32FC1, cv::Scalar(255.0f));
    double lo, hi;
    cv::minMaxLoc(und.apply(white), &lo, &hi);
    EXPECT_GT(lo, 254.999) << camera_model_name(c.model);
    // The target is not needlessly zoomed: its focal length is within 40% of the source's.
    EXPECT_LT(t.fx, 1.4 * c.fx) << camera_model_name(c.model);
    if (c.model == CameraModel::kPinhole) {
      EXPECT_NEAR(t.fx, c.fx, 1e-9);
      EXPECT_NEAR(t.cx, c.cx, 1e-6);
    }
  }
  // Keeping the source intrinsics leaves black corners for pincushion distortion.
  UndistorterOptions keep;
  keep.no_invalid_border = false;
  const Undistorter und(calib(CameraModel::kRadTan, {0.2, 0.0, 0.0, 0.0}), keep);
  const cv::Mat white(480, 752, CV_32FC1, cv::Scalar(255.0f));
  EXPECT_EQ(und.apply(white).at<float>(0, 0), 0.0f);
  EXPECT_THROW(und.apply(cv::Mat(10, 10, CV_32FC1)), Error);
}

TEST(Undistorter, BlobLandsWhereTheTargetProjects) {
  for (const auto& c : all_models()) {
    const Undistorter und(c);
    const CameraCalibration t = und.target();
    const Camera src = make_camera(c);
    const PinholeCamera pin(t.fx, t.fy, t.cx, t.cy);
    const Eigen::Vector3d p(0.35, -0.2, 1.0);
    Eigen::Vector2d us, ut;
    ASSERT_TRUE(project(src, p, &us));
    ASSERT_TRUE(pin.project(p, &ut));
    cv::Mat img(c.height, c.width, CV_32FC1);
    for (int v = 0; v < c.height; ++v)
      for (int u = 0; u < c.width; ++u)
        img.at<float>(v, u) =
            255.0f * std::exp(-((u - us.x()) * (u - us.x()) + (v - us.y()) * (v - us.y())) / 18.0);
    const cv::Mat out = und.apply(img);
    // Intensity-weighted centroid around the expected location.
    double sw = 0, su = 0, sv = 0;
    for (int v = static_cast<int>(ut.y()) - 15; v <= static_cast<int>(ut.y()) + 15; ++v)
      for (int u = static_cast<int>(ut.x()) - 15; u <= static_cast<int>(ut.x()) + 15; ++u) {
        const double w = out.at<float>(v, u);
        sw += w;
        su += w * u;
        sv += w * v;
      }
    EXPECT_NEAR(su / sw, ut.x(), 0.1) << camera_model_name(c.model);
    EXPECT_NEAR(sv / sw, ut.y(), 0.1) << camera_model_name(c.model);
  }
}

}  // namespace
}  // namespace flexvo
