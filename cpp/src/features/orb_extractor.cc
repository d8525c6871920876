#include "motslam/features/orb_extractor.h"

#include <opencv2/core/utility.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <exception>
#include <numeric>
#include <stdexcept>
#include <string>

#include "motslam/features/fast_cells.h"

namespace motslam {

double octave_inv_sigma2(int octave, double scale_factor) {
  if (octave < 0) throw std::invalid_argument("octave_inv_sigma2: octave must be >= 0");
  if (!(scale_factor >= 1.0) || !std::isfinite(scale_factor)) {
    throw std::invalid_argument("octave_inv_sigma2: scale_factor must be finite and >= 1");
  }
  return 1.0 / std::pow(scale_factor, 2.0 * octave);
}

namespace {

constexpr double kPi = 3.14159265358979323846;

// Half-width of the circular orientation patch for each row offset |v| = 0..kHalfPatchSize.
const std::array<int, OrbExtractor::kHalfPatchSize + 1>& circle_half_widths() {
  static const std::array<int, OrbExtractor::kHalfPatchSize + 1> umax = [] {
    // The pixels with u^2 + v^2 <= r^2 + r (about (r + 1/2)^2): a disc symmetric under the
    // swap of u and v, so that a linear ramp has its centroid exactly along its gradient.
    std::array<int, OrbExtractor::kHalfPatchSize + 1> u{};
    const int r = OrbExtractor::kHalfPatchSize;
    for (int v = 0; v <= r; ++v) {
      int w = 0;
      while ((w + 1) * (w + 1) + v * v <= r * r + r) ++w;
      u[v] = w;
    }
    return u;
  }();
  return umax;
}

// A quadtree node: the half-open box [x0, x1) x [y0, y1) and the candidates inside it.
struct QuadNode {
  float x0, x1, y0, y1;
  std::vector<int> members;

  // Splitting can separate two distinct integer pixels only while the box is 1 px or larger.
  bool splittable() const { return members.size() > 1 && (x1 - x0 >= 1.f || y1 - y0 >= 1.f); }
};

// The non-empty children of `node`, in the order top-left, top-right, bottom-left, bottom-right.
std::vector<QuadNode> split(const QuadNode& node, const std::vector<cv::KeyPoint>& kps) {
  const float xm = 0.5f * (node.x0 + node.x1), ym = 0.5f * (node.y0 + node.y1);
  std::array<QuadNode, 4> child = {QuadNode{node.x0, xm, node.y0, ym, {}},
                                   QuadNode{xm, node.x1, node.y0, ym, {}},
                                   QuadNode{node.x0, xm, ym, node.y1, {}},
                                   QuadNode{xm, node.x1, ym, node.y1, {}}};
  for (int i : node.members) {
    const cv::Point2f& p = kps[i].pt;
    child[(p.x < xm ? 0 : 1) + (p.y < ym ? 0 : 2)].members.push_back(i);
  }
  std::vector<QuadNode> out;
  for (QuadNode& c : child) {
    if (!c.members.empty()) out.push_back(std::move(c));
  }
  return out;
}

// Replaces nodes[k] by its children (the first in place, the others at the end); returns the
// children's indices.
std::vector<size_t> split_in_place(std::vector<QuadNode>& nodes, size_t k,
                                   const std::vector<cv::KeyPoint>& kps) {
  std::vector<QuadNode> children = split(nodes[k], kps);
  std::vector<size_t> where = {k};
  nodes[k] = std::move(children[0]);
  for (size_t c = 1; c < children.size(); ++c) {
    where.push_back(nodes.size());
    nodes.push_back(std::move(children[c]));
  }
  return where;
}

void require(bool ok, const std::string& message) {
  if (!ok) throw std::invalid_argument(message);
}

}  // namespace

float intensity_centroid_angle(const cv::Mat& grey, int u, int v) {
  const auto& umax = circle_half_widths();
  const int r = OrbExtractor::kHalfPatchSize;
  // int sums are exact here (|m10|, |m01| < 15 * 255 * 31 * 31) and let the compiler vectorise
  // the row loop, which 64-bit products on SSE2 do not.
  int m01 = 0, m10 = 0;
  for (int dv = -r; dv <= r; ++dv) {
    const uchar* row = grey.ptr<uchar>(v + dv) + u;
    const int w = umax[std::abs(dv)];
    int row_m10 = 0, row_sum = 0;
    for (int du = -w; du <= w; ++du) {
      const int I = row[du];
      row_m10 += du * I;
      row_sum += I;
    }
    m10 += row_m10;
    m01 += dv * row_sum;
  }
  double deg = std::atan2(static_cast<double>(m01), static_cast<double>(m10)) * 180.0 / kPi;
  if (deg < 0.0) deg += 360.0;
  if (deg >= 360.0) deg -= 360.0;
  return static_cast<float>(deg);
}

std::vector<cv::KeyPoint> distribute_quadtree(const std::vector<cv::KeyPoint>& candidates,
                                              float x0, float x1, float y0, float y1,
                                              int target) {
  if (candidates.empty() || target <= 0 || !(x1 > x0) || !(y1 > y0)) return {};

  // Root nodes: about square, side by side along the longer axis (KITTI: three or four).
  const int n_roots = std::max(1, static_cast<int>(std::lround((x1 - x0) / (y1 - y0))));
  const float root_w = (x1 - x0) / static_cast<float>(n_roots);
  std::vector<QuadNode> nodes;
  for (int r = 0; r < n_roots; ++r) {
    nodes.push_back(QuadNode{x0 + r * root_w, r + 1 == n_roots ? x1 : x0 + (r + 1) * root_w, y0,
                             y1, {}});
  }
  for (int i = 0; i < static_cast<int>(candidates.size()); ++i) {
    const int r = static_cast<int>((candidates[i].pt.x - x0) / root_w);
    nodes[std::clamp(r, 0, n_roots - 1)].members.push_back(i);
  }
  nodes.erase(std::remove_if(nodes.begin(), nodes.end(),
                             [](const QuadNode& n) { return n.members.empty(); }),
              nodes.end());

  const size_t want = static_cast<size_t>(target);
  std::vector<size_t> last_children;  // the nodes made by the last split
  while (nodes.size() < want) {
    std::vector<size_t> expandable;
    for (size_t k = 0; k < nodes.size(); ++k) {
      if (nodes[k].splittable()) expandable.push_back(k);
    }
    if (expandable.empty()) break;
    if (nodes.size() + 3 * expandable.size() <= want) {
      // Every split fits in the budget: split all of them.
      for (size_t k : expandable) split_in_place(nodes, k, candidates);
      last_children.clear();
      continue;
    }
    // The last round: the most crowded nodes first, until the budget is met.
    std::stable_sort(expandable.begin(), expandable.end(), [&](size_t a, size_t b) {
      return nodes[a].members.size() > nodes[b].members.size();
    });
    for (size_t k : expandable) {
      last_children = split_in_place(nodes, k, candidates);
      if (nodes.size() >= want) break;
    }
  }

  // The strongest candidate of each node (the earlier one on ties).
  std::vector<int> best(nodes.size());
  for (size_t k = 0; k < nodes.size(); ++k) {
    int b = nodes[k].members.front();
    for (int i : nodes[k].members) {
      if (candidates[i].response > candidates[b].response) b = i;
    }
    best[k] = b;
  }
  std::vector<bool> dropped(nodes.size(), false);
  if (nodes.size() > want) {
    // The last split overshot by up to three: drop its weakest children, which share a
    // crowded region, so the spread elsewhere stays.
    std::stable_sort(last_children.begin(), last_children.end(), [&](size_t a, size_t b) {
      return candidates[best[a]].response < candidates[best[b]].response;
    });
    for (size_t e = 0; e < nodes.size() - want && e < last_children.size(); ++e) {
      dropped[last_children[e]] = true;
    }
  }
  std::vector<int> picked;
  for (size_t k = 0; k < nodes.size(); ++k) {
    if (!dropped[k]) picked.push_back(best[k]);
  }
  std::sort(picked.begin(), picked.end());  // candidate order: independent of the tree layout
  std::vector<cv::KeyPoint> out;
  out.reserve(picked.size());
  for (int i : picked) out.push_back(candidates[i]);
  return out;
}

OrbExtractor::OrbExtractor(const OrbConfig& config) : config_(config) {
  require(config.n_features >= 1, "n_features: expected an integer >= 1, got " +
                                      std::to_string(config.n_features));
  require(config.scale_factor > 1.0 && std::isfinite(config.scale_factor),
          "scale_factor: expected a number > 1, got " + std::to_string(config.scale_factor));
  require(config.n_levels >= 1,
          "n_levels: expected an integer >= 1, got " + std::to_string(config.n_levels));
  require(config.ini_fast >= 1 && config.ini_fast <= 255,
          "ini_fast: expected an integer in [1, 255], got " + std::to_string(config.ini_fast));
  require(config.min_fast >= 1 && config.min_fast <= config.ini_fast,
          "min_fast: expected an integer in [1, ini_fast], got " +
              std::to_string(config.min_fast));

  const int L = config.n_levels;
  scale_factors_.resize(L);
  inv_scale_factors_.resize(L);
  level_sigma2_.resize(L);
  inv_level_sigma2_.resize(L);
  for (int l = 0; l < L; ++l) {
    scale_factors_[l] = std::pow(config.scale_factor, l);
    inv_scale_factors_[l] = 1.0 / scale_factors_[l];
    level_sigma2_[l] = scale_factors_[l] * scale_factors_[l];
    inv_level_sigma2_[l] = 1.0 / level_sigma2_[l];
  }

  // Geometric budget: level l gets n_0 / scale_factor^l, the n_l summing to n_features.
  const double ratio = 1.0 / config.scale_factor;
  double per_level = config.n_features * (1.0 - ratio) / (1.0 - std::pow(ratio, L));
  features_per_level_.assign(L, 0);
  int sum = 0;
  for (int l = 0; l + 1 < L; ++l) {
    features_per_level_[l] = static_cast<int>(std::lround(per_level));
    sum += features_per_level_[l];
    per_level *= ratio;
  }
  features_per_level_[L - 1] = std::max(config.n_features - sum, 0);
}

cv::Point2f level_to_image(const cv::Point2f& p, const cv::Size& level_size,
                           const cv::Size& image_size) {
  const double sx = static_cast<double>(image_size.width) / level_size.width;
  const double sy = static_cast<double>(image_size.height) / level_size.height;
  return {static_cast<float>((p.x + 0.5) * sx - 0.5), static_cast<float>((p.y + 0.5) * sy - 0.5)};
}

cv::Mat compute_orb_descriptors(const cv::Mat& level_grey,
                                const std::vector<cv::KeyPoint>& keypoints) {
  require(level_grey.type() == CV_8UC1, "level_grey: expected a CV_8UC1 image");
  const float b = static_cast<float>(OrbExtractor::kEdgeThreshold);
  for (const cv::KeyPoint& kp : keypoints) {
    if (!(kp.pt.x >= b && kp.pt.x < level_grey.cols - b && kp.pt.y >= b &&
          kp.pt.y < level_grey.rows - b)) {
      throw std::invalid_argument(
          "keypoints: (" + std::to_string(kp.pt.x) + ", " + std::to_string(kp.pt.y) +
          ") is closer than " + std::to_string(OrbExtractor::kEdgeThreshold) +
          " px to the border of a " + std::to_string(level_grey.cols) + "x" +
          std::to_string(level_grey.rows) + " image");
    }
  }
  if (keypoints.empty()) return cv::Mat(0, 32, CV_8UC1);
  // OpenCV's ORB on this one image (one level, octave 0): with given keypoints it keeps their
  // angles, blurs the image with the 7x7 sigma-2 Gaussian and samples the standard pattern;
  // its own border filter (at kEdgeThreshold) has nothing left to drop.
  cv::Ptr<cv::ORB> orb =
      cv::ORB::create(static_cast<int>(keypoints.size()), 1.2f, 1, OrbExtractor::kEdgeThreshold,
                      0, 2, cv::ORB::FAST_SCORE, OrbExtractor::kPatchSize, 20);
  std::vector<cv::KeyPoint> work = keypoints;
  for (cv::KeyPoint& kp : work) {
    kp.octave = 0;
    kp.size = static_cast<float>(OrbExtractor::kPatchSize);
  }
  cv::Mat desc;
  orb->compute(level_grey, work, desc);
  bool same = work.size() == keypoints.size() && desc.rows == static_cast<int>(keypoints.size()) &&
              desc.cols == 32 && desc.type() == CV_8UC1;
  for (size_t i = 0; same && i < keypoints.size(); ++i) {
    same = work[i].pt == keypoints[i].pt && work[i].angle == keypoints[i].angle;  // no reorder
  }
  if (!same) throw std::logic_error("compute_orb_descriptors: OpenCV changed the keypoints");
  return desc;
}

std::vector<cv::Mat> OrbExtractor::build_pyramid(const cv::Mat& grey) const {
  std::vector<cv::Mat> pyramid(config_.n_levels);
  pyramid[0] = grey;
  for (int l = 1; l < config_.n_levels; ++l) {
    const cv::Size size(
        std::max(1, static_cast<int>(std::lround(grey.cols * inv_scale_factors_[l]))),
        std::max(1, static_cast<int>(std::lround(grey.rows * inv_scale_factors_[l]))));
    cv::resize(pyramid[l - 1], pyramid[l], size, 0, 0, cv::INTER_LINEAR);
  }
  return pyramid;
}

OrbFeatures OrbExtractor::extract_level(int level, const cv::Mat& img, const cv::Mat& mask,
                                        const cv::Size& image_size) const {
  const FastCellGrid grid = orb_cell_grid(img.size(), kEdgeThreshold, kCellSize);
  OrbFeatures out;
  if (grid.max_x - grid.min_x < 7 || grid.max_y - grid.min_y < 7 ||
      features_per_level_[level] == 0) {
    return out;
  }
  const double scale = scale_factors_[level];

  std::vector<cv::KeyPoint> candidates =
      detect_fast_in_cells(img, grid, config_.ini_fast, config_.min_fast);
  if (!mask.empty()) {
    const auto masked_out = [&](const cv::KeyPoint& kp) {
      const cv::Point2f p0 = level_to_image(kp.pt, img.size(), image_size);
      const int u = std::clamp(static_cast<int>(std::lround(p0.x)), 0, mask.cols - 1);
      const int v = std::clamp(static_cast<int>(std::lround(p0.y)), 0, mask.rows - 1);
      return mask.at<uchar>(v, u) == 0;
    };
    candidates.erase(std::remove_if(candidates.begin(), candidates.end(), masked_out),
                     candidates.end());
  }

  std::vector<cv::KeyPoint> kps =
      distribute_quadtree(candidates, static_cast<float>(grid.min_x),
                          static_cast<float>(grid.max_x), static_cast<float>(grid.min_y),
                          static_cast<float>(grid.max_y), features_per_level_[level]);
  if (kps.empty()) return out;
  for (cv::KeyPoint& kp : kps) {
    kp.angle = intensity_centroid_angle(img, static_cast<int>(std::lround(kp.pt.x)),
                                        static_cast<int>(std::lround(kp.pt.y)));
    kp.octave = level;
    kp.size = static_cast<float>(kPatchSize * scale);
  }

  out.descriptors = compute_orb_descriptors(img, kps);
  for (cv::KeyPoint& kp : kps) kp.pt = level_to_image(kp.pt, img.size(), image_size);
  out.keypoints = std::move(kps);
  return out;
}

OrbFeatures OrbExtractor::extract(const cv::Mat& image, const cv::Mat& mask) const {
  require(!image.empty(), "image: expected a non-empty 8-bit image");
  require(image.type() == CV_8UC1 || image.type() == CV_8UC3,
          "image: expected an 8-bit image of 1 or 3 channels (CV_8UC1 or CV_8UC3)");
  require(mask.empty() || (mask.type() == CV_8UC1 && mask.size() == image.size()),
          "mask: expected an empty mask or a CV_8UC1 mask of the image's size");
  cv::Mat grey;
  if (image.type() == CV_8UC3) {
    cv::cvtColor(image, grey, cv::COLOR_RGB2GRAY);
  } else {
    grey = image;
  }
  const std::vector<cv::Mat> pyramid = build_pyramid(grey);

  // The levels are independent: this thread and up to cv::getNumThreads() - 1 helpers take
  // them in turn, each into its own slot, joined in level order, so the output does not depend
  // on the thread count or the schedule. Own threads (worker_threads.h) rather than
  // cv::parallel_for_: ThreadSanitizer (scripts/tsan.sh) cannot see the synchronisation inside
  // OpenCV's pool.
  const int L = config_.n_levels;
  std::vector<OrbFeatures> levels(L);
  std::vector<std::exception_ptr> errors(L);
  std::atomic<int> next_level{0};
  const auto work = [&] {
    for (int l = next_level++; l < L; l = next_level++) {
      try {
        levels[l] = extract_level(l, pyramid[l], mask, grey.size());
      } catch (...) {
        errors[l] = std::current_exception();  // rethrown below with its own type
      }
    }
  };
  workers_->run(std::max(0, std::min(cv::getNumThreads(), L) - 1), work);
  for (const std::exception_ptr& e : errors) {
    if (e) std::rethrow_exception(e);
  }

  OrbFeatures out;
  std::size_t n = 0;
  for (const OrbFeatures& f : levels) n += f.keypoints.size();
  out.keypoints.reserve(n);
  out.descriptors.create(static_cast<int>(n), 32, CV_8UC1);
  int row = 0;
  for (const OrbFeatures& f : levels) {
    if (f.keypoints.empty()) continue;
    out.keypoints.insert(out.keypoints.end(), f.keypoints.begin(), f.keypoints.end());
    f.descriptors.copyTo(out.descriptors.rowRange(row, row + f.descriptors.rows));
    row += f.descriptors.rows;
  }
  return out;
}

}  // namespace motslam
