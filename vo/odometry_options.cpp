// OdometryOptions: one table of every option (key, field, check), used to load YAML, apply
// overrides, validate and print, so the four can never disagree. Validation goes through
// check_option (vo/option_check.h) like that of the nested options.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <iomanip>
#include <set>
#include <sstream>
#include <variant>

#include "runtime/error.h"
#include "runtime/excerpt.h"
#include "vo/odometry.h"
#include "vo/option_check.h"

namespace flexvo {
namespace {

// A config file is small; a bigger one is not one (and is not parsed).
constexpr uintmax_t kMaxConfigBytes = 1 << 20;

using FieldPtr = std::variant<double*, int*, bool*, std::string*, uint32_t*>;

struct Field {
  std::string key;
  FieldPtr ptr;
  // Empty when fine, else "expected ...".
  std::function<std::string(const OdometryOptions&)> check;
};

std::string positive(double v) { return v > 0 && std::isfinite(v) ? "" : "expected a positive number"; }
std::string share(double v) { return v >= 0 && v <= 1 ? "" : "expected a number in [0, 1]"; }
std::string ratio_or_off(double v) {
  return v == 0 || (v > 1 && std::isfinite(v)) ? "" : "expected 0 (off) or a ratio > 1";
}

// Every field of OdometryOptions and its nested options, except tracker.tracking_pairs and
// mapper.pairs, which the odometry sets from pairs / tracking_pairs / mapping_pairs. Fields of
// the nested structs are checked by their own validate().
std::vector<Field> fields(OdometryOptions& o) {
  auto& t = o.tracker;
  auto& m = o.mapper;
  auto& k = o.keyframe;
  std::vector<Field> f = {
      {"rig_model", &o.rig_model,
       [](const OdometryOptions& x) {
         const auto& names = rig_model_names();
         if (x.rig_model == "auto" ||
             std::find(names.begin(), names.end(), x.rig_model) != names.end())
           return std::string();
         return "expected one of auto, " + rig_model_names_text();
       }},
      {"pan_lambda", &o.pan_lambda, [](const OdometryOptions& x) { return share(x.pan_lambda); }},
      {"pairs", &o.pairs, nullptr},
      {"tracking_pairs", &o.tracking_pairs, nullptr},
      {"mapping_pairs", &o.mapping_pairs, nullptr},
      {"pyramid_levels", &o.pyramid_levels,
       [](const OdometryOptions& x) {
         return x.pyramid_levels >= 1 && x.pyramid_levels <= 8 ? "" : "expected an integer in [1, 8]";
       }},
      {"image_scale", &o.image_scale,
       [](const OdometryOptions& x) {
         return x.image_scale > 0 && x.image_scale <= 1 ? "" : "expected a number in (0, 1]";
       }},
      {"seed", &o.seed, nullptr},
      {"calibrate_first_frame", &o.calibrate_first_frame, nullptr},
      {"keyframe.distance", &k.distance,
       [](const OdometryOptions& x) { return positive(x.keyframe.distance); }},
      {"keyframe.first_distance", &k.first_distance,
       [](const OdometryOptions& x) { return positive(x.keyframe.first_distance); }},
      {"keyframe.min_frames", &k.min_frames,
       [](const OdometryOptions& x) {
         return x.keyframe.min_frames >= 1 ? "" : "expected an integer >= 1";
       }},
      {"keyframe.far_distance", &k.far_distance,
       [](const OdometryOptions& x) { return positive(x.keyframe.far_distance); }},
      {"keyframe.far_angle_deg", &k.far_angle_deg,
       [](const OdometryOptions& x) { return positive(x.keyframe.far_angle_deg); }},
      {"keyframe.rms_ratio", &k.rms_ratio,
       [](const OdometryOptions& x) { return ratio_or_off(x.keyframe.rms_ratio); }},
      {"keyframe.angle_deg", &k.angle_deg,
       [](const OdometryOptions& x) { return positive(x.keyframe.angle_deg); }},
      {"keyframe.min_valid_share", &k.min_valid_share,
       [](const OdometryOptions& x) { return share(x.keyframe.min_valid_share); }},
      {"keyframe.max_frames", &k.max_frames,
       [](const OdometryOptions& x) {
         return x.keyframe.max_frames >= 1 ? "" : "expected an integer >= 1";
       }},
      {"rig_prior.sigma_deg", &o.rig_prior.sigma_deg, nullptr},
      {"rig_prior.time_constant_s", &o.rig_prior.time_constant_s,
       [](const OdometryOptions& x) { return positive(x.rig_prior.time_constant_s); }},
      {"rig_prior.max_sigmas", &o.rig_prior.max_sigmas,
       [](const OdometryOptions& x) { return positive(x.rig_prior.max_sigmas); }},
      {"max_hypotheses", &o.max_hypotheses,
       [](const OdometryOptions& x) {
         return x.max_hypotheses >= 0 && x.max_hypotheses <= 16 ? ""
                                                                : "expected an integer in [0, 16]";
       }},
      {"feature_start", &o.feature_start, nullptr},
      {"hypothesis_angle_deg", &o.hypothesis_angle_deg,
       [](const OdometryOptions& x) { return positive(x.hypothesis_angle_deg); }},
      {"suspect_rms_ratio", &o.suspect_rms_ratio,
       [](const OdometryOptions& x) { return ratio_or_off(x.suspect_rms_ratio); }},
      {"retry_level", &o.retry_level,
       [](const OdometryOptions& x) {
         return x.retry_level >= -1 && x.retry_level <= 12
                    ? ""
                    : "expected -1 (off) or a pyramid level in [0, 12]";
       }},
      {"initial_pan_range_deg", &o.initial_pan_range_deg,
       [](const OdometryOptions& x) {
         return x.initial_pan_range_deg >= 0 && x.initial_pan_range_deg <= 5
                    ? ""
                    : "expected degrees in [0, 5]";
       }},
      {"initial_pan_step_deg", &o.initial_pan_step_deg,
       [](const OdometryOptions& x) { return positive(x.initial_pan_step_deg); }},
      {"initial_pan_wide_deg", &o.initial_pan_wide_deg,
       [](const OdometryOptions& x) {
         return x.initial_pan_wide_deg >= 0 && x.initial_pan_wide_deg <= 10
                    ? ""
                    : "expected degrees in [0, 10] (0: off)";
       }},
      {"initial_pan_wide_share", &o.initial_pan_wide_share,
       [](const OdometryOptions& x) {
         return x.initial_pan_wide_share >= 0 && x.initial_pan_wide_share <= 1
                    ? ""
                    : "expected a ratio in [0, 1]";
       }},
      {"initial_pan_second_distance", &o.initial_pan_second_distance,
       [](const OdometryOptions& x) {
         return x.initial_pan_second_distance >= 0 ? "" : "expected a distance >= 0 (0: off)";
       }},
      {"pan_resettle_keyframes", &o.pan_resettle_keyframes,
       [](const OdometryOptions& x) {
         return x.pan_resettle_keyframes >= 0 ? "" : "expected an integer >= 0 (0: off)";
       }},
      {"tracker.points.block_size", &t.points.block_size, nullptr},
      {"tracker.points.gradient_offset", &t.points.gradient_offset, nullptr},
      {"tracker.points.min_gradient", &t.points.min_gradient, nullptr},
      {"tracker.points.keep_block_best", &t.points.keep_block_best, nullptr},
      {"tracker.points.max_depth_spread", &t.points.max_depth_spread, nullptr},
      {"tracker.levels", &t.levels, nullptr},
      {"tracker.finest_level", &t.finest_level, nullptr},
      {"tracker.max_iterations", &t.max_iterations, nullptr},
      {"tracker.speculate_max_points", &t.speculate_max_points, nullptr},
      {"tracker.convergence_eps", &t.convergence_eps, nullptr},
      {"tracker.min_step", &t.min_step, nullptr},
      {"tracker.initial_lambda", &t.initial_lambda, nullptr},
      {"tracker.lambda_down", &t.lambda_down, nullptr},
      {"tracker.lambda_up", &t.lambda_up, nullptr},
      {"tracker.max_lambda", &t.max_lambda, nullptr},
      {"tracker.noise_sigma", &t.noise_sigma, nullptr},
      {"tracker.huber_k", &t.huber_k, nullptr},
      {"tracker.estimate_brightness", &t.estimate_brightness, nullptr},
      {"tracker.depth_variance_weighting", &t.depth_variance_weighting, nullptr},
      {"tracker.apply_post_step", &t.apply_post_step, nullptr},
      {"tracker.ok_valid_share", &t.ok_valid_share, nullptr},
      {"tracker.weak_valid_share", &t.weak_valid_share, nullptr},
      {"tracker.ok_rms", &t.ok_rms, nullptr},
      {"tracker.weak_rms", &t.weak_rms, nullptr},
      {"tracker.workgroup_size", &t.workgroup_size, nullptr},
      {"tracker.points_per_invocation", &t.points_per_invocation, nullptr},
      {"tracker.reduction", &t.reduction, nullptr},
      {"mapper.min_idepth", &m.min_idepth, nullptr},
      {"mapper.max_idepth", &m.max_idepth, nullptr},
      {"mapper.prior_sigmas", &m.prior_sigmas, nullptr},
      {"mapper.min_search_px", &m.min_search_px, nullptr},
      {"mapper.max_search_steps", &m.max_search_steps, nullptr},
      {"mapper.max_search_fraction", &m.max_search_fraction, nullptr},
      {"mapper.min_search_reach_px", &m.min_search_reach_px, nullptr},
      {"mapper.min_epl_gradient", &m.min_epl_gradient, nullptr},
      {"mapper.min_epl_gradient_new", &m.min_epl_gradient_new, nullptr},
      {"mapper.image_noise_sigma", &m.image_noise_sigma, nullptr},
      {"mapper.pose_sigma_px", &m.pose_sigma_px, nullptr},
      {"mapper.max_ssd", &m.max_ssd, nullptr},
      {"mapper.ambiguity", &m.ambiguity, nullptr},
      {"mapper.max_scale_change", &m.max_scale_change, nullptr},
      {"mapper.init_half_window", &m.init_half_window, nullptr},
      {"mapper.coarse_min_px", &m.coarse_min_px, nullptr},
      {"mapper.select_rows", &m.select_rows, nullptr},
      {"mapper.outlier_sigmas", &m.outlier_sigmas, nullptr},
      {"mapper.fail_var_factor", &m.fail_var_factor, nullptr},
      {"mapper.max_var", &m.max_var, nullptr},
      {"mapper.max_validity", &m.max_validity, nullptr},
      {"mapper.max_blacklist", &m.max_blacklist, nullptr},
      {"mapper.max_blacklist_new", &m.max_blacklist_new, nullptr},
      {"mapper.obs_correlation", &m.obs_correlation, nullptr},
      {"mapper.regularise_radius", &m.regularise_radius, nullptr},
      {"mapper.agree_sigmas", &m.agree_sigmas, nullptr},
      {"mapper.min_support", &m.min_support, nullptr},
      {"mapper.fill_min", &m.fill_min, nullptr},
      {"mapper.smoothing", &m.smoothing, nullptr},
      {"mapper.propagation_rel_sigma", &m.propagation_rel_sigma, nullptr},
      {"mapper.occlusion_margin", &m.occlusion_margin, nullptr},
      {"mapper.fit_brightness", &m.fit_brightness, nullptr},
  };
  return f;
}

std::string to_text(const FieldPtr& p) {
  std::ostringstream s;
  std::visit(
      [&](auto* v) {
        using T = std::remove_pointer_t<decltype(v)>;
        if constexpr (std::is_same_v<T, bool>) s << (*v ? "true" : "false");
        else if constexpr (std::is_same_v<T, std::string>) s << '"' << *v << '"';
        else s << *v;
      },
      p);
  return s.str();
}

void assign(const FieldPtr& p, const std::string& value, const std::string& where) {
  std::visit(
      [&](auto* v) {
        using T = std::remove_pointer_t<decltype(v)>;
        if constexpr (std::is_same_v<T, std::string>) {
          *v = value;
        } else if constexpr (std::is_same_v<T, bool>) {
          if (value == "true" || value == "1" || value == "yes") *v = true;
          else if (value == "false" || value == "0" || value == "no") *v = false;
          else throw Error(where + ": expected true or false, found '" + printable_excerpt(value) + "'");
        } else {
          std::istringstream in(value);
          T parsed{};
          in >> parsed;
          if (!in || !(in >> std::ws).eof())
            throw Error(where + ": expected " +
                        (std::is_floating_point_v<T> ? std::string("a number")
                                                     : std::string("an integer")) +
                        ", found '" + printable_excerpt(value) + "'");
          if constexpr (std::is_floating_point_v<T>)
            if (!std::isfinite(parsed))
              throw Error(where + ": expected a finite number, found '" + printable_excerpt(value) + "'");
          if constexpr (std::is_same_v<T, uint32_t>)
            if (value.find('-') != std::string::npos)
              throw Error(where + ": expected a non-negative integer, found '" + printable_excerpt(value) + "'");
          *v = parsed;
        }
      },
      p);
}

void walk(const YAML::Node& node, const std::string& prefix, OdometryOptions& o,
          const std::string& file) {
  if (!node.IsMap())
    throw Error(file + ": " + (prefix.empty() ? std::string("top level") : prefix) +
                ": expected a mapping of option names to values");
  auto table = fields(o);
  std::set<std::string> seen;
  for (const auto& kv : node) {
    if (!kv.first.IsScalar())
      throw Error(file + ": line " + std::to_string(kv.first.Mark().line + 1) +
                  ": expected an option name, found a list or map as a key");
    const std::string key = prefix + printable_excerpt(kv.first.Scalar());
    // yaml-cpp keeps both values of a repeated key; one would silently win.
    if (!seen.insert(key).second)
      throw Error(file + ": " + key + ": expected once, found again at line " +
                  std::to_string(kv.first.Mark().line + 1));
    if (kv.second.IsMap()) {
      walk(kv.second, key + ".", o, file);
      continue;
    }
    bool found = false;
    for (const auto& f : table)
      if (f.key == key) {
        if (!kv.second.IsScalar())
          throw Error(file + ": " + key + ": expected a single value");
        assign(f.ptr, kv.second.Scalar(), file + ": " + key);
        found = true;
      }
    if (!found) {
      // Name a close sibling to help with typos.
      std::string hint;
      const auto dot = key.rfind('.');
      const std::string group = dot == std::string::npos ? "" : key.substr(0, dot + 1);
      for (const auto& f : table)
        if (f.key.rfind(group, 0) == 0 && (group.size() || f.key.find('.') == std::string::npos))
          hint += (hint.empty() ? "" : ", ") + f.key.substr(group.size());
      throw Error(file + ": unknown option '" + key + "'" +
                  (hint.empty() ? "" : " (known" + (group.empty() ? std::string("") : " in " + group) +
                                           ": " + hint + ")"));
    }
  }
}

}  // namespace

void OdometryOptions::validate(const std::string& source) const {
  auto copy = *this;
  for (const auto& f : fields(copy))
    if (f.check) {
      const std::string e = f.check(*this);
      check_option(e.empty(), source + ": " + f.key, e + ", found " + to_text(f.ptr));
    }
  tracker.validate(source + ": tracker.");
  rig_prior.sigmas_rad(-1, source + ": rig_prior.sigma_deg");  // syntax; the count is checked per model
  mapper.validate(source + ": mapper.");
}

OdometryOptions OdometryOptions::from_yaml(const std::filesystem::path& path) {
  OdometryOptions o;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw Error(path.string() + ": config file not found");
  if (std::filesystem::is_directory(path, ec))
    throw Error(path.string() + ": expected a config file, found a folder");
  const uintmax_t bytes = std::filesystem::file_size(path, ec);
  if (ec) throw Error(path.string() + ": cannot read the config file: " + ec.message());
  if (bytes > kMaxConfigBytes)
    throw Error(path.string() + ": expected a config file of at most 1 MiB, found " +
                std::to_string(bytes) + " bytes");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot read the config file (unreadable)");
  std::ostringstream text;
  text << in.rdbuf();
  YAML::Node root;
  try {
    root = YAML::Load(text.str());
  } catch (const YAML::Exception& e) {
    throw Error(path.string() + ": line " + std::to_string(e.mark.line + 1) +
                ": not valid YAML (" + e.msg + ")");
  }
  if (!root.IsNull()) walk(root, "", o, path.string());
  o.validate(path.string());
  return o;
}

void OdometryOptions::set(const std::string& key, const std::string& value,
                          const std::string& source) {
  for (const auto& f : fields(*this))
    if (f.key == key) {
      assign(f.ptr, value, source + ": " + key);
      return;
    }
  throw Error(source + ": unknown option '" + key + "'");
}

void OdometryOptions::print(std::ostream& out) const {
  auto copy = *this;
  for (const auto& f : fields(copy)) out << f.key << ": " << to_text(f.ptr) << "\n";
}

}  // namespace flexvo
