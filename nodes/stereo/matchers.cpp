// Node wrappers of the matchers: mxr's block matcher and semi-global matcher, cv::StereoBM,
// cv::StereoSGBM.
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "nodes/stereo/nodes.hpp"
#include "runtime/error.hpp"

namespace mxr::stereo {

namespace {

std::string multiple_of_16(const json& v) {
  return v.get<std::int64_t>() % 16 == 0
             ? ""
             : "must be a multiple of 16 (got " + std::to_string(v.get<std::int64_t>()) + ")";
}
std::string odd(const json& v) {
  return v.get<std::int64_t>() % 2 == 1 ? ""
                                        : "must be odd (got " + std::to_string(v.get<std::int64_t>()) + ")";
}

// The search range, under the same names in every matcher of node class N.
template <class N>
struct RangeParams {
  static inline const ParamHandle<N, int> kNumDisparities{"num_disparities"}, kMinDisparity{"min_disparity"};
  static NodeSpec& declare(NodeSpec& s) {
    return s.param(kNumDisparities, 64, "disparities searched, from min_disparity up")
        .range(16, 256)
        .unit("px")
        .check(multiple_of_16)
        .param(kMinDisparity, 0, "smallest disparity searched")
        .range(-1024, 1024)
        .unit("px");
  }
};

// The postfilters every matcher has, with each matcher's defaults.
struct PostfilterDefaults {
  int uniqueness_ratio = 15, speckle_window = 0, lr_check = -1;
};
template <class N>
struct PostfilterParams {
  static inline const ParamHandle<N, int> kUniquenessRatio{"uniqueness_ratio"}, kSpeckleWindow{"speckle_window"},
      kSpeckleRange{"speckle_range"}, kLrCheck{"lr_check"};
  static NodeSpec& declare(NodeSpec& s, PostfilterDefaults d) {
    return s
        .param(kUniquenessRatio, d.uniqueness_ratio, "reject unless every other disparity (but the best +-1) costs this % more")
        .range(0, 100)
        .unit("%")
        .param(kSpeckleWindow, d.speckle_window, "blobs of similar disparity up to this size are removed (0 = off)")
        .range(0, std::nullopt)
        .unit("px")
        .param(kSpeckleRange, 2, "largest disparity step inside one blob")
        .range(0, std::nullopt)
        .unit("px")
        .param(kLrCheck, d.lr_check, "left-right consistency: largest |dL - dR| kept (-1 = off)")
        .range(-1, std::nullopt)
        .unit("px");
  }
};

// The params the three window matchers share.
template <class N>
struct WindowParams {
  using Range = RangeParams<N>;
  using Post = PostfilterParams<N>;
  static inline const ParamHandle<N, int> kBlockSize{"block_size"}, kPrefilterCap{"prefilter_cap"};
  static NodeSpec& declare(NodeSpec& s, int min_block, int default_block) {
    Range::declare(s)
        .param(kBlockSize, default_block, "matching window edge (odd)")
        .range(min_block, 41)
        .unit("px")
        .check(odd)
        .param(kPrefilterCap, 31, "prefiltered values are clamped to +-cap")
        .range(1, 63);
    return Post::declare(s, {});
  }
};

// The prefilter and texture params of the block matchers (mxr's and StereoBM).
template <class N>
struct BlockPrefilterParams {
  static inline const ParamHandle<N, int> kPrefilterSize{"prefilter_size"}, kTextureThreshold{"texture_threshold"};
  static NodeSpec& declare(NodeSpec& s) {
    return s.param(kPrefilterSize, 9, "normalized_response window (odd)")
        .range(5, 255)
        .check(odd)
        .param(kTextureThreshold, 10, "windows whose summed texture is below this give no result")
        .range(0, std::nullopt);
  }
};

// A function, not a vector at namespace scope: the handles below are static members of class
// templates, whose initialisation is unordered with this file's globals (clang ran them first).
const std::vector<std::pair<std::string, Subpixel>>& subpixel_names() {
  static const std::vector<std::pair<std::string, Subpixel>> names = {
      {"equiangular", Subpixel::Equiangular}, {"parabola", Subpixel::Parabola}, {"none", Subpixel::None}};
  return names;
}
constexpr const char* kSubpixelDoc =
    "refinement from the best cost's neighbours: equiangular (V), parabola, or none";

void check_pair(const cv::Mat& left, const cv::Mat& right) {
  if (left.size() != right.size())
    throw Error("left is " + std::to_string(left.cols) + "x" + std::to_string(left.rows) +
                " but right is " + std::to_string(right.cols) + "x" + std::to_string(right.rows));
  for (const cv::Mat* m : {&left, &right})
    if (m->depth() != CV_8U || (m->channels() != 1 && m->channels() != 3))
      throw Error("matchers need 8-bit BGR or grey images, got " + to_json(*m)["type"].get<std::string>());
  if (left.type() != right.type()) throw Error("left and right differ in type");
}

const cv::Mat& grey(const cv::Mat& image, cv::Mat& buffer) {
  if (image.channels() == 1) return image;
  cv::cvtColor(image, buffer, cv::COLOR_BGR2GRAY);
  return buffer;
}

// OpenCV's fixed-point disparity (16 * d, (min_disparity - 1) * 16 where none) to float
// pixels with NaN where none.
void fixed_to_float(const cv::Mat& fixed, int min_disparity, cv::Mat& out) {
  const int invalid = (min_disparity - 1) * 16;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int y = 0; y < fixed.rows; ++y) {
    const std::int16_t* s = fixed.ptr<std::int16_t>(y);
    float* o = out.ptr<float>(y);
    for (int x = 0; x < fixed.cols; ++x) o[x] = s[x] <= invalid ? nan : s[x] * (1.0f / 16);
  }
}

}  // namespace

// Node classes' own params, tagged by their class.
struct BlockMatchOwn {
  using N = BlockMatchNode;
  using Window = WindowParams<N>;
  using Filter = BlockPrefilterParams<N>;
  static inline const ParamHandle<N, Prefilter> kPrefilter{
      "prefilter", {{"normalized_response", Prefilter::NormalizedResponse}, {"xsobel", Prefilter::XSobel}, {"none", Prefilter::None}}};
  static inline const ParamHandle<N, Subpixel> kSubpixel{"subpixel", subpixel_names()};
  static inline const ParamHandle<N, int> kThreads{"threads"};
};

NodeSpec BlockMatchNode::spec() {
  using P = BlockMatchOwn;
  NodeSpec s("stereo.block_match",
             "mxr's SAD block matcher (thesis 4.3.1): prefilter, running-sum SAD, postfilters");
  s.input(kLeft, "image", "rectified left image (BGR or grey)")
      .input(kRight, "image", "rectified right image, same size")
      .output(kDisparity, "disparity", "left-view disparity, float px, NaN = none");
  P::Window::declare(s, 5, 9)
      .param(P::kPrefilter, Prefilter::NormalizedResponse,
             "normalized_response: the pixel, lightly smoothed, minus its local mean; xsobel: "
             "horizontal Sobel; none: raw grey");
  P::Filter::declare(s)
      .param(P::kSubpixel, Subpixel::Equiangular, kSubpixelDoc)
      .param(P::kThreads, 1, "row bands matched in parallel")
      .range(1, 64);
  return s;
}

BlockMatchParams BlockMatchNode::options(const Params& p) {
  using P = BlockMatchOwn;
  using W = P::Window;
  BlockMatchParams b;
  b.num_disparities = p.get(W::Range::kNumDisparities);
  b.min_disparity = p.get(W::Range::kMinDisparity);
  b.block_size = p.get(W::kBlockSize);
  b.prefilter = p.get(P::kPrefilter);
  b.prefilter_size = p.get(P::Filter::kPrefilterSize);
  b.prefilter_cap = p.get(W::kPrefilterCap);
  b.texture_threshold = p.get(P::Filter::kTextureThreshold);
  b.uniqueness_ratio = p.get(W::Post::kUniquenessRatio);
  b.speckle_window = p.get(W::Post::kSpeckleWindow);
  b.speckle_range = p.get(W::Post::kSpeckleRange);
  b.lr_check = p.get(W::Post::kLrCheck);
  b.subpixel = p.get(P::kSubpixel);
  b.threads = p.get(P::kThreads);
  return b;
}

void BlockMatchNode::open(const Params& p, OpenContext&) { matcher_ = std::make_unique<BlockMatcher>(options(p)); }

struct SgmOwn {
  using N = SgmNode;
  using Range = RangeParams<N>;
  using Post = PostfilterParams<N>;
  static inline const ParamHandle<N, int> kP1{"p1"}, kP2{"p2"}, kP2Gradient{"p2_gradient"}, kPaths{"paths"},
      kThreads{"threads"};
  static inline const ParamHandle<N, HoleFill> kFill{"fill", {{"hirschmueller", HoleFill::Hirschmueller}, {"none", HoleFill::None}}};
  static inline const ParamHandle<N, bool> kMedian{"median"};
  static inline const ParamHandle<N, Subpixel> kSubpixel{"subpixel", subpixel_names()};
};

NodeSpec SgmNode::spec() {
  using P = SgmOwn;
  NodeSpec s("stereo.sgm",
             "mxr's semi-global matcher (Hirschmueller 2008): census cost, 8-path aggregation, "
             "left-right check, hole filling");
  s.input(kLeft, "image", "rectified left image (BGR or grey)")
      .input(kRight, "image", "rectified right image, same size")
      .output(kDisparity, "disparity", "left-view disparity, float px, NaN = none");
  const SgmParams d;
  P::Range::declare(s)
      .param(P::kP1, d.p1, "penalty for a 1 px disparity step (census bits)")
      .range(0, 100)
      .param(P::kP2, d.p2, "penalty for a larger step in flat image regions (up to 192 keeps path costs in bytes: the fast sweeps)")
      .range(1, 1000)
      .param(P::kP2Gradient, d.p2_gradient, "grey-level step between neighbours that halves p2 (0 = constant p2)")
      .range(0, 255)
      .param(P::kPaths, d.paths, "aggregation paths: 8, or 4 (no diagonals)")
      .range(4, 8)
      .check([](const json& v) { return v == 4 || v == 8 ? "" : "must be 4 or 8 (got " + v.dump() + ")"; })
      .rule(P::kP2, "p2 > p1", [](const Params& p) {
        return p.get(P::kP2) > p.get(P::kP1)
                   ? std::string()
                   : "must be larger than p1 (got " + std::to_string(p.get(P::kP2)) + ", p1 is " + std::to_string(p.get(P::kP1)) + ")";
      });
  P::Post::declare(s, {d.uniqueness_ratio, d.speckle_window, d.lr_check})
      .param(P::kFill, HoleFill::Hirschmueller,
             "holes: hirschmueller (occlusions take the background, mismatches the median of 8 "
             "directions) or none (NaN)")
      .param(P::kMedian, d.median, "3x3 median after filling")
      .param(P::kSubpixel, Subpixel::Parabola, kSubpixelDoc)
      .param(P::kThreads, d.threads, "1, or 2: the two sweep directions at once")
      .range(1, 2);
  return s;
}

void SgmNode::open(const Params& p, OpenContext&) {
  using P = SgmOwn;
  SgmParams m;
  m.num_disparities = p.get(P::Range::kNumDisparities);
  m.min_disparity = p.get(P::Range::kMinDisparity);
  m.p1 = p.get(P::kP1);
  m.p2 = p.get(P::kP2);
  m.p2_gradient = p.get(P::kP2Gradient);
  m.paths = p.get(P::kPaths);
  m.uniqueness_ratio = p.get(P::Post::kUniquenessRatio);
  m.speckle_window = p.get(P::Post::kSpeckleWindow);
  m.speckle_range = p.get(P::Post::kSpeckleRange);
  m.lr_check = p.get(P::Post::kLrCheck);
  m.fill = p.get(P::kFill);
  m.median = p.get(P::kMedian);
  m.subpixel = p.get(P::kSubpixel);
  m.threads = p.get(P::kThreads);
  matcher_ = std::make_unique<SemiGlobalMatcher>(m);
}

template <class Matcher>
void GreyMatcherNode<Matcher>::process(Context& ctx) {
  const cv::Mat &left = ctx.in(kLeft), &right = ctx.in(kRight);
  check_pair(left, right);
  cv::Mat disparity = pool_.acquire(left.size(), CV_32FC1);
  matcher_->compute(grey(left, left_grey_), grey(right, right_grey_), disparity);
  ctx.emit(kDisparity, std::move(disparity));
}
template class GreyMatcherNode<BlockMatcher>;
template class GreyMatcherNode<SemiGlobalMatcher>;

struct OpenCvBmOwn {
  using N = OpenCvBmNode;
  using Window = WindowParams<N>;
  using Filter = BlockPrefilterParams<N>;
  static inline const ParamHandle<N, Prefilter> kPrefilter{
      "prefilter", {{"normalized_response", Prefilter::NormalizedResponse}, {"xsobel", Prefilter::XSobel}}};
};

NodeSpec OpenCvBmNode::spec() {
  using P = OpenCvBmOwn;
  NodeSpec s("stereo.opencv_bm", "cv::StereoBM block matcher, for comparison");
  s.input(kLeft, "image", "rectified left image (BGR or grey)")
      .input(kRight, "image", "rectified right image, same size")
      .output(kDisparity, "disparity", "left-view disparity, float px, NaN = none");
  P::Window::declare(s, 5, 9)
      .param(P::kPrefilter, Prefilter::NormalizedResponse, "normalized_response or xsobel (StereoBM has no 'none')");
  return P::Filter::declare(s);
}

void OpenCvBmNode::open(const Params& p, OpenContext&) {
  using P = OpenCvBmOwn;
  using W = P::Window;
  bm_ = cv::StereoBM::create(p.get(W::Range::kNumDisparities), p.get(W::kBlockSize));
  bm_->setMinDisparity(p.get(W::Range::kMinDisparity));
  bm_->setPreFilterType(p.get(P::kPrefilter) == Prefilter::XSobel ? cv::StereoBM::PREFILTER_XSOBEL
                                                                   : cv::StereoBM::PREFILTER_NORMALIZED_RESPONSE);
  bm_->setPreFilterSize(p.get(P::Filter::kPrefilterSize));
  bm_->setPreFilterCap(p.get(W::kPrefilterCap));
  bm_->setTextureThreshold(p.get(P::Filter::kTextureThreshold));
  bm_->setUniquenessRatio(p.get(W::Post::kUniquenessRatio));
  bm_->setSpeckleWindowSize(p.get(W::Post::kSpeckleWindow));
  // StereoBM compares speckle disparities in its 1/16 px units.
  bm_->setSpeckleRange(p.get(W::Post::kSpeckleRange) * 16);
  bm_->setDisp12MaxDiff(p.get(W::Post::kLrCheck));
}

void OpenCvBmNode::process(Context& ctx) {
  const cv::Mat &left = ctx.in(kLeft), &right = ctx.in(kRight);
  check_pair(left, right);
  bm_->compute(grey(left, left_grey_), grey(right, right_grey_), fixed_);
  cv::Mat disparity = pool_.acquire(left.size(), CV_32FC1);
  fixed_to_float(fixed_, bm_->getMinDisparity(), disparity);
  ctx.emit(kDisparity, std::move(disparity));
}

enum class SgbmMode : int {
  Sgbm = cv::StereoSGBM::MODE_SGBM,
  HH = cv::StereoSGBM::MODE_HH,
  Sgbm3Way = cv::StereoSGBM::MODE_SGBM_3WAY,
  HH4 = cv::StereoSGBM::MODE_HH4,
};

struct OpenCvSgbmOwn {
  using N = OpenCvSgbmNode;
  using Window = WindowParams<N>;
  static inline const ParamHandle<N, int> kP1{"p1"}, kP2{"p2"};
  static inline const ParamHandle<N, SgbmMode> kMode{
      "mode", {{"sgbm", SgbmMode::Sgbm}, {"hh", SgbmMode::HH}, {"sgbm_3way", SgbmMode::Sgbm3Way}, {"hh4", SgbmMode::HH4}}};
  // The penalties are scaled for 3 channels: the node matches the BGR images.
  static int p1(const Params& p) { return p.get(kP1) ? p.get(kP1) : 8 * 3 * block2(p); }
  static int p2(const Params& p) { return p.get(kP2) ? p.get(kP2) : 32 * 3 * block2(p); }
  static int block2(const Params& p) { return p.get(Window::kBlockSize) * p.get(Window::kBlockSize); }
};

NodeSpec OpenCvSgbmNode::spec() {
  using P = OpenCvSgbmOwn;
  NodeSpec s("stereo.opencv_sgbm", "cv::StereoSGBM semi-global matcher, for comparison");
  s.input(kLeft, "image", "rectified left image (BGR or grey)")
      .input(kRight, "image", "rectified right image, same size")
      .output(kDisparity, "disparity", "left-view disparity, float px, NaN = none");
  P::Window::declare(s, 1, 5)
      .param(P::kP1, 0, "penalty for a 1 px disparity step (0 = 8 * channels * block^2)")
      .range(0, std::nullopt)
      .param(P::kP2, 0, "penalty for larger steps (0 = 32 * channels * block^2)")
      .range(0, std::nullopt)
      .param(P::kMode, SgbmMode::Sgbm, "sgbm (5 paths), hh (8 paths), sgbm_3way, hh4")
      .rule(P::kP2, "p2 > p1 (after the defaults)", [](const Params& p) {
        return P::p2(p) > P::p1(p) ? std::string()
                                   : "must be larger than p1 (got " + std::to_string(P::p2(p)) + ", p1 is " +
                                         std::to_string(P::p1(p)) + ")";
      });
  return s;
}

void OpenCvSgbmNode::open(const Params& p, OpenContext&) {
  using P = OpenCvSgbmOwn;
  using W = P::Window;
  sgbm_ = cv::StereoSGBM::create(p.get(W::Range::kMinDisparity), p.get(W::Range::kNumDisparities),
                                 p.get(W::kBlockSize), P::p1(p), P::p2(p), p.get(W::Post::kLrCheck),
                                 p.get(W::kPrefilterCap), p.get(W::Post::kUniquenessRatio),
                                 p.get(W::Post::kSpeckleWindow), p.get(W::Post::kSpeckleRange),
                                 static_cast<int>(p.get(P::kMode)));
}

void OpenCvSgbmNode::process(Context& ctx) {
  const cv::Mat &left = ctx.in(kLeft), &right = ctx.in(kRight);
  check_pair(left, right);
  sgbm_->compute(left, right, fixed_);
  cv::Mat disparity = pool_.acquire(left.size(), CV_32FC1);
  fixed_to_float(fixed_, sgbm_->getMinDisparity(), disparity);
  ctx.emit(kDisparity, std::move(disparity));
}

}  // namespace mxr::stereo
