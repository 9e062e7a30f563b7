#pragma once
// Full-reference image quality of a render against a reference render (the realism
// benchmark, `testbed realism`, sim/README_photoreal.md): PSNR and SSIM of 8-bit images.
//
//   const double s = Ssim(render, reference);   // 1 for identical images
#include <opencv2/core.hpp>

namespace testbed {

// PSNR in dB of 8-bit images of equal size and type over all channels (peak 255);
// +infinity for identical images. Throws std::invalid_argument on a size / type mismatch.
double Psnr(const cv::Mat& image, const cv::Mat& reference);

// Mean SSIM (Wang, Bovik, Sheikh, Simoncelli 2004): 11 x 11 Gaussian window of sigma 1.5,
// K1 = 0.01, K2 = 0.03, dynamic range 255, computed per channel over the whole image
// (borders replicated) and averaged over pixels and channels (as scikit-image's
// structural_similarity with gaussian_weights, without its sample-covariance factor). 8-bit images of equal
// size and type (1 or 3 channels); throws std::invalid_argument otherwise.
double Ssim(const cv::Mat& image, const cv::Mat& reference);

}  // namespace testbed
