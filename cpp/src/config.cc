#include "motslam/config.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <stdexcept>

namespace motslam {

std::string mode_name(Mode mode) {
  switch (mode) {
    case Mode::kRgbd:
      return "rgbd";
    case Mode::kMono:
      return "mono";
    case Mode::kMotslam:
    default:
      return "motslam";
  }
}

Mode mode_from_name(const std::string& name) {
  if (name == "motslam") return Mode::kMotslam;
  if (name == "rgbd") return Mode::kRgbd;
  if (name == "mono") return Mode::kMono;
  throw std::invalid_argument("mode: expected 'motslam', 'rgbd' or 'mono', got '" + name + "'");
}

std::string association_name(Association association) {
  return association == Association::kWorld3d ? "world3d" : "sort2d";
}

Association association_from_name(const std::string& name) {
  if (name == "sort2d") return Association::kSort2d;
  if (name == "world3d") return Association::kWorld3d;
  throw std::invalid_argument("association: expected 'sort2d' or 'world3d', got '" + name + "'");
}

std::string mapping_name(Mapping mapping) {
  return mapping == Mapping::kThread ? "thread" : "inline";
}

Mapping mapping_from_name(const std::string& name) {
  if (name == "inline") return Mapping::kInline;
  if (name == "thread") return Mapping::kThread;
  throw std::invalid_argument("mapping: expected 'inline' or 'thread', got '" + name + "'");
}

std::string number_text(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  const double a = std::abs(v);
  const bool scientific = a != 0.0 && (a < 1e-4 || a >= 1e16);
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v,
                               scientific ? std::chars_format::scientific
                                          : std::chars_format::fixed);
  std::string s(buf, r.ptr);
  if (!scientific && s.find('.') == std::string::npos) s += ".0";
  return s;
}

namespace {

// Bounds read as written in the table: 0, 1, 0.5.
std::string bound_text(double b, bool is_integer) {
  if (is_integer) return std::to_string(static_cast<long long>(b));
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, b);
  return std::string(buf, r.ptr);
}

template <typename T>
std::string value_text(T v) {
  if constexpr (std::is_same_v<T, double>) {
    return number_text(v);
  } else {
    return std::to_string(v);
  }
}

}  // namespace

std::string expected_form(const Range& r, bool is_integer) {
  const bool lo = std::isfinite(r.lo), hi = std::isfinite(r.hi);
  std::string form = is_integer ? "an integer" : (lo || hi ? "a number" : "a finite number");
  if (lo && hi) {
    if (is_integer && !r.lo_open && !r.hi_open) {
      form += " in " + bound_text(r.lo, true) + ".." + bound_text(r.hi, true);
    } else {
      form += std::string(" in ") + (r.lo_open ? "(" : "[") + bound_text(r.lo, is_integer) +
              ", " + bound_text(r.hi, is_integer) + (r.hi_open ? ")" : "]");
    }
  } else if (lo) {
    form += std::string(r.lo_open ? " > " : " >= ") + bound_text(r.lo, is_integer);
  } else if (hi) {
    form += std::string(r.hi_open ? " < " : " <= ") + bound_text(r.hi, is_integer);
  }
  if (r.note[0] != '\0') form += std::string(" (") + r.note + ")";
  return form;
}

StaticObjectOptions static_object_options(const Config& c) {
  StaticObjectOptions o;
  o.window_seconds = c.static_object_window;
  o.min_samples = c.static_object_min_samples;
  o.max_speed = c.static_object_max_speed;
  o.max_speed_ratio = c.static_object_speed_ratio;
  return o;
}

StandingObjectFusionOptions standing_object_fusion_options(const Config& c) {
  StandingObjectFusionOptions o;
  o.depth_sigma = c.object_detection_depth_sigma;
  o.max_speed = c.object_standing_fusion_max_speed;
  return o;
}

double sort_high_score(const Config& c) {
  return c.sort_low_score < c.min_detection_score ? c.min_detection_score : 0.0;
}

World3dOptions world3d_options(const Config& c) {
  World3dOptions o;
  o.giou_threshold = c.world3d_giou_threshold;
  o.iou_threshold = c.world3d_iou_threshold;
  o.high_score = c.min_detection_score;
  o.low_score = c.world3d_low_score;
  o.max_distance = c.world3d_max_distance;
  o.max_age = c.world3d_max_age;
  o.min_hits = c.world3d_min_hits;
  o.class_aware = c.sort.class_aware;
  o.persistent_confirmation = c.sort.persistent_confirmation;
  return o;
}

PoseOptimizerOptions object_pose_options(const Config& c) {
  PoseOptimizerOptions o;
  o.min_inliers = std::max(3, c.object_min_points_pose);
  return o;
}

void Config::check() const {
  visit_config_fields([this](const auto& f) {
    using T = std::decay_t<decltype(f.of(*this))>;
    if constexpr (!std::is_same_v<T, bool>) {
      const T v = f.of(*this);
      const double d = static_cast<double>(v);
      if (!std::isfinite(d) || !f.range.contains(d)) {
        throw std::invalid_argument("Config." + python_path(f) + ": expected " +
                                    expected_form(f.range, std::is_integral_v<T>) + ", got " +
                                    value_text(v));
      }
    }
  });
  if (orb.min_fast > orb.ini_fast) {
    throw std::invalid_argument("Config.min_fast: expected an integer <= ini_fast (" +
                                std::to_string(orb.ini_fast) + "), got " +
                                std::to_string(orb.min_fast));
  }
  if (!(min_depth < max_depth)) {
    throw std::invalid_argument("Config.max_depth: expected a number > min_depth (" +
                                number_text(min_depth) + "), got " + number_text(max_depth));
  }
  if (max_keyframes != 0 && max_keyframes < max_local_keyframes_ba) {
    throw std::invalid_argument(
        "Config.max_keyframes: expected 0 (unlimited) or an integer >= max_local_keyframes_ba "
        "(" + std::to_string(max_local_keyframes_ba) + "), got " + std::to_string(max_keyframes));
  }
}

}  // namespace motslam
