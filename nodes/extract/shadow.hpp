// extract.shadow: ShadowSuppressor (thesis 4.2.2.1, eq. 4.2.4; Cucchiara et al., "Detecting
// moving objects, ghosts, and shadows in video streams", PAMI 2003).
//
//   inputs:  image       image.bgr8, the current frame
//            background  image.bgr8, the background model; the newest packet is used
//                        (extract.foreground's `background` output). Until one arrives
//                        the mask passes through and no pixel is shadow.
//            mask        mask, foreground from an extractor (same seq as image)
//   outputs: mask        the foreground with shadow pixels removed
//            shadow      the shadow pixels
//   params:  alpha, beta  a foreground pixel is shadow when alpha <= V_I / V_B <= beta
//            tau_h       and the circular hue difference |H_I - H_B| <= tau_h (0..179 scale)
//            tau_s       and S_I - S_B <= tau_s (0..255 scale)
//
//   {"id": "shadow", "type": "extract.shadow",
//    "params": {"alpha": 0.4, "beta": 0.9, "tau_h": 30, "tau_s": 40}}
//
// HSV is OpenCV's (bit-exact with cvtColor); the background's HSV is computed once per
// background packet, the frame's is computed in registers inside the one decision pass.
#pragma once

#include <opencv2/core.hpp>

#include "nodes/mat_pool.hpp"
#include "runtime/node.hpp"

namespace mxr {

struct ShadowParams {
  double alpha = 0.4, beta = 0.9;
  int tau_h = 30, tau_s = 40;
};

// Splits the foreground `mask` of `image` into `object` (mask minus shadow) and `shadow`.
// `background_hsv` is cvtColor(background, COLOR_BGR2HSV). All the same size.
void shadow_suppress_hsv(const cv::Mat& image, const cv::Mat& background_hsv,
                         const cv::Mat& mask, const ShadowParams& params, cv::Mat& object,
                         cv::Mat& shadow);
// The same from a BGR background.
void shadow_suppress(const cv::Mat& image, const cv::Mat& background, const cv::Mat& mask,
                     const ShadowParams& params, cv::Mat& object, cv::Mat& shadow);

class ShadowSuppressor : public NodeBase<ShadowSuppressor> {
 public:
  static constexpr In<cv::Mat> kImage{0, "image"};
  static constexpr In<cv::Mat> kBackground{1, "background"};
  static constexpr In<cv::Mat> kMask{2, "mask"};
  static constexpr Out<cv::Mat> kObject{0, "mask"};
  static constexpr Out<cv::Mat> kShadow{1, "shadow"};
  static inline const Param<double> kAlpha{"alpha"}, kBeta{"beta"};
  static inline const Param<int> kTauH{"tau_h"}, kTauS{"tau_s"};
  static NodeSpec spec();
  // The shadow test's params as a node's validated params give them.
  static ShadowParams options(const Params& params);

  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;

 private:
  ShadowParams params_;
  cv::Mat background_;  // the packet the cached HSV came from (held, so its data stays)
  cv::Mat background_hsv_;
  MatPool object_pool_, shadow_pool_;
};

}  // namespace mxr
