// Small helpers for `flexvo bench`: repeated timing with medians, a table and JSON output.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "runtime/error.h"

namespace flexvo::cli {

struct BenchStats {
  double median = NAN, min = NAN, p95 = NAN;
};

inline BenchStats stats_of(std::vector<double> v) {
  BenchStats s;
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return std::isnan(x); }), v.end());
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.min = v.front();
  s.median = v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  s.p95 = v[std::min(v.size() - 1, size_t(std::ceil(0.95 * double(v.size()))) - 1)];
  return s;
}

inline double now_ms() {
  using clock = std::chrono::steady_clock;
  return std::chrono::duration<double, std::milli>(clock::now().time_since_epoch()).count();
}

struct BenchSize {
  int width, height;
  std::string label() const { return std::to_string(width) + "x" + std::to_string(height); }
};

inline const std::vector<BenchSize>& bench_sizes() {
  static const std::vector<BenchSize> sizes = {{640, 480}, {1241, 376}, {1280, 720}, {2048, 2048}};
  return sizes;
}

// --size values (WxH, each side >= min_side); none given: the four benchmark sizes.
inline std::vector<BenchSize> parse_bench_sizes(const std::vector<std::string>& given, int min_side) {
  if (given.empty()) return bench_sizes();
  std::vector<BenchSize> out;
  for (const auto& s : given) {
    int w = 0, h = 0;
    if (std::sscanf(s.c_str(), "%dx%d", &w, &h) != 2 || w < min_side || h < min_side)
      throw Error("--size: expected WxH with integers >= " + std::to_string(min_side) +
                  ", found '" + s + "'");
    out.push_back({w, h});
  }
  return out;
}

// --json output; nothing when `path` is empty.
inline void write_bench_json(const std::string& path, const nlohmann::json& j) {
  if (path.empty()) return;
  std::ofstream f(path);
  if (!f) throw Error(path + ": cannot open for writing");
  f << j.dump(2) << "\n";
  if (!f) throw Error(path + ": write failed");
}

}  // namespace flexvo::cli
