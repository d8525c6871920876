#pragma once

// Per-track histories of timed samples (the static-object classifier's positions and the
// standing-object fusion's detections) in an archive: their count, then per track its id, its
// sample count and the samples (Sample::save / load, kBytes each).

#include <cstddef>
#include <deque>
#include <map>

#include "motslam/io/archive.h"

namespace motslam {

template <class Sample>
void save_timed_histories(ArchiveWriter& w, const std::map<int, std::deque<Sample>>& histories) {
  w.size(histories.size());
  for (const auto& [id, h] : histories) {
    w.i32(id);
    w.size(h.size());
    for (const Sample& s : h) s.save(w);
  }
}

/// Errors name `history` (a repeated id) or `samples` (a track's count).
template <class Sample>
std::map<int, std::deque<Sample>> load_timed_histories(ArchiveReader& r, const char* history,
                                                       const char* samples) {
  std::map<int, std::deque<Sample>> out;
  const std::size_t n = r.count(history, 12);
  for (std::size_t k = 0; k < n; ++k) {
    const int id = r.i32(history);
    const std::size_t ns = r.count(samples, Sample::kBytes);
    std::deque<Sample>& h = out[id];
    for (std::size_t j = 0; j < ns; ++j) h.push_back(Sample::load(r));
  }
  if (out.size() != n) r.fail(history, "repeated id");
  return out;
}

}  // namespace motslam
