#include "motslam/objects/giou3d.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace motslam {

namespace {

using Point = Eigen::Vector2d;

double cross(const Point& o, const Point& a, const Point& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

double polygon_area(const std::vector<Point>& p) {
  double s = 0.0;
  for (size_t i = 0, n = p.size(); i < n; ++i) {
    const Point& a = p[i];
    const Point& b = p[(i + 1) % n];
    s += a.x() * b.y() - b.x() * a.y();
  }
  return 0.5 * std::abs(s);
}

// Sutherland-Hodgman: `subject` clipped by every edge of the convex counter-clockwise `clip`.
std::vector<Point> clip_polygon(std::vector<Point> subject, const std::vector<Point>& clip) {
  for (size_t e = 0, m = clip.size(); e < m && !subject.empty(); ++e) {
    const Point& c0 = clip[e];
    const Point& c1 = clip[(e + 1) % m];
    std::vector<Point> out;
    out.reserve(subject.size() + 2);
    for (size_t i = 0, n = subject.size(); i < n; ++i) {
      const Point& p = subject[i];
      const Point& q = subject[(i + 1) % n];
      const double dp = cross(c0, c1, p), dq = cross(c0, c1, q);
      if (dp >= 0.0) out.push_back(p);
      if ((dp >= 0.0) != (dq >= 0.0)) {
        const double t = dp / (dp - dq);
        out.push_back(p + t * (q - p));
      }
    }
    subject = std::move(out);
  }
  return subject;
}

// Andrew's monotone chain; the hull's area.
double hull_area(std::vector<Point> pts) {
  std::sort(pts.begin(), pts.end(), [](const Point& a, const Point& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  std::vector<Point> hull(2 * pts.size());
  size_t k = 0;
  for (const Point& p : pts) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], p) <= 0.0) --k;
    hull[k++] = p;
  }
  for (size_t i = pts.size() - 1, t = k + 1; i > 0; --i) {
    const Point& p = pts[i - 1];
    while (k >= t && cross(hull[k - 2], hull[k - 1], p) <= 0.0) --k;
    hull[k++] = p;
  }
  hull.resize(k > 0 ? k - 1 : 0);
  return polygon_area(hull);
}

std::vector<Point> to_points(const std::array<Point, 4>& c) { return {c.begin(), c.end()}; }

std::vector<Point> ccw(const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 2>>& m) {
  std::vector<Point> p;
  for (Eigen::Index i = 0; i < m.rows(); ++i) p.emplace_back(m(i, 0), m(i, 1));
  return p;
}

double bev_intersection(const OrientedBox& a, const OrientedBox& b) {
  return polygon_area(clip_polygon(to_points(a.bev_corners()), to_points(b.bev_corners())));
}

double height_overlap(const OrientedBox& a, const OrientedBox& b) {
  const double lo = std::max(a.centre.y() - a.h / 2.0, b.centre.y() - b.h / 2.0);
  const double hi = std::min(a.centre.y() + a.h / 2.0, b.centre.y() + b.h / 2.0);
  return std::max(0.0, hi - lo);
}

}  // namespace

OrientedBox OrientedBox::from_vector(const Eigen::Matrix<double, 7, 1>& v) {
  OrientedBox b;
  b.centre = v.head<3>();
  b.yaw = v(3);
  b.l = v(4);
  b.w = v(5);
  b.h = v(6);
  return b;
}

Eigen::Matrix<double, 7, 1> OrientedBox::to_vector() const {
  Eigen::Matrix<double, 7, 1> v;
  v << centre, yaw, l, w, h;
  return v;
}

std::array<Eigen::Vector2d, 4> OrientedBox::bev_corners() const {
  // rot_y: an object-frame offset (dx, dz) lands at (c dx + s dz, -s dx + c dz) in x-z.
  const double c = std::cos(yaw), s = std::sin(yaw);
  auto corner = [&](double dx, double dz) {
    return Point(centre.x() + c * dx + s * dz, centre.z() - s * dx + c * dz);
  };
  const double hl = l / 2.0, hw = w / 2.0;
  // The clipping needs one winding: counter-clockwise in (x, z), reversed when not.
  std::array<Point, 4> p{corner(hl, -hw), corner(hl, hw), corner(-hl, hw), corner(-hl, -hw)};
  double s2 = 0.0;
  for (int i = 0; i < 4; ++i) {
    const Point& a = p[i];
    const Point& b = p[(i + 1) % 4];
    s2 += a.x() * b.y() - b.x() * a.y();
  }
  if (s2 < 0.0) std::reverse(p.begin(), p.end());
  return p;
}

double convex_intersection_area(
    const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 2>>& a,
    const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 2>>& b) {
  return polygon_area(clip_polygon(ccw(a), ccw(b)));
}

double iou_3d(const OrientedBox& a, const OrientedBox& b) {
  const double inter = bev_intersection(a, b) * height_overlap(a, b);
  const double uni = a.l * a.w * a.h + b.l * b.w * b.h - inter;
  return uni > 0.0 ? inter / uni : 0.0;
}

double giou_3d(const OrientedBox& a, const OrientedBox& b) {
  const double inter = bev_intersection(a, b) * height_overlap(a, b);
  const double uni = a.l * a.w * a.h + b.l * b.w * b.h - inter;
  std::vector<Point> all = to_points(a.bev_corners());
  for (const Point& p : b.bev_corners()) all.push_back(p);
  const double span = std::max(a.centre.y() + a.h / 2.0, b.centre.y() + b.h / 2.0) -
                      std::min(a.centre.y() - a.h / 2.0, b.centre.y() - b.h / 2.0);
  const double enclosing = hull_area(std::move(all)) * span;
  if (!(uni > 0.0) || !(enclosing > 0.0)) return -1.0;
  return inter / uni - (enclosing - uni) / enclosing;
}

}  // namespace motslam
