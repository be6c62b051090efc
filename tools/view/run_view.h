// What the viewer shows of a run folder (the outputs of `flexvo run`, tools/run_outputs.h): one
// JSON document with every frame (pose, rig parameters and sigma, status), the keyframes (pose,
// the rig's cameras at rest and as estimated, their share of the point cloud, the inverse-depth
// previews), the cloud itself and, given a dataset, the ground truth. The page
// (tools/view/page/viewer.js) reads exactly this document; `flexvo view --export` inlines it.
#pragma once

#include <Eigen/Geometry>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rigs/rig.h"
#include "rigs/rig_model.h"

namespace flexvo {
class Dataset;
}

namespace flexvo::view {

struct LoadOptions {
  // A run still being written (`flexvo run --view`): a last line without its newline is one
  // being written and is left out, files may be a line apart, keyframes may miss their points
  // and summary.json may be absent. Otherwise every file must be there and agree.
  bool live = false;
  // Ground truth: the pose of every frame of the run.
  const Dataset* dataset = nullptr;
  // Point cloud and keyframe previews inline (base64); off, the document names the files.
  bool inline_data = true;
};

// Reads the run folder. Throws flexvo::Error naming the folder or the file (and line) that is
// missing or does not parse.
nlohmann::json load_run(const std::filesystem::path& dir, const LoadOptions& options);

// Points [begin, end) of cloud.ply as the viewer's binary layout: end - begin little-endian
// float triples (x, y, z) followed by end - begin intensity bytes. `end` is clamped to the
// points the file holds now. Throws flexvo::Error naming the file.
std::string read_cloud_range(const std::filesystem::path& cloud_ply, size_t begin, size_t end);

// [tx, ty, tz, qx, qy, qz, qw]
nlohmann::json pose_json(const Eigen::Isometry3d& T);
// A keyframe's cameras: rig_from_cam at rest and at `params` (radians), the first as the
// viewer's exaggeration slider starts from it.
nlohmann::json cameras_json(const Rig& rig, const RigModel& model, const Eigen::VectorXd& params);

std::string base64(std::string_view bytes);

}  // namespace flexvo::view
