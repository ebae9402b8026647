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

// The search range, under the same names in every matcher.
NodeSpec& range_params(NodeSpec& s) {
  return s
      .param("num_disparities", ParamKind::Int, 64, "disparities searched, from min_disparity up")
      .range(16, 256)
      .unit("px")
      .check(multiple_of_16)
      .param("min_disparity", ParamKind::Int, 0, "smallest disparity searched")
      .range(-1024, 1024)
      .unit("px");
}

// The postfilters every matcher has, with each matcher's defaults.
struct PostfilterDefaults {
  int uniqueness_ratio = 15, speckle_window = 0, lr_check = -1;
};
NodeSpec& postfilter_params(NodeSpec& s, PostfilterDefaults d) {
  return s
      .param("uniqueness_ratio", ParamKind::Int, d.uniqueness_ratio,
             "reject unless every other disparity (but the best +-1) costs this % more")
      .range(0, 100)
      .unit("%")
      .param("speckle_window", ParamKind::Int, d.speckle_window,
             "blobs of similar disparity up to this size are removed (0 = off)")
      .range(0, std::nullopt)
      .unit("px")
      .param("speckle_range", ParamKind::Int, 2, "largest disparity step inside one blob")
      .range(0, std::nullopt)
      .unit("px")
      .param("lr_check", ParamKind::Int, d.lr_check,
             "left-right consistency: largest |dL - dR| kept (-1 = off)")
      .range(-1, std::nullopt)
      .unit("px");
}

// The params the three window matchers share.
NodeSpec& common_params(NodeSpec& s, int min_block, int default_block) {
  range_params(s)
      .param("block_size", ParamKind::Int, default_block, "matching window edge (odd)")
      .range(min_block, 41)
      .unit("px")
      .check(odd)
      .param("prefilter_cap", ParamKind::Int, 31, "prefiltered values are clamped to +-cap")
      .range(1, 63);
  return postfilter_params(s, {});
}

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

int integer(const Params& p, const char* name) { return static_cast<int>(p.integer(name)); }

constexpr const char* kSubpixelDoc =
    "refinement from the best cost's neighbours: equiangular (V), parabola, or none";
Subpixel subpixel(const Params& p) {
  const std::string sub = p.str("subpixel");
  return sub == "parabola" ? Subpixel::Parabola : sub == "none" ? Subpixel::None : Subpixel::Equiangular;
}

}  // namespace

NodeSpec BlockMatchNode::spec() {
  NodeSpec s("stereo.block_match",
             "mxr's SAD block matcher (thesis 4.3.1): prefilter, running-sum SAD, postfilters");
  s.input(kLeft, "image", "rectified left image (BGR or grey)")
      .input(kRight, "image", "rectified right image, same size")
      .output(kDisparity, "disparity", "left-view disparity, float px, NaN = none");
  common_params(s, 5, 9)
      .param("prefilter", ParamKind::Enum, "normalized_response",
             "normalized_response: the pixel, lightly smoothed, minus its local mean; xsobel: "
             "horizontal Sobel; none: raw grey")
      .choices({"normalized_response", "xsobel", "none"})
      .param("prefilter_size", ParamKind::Int, 9, "normalized_response window (odd)")
      .range(5, 255)
      .check(odd)
      .param("texture_threshold", ParamKind::Int, 10,
             "windows whose summed texture is below this give no result")
      .range(0, std::nullopt)
      .param("subpixel", ParamKind::Enum, "equiangular", kSubpixelDoc)
      .choices({"equiangular", "parabola", "none"})
      .param("threads", ParamKind::Int, 1, "row bands matched in parallel")
      .range(1, 64);
  return s;
}

void BlockMatchNode::open(const Params& p, OpenContext&) {
  BlockMatchParams b;
  b.num_disparities = integer(p, "num_disparities");
  b.min_disparity = integer(p, "min_disparity");
  b.block_size = integer(p, "block_size");
  const std::string pf = p.str("prefilter");
  b.prefilter = pf == "xsobel" ? Prefilter::XSobel
                : pf == "none" ? Prefilter::None
                               : Prefilter::NormalizedResponse;
  b.prefilter_size = integer(p, "prefilter_size");
  b.prefilter_cap = integer(p, "prefilter_cap");
  b.texture_threshold = integer(p, "texture_threshold");
  b.uniqueness_ratio = integer(p, "uniqueness_ratio");
  b.speckle_window = integer(p, "speckle_window");
  b.speckle_range = integer(p, "speckle_range");
  b.lr_check = integer(p, "lr_check");
  b.subpixel = subpixel(p);
  b.threads = integer(p, "threads");
  matcher_ = std::make_unique<BlockMatcher>(b);
}


NodeSpec SgmNode::spec() {
  NodeSpec s("stereo.sgm",
             "mxr's semi-global matcher (Hirschmueller 2008): census cost, 8-path aggregation, "
             "left-right check, hole filling");
  s.input(kLeft, "image", "rectified left image (BGR or grey)")
      .input(kRight, "image", "rectified right image, same size")
      .output(kDisparity, "disparity", "left-view disparity, float px, NaN = none");
  const SgmParams d;
  range_params(s)
      .param("p1", ParamKind::Int, d.p1, "penalty for a 1 px disparity step (census bits)")
      .range(0, 100)
      .param("p2", ParamKind::Int, d.p2, "penalty for a larger step in flat image regions")
      .range(1, 1000)
      .param("p2_gradient", ParamKind::Int, d.p2_gradient,
             "grey-level step between neighbours that halves p2 (0 = constant p2)")
      .range(0, 255)
      .param("paths", ParamKind::Int, d.paths, "aggregation paths: 8, or 4 (no diagonals)")
      .range(4, 8)
      .check([](const json& v) {
        return v == 4 || v == 8 ? "" : "must be 4 or 8 (got " + v.dump() + ")";
      });
  postfilter_params(s, {d.uniqueness_ratio, d.speckle_window, d.lr_check})
      .param("fill", ParamKind::Enum, "hirschmueller",
             "holes: hirschmueller (occlusions take the background, mismatches the median of 8 "
             "directions) or none (NaN)")
      .choices({"hirschmueller", "none"})
      .param("median", ParamKind::Bool, d.median, "3x3 median after filling")
      .param("subpixel", ParamKind::Enum, "parabola", kSubpixelDoc)
      .choices({"parabola", "equiangular", "none"})
      .param("threads", ParamKind::Int, d.threads, "1, or 2: the two sweep directions at once")
      .range(1, 2);
  return s;
}

void SgmNode::open(const Params& p, OpenContext&) {
  SgmParams m;
  m.num_disparities = integer(p, "num_disparities");
  m.min_disparity = integer(p, "min_disparity");
  m.p1 = integer(p, "p1");
  m.p2 = integer(p, "p2");
  if (m.p2 <= m.p1)
    throw Error("p2 (" + std::to_string(m.p2) + ") must be larger than p1 (" + std::to_string(m.p1) + ")");
  m.p2_gradient = integer(p, "p2_gradient");
  m.paths = integer(p, "paths");
  m.uniqueness_ratio = integer(p, "uniqueness_ratio");
  m.speckle_window = integer(p, "speckle_window");
  m.speckle_range = integer(p, "speckle_range");
  m.lr_check = integer(p, "lr_check");
  m.fill = p.str("fill") == "none" ? HoleFill::None : HoleFill::Hirschmueller;
  m.median = p.flag("median");
  m.subpixel = subpixel(p);
  m.threads = integer(p, "threads");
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

NodeSpec OpenCvBmNode::spec() {
  NodeSpec s("stereo.opencv_bm", "cv::StereoBM block matcher, for comparison");
  s.input(kLeft, "image", "rectified left image (BGR or grey)")
      .input(kRight, "image", "rectified right image, same size")
      .output(kDisparity, "disparity", "left-view disparity, float px, NaN = none");
  common_params(s, 5, 9)
      .param("prefilter", ParamKind::Enum, "normalized_response",
             "normalized_response or xsobel (StereoBM has no 'none')")
      .choices({"normalized_response", "xsobel"})
      .param("prefilter_size", ParamKind::Int, 9, "normalized_response window (odd)")
      .range(5, 255)
      .check(odd)
      .param("texture_threshold", ParamKind::Int, 10,
             "windows whose summed texture is below this give no result")
      .range(0, std::nullopt);
  return s;
}

void OpenCvBmNode::open(const Params& p, OpenContext&) {
  bm_ = cv::StereoBM::create(integer(p, "num_disparities"), integer(p, "block_size"));
  bm_->setMinDisparity(integer(p, "min_disparity"));
  bm_->setPreFilterType(p.str("prefilter") == "xsobel" ? cv::StereoBM::PREFILTER_XSOBEL
                                                       : cv::StereoBM::PREFILTER_NORMALIZED_RESPONSE);
  bm_->setPreFilterSize(integer(p, "prefilter_size"));
  bm_->setPreFilterCap(integer(p, "prefilter_cap"));
  bm_->setTextureThreshold(integer(p, "texture_threshold"));
  bm_->setUniquenessRatio(integer(p, "uniqueness_ratio"));
  bm_->setSpeckleWindowSize(integer(p, "speckle_window"));
  // StereoBM compares speckle disparities in its 1/16 px units.
  bm_->setSpeckleRange(integer(p, "speckle_range") * 16);
  bm_->setDisp12MaxDiff(integer(p, "lr_check"));
}

void OpenCvBmNode::process(Context& ctx) {
  const cv::Mat &left = ctx.in(kLeft), &right = ctx.in(kRight);
  check_pair(left, right);
  bm_->compute(grey(left, left_grey_), grey(right, right_grey_), fixed_);
  cv::Mat disparity = pool_.acquire(left.size(), CV_32FC1);
  fixed_to_float(fixed_, bm_->getMinDisparity(), disparity);
  ctx.emit(kDisparity, std::move(disparity));
}

NodeSpec OpenCvSgbmNode::spec() {
  NodeSpec s("stereo.opencv_sgbm", "cv::StereoSGBM semi-global matcher, for comparison");
  s.input(kLeft, "image", "rectified left image (BGR or grey)")
      .input(kRight, "image", "rectified right image, same size")
      .output(kDisparity, "disparity", "left-view disparity, float px, NaN = none");
  common_params(s, 1, 5)
      .param("p1", ParamKind::Int, 0, "penalty for a 1 px disparity step (0 = 8 * channels * block^2)")
      .range(0, std::nullopt)
      .param("p2", ParamKind::Int, 0, "penalty for larger steps (0 = 32 * channels * block^2)")
      .range(0, std::nullopt)
      .param("mode", ParamKind::Enum, "sgbm", "sgbm (5 paths), hh (8 paths), sgbm_3way, hh4")
      .choices({"sgbm", "hh", "sgbm_3way", "hh4"});
  return s;
}

void OpenCvSgbmNode::open(const Params& p, OpenContext&) {
  const int block = integer(p, "block_size");
  const std::string mode = p.str("mode");
  // The penalties are scaled for 3 channels: the node matches the BGR images.
  const int p1 = integer(p, "p1") ? integer(p, "p1") : 8 * 3 * block * block;
  const int p2 = integer(p, "p2") ? integer(p, "p2") : 32 * 3 * block * block;
  if (p2 <= p1)
    throw Error("p2 (" + std::to_string(p2) + ") must be larger than p1 (" + std::to_string(p1) + ")");
  sgbm_ = cv::StereoSGBM::create(
      integer(p, "min_disparity"), integer(p, "num_disparities"), block, p1, p2,
      integer(p, "lr_check"), integer(p, "prefilter_cap"), integer(p, "uniqueness_ratio"),
      integer(p, "speckle_window"), integer(p, "speckle_range"),
      mode == "hh"          ? cv::StereoSGBM::MODE_HH
      : mode == "sgbm_3way" ? cv::StereoSGBM::MODE_SGBM_3WAY
      : mode == "hh4"       ? cv::StereoSGBM::MODE_HH4
                            : cv::StereoSGBM::MODE_SGBM);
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
