// Pair presets and explicit pair lists.
#include "vo/camera_pairs.h"

#include <algorithm>
#include <sstream>

#include "runtime/error.h"

namespace flexvo {
namespace {

std::vector<CameraPair> all_static(int n) {
  std::vector<CameraPair> out;
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b)
      if (a != b) out.push_back({a, b});
  return out;
}

int parse_camera(const std::string& text, int n, const std::string& field,
                 const std::string& spec) {
  size_t used = 0;
  int cam = -1;
  try {
    cam = std::stoi(text, &used);
  } catch (...) {
    used = 0;
  }
  if (used != text.size() || text.empty())
    throw Error(field + ": '" + spec + "': expected a preset (L2L, intra, all, optionally +S) or a "
                "list like 0-0,0-1; '" + text + "' is not a camera index");
  if (cam < 0 || cam >= n)
    throw Error(field + ": '" + spec + "' names camera " + std::to_string(cam) +
                " but the rig has " + std::to_string(n) + " camera(s) (0.." +
                std::to_string(n - 1) + ")");
  return cam;
}

}  // namespace

uint64_t depth_observation_records(const Rig& rig, const PairConfig& pairs) {
  uint64_t records = 0;
  for (const auto* set : {&pairs.dynamic_pairs, &pairs.static_pairs}) {
    uint64_t n = 0;
    for (const auto& p : *set)
      n += uint64_t(rig.cameras.at(p.key_cam).width) * uint64_t(rig.cameras.at(p.key_cam).height);
    records = std::max(records, n);
  }
  return records;
}

PairConfig parse_pairs(const std::string& spec, int n, const std::string& field) {
  PairConfig cfg;
  cfg.description = spec;
  std::string base = spec;
  bool with_static = false;
  if (base.size() >= 2 && (base.ends_with("+S") || base.ends_with("+s"))) {
    with_static = true;
    base = base.substr(0, base.size() - 2);
  }
  if (base == "L2L") {
    cfg.dynamic_pairs = {{0, 0}};
  } else if (base == "intra") {
    for (int c = 0; c < n; ++c) cfg.dynamic_pairs.push_back({c, c});
  } else if (base == "all" || base == "LR2LR") {
    for (int a = 0; a < n; ++a)
      for (int b = 0; b < n; ++b) cfg.dynamic_pairs.push_back({a, b});
  } else {
    std::stringstream ss(base);
    std::string item;
    while (std::getline(ss, item, ',')) {
      const auto dash = item.find('-');
      if (dash == std::string::npos)
        throw Error(field + ": '" + spec + "': expected a preset (L2L, intra, all, optionally +S) "
                    "or a list like 0-0,0-1; found '" + item + "'");
      CameraPair p{parse_camera(item.substr(0, dash), n, field, spec),
                   parse_camera(item.substr(dash + 1), n, field, spec)};
      for (const auto& q : cfg.dynamic_pairs)
        if (q == p) throw Error(field + ": '" + spec + "' lists pair " + item + " twice");
      cfg.dynamic_pairs.push_back(p);
    }
    if (cfg.dynamic_pairs.empty())
      throw Error(field + ": empty pair list; expected a preset (L2L, intra, all, optionally +S) "
                  "or a list like 0-0,0-1");
  }
  if (with_static) cfg.static_pairs = all_static(n);
  return cfg;
}

std::string format_pairs(const std::vector<CameraPair>& pairs) {
  std::string out;
  for (const auto& p : pairs) {
    if (!out.empty()) out += ',';
    out += std::to_string(p.key_cam);
    out += '-';
    out += std::to_string(p.frame_cam);
  }
  return out;
}

}  // namespace flexvo
