// Loader of Middlebury 2014 calib.txt calibrations.
//
// Middlebury 2014 calib.txt: cam0=[f 0 cx; 0 f cy; 0 0 1], cam1=[...], doffs, baseline (mm),
// width, height; cam1's centre is +baseline/1000 m along x of cam0 (the rig frame). Its cx
// differs from cam0's by doffs, which the intrinsics carry as they are.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <map>
#include <sstream>
#include <string>

#include "rigs/rig_io_internal.h"

namespace fs = std::filesystem;

namespace flexvo {
namespace rig_io_detail {

Rig load_middlebury(const fs::path& path) {
  const std::string file = path.string();
  std::istringstream in(read_text(path));
  std::map<std::string, std::string> kv;
  std::string line;
  while (std::getline(in, line)) {
    const size_t eq = line.find('=');
    if (eq == std::string::npos) continue;
    std::string key = line.substr(0, eq), value = line.substr(eq + 1);
    key.erase(std::remove_if(key.begin(), key.end(), ::isspace), key.end());
    while (!value.empty() && std::isspace(static_cast<unsigned char>(value.back())))
      value.pop_back();
    kv[key] = value;
  }
  auto get = [&](const std::string& key, const std::string& expected) {
    const auto it = kv.find(key);
    if (it == kv.end())
      throw Error(file + ": " + key + ": expected " + expected + ", found nothing (missing key)");
    return it->second;
  };
  auto scalar = [&](const std::string& key, bool positive) {
    const std::string expected = positive ? "a positive number" : "a finite number";
    const std::string s = get(key, expected);
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    const bool whole =
        !s.empty() && std::all_of(static_cast<const char*>(end), s.c_str() + s.size(), [](char ch) {
          return std::isspace(static_cast<unsigned char>(ch)) != 0;
        });
    if (!whole) throw Error(file + ": " + key + ": expected " + expected + ", found '" + printable_excerpt(s) + "'");
    if (!std::isfinite(v) || (positive && v <= 0))
      throw Error(file + ": " + key + ": expected " + expected + ", found " + s);
    return v;
  };
  auto matrix = [&](const std::string& key) {
    const std::string expected = "a 3x3 matrix [f 0 cx; 0 f cy; 0 0 1]";
    std::string s = get(key, expected);
    if (s.size() < 2 || s.front() != '[' || s.back() != ']')
      throw Error(file + ": " + key + ": expected " + expected + ", found '" + printable_excerpt(s) + "'");
    s = s.substr(1, s.size() - 2);
    std::replace(s.begin(), s.end(), ';', ' ');
    std::istringstream values(s);
    std::vector<double> v;
    std::string tok;
    while (values >> tok) {
      char* end = nullptr;
      const double d = std::strtod(tok.c_str(), &end);
      if (end != tok.c_str() + tok.size() || !std::isfinite(d))
        throw Error(file + ": " + key + ": expected " + expected + ", found '" + tok + "' in it");
      v.push_back(d);
    }
    if (v.size() != 9)
      throw Error(file + ": " + key + ": expected " + expected + ", found " +
                  std::to_string(v.size()) + " numbers");
    if (v[0] <= 0 || v[4] <= 0)
      throw Error(file + ": " + key + ": expected positive focal lengths, found " + num(v[0]) +
                  ", " + num(v[4]));
    if (v[1] != 0 || v[3] != 0 || v[6] != 0 || v[7] != 0 || v[8] != 1)
      throw Error(file + ": " + key + ": expected " + expected + ", found another matrix");
    return v;
  };
  auto integer = [&](const std::string& key) {
    const double v = scalar(key, true);
    if (v != std::floor(v) || v > 1e6)
      throw Error(file + ": " + key + ": expected a positive integer up to 1000000, found " +
                  num(v));
    return static_cast<int>(v);
  };
  Rig rig;
  rig.rig_frame = "cam0";
  const int width = integer("width"), height = integer("height");
  const double baseline_m = scalar("baseline", true) / 1000.0;
  scalar("doffs", false);  // required by the format; cx of the two cameras already carries it
  for (int k = 0; k < 2; ++k) {
    const std::vector<double> K = matrix("cam" + std::to_string(k));
    CameraCalibration cal;
    cal.name = "cam" + std::to_string(k);
    cal.width = width;
    cal.height = height;
    cal.fx = K[0];
    cal.fy = K[4];
    cal.cx = K[2];
    cal.cy = K[5];
    cal.rig_from_cam.translation() = Eigen::Vector3d(k * baseline_m, 0, 0);
    rig.cameras.push_back(cal);
  }
  finish(rig, file);
  return rig;
}

}  // namespace rig_io_detail

}  // namespace flexvo
