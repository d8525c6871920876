#pragma once

// The object classes a detection may carry. The ids extend KITTI-MOTS (1 Car, 2 Pedestrian)
// with the other KITTI classes we track, so a KITTI-MOTS instance PNG (class * 1000 +
// instance) decodes with the same table; 0 is the background and no detection's class.

#include <array>
#include <string>

namespace motslam {

struct ObjectClass {
  int id;
  const char* name;  ///< the KITTI type name
};

inline constexpr std::array<ObjectClass, 5> kObjectClasses{
    {{1, "Car"}, {2, "Pedestrian"}, {3, "Cyclist"}, {4, "Van"}, {5, "Truck"}}};

inline bool is_object_class(long id) {
  for (const ObjectClass& c : kObjectClasses) {
    if (c.id == id) return true;
  }
  return false;
}

/// "1 Car, 2 Pedestrian, 3 Cyclist, 4 Van, 5 Truck", as error messages list them.
inline std::string object_class_list() {
  std::string out;
  for (const ObjectClass& c : kObjectClasses) {
    if (!out.empty()) out += ", ";
    out += std::to_string(c.id) + " " + c.name;
  }
  return out;
}

}  // namespace motslam
