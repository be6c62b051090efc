// The feature start (vo/feature_start.h) against ground truth: the pose of a rendered frame's
// camera 0 relative to the keyframe's, from ORB corners lifted with the keyframe's true inverse
// depth, and no start where there is nothing to match.
#include <gtest/gtest.h>

#include <cmath>

#include "support/synth_support.h"
#include "support/test_support.h"
#include "vo/feature_start.h"
#include "vo/io/dataset.h"

namespace flexvo {
namespace {

Eigen::Isometry3d world_from_cam0(const Dataset& ds, size_t i) {
  return ds.gt_world_from_rig(i) * ds.gt_cam_from_rig(i, 0).inverse();
}

double angle_deg(const Eigen::Isometry3d& T) {
  return Eigen::AngleAxisd(T.rotation()).angle() * 180 / M_PI;
}

// paper-720p seed 1 at 640x360: frames 3, 6 and 11 (0.5, 1.0 and 1.9 m from frame 0), each
// located against frame 0 with its true depth.
TEST(FeatureStart, LocatesRenderedFramesAgainstTheKeyframeDepth) {
  auto ds = open_dataset(test::render_synth("feature_start_paper720p_depth",
                                            test::synth_options("paper-720p", 12, 640, 360, 1)));
  ASSERT_TRUE(ds->has_gt_depth() && ds->has_gt_cam_from_rig());
  const auto key = ds->frame(0);
  const FeatureKeyframe kf(key.images[0], ds->gt_inverse_depth(0, 0), ds->rig().cameras[0],
                           FeatureStartOptions{});
  ASSERT_FALSE(kf.empty());
  for (size_t i : {3u, 6u, 11u}) {
    const FeatureStart f = kf.locate(ds->frame(i).images[0]);
    ASSERT_TRUE(f.ok) << "frame " << i << ": " << f.matches << " matches, " << f.inliers
                      << " inliers";
    const Eigen::Isometry3d truth = world_from_cam0(*ds, i).inverse() * world_from_cam0(*ds, 0);
    const Eigen::Isometry3d err = truth.inverse() * f.camf_from_camk;
    test::diagf("[ feature ] frame %zu: motion %.3f m %.2f deg, error %.4f m %.4f deg, %d of %d "
                "matches inliers\n",
                i, truth.translation().norm(), angle_deg(truth), err.translation().norm(),
                angle_deg(err), f.inliers, f.matches);
    EXPECT_GT(truth.translation().norm(), 0.05);
    // A start for direct tracking, which refines it: within 5% of the motion and 0.15 deg
    // (measured: 2.5-4%, 0.06-0.09 deg; the corners' depth is the nearest pixels' median).
    EXPECT_LT(err.translation().norm(), 0.05 * truth.translation().norm()) << "frame " << i;
    EXPECT_LT(angle_deg(err), 0.15) << "frame " << i;
  }
}

TEST(FeatureStart, NoStartWithoutCornersOrDepth) {
  CameraCalibration cam;
  cam.width = 320;
  cam.height = 240;
  cam.fx = cam.fy = 300;
  cam.cx = 160;
  cam.cy = 120;
  const cv::Mat flat(240, 320, CV_8UC1, cv::Scalar(128));
  const cv::Mat depth(240, 320, CV_32F, cv::Scalar(0.1));
  // A flat image has no corners; a textured one with no depth lifts none.
  EXPECT_TRUE(FeatureKeyframe(flat, depth, cam, {}).empty());
  cv::Mat texture(240, 320, CV_8UC1);
  cv::randu(texture, 0, 255);
  const cv::Mat no_depth(240, 320, CV_32F, cv::Scalar(NAN));
  EXPECT_TRUE(FeatureKeyframe(texture, no_depth, cam, {}).empty());
  // Wrong types or sizes give no keyframe rather than a throw from OpenCV.
  EXPECT_TRUE(FeatureKeyframe(cv::Mat(240, 320, CV_32F), depth, cam, {}).empty());
  EXPECT_TRUE(FeatureKeyframe(texture, cv::Mat(120, 160, CV_32F, cv::Scalar(0.1)), cam, {}).empty());
  // A keyframe with corners and depth, and a frame with nothing to match: no start.
  const FeatureKeyframe kf(texture, depth, cam, {});
  ASSERT_FALSE(kf.empty());
  EXPECT_FALSE(kf.locate(flat).ok);
  EXPECT_FALSE(kf.locate(cv::Mat()).ok);
}

}  // namespace
}  // namespace flexvo
