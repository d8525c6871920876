#include "motslam/io/config_codec.h"

#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace motslam {

namespace {

enum ConfigTag : std::uint8_t { kTagBool = 1, kTagInt = 2, kTagDouble = 3, kTagString = 4 };

struct ConfigValue {
  std::uint8_t tag = 0;
  std::int64_t i = 0;
  double d = 0.0;
  std::string s;
  bool used = false;
};

template <typename T>
constexpr std::uint8_t tag_of() {
  if constexpr (std::is_same_v<T, bool>) {
    return kTagBool;
  } else if constexpr (std::is_same_v<T, int>) {
    return kTagInt;
  } else {
    static_assert(std::is_same_v<T, double>, "Config fields: bool, int or double");
    return kTagDouble;
  }
}

ConfigValue real(double d) {
  ConfigValue v;
  v.tag = kTagDouble;
  v.d = d;
  return v;
}

ConfigValue integer(std::int64_t i) {
  ConfigValue v;
  v.tag = kTagInt;
  v.i = i;
  return v;
}

}  // namespace

void write_config(ArchiveWriter& w, const Config& config) {
  std::vector<std::pair<std::string, ConfigValue>> entries;
  visit_config_fields([&](const auto& f) {
    using T = typename std::decay_t<decltype(f)>::value_type;
    ConfigValue v;
    v.tag = tag_of<T>();
    if constexpr (std::is_same_v<T, double>) {
      v.d = f.of(config);
    } else {
      v.i = static_cast<std::int64_t>(f.of(config));
    }
    entries.emplace_back(field_key(f), v);
  });
  const PinholeCamera& cam = config.camera;
  entries.emplace_back("camera.fx", real(cam.fx()));
  entries.emplace_back("camera.fy", real(cam.fy()));
  entries.emplace_back("camera.cx", real(cam.cx()));
  entries.emplace_back("camera.cy", real(cam.cy()));
  entries.emplace_back("camera.width", integer(cam.width()));
  entries.emplace_back("camera.height", integer(cam.height()));
  ConfigValue mode;
  mode.tag = kTagString;
  mode.s = mode_name(config.mode);
  entries.emplace_back("mode", mode);
  // Written only when it is not the default, so that a sort2d system's file is unchanged.
  if (config.association != Association::kSort2d) {
    ConfigValue association;
    association.tag = kTagString;
    association.s = association_name(config.association);
    entries.emplace_back("association", association);
  }
  // The same for the mapping: an inline system's file is as before.
  if (config.mapping != Mapping::kInline) {
    ConfigValue mapping;
    mapping.tag = kTagString;
    mapping.s = mapping_name(config.mapping);
    entries.emplace_back("mapping", mapping);
  }

  w.size(entries.size());
  for (const auto& [name, v] : entries) {
    w.string(name);
    w.u8(v.tag);
    switch (v.tag) {
      case kTagBool:
        w.boolean(v.i != 0);
        break;
      case kTagInt:
        w.i64(v.i);
        break;
      case kTagDouble:
        w.f64(v.d);
        break;
      default:
        w.string(v.s);
    }
  }
}

Config read_config(ArchiveReader& r) {
  std::map<std::string, ConfigValue> values;
  const std::size_t n = r.count("config", 10);
  for (std::size_t k = 0; k < n; ++k) {
    const std::string name = r.string("config name");
    ConfigValue v;
    v.tag = r.u8("config type");
    switch (v.tag) {
      case kTagBool:
        v.i = r.boolean("config value") ? 1 : 0;
        break;
      case kTagInt:
        v.i = r.i64("config value");
        break;
      case kTagDouble:
        v.d = r.f64("config value");
        break;
      case kTagString:
        v.s = r.string("config value");
        break;
      default:
        r.fail("config", "setting '" + name + "' has an unknown type " + std::to_string(v.tag));
    }
    if (!values.emplace(name, v).second) r.fail("config", "setting '" + name + "' repeated");
  }
  auto take = [&](const std::string& name, std::uint8_t tag) -> ConfigValue* {
    const auto it = values.find(name);
    if (it == values.end()) return nullptr;
    if (it->second.tag != tag) {
      r.fail("config", "setting '" + name + "' has type " + std::to_string(it->second.tag) +
                           ", expected " + std::to_string(tag));
    }
    it->second.used = true;
    return &it->second;
  };
  auto int_value = [&](const std::string& name, const ConfigValue& v, std::int64_t lo) {
    if (v.i < lo || v.i > std::numeric_limits<int>::max()) {
      r.fail("config", "setting '" + name + "' out of range");
    }
    return static_cast<int>(v.i);
  };

  Config config;
  // Files written before these settings existed ran Ceres with its default tolerance; they
  // continue as they did.
  config.ba_function_tolerance = 1e-6;
  config.ba_use_ceres = true;
  visit_config_fields([&](const auto& f) {
    using T = typename std::decay_t<decltype(f)>::value_type;
    const std::string key = field_key(f);
    const ConfigValue* v = take(key, tag_of<T>());
    if (!v) return;
    if constexpr (std::is_same_v<T, double>) {
      f.of(config) = v->d;
    } else if constexpr (std::is_same_v<T, bool>) {
      f.of(config) = v->i != 0;
    } else {
      f.of(config) = int_value(key, *v, std::numeric_limits<int>::min());
    }
  });
  const PinholeCamera& def = config.camera;
  double cam_d[4] = {def.fx(), def.fy(), def.cx(), def.cy()};
  int cam_i[2] = {def.width(), def.height()};
  const char* d_names[4] = {"camera.fx", "camera.fy", "camera.cx", "camera.cy"};
  for (int k = 0; k < 4; ++k) {
    if (const ConfigValue* v = take(d_names[k], kTagDouble)) cam_d[k] = v->d;
  }
  const char* i_names[2] = {"camera.width", "camera.height"};
  for (int k = 0; k < 2; ++k) {
    if (const ConfigValue* v = take(i_names[k], kTagInt)) cam_i[k] = int_value(i_names[k], *v, 0);
  }
  try {
    config.camera = PinholeCamera(cam_d[0], cam_d[1], cam_d[2], cam_d[3], cam_i[0], cam_i[1]);
    if (const ConfigValue* v = take("mode", kTagString)) config.mode = mode_from_name(v->s);
    if (const ConfigValue* v = take("association", kTagString)) {
      config.association = association_from_name(v->s);
    }
    if (const ConfigValue* v = take("mapping", kTagString)) config.mapping = mapping_from_name(v->s);
  } catch (const std::invalid_argument& e) {
    r.fail("config", e.what());
  }
  for (const auto& [name, v] : values) {
    if (!v.used) r.fail("config", "unknown setting '" + name + "'");
  }
  return config;
}

}  // namespace motslam
