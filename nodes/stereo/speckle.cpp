#include "nodes/stereo/speckle.hpp"

#include <algorithm>
#include <cstring>

#include "runtime/error.hpp"

namespace mxr::stereo {

namespace {

constexpr std::uint64_t kOnes = 0x0101010101010101ull;

// The first x in [from, to) whose byte in `mask` (bytes 0 / 1) equals `value`, else `to`;
// eight bytes at a time.
int first_of(const std::uint8_t* mask, int from, int to, bool value) {
  const std::uint64_t flip = value ? 0 : kOnes;
  int x = from;
  for (; x + 8 <= to; x += 8) {
    std::uint64_t word;
    std::memcpy(&word, mask + x, 8);
    if (word ^ flip) return x + __builtin_ctzll(word ^ flip) / 8;  // little-endian bytes
  }
  for (; x < to; ++x)
    if (bool(mask[x]) == value) return x;
  return to;
}

// Which pixels of row d are in some region (valid), joined to their left neighbour (left)
// and to the pixel above (up; `above` = null for the first row). |a - b| <= limit in
// 16-bit lanes: max - min of two int16 is 0 .. 65535, exact in uint16.
[[gnu::target_clones("avx2", "default")]] void row_masks(
    const std::int16_t* __restrict d, const std::int16_t* __restrict above, int w,
    std::int16_t invalid, std::uint16_t limit, std::uint8_t* __restrict valid,
    std::uint8_t* __restrict left, std::uint8_t* __restrict up) {
  const auto near = [limit](std::int16_t a, std::int16_t b) {
    return static_cast<std::uint16_t>(std::max(a, b) - std::min(a, b)) <= limit;
  };
  for (int x = 0; x < w; ++x) valid[x] = d[x] != invalid;
  if (w > 0) left[0] = 0;
  for (int x = 1; x < w; ++x) left[x] = valid[x] & valid[x - 1] & near(d[x], d[x - 1]);
  if (above)
    for (int x = 0; x < w; ++x) up[x] = valid[x] & (above[x] != invalid) & near(d[x], above[x]);
}

// Root of i; every link points to a lower index, so the path only descends.
int find(std::vector<int>& parent, int i) {
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];
    i = parent[i];
  }
  return i;
}

}  // namespace

void SpeckleFilter::apply(cv::Mat& disparity, std::int16_t invalid, int max_size, int max_diff) {
  if (disparity.type() != CV_16SC1) throw Error("speckle filter: the map must be CV_16SC1");
  const int w = disparity.cols, h = disparity.rows;
  runs_.clear();
  parent_.clear();
  row_first_.assign(h + 1, 0);
  valid_.resize(w);
  left_.resize(w);
  up_.resize(w);
  const std::uint8_t *valid = valid_.data(), *left = left_.data(), *up = up_.data();
  const std::uint16_t limit = static_cast<std::uint16_t>(std::clamp(max_diff, 0, 65535));

  for (int y = 0; y < h; ++y) {
    row_masks(disparity.ptr<std::int16_t>(y), y > 0 ? disparity.ptr<std::int16_t>(y - 1) : nullptr,
              w, invalid, limit, valid_.data(), left_.data(), up_.data());

    const int first = row_first_[y] = static_cast<int>(runs_.size());
    for (int x = first_of(valid, 0, w, true); x < w; x = first_of(valid, x, w, true)) {
      const int end = first_of(left, x + 1, w, false);
      runs_.push_back({x, end - 1});
      parent_.push_back(static_cast<int>(parent_.size()));
      x = end;
    }
    if (y == 0) continue;

    // Join each run to the runs above that it touches through a connected pair.
    const int above_end = first;
    int j = row_first_[y - 1];
    for (int i = first; i < static_cast<int>(runs_.size()); ++i) {
      const Run r = runs_[i];
      while (j < above_end && runs_[j].x1 < r.x0) ++j;
      for (int k = j; k < above_end && runs_[k].x0 <= r.x1; ++k) {
        const int a = std::max(r.x0, runs_[k].x0), b = std::min(r.x1, runs_[k].x1);
        if (first_of(up, a, b + 1, true) > b) continue;
        const int ri = find(parent_, i), rk = find(parent_, k);
        if (ri != rk) parent_[std::max(ri, rk)] = std::min(ri, rk);
      }
    }
  }
  const int n = static_cast<int>(runs_.size());
  row_first_[h] = n;

  // Roots in one ascending pass (a parent's root is known before its children's), then
  // region sizes, then the small regions cleared.
  size_.assign(n, 0);
  for (int i = 0; i < n; ++i) {
    parent_[i] = parent_[parent_[i]];
    size_[parent_[i]] += runs_[i].x1 - runs_[i].x0 + 1;
  }
  for (int y = 0; y < h; ++y) {
    std::int16_t* d = disparity.ptr<std::int16_t>(y);
    for (int i = row_first_[y]; i < row_first_[y + 1]; ++i)
      if (size_[parent_[i]] <= max_size) std::fill(d + runs_[i].x0, d + runs_[i].x1 + 1, invalid);
  }
}

}  // namespace mxr::stereo
