#include "nodes/stereo/block_match.hpp"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <limits>
#include <mutex>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>
#include <type_traits>
#include <vector>

#include "nodes/stereo/block_match_kernel.hpp"
#include "runtime/error.hpp"

namespace mxr::stereo {

std::string check(const BlockMatchParams& p) {
  if (p.num_disparities < 16 || p.num_disparities > 256 || p.num_disparities % 16 != 0)
    return "num_disparities must be a multiple of 16 in 16..256 (got " +
           std::to_string(p.num_disparities) + ")";
  if (p.block_size < 5 || p.block_size > 41 || p.block_size % 2 == 0)
    return "block_size must be odd in 5..41 (got " + std::to_string(p.block_size) + ")";
  if (p.prefilter_size < 5 || p.prefilter_size > 255 || p.prefilter_size % 2 == 0)
    return "prefilter_size must be odd in 5..255 (got " + std::to_string(p.prefilter_size) + ")";
  if (p.prefilter_cap < 1 || p.prefilter_cap > 63)
    return "prefilter_cap must be in 1..63 (got " + std::to_string(p.prefilter_cap) + ")";
  if (p.min_disparity < -1024 || p.min_disparity > 1024)
    return "min_disparity must be in -1024..1024 (got " + std::to_string(p.min_disparity) + ")";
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

// A fixed set of worker threads that run the bands of one frame; the caller runs band 0.
class BandPool {
 public:
  explicit BandPool(int threads) {
    for (int i = 1; i < threads; ++i) workers_.emplace_back([this, i] { work(i); });
  }
  ~BandPool() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    for (std::thread& t : workers_) t.join();
  }

  void run(const std::function<void(int)>& band) {
    if (workers_.empty()) return band(0);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      job_ = &band;
      pending_ = static_cast<int>(workers_.size());
      ++generation_;
    }
    wake_.notify_all();
    band(0);
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [this] { return pending_ == 0; });
    job_ = nullptr;
  }

 private:
  void work(int index) {
    std::uint64_t seen = 0;
    for (;;) {
      const std::function<void(int)>* job;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
        job = job_;
      }
      (*job)(index);
      std::lock_guard<std::mutex> lock(mutex_);
      if (--pending_ == 0) done_.notify_one();
    }
  }

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  const std::function<void(int)>* job_ = nullptr;
  int pending_ = 0;
  std::uint64_t generation_ = 0;
  bool stop_ = false;
};

bool cpu_has(Simd simd) {
  switch (simd) {
    case Simd::Avx2: return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("popcnt");
    case Simd::Avx512:
      return cpu_has(Simd::Avx2) && __builtin_cpu_supports("avx512bw") &&
             __builtin_cpu_supports("avx512vl");
    default: return true;
  }
}

// out = clamp(v, -cap, cap) + cap, the form all prefilters share.
void clamp_to_u8(const cv::Mat& v16, int cap, cv::Mat& out) {
  out.create(v16.size(), CV_8UC1);
  for (int y = 0; y < v16.rows; ++y) {
    const std::int16_t* s = v16.ptr<std::int16_t>(y);
    std::uint8_t* o = out.ptr<std::uint8_t>(y);
    for (int x = 0; x < v16.cols; ++x)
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
  cv::Mat left_pf, right_pf, right_mirror, right_padded, texture, tex_src, scratch16, sum32;
  cv::Mat fixed;  // CV_16S disparity * 16
  cv::Mat speckle_buffer;
  std::vector<std::uint8_t> zero_left, zero_right;

  Impl(const BlockMatchParams& params, Simd s) : p(params), pool(params.threads) {
    const int maxv = p.prefilter == Prefilter::None ? 255 : 2 * p.prefilter_cap;
    wide = static_cast<long>(p.block_size) * p.block_size * maxv > 65535;
    if (s == Simd::Auto)
      s = cpu_has(Simd::Avx512) ? Simd::Avx512 : cpu_has(Simd::Avx2) ? Simd::Avx2 : Simd::Baseline;
    if (!cpu_has(s)) throw Error(std::string("this CPU has no ") + to_string(s));
    simd = s;
  }

  void prefilter(const cv::Mat& src, cv::Mat& dst) {
    switch (p.prefilter) {
      case Prefilter::NormalizedResponse: {
        // The pixel, lightly smoothed (weights 5 and 1 on a cross, as cv::StereoBM does),
        // minus its neighbourhood's mean, times 4 so the 8-bit result keeps fractions of a
        // grey level before the clamp. Measured on the Middlebury pairs: both the smoothing
        // and the gain lower the bad-pixel rates.
        static const cv::Mat cross = (cv::Mat_<float>(3, 3) << 0, 1, 0, 1, 5, 1, 0, 1, 0);
        cv::filter2D(src, scratch16, CV_16S, cross, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
        cv::boxFilter(src, sum32, CV_32S, cv::Size(p.prefilter_size, p.prefilter_size),
                      cv::Point(-1, -1), false, cv::BORDER_REPLICATE);
        const float a = 4.0f / 9, b = 4.0f / (p.prefilter_size * p.prefilter_size);
        const float cap = static_cast<float>(p.prefilter_cap);
        dst.create(src.size(), CV_8UC1);
        for (int y = 0; y < src.rows; ++y) {
          const std::int16_t* c = scratch16.ptr<std::int16_t>(y);
          const std::int32_t* m = sum32.ptr<std::int32_t>(y);
          std::uint8_t* o = dst.ptr<std::uint8_t>(y);
          for (int x = 0; x < src.cols; ++x) {
            const float v = std::clamp(c[x] * a - static_cast<float>(m[x]) * b, -cap, cap);
            o[x] = static_cast<std::uint8_t>(v + cap + 0.5f);
          }
        }
        break;
      }
      case Prefilter::XSobel:
        cv::Sobel(src, scratch16, CV_16S, 1, 0, 3, 1, 0, cv::BORDER_REPLICATE);
        clamp_to_u8(scratch16, p.prefilter_cap, dst);
        break;
      case Prefilter::None: src.copyTo(dst); break;
    }
  }

  void texture_map() {
    if (p.texture_threshold <= 0) {
      texture.release();
      return;
    }
    tex_src.create(left_pf.size(), CV_8UC1);
    for (int y = 0; y < left_pf.rows; ++y) {
      const std::uint8_t* s = left_pf.ptr<std::uint8_t>(y);
      std::uint8_t* t = tex_src.ptr<std::uint8_t>(y);
      if (p.prefilter == Prefilter::None) {
        const int last = left_pf.cols - 1;
        for (int x = 0; x <= last; ++x)
          t[x] = static_cast<std::uint8_t>(
              std::abs(int(s[std::min(x + 1, last)]) - int(s[std::max(x - 1, 0)])) / 2);
      } else {
        for (int x = 0; x < left_pf.cols; ++x)
          t[x] = static_cast<std::uint8_t>(std::abs(int(s[x]) - p.prefilter_cap));
      }
    }
    cv::boxFilter(tex_src, texture, CV_32S, cv::Size(p.block_size, p.block_size), cv::Point(-1, -1),
                  false, cv::BORDER_REPLICATE);
  }

  template <class T>
  void run(std::vector<Band<T>>& bands, const kernel::Frame& f) {
    const int n = p.threads, height = f.left->rows;
    bands.resize(n);
    for (Band<T>& b : bands)
      if (b.best.size() != static_cast<std::size_t>(f.left->cols))
        b.resize(f.left->cols, f.pad, p.num_disparities);
    using Rows = void (*)(const BlockMatchParams&, const kernel::Frame&, Band<T>&, int, int);
    Rows match = &kernel::match_rows<T, kernel::LoopOps<T>>;
    if (simd != Simd::Baseline) match = &kernel::match_rows_avx2;
    if constexpr (std::is_same_v<T, std::uint16_t>)
      if (simd == Simd::Avx512 && p.num_disparities % 32 == 0) match = &kernel::match_rows_avx512;
    const int r = p.block_size / 2, rows = height - 2 * r;
    pool.run([&](int i) {
      const int y0 = r + static_cast<int>(static_cast<long>(rows) * i / n);
      const int y1 = r + static_cast<int>(static_cast<long>(rows) * (i + 1) / n);
      match(p, f, bands[i], y0, y1);
    });
  }

  void compute(const cv::Mat& left, const cv::Mat& right, cv::Mat& disparity) {
    if (left.type() != CV_8UC1 || right.type() != CV_8UC1)
      throw Error("block matcher: left and right must be 8-bit single-channel images");
    if (left.size() != right.size())
      throw Error("block matcher: left is " + std::to_string(left.cols) + "x" +
                  std::to_string(left.rows) + " but right is " + std::to_string(right.cols) +
                  "x" + std::to_string(right.rows));
    const int width = left.cols, height = left.rows, r = p.block_size / 2;
    prefilter(left, left_pf);
    prefilter(right, right_pf);
    texture_map();
    // The right image mirrored, so that the candidates x - d of one left pixel lie at
    // increasing addresses; padded so that every candidate address is in the buffer.
    const int pad = p.num_disparities + std::abs(p.min_disparity) + 1;
    cv::flip(right_pf, right_mirror, 1);
    cv::copyMakeBorder(right_mirror, right_padded, 0, 0, pad, pad, cv::BORDER_CONSTANT, 0);
    zero_left.assign(width, 0);
    zero_right.assign(width + 2 * pad, 0);

    fixed.create(height, width, CV_16SC1);
    fixed.setTo(kInvalid);
    kernel::Frame f{&left_pf, &right_padded, &texture, &fixed, pad,
            // full window and search range: x - r - min - (n - 1) >= 0, x + r - min <= w - 1
            std::max(r, r + p.min_disparity + p.num_disparities - 1),
            std::min(width - 1 - r, width - 1 - r + p.min_disparity), zero_left.data(),
            zero_right.data()};
    if (wide)
      run(bands32, f);
    else
      run(bands16, f);

    if (p.speckle_window > 0)
      cv::filterSpeckles(fixed, kInvalid, p.speckle_window, p.speckle_range * 16, speckle_buffer);

    disparity.create(height, width, CV_32FC1);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    for (int y = 0; y < height; ++y) {
      const std::int16_t* s = fixed.ptr<std::int16_t>(y);
      float* o = disparity.ptr<float>(y);
      for (int x = 0; x < width; ++x) o[x] = s[x] == kInvalid ? nan : s[x] * (1.0f / 16);
    }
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
