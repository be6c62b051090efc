// Ground-truth and estimated trajectories on disk: KITTI (3x4 row-major per line), TUM
// ("t tx ty tz qx qy qz qw", seconds) and EuRoC CSV (ns, position, quaternion w x y z).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace flexvo {

struct StampedPose {
  int64_t timestamp_ns = 0;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // world_from_body
};

// Parses a decimal number of seconds ("1403715273.262142976", "1.0e-01") into nanoseconds
// without going through a double where the digits allow it. Throws flexvo::Error naming
// `where` for anything that is not a number.
int64_t parse_seconds_ns(const std::string& text, const std::string& where);
// Seconds with 9 decimals, e.g. "12.345678900".
std::string format_seconds(int64_t ns);

// One pose per line, 12 numbers. Throws flexvo::Error naming the file and line.
std::vector<Eigen::Isometry3d> read_kitti_poses(const std::filesystem::path& path);
// '#' comments allowed. Timestamps must increase.
std::vector<StampedPose> read_tum_trajectory(const std::filesystem::path& path);
// EuRoC state_groundtruth_estimate0/data.csv (extra columns after the quaternion ignored).
std::vector<StampedPose> read_euroc_trajectory(const std::filesystem::path& path);
// Picks the reader by content: 12 numbers per line -> KITTI (no timestamps: timestamp_ns = line
// index), commas -> EuRoC, else TUM.
std::vector<StampedPose> read_trajectory(const std::filesystem::path& path);

// One line of each format, with the newline, as the writers below write them (so a run can
// append its trajectory frame by frame).
std::string kitti_pose_line(const Eigen::Isometry3d& pose);
std::string tum_pose_line(const StampedPose& pose);
inline constexpr const char* kTumHeader = "# timestamp tx ty tz qx qy qz qw\n";

void write_kitti_poses(const std::filesystem::path& path,
                       const std::vector<Eigen::Isometry3d>& poses);
void write_tum_trajectory(const std::filesystem::path& path, const std::vector<StampedPose>& poses);

// Pose at `timestamp_ns` by linear/slerp interpolation between the two neighbours when both lie
// within `max_gap_ns` of each other (a pose within 0.1 ms is taken as it is, so rounded text
// timestamps still cover the first and last frames); false when the time is not covered.
bool interpolate_pose(const std::vector<StampedPose>& trajectory, int64_t timestamp_ns,
                      int64_t max_gap_ns, Eigen::Isometry3d* pose);

}  // namespace flexvo
