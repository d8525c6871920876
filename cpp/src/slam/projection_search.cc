#include "motslam/slam/projection_search.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <set>

#include "motslam/features/orb_matcher.h"

namespace motslam {

namespace {

// The step every search ends with: queries[k] (descriptor row k, keypoint (*query_keypoints)[k]
// for the rotation check when given) for points[k], matched to the frame's keypoints that are
// background and hold no point yet; the matched keypoints take their points.
int match_into_frame(Frame& frame, const std::vector<ProjectionQuery>& queries,
                     const cv::Mat& query_descriptors,
                     const std::vector<std::shared_ptr<MapPoint>>& points,
                     const std::vector<cv::KeyPoint>* query_keypoints,
                     const ProjectionSearchParams& params) {
  if (queries.empty()) return 0;
  std::vector<std::uint8_t> taken(frame.size(), 0);
  for (int i = 0; i < frame.size(); ++i) {
    taken[i] = usable(frame.map_point(i)) || !frame.is_background(i) ? 1 : 0;
  }
  auto matches = match_by_projection(queries, query_descriptors, frame.grid(),
                                     frame.descriptors(), params, &taken);
  if (query_keypoints != nullptr) {
    matches = filter_by_rotation(matches, *query_keypoints, frame.keypoints());
  }
  for (const auto& m : matches) frame.set_map_point(m.train, points[m.query]);
  return static_cast<int>(matches.size());
}

// Rows `rows` of `descriptors`, in that order.
cv::Mat descriptor_rows(const cv::Mat& descriptors, const std::vector<int>& rows) {
  cv::Mat out(static_cast<int>(rows.size()), kOrbDescriptorBytes, CV_8UC1);
  // memcpy: a cv::Mat row copy builds two headers per row, which showed in the tracking profile.
  for (size_t k = 0; k < rows.size(); ++k) {
    std::memcpy(out.ptr(static_cast<int>(k)), descriptors.ptr(rows[k]), kOrbDescriptorBytes);
  }
  return out;
}

template <typename Keep>
KeypointSelection select_keypoints(const Frame& frame, const Keep& keep) {
  KeypointSelection s;
  for (int i = 0; i < frame.size(); ++i) {
    if (!keep(i)) continue;
    s.index.push_back(i);
    s.keypoints.push_back(frame.keypoints()[i]);
  }
  s.descriptors = descriptor_rows(frame.descriptors(), s.index);
  return s;
}

cv::Mat point_descriptors(const std::vector<std::shared_ptr<MapPoint>>& points) {
  cv::Mat desc(static_cast<int>(points.size()), kOrbDescriptorBytes, CV_8UC1);
  for (size_t k = 0; k < points.size(); ++k) {
    std::memcpy(desc.ptr(static_cast<int>(k)), points[k]->descriptor().ptr(), kOrbDescriptorBytes);
  }
  return desc;
}

// How the map-point searches (local map, keyframe) predict and accept their matches.
struct MapPointSearch {
  double radius = 0.0;  // at level 0; times scale^predicted level
  bool radius_by_viewing_angle = false;  // ORB-SLAM's RadiusByViewingCos
  double min_view_cos = -std::numeric_limits<double>::infinity();
  ProjectionSearchParams match;
};

// points[k] (with (*point_keypoints)[k], an observation of it, for the rotation check when
// given), projected from the frame's pose and matched; those in view are appended to *in_view.
int search_map_points(Frame& frame, const std::vector<std::shared_ptr<MapPoint>>& points,
                      const std::vector<cv::KeyPoint>* point_keypoints,
                      const PinholeCamera& camera, const OrbConfig& orb,
                      const MapPointSearch& search,
                      std::vector<std::shared_ptr<MapPoint>>* in_view) {
  const Eigen::Vector3d centre = frame.centre();
  const double scale = orb.scale_factor;
  std::vector<ProjectionQuery> queries;
  std::vector<cv::KeyPoint> query_kps;
  std::vector<std::shared_ptr<MapPoint>> query_mps;
  for (size_t k = 0; k < points.size(); ++k) {
    const auto& mp = points[k];
    const std::optional<PointInView> view = project_map_point(*mp, frame.T_cw(), centre, camera);
    if (!view) continue;
    const double view_cos = view->view_cos();
    if (view_cos < search.min_view_cos) continue;
    if (in_view != nullptr) in_view->push_back(mp);
    ProjectionQuery q;
    q.uv = view->uv;
    q.predicted_octave = mp->predict_octave(view->distance, scale, orb.n_levels);
    const double factor = search.radius_by_viewing_angle ? (view_cos > 0.998 ? 2.5 : 4.0) : 1.0;
    q.radius = search.radius * factor * std::pow(scale, q.predicted_octave);
    queries.push_back(q);
    if (point_keypoints != nullptr) query_kps.push_back((*point_keypoints)[k]);
    query_mps.push_back(mp);
  }
  if (queries.empty()) return 0;
  return match_into_frame(frame, queries, point_descriptors(query_mps), query_mps,
                          point_keypoints != nullptr ? &query_kps : nullptr, search.match);
}

}  // namespace

KeypointSelection keypoints_with_points(const Frame& frame) {
  return select_keypoints(frame, [&](int i) { return usable(frame.map_point(i)); });
}

KeypointSelection background_keypoints(const Frame& frame) {
  return select_keypoints(frame, [&](int i) { return frame.is_background(i); });
}

std::optional<PointInView> project_map_point(const MapPoint& mp, const SE3& T_cw,
                                             const Eigen::Vector3d& centre,
                                             const PinholeCamera& camera) {
  const Eigen::Vector3d p_c = T_cw * mp.p_w();
  if (p_c.z() <= 0.0) return std::nullopt;
  const Eigen::Vector2d uv = camera.project(p_c);
  if (!camera.in_image(uv)) return std::nullopt;
  const Eigen::Vector3d ray = mp.p_w() - centre;
  const double distance = ray.norm();
  if (!mp.in_scale_range(distance)) return std::nullopt;
  PointInView view;
  view.uv = uv;
  view.distance = distance;
  view.view_dot = ray.dot(mp.normal());
  return view;
}

int search_by_projection(Frame& frame, const Frame& last, double radius,
                         const PinholeCamera& camera) {
  std::vector<ProjectionQuery> queries;
  std::vector<cv::KeyPoint> query_kps;
  std::vector<std::shared_ptr<MapPoint>> query_mps;
  std::vector<int> rows;
  for (int i = 0; i < last.size(); ++i) {
    const auto& mp = last.map_point(i);
    if (!usable(mp) || last.outlier(i)) continue;
    const Eigen::Vector3d p_c = frame.T_cw() * mp->p_w();
    if (p_c.z() <= 0.0) continue;
    const Eigen::Vector2d uv = camera.project(p_c);
    if (!camera.in_image(uv)) continue;
    ProjectionQuery q;
    q.uv = uv;
    q.radius = radius * last.scale_factor(last.octave(i));
    q.predicted_octave = last.octave(i);
    queries.push_back(q);
    query_kps.push_back(last.keypoints()[i]);
    query_mps.push_back(mp);
    rows.push_back(i);
  }
  if (queries.empty()) return 0;
  const cv::Mat query_desc = descriptor_rows(last.descriptors(), rows);
  // Frame to frame: no ratio test, a window of one octave either side (ORB-SLAM).
  ProjectionSearchParams params;
  params.ratio = 1.0;
  params.octaves_below = 1;
  params.octaves_above = 1;
  return match_into_frame(frame, queries, query_desc, query_mps, &query_kps, params);
}

int search_by_projection(Frame& frame, const std::vector<std::shared_ptr<MapPoint>>& points,
                         double radius, const PinholeCamera& camera, const OrbConfig& orb,
                         std::vector<std::shared_ptr<MapPoint>>* in_view) {
  MapPointSearch search;
  search.radius = radius;
  search.radius_by_viewing_angle = true;
  search.min_view_cos = 0.5;
  return search_map_points(frame, points, nullptr, camera, orb, search, in_view);
}

int search_by_projection(Frame& frame, const KeyFrame& kf, double radius, int max_distance,
                         const PinholeCamera& camera, const OrbConfig& orb) {
  const Frame& ref = kf.frame();
  std::set<long> present;
  for (int i = 0; i < frame.size(); ++i) {
    const auto& mp = frame.map_point(i);
    if (usable(mp)) present.insert(mp->id());
  }
  std::vector<std::shared_ptr<MapPoint>> points;
  std::vector<cv::KeyPoint> keypoints;
  for (int i = 0; i < ref.size(); ++i) {
    const auto& mp = ref.map_point(i);
    if (!usable(mp) || present.count(mp->id())) continue;
    points.push_back(mp);
    keypoints.push_back(ref.keypoints()[i]);
  }
  MapPointSearch search;
  search.radius = radius;
  search.match.max_distance = max_distance;
  search.match.ratio = 1.0;
  search.match.octaves_below = 1;
  search.match.octaves_above = 1;
  return search_map_points(frame, points, &keypoints, camera, orb, search, nullptr);
}

}  // namespace motslam
