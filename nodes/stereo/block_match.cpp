#include "nodes/stereo/block_match.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <type_traits>
#include <vector>

#include "nodes/band_pool.hpp"
#include "nodes/stereo/block_match_kernel.hpp"
#include "nodes/stereo/speckle.hpp"
#include "runtime/error.hpp"

namespace mxr::stereo {

std::string check_search_range(int num_disparities, int min_disparity) {
  if (num_disparities < 16 || num_disparities > 256 || num_disparities % 16 != 0)
    return "num_disparities must be a multiple of 16 in 16..256 (got " +
           std::to_string(num_disparities) + ")";
  if (min_disparity < -1024 || min_disparity > 1024)
    return "min_disparity must be in -1024..1024 (got " + std::to_string(min_disparity) + ")";
  return "";
}

void check_grey_pair(const char* matcher, const cv::Mat& left, const cv::Mat& right) {
  if (left.type() != CV_8UC1 || right.type() != CV_8UC1)
    throw Error(std::string(matcher) + ": left and right must be 8-bit single-channel images");
  if (left.size() != right.size())
    throw Error(std::string(matcher) + ": left is " + std::to_string(left.cols) + "x" +
                std::to_string(left.rows) + " but right is " + std::to_string(right.cols) + "x" +
                std::to_string(right.rows));
}

std::string check(const BlockMatchParams& p) {
  if (std::string range = check_search_range(p.num_disparities, p.min_disparity); !range.empty())
    return range;
  if (p.block_size < 5 || p.block_size > 41 || p.block_size % 2 == 0)
    return "block_size must be odd in 5..41 (got " + std::to_string(p.block_size) + ")";
  if (p.prefilter_size < 5 || p.prefilter_size > 255 || p.prefilter_size % 2 == 0)
    return "prefilter_size must be odd in 5..255 (got " + std::to_string(p.prefilter_size) + ")";
  if (p.prefilter_cap < 1 || p.prefilter_cap > 63)
    return "prefilter_cap must be in 1..63 (got " + std::to_string(p.prefilter_cap) + ")";
  if (p.uniqueness_ratio < 0 || p.uniqueness_ratio > 100)
    return "uniqueness_ratio must be in 0..100 (got " + std::to_string(p.uniqueness_ratio) + ")";
  if (p.texture_threshold < 0 || p.speckle_window < 0 || p.speckle_range < 0)
    return "texture_threshold, speckle_window and speckle_range must be >= 0";
  if (p.threads < 1 || p.threads > 64)
    return "threads must be in 1..64 (got " + std::to_string(p.threads) + ")";
  return "";
}

const char* to_string(Simd simd) {
  switch (simd) {
    case Simd::Auto: return "auto";
    case Simd::Baseline: return "baseline";
    case Simd::Avx2: return "avx2";
    case Simd::Avx512: return "avx512";
  }
  return "?";
}

namespace {

using kernel::Band;
using kernel::kInvalid;

bool cpu_has(Simd simd) {
  switch (simd) {
    case Simd::Avx2: return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("popcnt");
    case Simd::Avx512:
      return cpu_has(Simd::Avx2) && __builtin_cpu_supports("avx512bw") &&
             __builtin_cpu_supports("avx512vl");
    default: return true;
  }
}

// Rows [y0, y1) of out = clamp(v, -cap, cap) + cap, the form all prefilters share.
void clamp_to_u8(const cv::Mat& v16, int cap, int y0, int y1, cv::Mat& out) {
  const int cols = v16.cols;
  for (int y = y0; y < y1; ++y) {
    const std::int16_t* __restrict s = v16.ptr<std::int16_t>(y);
    std::uint8_t* __restrict o = out.ptr<std::uint8_t>(y);
    for (int x = 0; x < cols; ++x)
      o[x] = static_cast<std::uint8_t>(std::clamp<int>(s[x], -cap, cap) + cap);
  }
}

}  // namespace

struct BlockMatcher::Impl {
  BlockMatchParams p;
  Simd simd = Simd::Baseline;
  bool wide = false;  // 32-bit costs
  BandPool pool;
  std::vector<Band<std::uint16_t>> bands16;
  std::vector<Band<std::uint32_t>> bands32;
  cv::Mat left_pf, right_pf, right_padded, texture, tex_src, scratch16, sum32;
  cv::Mat fixed;  // CV_16S disparity * 16
  SpeckleFilter speckles;
  std::vector<std::uint8_t> zero_left, zero_right;

  Impl(const BlockMatchParams& params, Simd s) : p(params), pool(params.threads) {
    const int maxv = p.prefilter == Prefilter::None ? 255 : 2 * p.prefilter_cap;
    wide = static_cast<long>(p.block_size) * p.block_size * maxv > 65535;
    if (s == Simd::Auto)
      s = cpu_has(Simd::Avx512) ? Simd::Avx512 : cpu_has(Simd::Avx2) ? Simd::Avx2 : Simd::Baseline;
    if (!cpu_has(s)) throw Error(std::string("this CPU has no ") + to_string(s));
    simd = s;
  }

  // Rows [y0, y1) of the prefiltered image. OpenCV's filters on a band of rows read the
  // rows around it from the whole image, so bands give the same result as one call.
  // sum32 (window sums) and scratch16 (Sobel) hold the intermediates.
  void prefilter(const cv::Mat& src, int y0, int y1, cv::Mat& dst) {
    const cv::Mat in = src.rowRange(y0, y1);
    switch (p.prefilter) {
      case Prefilter::NormalizedResponse: {
        // The pixel, lightly smoothed (weights 4 and 1 on a cross, as cv::StereoBM does),
        // minus its neighbourhood's mean, times 4.5 so the 8-bit result keeps fractions of
        // a grey level before the clamp. Measured on Cones and Aloe: weights 5 and 1 with
        // gain 4 lost to StereoBM on Aloe (more smoothing helps there, less on Cones 9x9,
        // more gain on 15x15); these beat StereoBM on both pairs with both windows.
        cv::boxFilter(in, sum32.rowRange(y0, y1), CV_32S, cv::Size(p.prefilter_size, p.prefilter_size),
                      cv::Point(-1, -1), false, cv::BORDER_REPLICATE);
        const float a = 4.5f / 8, b = 4.5f / (p.prefilter_size * p.prefilter_size);
        const float cap = static_cast<float>(p.prefilter_cap);
        const int last = src.cols - 1;
        for (int y = y0; y < y1; ++y) {
          // The cross, with the edge pixels repeated outside the image.
          const std::uint8_t* __restrict up = src.ptr<std::uint8_t>(std::max(y - 1, 0));
          const std::uint8_t* __restrict mid = src.ptr<std::uint8_t>(y);
          const std::uint8_t* __restrict down = src.ptr<std::uint8_t>(std::min(y + 1, src.rows - 1));
          const std::int32_t* __restrict m = sum32.ptr<std::int32_t>(y);
          std::uint8_t* __restrict o = dst.ptr<std::uint8_t>(y);
          // Through int so that the compiler vectorises it; v + cap + 0.5 > 0 truncates the same.
          auto response = [&](int x, int left, int right) {
            const int cross = 4 * mid[x] + mid[left] + mid[right] + up[x] + down[x];
            const float v = std::clamp(static_cast<float>(cross) * a - static_cast<float>(m[x]) * b, -cap, cap);
            return static_cast<std::uint8_t>(static_cast<int>(v + cap + 0.5f));
          };
          o[0] = response(0, 0, std::min(1, last));
          for (int x = 1; x < last; ++x) o[x] = response(x, x - 1, x + 1);
          if (last > 0) o[last] = response(last, last - 1, last);
        }
        break;
      }
      case Prefilter::XSobel:
        cv::Sobel(in, scratch16.rowRange(y0, y1), CV_16S, 1, 0, 3, 1, 0, cv::BORDER_REPLICATE);
        clamp_to_u8(scratch16, p.prefilter_cap, y0, y1, dst);
        break;
      case Prefilter::None: in.copyTo(dst.rowRange(y0, y1)); break;
    }
  }

  // Rows [y0, y1) of the per-pixel texture (its window sums need the rows around).
  void texture_source(int y0, int y1) {
    const int cols = left_pf.cols;
    for (int y = y0; y < y1; ++y) {
      const std::uint8_t* __restrict s = left_pf.ptr<std::uint8_t>(y);
      std::uint8_t* __restrict t = tex_src.ptr<std::uint8_t>(y);
      if (p.prefilter == Prefilter::None) {
        const int last = cols - 1;
        for (int x = 0; x <= last; ++x)
          t[x] = static_cast<std::uint8_t>(
              std::abs(int(s[std::min(x + 1, last)]) - int(s[std::max(x - 1, 0)])) / 2);
      } else {
        const int cap = p.prefilter_cap;
        for (int x = 0; x < cols; ++x) t[x] = static_cast<std::uint8_t>(std::abs(int(s[x]) - cap));
      }
    }
  }

  // Rows [y0, y1) of the float output.
  void to_float(int y0, int y1, cv::Mat& disparity) const {
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const int cols = fixed.cols;
    for (int y = y0; y < y1; ++y) {
      const std::int16_t* __restrict s = fixed.ptr<std::int16_t>(y);
      float* __restrict o = disparity.ptr<float>(y);
      for (int x = 0; x < cols; ++x) o[x] = s[x] == kInvalid ? nan : s[x] * (1.0f / 16);
    }
  }

  template <class T>
  void match(Band<T>& b, const kernel::Frame& f, int y0, int y1) {
    if (b.cost.size() != static_cast<std::size_t>(f.left->cols))
      b.resize(f.left->cols, p.num_disparities);
    using Rows = void (*)(const BlockMatchParams&, const kernel::Frame&, Band<T>&, int, int);
    Rows rows = &kernel::match_rows<T, kernel::LoopOps<T>>;
    if (simd != Simd::Baseline) rows = &kernel::match_rows_avx2;
    if constexpr (std::is_same_v<T, std::uint16_t>)
      if (simd == Simd::Avx512 && p.num_disparities % 32 == 0) rows = &kernel::match_rows_avx512;
    rows(p, f, b, y0, y1);
  }

  void compute(const cv::Mat& left, const cv::Mat& right, cv::Mat& disparity) {
    check_grey_pair("block matcher", left, right);
    const int width = left.cols, height = left.rows, r = p.block_size / 2, n = p.threads;
    const bool textured = p.texture_threshold > 0, despeckle = p.speckle_window > 0;
    // The right image mirrored, so that the candidates x - d of one left pixel lie at
    // increasing addresses; padded with zeros so that every candidate address is in the
    // buffer (the padding is written only when the buffer is made).
    const int pad = p.num_disparities + std::abs(p.min_disparity) + 1;
    if (right_padded.size() != cv::Size(width + 2 * pad, height)) {
      right_padded.create(height, width + 2 * pad, CV_8UC1);
      right_padded.setTo(0);
    }
    left_pf.create(left.size(), CV_8UC1);
    right_pf.create(left.size(), CV_8UC1);
    scratch16.create(left.size(), CV_16SC1);
    sum32.create(left.size(), CV_32SC1);
    if (textured) {
      tex_src.create(left.size(), CV_8UC1);
      texture.create(left.size(), CV_32SC1);
    } else {
      texture.release();
    }
    fixed.create(height, width, CV_16SC1);
    disparity.create(height, width, CV_32FC1);
    zero_left.assign(width, 0);
    zero_right.assign(width + 2 * pad, 0);
    bands16.resize(wide ? 0 : n);
    bands32.resize(wide ? n : 0);

    // Everything per pixel or per row neighbourhood of the source images, in bands of rows.
    auto rows = [&](int i, int total) { return static_cast<int>(static_cast<long>(total) * i / n); };
    pool.run([&](int i) {
      const int y0 = rows(i, height), y1 = rows(i + 1, height);
      if (y0 == y1) return;
      prefilter(left, y0, y1, left_pf);
      prefilter(right, y0, y1, right_pf);
      if (textured) texture_source(y0, y1);
      cv::flip(right_pf.rowRange(y0, y1), right_padded(cv::Rect(pad, y0, width, y1 - y0)), 1);
      fixed.rowRange(y0, y1).setTo(kInvalid);
    });

    kernel::Frame f{&left_pf, &right_padded, &texture, &fixed, pad,
            // full window and search range: x - r - min - (n - 1) >= 0, x + r - min <= w - 1
            std::max(r, r + p.min_disparity + p.num_disparities - 1),
            std::min(width - 1 - r, width - 1 - r + p.min_disparity), zero_left.data(),
            zero_right.data()};
    // Output rows r .. height - r - 1 in bands; a band's float rows (with the border rows
    // for the first and last) follow its matching unless the speckle filter needs them all.
    const int matched = std::max(0, height - 2 * r);
    pool.run([&](int i) {
      const int y0 = r + rows(i, matched), y1 = r + rows(i + 1, matched);
      if (textured && y0 < y1)
        cv::boxFilter(tex_src.rowRange(y0, y1), texture.rowRange(y0, y1), CV_32S,
                      cv::Size(p.block_size, p.block_size), cv::Point(-1, -1), false,
                      cv::BORDER_REPLICATE);
      if (wide)
        match(bands32[i], f, y0, y1);
      else
        match(bands16[i], f, y0, y1);
      if (!despeckle)
        to_float(i == 0 ? 0 : std::min(y0, height), i == n - 1 ? height : std::min(y1, height),
                 disparity);
    });
    if (!despeckle) return;
    speckles.apply(fixed, kInvalid, p.speckle_window, p.speckle_range * 16);
    pool.run([&](int i) { to_float(rows(i, height), rows(i + 1, height), disparity); });
  }
};

BlockMatcher::BlockMatcher(const BlockMatchParams& params, Simd simd) {
  if (std::string problem = check(params); !problem.empty()) throw Error(problem);
  impl_ = std::make_unique<Impl>(params, simd);
}

BlockMatcher::~BlockMatcher() = default;

void BlockMatcher::compute(const cv::Mat& left, const cv::Mat& right, cv::Mat& disparity) {
  impl_->compute(left, right, disparity);
}

const BlockMatchParams& BlockMatcher::params() const { return impl_->p; }
Simd BlockMatcher::simd() const { return impl_->simd; }

}  // namespace mxr::stereo
