// KITTI odometry calib.txt: its loader and the writer save_kitti_calib.
//
// KITTI odometry calib.txt: rows "P0:" .. "P3:" (12 numbers, 3x4 row-major, rectified
// K [I | t]); intrinsics from K; camera k's centre is -K^-1 p4 (p4 the fourth column),
// taken relative to P0's, so the baseline of P1 is -P1[0][3] / fx. Other rows (Tr:) are
// ignored. calib.txt has no image size: it is read from the first image in image_<k>/ beside
// the file, or, without images, estimated as 2 c + 1 from the principal point (KITTI's is
// within a few percent of the image centre). Cameras are named cam0.. ; rig frame cam0.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <map>
#include <optional>
#include <sstream>

#include "rigs/rig_io_internal.h"
#include "vo/io/image_file.h"

namespace fs = std::filesystem;

namespace flexvo {
namespace rig_io_detail {

namespace {

std::optional<cv::Size> first_image_size(const fs::path& folder) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) return std::nullopt;
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(folder, ec)) {
    const std::string ext = e.path().extension().string();
    if (ext == ".png" || ext == ".jpg" || ext == ".pgm") files.push_back(e.path());
  }
  if (files.empty()) return std::nullopt;
  std::sort(files.begin(), files.end());
  const cv::Mat img = image_file::read(files.front(), nullptr);
  if (img.empty()) return std::nullopt;
  return img.size();
}

}  // namespace

Rig load_kitti(const fs::path& path) {
  const std::string file = path.string();
  std::istringstream in(read_text(path));
  std::map<int, std::vector<double>> rows;
  std::string line;
  for (int line_no = 1; std::getline(in, line); ++line_no) {
    if (line.size() < 3 || line[0] != 'P' || line[2] != ':' || line[1] < '0' || line[1] > '9')
      continue;
    const int k = line[1] - '0';
    const std::string field = std::string("P") + line[1];
    std::istringstream values(line.substr(3));
    std::vector<double> v;
    std::string tok;
    while (values >> tok) {
      char* end = nullptr;
      const double d = std::strtod(tok.c_str(), &end);
      if (end != tok.c_str() + tok.size())
        throw Error(file + ": " + field + ": expected 12 numbers, found '" + printable_excerpt(tok) + "'");
      if (!std::isfinite(d))
        throw Error(file + ": " + field + "[" + std::to_string(v.size()) +
                    "]: expected a finite number, found " + tok);
      v.push_back(d);
    }
    if (v.size() != 12)
      throw Error(file + ": " + field + ": expected 12 numbers (3x4 row-major), found " +
                  std::to_string(v.size()));
    if (rows.count(k)) throw Error(file + ": " + field + ": expected once, found twice");
    rows[k] = v;
  }
  if (!rows.count(0)) throw Error(file + ": P0: expected a row 'P0: <12 numbers>', found none");
  Rig rig;
  rig.rig_frame = "cam0";
  Eigen::Vector3d centre0 = Eigen::Vector3d::Zero();
  for (int k = 0; rows.count(k); ++k) {
    const std::vector<double>& v = rows[k];
    // Appended, not "P" + std::to_string(k): that trips GCC 12's -Wrestrict false positive at -O3.
    std::string field = "P";
    field += std::to_string(k);
    Eigen::Matrix<double, 3, 4> P;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) P(r, c) = v[4 * r + c];
    const Eigen::Matrix3d K = P.leftCols<3>();
    if (K(0, 0) <= 0 || K(1, 1) <= 0)
      throw Error(file + ": " + field +
                  ": expected positive focal lengths P[0][0], P[1][1], found " + num(K(0, 0)) +
                  ", " + num(K(1, 1)));
    const double tol = 1e-9 * K(0, 0);
    if (std::abs(K(0, 1)) > tol || std::abs(K(1, 0)) > tol || std::abs(K(2, 0)) > 1e-9 ||
        std::abs(K(2, 1)) > 1e-9 || std::abs(K(2, 2) - 1.0) > 1e-9)
      throw Error(file + ": " + field +
                  ": expected a rectified projection K [I | t] (rows [fx 0 cx *; 0 fy cy *; 0 0 1 "
                  "*]), found another 3x4 matrix");
    CameraCalibration cal;
    cal.name = "cam" + std::to_string(k);
    cal.fx = K(0, 0);
    cal.fy = K(1, 1);
    cal.cx = K(0, 2);
    cal.cy = K(1, 2);
    const Eigen::Vector3d centre = -(K.inverse() * P.col(3));
    if (k == 0) centre0 = centre;
    for (int j = 0; j < k; ++j)
      if ((centre - centre0 - rig.cameras[j].rig_from_cam.translation()).norm() < 1e-9)
        throw Error(file + ": " + field + ": expected a camera displaced from P" +
                    std::to_string(j) + " (a non-zero baseline), found the same camera centre");
    cal.rig_from_cam.translation() = centre - centre0;
    const std::optional<cv::Size> size =
        first_image_size(path.parent_path() / ("image_" + std::to_string(k)));
    if (size) {
      cal.width = size->width;
      cal.height = size->height;
    } else {
      // No image_K/ beside the file: the size comes from the principal point at its centre.
      if (!(cal.cx >= 0 && cal.cy >= 0 && cal.cx < 5e5 && cal.cy < 5e5))
        throw Error(file + ": " + field +
                    ": expected a principal point in [0, 500000) to take the image size from "
                    "(there is no image_" +
                    std::to_string(k) + "/ beside the file), found cx " + num(cal.cx) + ", cy " +
                    num(cal.cy));
      cal.width = static_cast<int>(std::lround(2.0 * cal.cx + 1.0));
      cal.height = static_cast<int>(std::lround(2.0 * cal.cy + 1.0));
    }
    rig.cameras.push_back(cal);
  }
  finish(rig, file);
  return rig;
}

}  // namespace rig_io_detail

void save_kitti_calib(const Rig& rig, const fs::path& path) {
  rig.validate(path.string());
  const Eigen::Isometry3d& rig_from_cam0 = rig.cameras[0].rig_from_cam;
  std::ostringstream s;
  s << std::scientific << std::setprecision(12);
  for (int k = 0; k < rig.num_cameras(); ++k) {
    const CameraCalibration& c = rig.cameras[k];
    const std::string at = path.string() + ": cameras[" + std::to_string(k) + "]";
    if (c.model != CameraModel::kPinhole)
      throw Error(at + ".model: expected pinhole for a KITTI calib.txt, found " +
                  camera_model_name(c.model));
    const Eigen::Isometry3d cam0_from_cam = rig_from_cam0.inverse() * c.rig_from_cam;
    const Eigen::Vector3d t = cam0_from_cam.translation();
    if ((cam0_from_cam.linear() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-9 ||
        std::abs(t.y()) > 1e-9 || std::abs(t.z()) > 1e-9)
      throw Error(at +
                  ".rig_from_cam: expected a camera parallel to camera 0 and displaced only "
                  "along x (KITTI's rectified layout), found another pose");
    s << "P" << k << ":";
    const double row[12] = {c.fx, 0, c.cx, -c.fx * t.x(), 0, c.fy, c.cy, 0, 0, 0, 1, 0};
    for (double v : row) s << " " << v;
    s << "\n";
  }
  std::ofstream f(path);
  if (!f) throw Error(path.string() + ": cannot open for writing");
  f << s.str();
  if (!f) throw Error(path.string() + ": write failed");
}

}  // namespace flexvo
