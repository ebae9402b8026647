// Reading and writing image files for the io nodes: file patterns, decoding with checks,
// and float images (disparity, depth) as 16-bit PNG or PFM.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace mxr {

// Files named by `pattern`, sorted: a glob ("data/left*.png"), a printf pattern with one
// integer ("frames/%06d.png", counted up from `first` until a file is missing), or one
// file. Throws mxr::Error when nothing matches.
std::vector<std::string> list_files(const std::string& pattern, int first = 0);

enum class PixelFormat { Bgr8, Gray8, Disparity };

// Decodes `path` as `format`. Disparity: 8- or 16-bit PNG divided by `scale` with 0 as
// unknown (NaN), or a PFM as is (inf = unknown). Throws mxr::Error naming the path when
// the file is missing, empty or not an image.
cv::Mat read_image(const std::string& path, PixelFormat format, double scale = 1.0);

// Writes `image`: 8-bit images as they are; float images as PFM (by extension) or as
// 16-bit PNG of value * scale, rounded, with NaN and negatives as 0.
void write_image(const std::string& path, const cv::Mat& image, double scale = 1.0);

// PFM (Portable Float Map), the Middlebury format for float disparity.
cv::Mat read_pfm(const std::string& path);
void write_pfm(const std::string& path, const cv::Mat& image);

// "out/%06d.png" with 12 -> "out/000012.png"; a pattern without % gets "_<n>" before its
// extension. The one conversion is an integer's (d, i or u, flags 0 and -, a width); %%
// is a percent sign. Throws mxr::Error for any other pattern with a %.
std::string format_frame_path(const std::string& pattern, std::int64_t n);

// "" when `pattern` is a frame pattern format_frame_path takes (or has no %, or is a glob
// when `glob`), else what is wrong with it: for the pattern params' spec checks.
std::string frame_pattern_problem(const std::string& pattern, bool glob);

}  // namespace mxr
