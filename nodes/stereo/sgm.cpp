#include "nodes/stereo/sgm.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "nodes/band_pool.hpp"
#include "nodes/stereo/sgm_kernel.hpp"
#include "nodes/stereo/speckle.hpp"
#include "runtime/error.hpp"

namespace mxr::stereo {

std::string check(const SgmParams& p) {
  if (std::string range = check_search_range(p.num_disparities, p.min_disparity); !range.empty())
    return range;
  if (p.p1 < 0 || p.p1 > 100)
    return "p1 must be in 0..100 (got " + std::to_string(p.p1) + ")";
  if (p.p2 <= p.p1 || p.p2 > 1000)
    return "p2 must be larger than p1 (" + std::to_string(p.p1) + ") and at most 1000 (got " +
           std::to_string(p.p2) + ")";
  if (p.p2_gradient < 0) return "p2_gradient must be >= 0";
  if (p.paths != 4 && p.paths != 8) return "paths must be 4 or 8 (got " + std::to_string(p.paths) + ")";
  if (p.uniqueness_ratio < 0 || p.uniqueness_ratio > 100)
    return "uniqueness_ratio must be in 0..100 (got " + std::to_string(p.uniqueness_ratio) + ")";
  if (p.speckle_window < 0 || p.speckle_range < 0)
    return "speckle_window and speckle_range must be >= 0";
  if (p.threads < 1 || p.threads > 64)
    return "threads must be in 1..64 (got " + std::to_string(p.threads) + ")";
  return "";
}

namespace {

using sgm::kMaxCost;
constexpr int kCensusW = 9, kCensusH = 7;
constexpr std::int16_t kInvalid = std::numeric_limits<std::int16_t>::min();

enum Hole : std::uint8_t { kValid = 0, kOccluded = 1, kMismatch = 2 };

// 9x7 census: one bit per neighbour, set when the neighbour is darker than the centre;
// neighbours 16j .. 16j + 15 (in raster order) go to plane j, so 16-bit lanes hold them.
// `mirror` stores each row right to left, at offset `pad` of rows `stride` long, so that
// the right-image candidates x - d of a left pixel lie at increasing addresses.
// avx512: rows from census_row_avx512 (the CPU has AVX-512 BW).
[[gnu::target_clones("avx2", "default")]] void census(const cv::Mat& grey, bool mirror, int pad,
                                                     int stride, bool avx512, cv::Mat& padded,
                                                     std::vector<std::uint16_t>& row,
                                                     std::array<std::vector<std::uint16_t>, 4>& out) {
  cv::copyMakeBorder(grey, padded, kCensusH / 2, kCensusH / 2, kCensusW / 2, kCensusW / 2,
                     cv::BORDER_REPLICATE);
  const int w = grey.cols;
  row.resize(4 * std::size_t(w));
  // Every row is written below; the pads (right view) are read but their costs replaced
  // by the maximum, so they are zeroed once, not per frame.
  for (auto& plane : out) plane.resize(std::size_t(grey.rows) * stride);
  std::uint16_t* const planes[4] = {row.data(), row.data() + w, row.data() + 2 * w, row.data() + 3 * w};
  for (int y = 0; y < grey.rows; ++y) {
    if (avx512) {
      sgm::census_row_avx512(padded, y, w, planes);
    } else {
      const std::uint8_t* centre = padded.ptr<std::uint8_t>(y + kCensusH / 2) + kCensusW / 2;
      int bit = 0;
      for (int dy = 0; dy < kCensusH; ++dy)
        for (int dx = 0; dx < kCensusW; ++dx) {
          if (dy == kCensusH / 2 && dx == kCensusW / 2) continue;
          std::uint16_t* __restrict c = planes[bit / 16];
          if (bit % 16 == 0) std::fill(c, c + w, std::uint16_t(0));
          const std::uint8_t* n = padded.ptr<std::uint8_t>(y + dy) + dx;
          for (int x = 0; x < w; ++x) c[x] = std::uint16_t((c[x] << 1) | (n[x] < centre[x]));
          ++bit;
        }
    }
    for (int j = 0; j < 4; ++j) {
      std::uint16_t* o = out[j].data() + std::size_t(y) * stride + pad;
      if (mirror)
        std::reverse_copy(planes[j], planes[j] + w, o);
      else
        std::copy(planes[j], planes[j] + w, o);
    }
  }
}

// out[x] = f[x], or from[x] where f[x] is invalid (hole filling's scans).
[[gnu::target_clones("arch=x86-64-v4", "avx2", "default")]] void take_where_invalid(
    const std::int16_t* __restrict f, const std::int16_t* __restrict from,
    std::int16_t* __restrict out, int count) {
  for (int x = 0; x < count; ++x) {
    const std::int16_t other = from[x];  // read either way, so that the loop has no branch
    out[x] = f[x] != kInvalid ? f[x] : other;
  }
}

// Per-thread buffers of the winner search: the right view's winners, pad lanes either side.
struct WinnerScratch {
  std::vector<std::uint16_t> right_cost, right_disp;
  std::vector<std::int16_t> best;
  void resize(int width, int pad) {
    right_cost.resize(width + 2 * pad);
    right_disp.resize(width + 2 * pad);
    best.resize(width);
  }
};

// Winner, uniqueness and sub-pixel fit of the left view of row y; winners of the right
// view from the same sums; then the left-right check, which also says why a pixel failed.
// total: the row's sums, [x][d].
void winner_row(const SgmParams& p, void (*winners)(const sgm::WinnerRow&),
                void (*fit)(const sgm::FitRow&), int pad, const std::uint16_t* total, int y,
                WinnerScratch& scratch, cv::Mat& fixed, cv::Mat& holes) {
  const int n = p.num_disparities, width = fixed.cols;
  std::fill(scratch.right_cost.begin(), scratch.right_cost.end(),
            std::numeric_limits<std::uint16_t>::max());
  std::fill(scratch.right_disp.begin(), scratch.right_disp.end(), std::uint16_t(0));
  std::int16_t* best = scratch.best.data();
  winners({total, width, n, p.min_disparity, pad, p.uniqueness_ratio, scratch.right_cost.data(),
           scratch.right_disp.data(), best});
  std::int16_t* out = fixed.ptr<std::int16_t>(y);
  std::uint8_t* hole = holes.ptr<std::uint8_t>(y);
  fit({total, best, width, n, p.min_disparity, p.subpixel, kInvalid, out});
  for (int x = 0; x < width; ++x) hole[x] = best[x] < 0 ? kMismatch : kValid;
  if (p.lr_check < 0) return;
  const std::uint16_t* right_disp = scratch.right_disp.data() + pad;
  for (int x = 0; x < width; ++x) {
    if (best[x] < 0) continue;
    const int xr = x - p.min_disparity - best[x];
    const int dr = xr >= 0 && xr < width ? right_disp[width - 1 - xr] : -1;
    if (dr >= 0 && std::abs(dr - best[x]) <= p.lr_check) continue;
    out[x] = kInvalid;
    // The right camera sees something nearer at xr: this pixel is hidden there.
    hole[x] = dr > best[x] ? kOccluded : kMismatch;
  }
}

bool cpu_has(Simd simd) {
  switch (simd) {
    case Simd::Avx2: return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("popcnt");
    case Simd::Avx512:
      return cpu_has(Simd::Avx2) && __builtin_cpu_supports("avx512bw") &&
             __builtin_cpu_supports("avx512bitalg");
    default: return true;
  }
}

}  // namespace

void sgm::sweep_baseline(const Frame& f, bool diagonals, const Rows& rows, Pass& pass,
                         RowSink sink, void* context) {
  sweep<VectorOps<U16x8>>(f, diagonals, rows, pass, sink, context);
}

void sgm::winners_baseline(const WinnerRow& r) { winners<U16x8>(r); }

void sgm::fit_baseline(const FitRow& r) {
  const std::uint16_t* total = r.total;
  for (int x = 0; x < r.width; ++x, total += r.n) {
    const int bd = r.best[x];
    if (bd < 0) {
      r.out[x] = r.none;
      continue;
    }
    float shift = 0;
    if (r.mode != Subpixel::None && bd > 0 && bd < r.n - 1) {
      const float cm = total[bd - 1], c = total[bd], cp = total[bd + 1];
      const float denom = r.mode == Subpixel::Parabola ? 2 * (cm - 2 * c + cp) : 2 * (std::max(cm, cp) - c);
      if (denom > 0) shift = (cm - cp) / denom;
    }
    // std::lround (half away from zero) without its call: v - int(v) is exact in float.
    const float v = (r.min_disparity + bd + shift) * 16;
    const int whole = static_cast<int>(v);
    const float frac = v - static_cast<float>(whole);
    r.out[x] = static_cast<std::int16_t>(whole + (frac >= 0.5f) - (frac <= -0.5f));
  }
}

struct SemiGlobalMatcher::Impl {
  SgmParams p;
  Simd simd = Simd::Baseline;
  std::array<std::array<std::vector<std::uint16_t>, 4>, 2> census_planes;  // left, right
  std::array<std::vector<std::uint16_t>, 2> census_row;
  std::array<cv::Mat, 2> padded;
  std::array<std::uint16_t, 256> p2_by_step;
  sgm::Buffer sums;
  std::array<sgm::Pass, 2> passes;
  std::array<WinnerScratch, 2> winners;
  std::array<cv::Mat, 8> nearest;  // fill_holes: per direction
  cv::Mat fixed, holes, filled, median_in, median_out, hole_mask;
  SpeckleFilter speckles;
  BandPool pool;

  Impl(const SgmParams& params, Simd s) : p(params), pool(std::min(params.threads, 2)) {
    if (s == Simd::Auto) s = cpu_has(Simd::Avx512) ? Simd::Avx512 : cpu_has(Simd::Avx2) ? Simd::Avx2 : Simd::Baseline;
    if (!cpu_has(s)) throw Error(std::string("this CPU has no ") + to_string(s));
    simd = s;
    for (int step = 0; step < 256; ++step)
      p2_by_step[step] = std::uint16_t(
          p.p2_gradient == 0 ? p.p2
                             : std::max(p.p1 + 1, p.p2 * p.p2_gradient / (p.p2_gradient + step)));
  }

  // Hirschmueller 2008, 4.3: each hole takes the disparities first met along 8
  // directions; occlusions the second lowest (the background), mismatches the median.
  void fill_holes() {
    const int w = fixed.cols, h = fixed.rows, threads = pool.size();
    constexpr int kDirs = 8;
    static const int dx[kDirs] = {1, -1, 0, 0, 1, -1, 1, -1};
    static const int dy[kDirs] = {0, 0, 1, -1, 1, -1, -1, 1};
    for (int k = 0; k < kDirs; ++k) nearest[k].create(h, w, CV_16SC1);
    // nearest[k]: the valid disparity first met from each pixel going against direction k;
    // the threads take the directions in turn.
    pool.run([&](int i) {
      for (int k = i; k < kDirs; k += threads) {
        const int sy = dy[k] > 0 ? 1 : -1, sx = dx[k] > 0 ? 1 : -1;
        for (int y = sy > 0 ? 0 : h - 1; y >= 0 && y < h; y += sy) {
          const std::int16_t* __restrict f = fixed.ptr<std::int16_t>(y);
          std::int16_t* __restrict out = nearest[k].ptr<std::int16_t>(y);
          const int py = y - dy[k];
          if (dy[k] == 0) {  // along the row: each pixel takes its predecessor's, in order
            std::int16_t last = kInvalid;
            for (int x = sx > 0 ? 0 : w - 1; x >= 0 && x < w; x += sx)
              out[x] = last = f[x] != kInvalid ? f[x] : last;
            continue;
          }
          // From the row before (none on the first): independent pixels, in any order, so
          // the compiler vectorises the interior; the pixel whose predecessor lies outside
          // the image keeps its own value or none.
          if (py < 0 || py >= h) {
            for (int x = 0; x < w; ++x) out[x] = f[x];
            continue;
          }
          const std::int16_t* before = nearest[k].ptr<std::int16_t>(py);
          const int x0 = std::max(0, dx[k]), x1 = std::min(w, w + dx[k]);
          for (int x = 0; x < x0; ++x) out[x] = f[x];
          for (int x = x1; x < w; ++x) out[x] = f[x];
          take_where_invalid(f + x0, before + x0 - dx[k], out + x0, x1 - x0);
        }
      }
    });
    fixed.copyTo(filled);
    pool.run([&](int i) {
      std::array<std::int16_t, kDirs> found;
      for (int y = h * i / threads; y < h * (i + 1) / threads; ++y)
        for (int x = 0; x < w; ++x) {
          if (fixed.at<std::int16_t>(y, x) != kInvalid) continue;
          int m = 0;  // found[0..m) sorted
          for (int k = 0; k < kDirs; ++k) {
            const std::int16_t d = nearest[k].at<std::int16_t>(y, x);
            if (d == kInvalid) continue;
            int j = m++;
            for (; j > 0 && found[j - 1] > d; --j) found[j] = found[j - 1];
            found[j] = d;
          }
          if (m == 0) continue;
          filled.at<std::int16_t>(y, x) =
              holes.at<std::uint8_t>(y, x) == kOccluded ? found[std::min(1, m - 1)] : found[m / 2];
        }
    });
    std::swap(fixed, filled);
  }

  // 3x3 median (cv::medianBlur on 16 bits, holes as 0); holes stay holes.
  void median3() {
    const std::int16_t offset = std::int16_t(16 - 16 * p.min_disparity);
    cv::compare(fixed, kInvalid, hole_mask, cv::CMP_EQ);
    fixed.convertTo(median_in, CV_16U, 1, offset);
    median_in.setTo(0, hole_mask);
    cv::medianBlur(median_in, median_out, 3);
    median_out.convertTo(filled, CV_16S, 1, -offset);
    filled.setTo(kInvalid, hole_mask);
    std::swap(fixed, filled);
  }

  // Receives each row's full sums from a sweep's second half.
  struct Sink {
    Impl* impl;
    int thread;
    void (*winners)(const sgm::WinnerRow&);
    void (*fit)(const sgm::FitRow&);
    int pad;
  };
  static void winners_of(void* context, int y, const std::uint16_t* total) {
    const Sink& sink = *static_cast<const Sink*>(context);
    Impl& m = *sink.impl;
    winner_row(m.p, sink.winners, sink.fit, sink.pad, total, y, m.winners[sink.thread], m.fixed, m.holes);
  }

  void compute(const cv::Mat& left, const cv::Mat& right, cv::Mat& disparity) {
    check_grey_pair("semi-global matcher", left, right);
    const int w = left.cols, h = left.rows, n = p.num_disparities;
    const int threads = pool.size();
    const bool census_avx512 = simd == Simd::Avx512;
    // Every candidate address of a left pixel lies in its right row.
    const int pad = n + std::abs(p.min_disparity) + 1, right_stride = w + 2 * pad;
    pool.run([&](int i) {
      if (i == 0) census(left, false, 0, w, census_avx512, padded[0], census_row[0], census_planes[0]);
      if (i == 1 || threads == 1)
        census(right, true, pad, right_stride, census_avx512, padded[1], census_row[1], census_planes[1]);
    });
    sgm::Frame f{};
    for (int j = 0; j < 4; ++j) {
      f.left[j] = census_planes[0][j].data();
      f.right[j] = census_planes[1][j].data();
    }
    f.right_stride = right_stride;
    f.pad = pad;
    f.grey = &left;
    f.width = w;
    f.height = h;
    f.n = n;
    f.min_disparity = p.min_disparity;
    f.p1 = std::uint16_t(p.p1);
    f.p2_by_step = p2_by_step.data();
    f.sums = sums.get(std::size_t(w) * h * n);
    fixed.create(h, w, CV_16SC1);
    holes.create(h, w, CV_8UC1);
    for (int i = 0; i < 2; ++i) {
      winners[i].resize(w, pad);
      passes[i].started = false;
    }

    const bool avx512 = simd == Simd::Avx512 && n % 32 == 0, avx2 = simd != Simd::Baseline;
    // Path costs in bytes where P2 keeps them below 256: AVX-512 takes 64 disparities a
    // register, AVX2 (also on an AVX-512 CPU, for a range of 32 x an odd number) 32.
    const bool bytes = p.p2 <= sgm::kMaxBytesP2;
    const auto sweep = bytes && avx512 && n % 64 == 0 ? &sgm::sweep_avx512_bytes
                       : bytes && avx2 && n % 32 == 0 ? &sgm::sweep_avx2_bytes
                       : avx512                       ? &sgm::sweep_avx512
                       : avx2                         ? &sgm::sweep_avx2
                                                      : &sgm::sweep_baseline;
    const auto pick = avx512 ? &sgm::winners_avx512 : avx2 ? &sgm::winners_avx2 : &sgm::winners_baseline;
    const bool diagonals = p.paths == 8;
    const auto fit = simd == Simd::Avx512 ? &sgm::fit_avx512 : &sgm::fit_baseline;
    std::array<Sink, 2> sinks{Sink{this, 0, pick, fit, pad}, Sink{this, 1, pick, fit, pad}};
    if (threads == 1) {
      // Top to bottom storing the sums, then bottom to top adding and picking winners.
      sweep(f, diagonals, {+1, 0, h, false}, passes[0], winners_of, &sinks[0]);
      sweep(f, diagonals, {-1, h - 1, -1, true}, passes[1], winners_of, &sinks[0]);
    } else {
      // Both directions at once, each storing the half of the rows it meets first, then
      // (after the pool's join) each finishing the half the other stored.
      const int m = h / 2;
      pool.run([&](int i) {
        if (i == 0) sweep(f, diagonals, {+1, 0, m, false}, passes[0], winners_of, &sinks[0]);
        else sweep(f, diagonals, {-1, h - 1, m - 1, false}, passes[1], winners_of, &sinks[1]);
      });
      pool.run([&](int i) {
        if (i == 0) sweep(f, diagonals, {+1, m, h, true}, passes[0], winners_of, &sinks[0]);
        else sweep(f, diagonals, {-1, m - 1, -1, true}, passes[1], winners_of, &sinks[1]);
      });
    }

    if (p.speckle_window > 0) {
      speckles.apply(fixed, kInvalid, p.speckle_window, p.speckle_range * 16);
      // Pixels the speckle filter removed (invalid but not yet classed) are mismatches.
      for (int y = 0; y < h; ++y) {
        const std::int16_t* fx = fixed.ptr<std::int16_t>(y);
        std::uint8_t* hole = holes.ptr<std::uint8_t>(y);
        for (int x = 0; x < w; ++x)
          hole[x] = fx[x] == kInvalid && hole[x] == kValid ? std::uint8_t(kMismatch) : hole[x];
      }
    }
    if (p.fill == HoleFill::Hirschmueller) fill_holes();
    if (p.median) median3();

    disparity.create(h, w, CV_32FC1);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    pool.run([&](int i) {
      for (int y = h * i / threads; y < h * (i + 1) / threads; ++y) {
        const std::int16_t* s = fixed.ptr<std::int16_t>(y);
        float* o = disparity.ptr<float>(y);
        for (int x = 0; x < w; ++x) o[x] = s[x] == kInvalid ? nan : s[x] * (1.0f / 16);
      }
    });
  }
};

SemiGlobalMatcher::SemiGlobalMatcher(const SgmParams& params, Simd simd) {
  if (std::string problem = check(params); !problem.empty()) throw Error(problem);
  impl_ = std::make_unique<Impl>(params, simd);
}

SemiGlobalMatcher::~SemiGlobalMatcher() = default;

void SemiGlobalMatcher::compute(const cv::Mat& left, const cv::Mat& right, cv::Mat& disparity) {
  impl_->compute(left, right, disparity);
}

const SgmParams& SemiGlobalMatcher::params() const { return impl_->p; }
Simd SemiGlobalMatcher::simd() const { return impl_->simd; }

}  // namespace mxr::stereo
