#pragma once
// Paper 001 IV: the ROCOCO texture check and the ROCOCO+3D shape words.
//
// Haar texture: the grey window resized to 64 x 64 and scaled to mean 0.5 (illumination), three levels of the Haar wavelet
// transform (averages H and differences G applied to rows and columns: HAH^T, HAG^T,
// GAH^T, GAG^T), the variance of each level's three detail bands: 9 numbers (the paper's
// "vector of 9 components").
//
// Shape words: around a point, the sphere of `radius_m` becomes the square of side
// S_side = radius / (a depth + b) pixels (the depth-scale function, metres per pixel);
// the distances from the centre's 3D point to the square's points inside the sphere make
// a normalised histogram of `bins` bins over [0, radius] (the word's raw form); words
// are the nearest of a k-means vocabulary (cv::kmeans); an object's phrase is the
// normalised histogram of its points' words; phrases match by intersection.
#include <array>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "detectors/fast3d/depth_scale.h"
#include "sim/depth_cloud.h"

namespace testbed::rococo {

std::array<float, 9> HaarTexture(const cv::Mat& gray_window);
double TextureDistance(const std::array<float, 9>& a, const std::array<float, 9>& b);  // on log(1 + variance)

// Empty when the centre has no depth or the sphere holds fewer than 4 points. Every
// `step_px`-th pixel of the square (1: every pixel, as the paper; the cost grows with
// the square's area, i.e. with radius^2).
std::vector<float> DistanceHistogram(const OrganizedCloud& cloud, int u, int v, double radius_m, int bins,
                                     const fast3d::DepthScaleFunction& depth_scale, int step_px = 1);

struct Vocabulary {
  cv::Mat words;  // V x bins CV_32F
  int Nearest(const std::vector<float>& histogram) const;
};
Vocabulary LearnVocabulary(const cv::Mat& histograms, int size, std::uint64_t seed);

// The phrase of the points of `region` (stride px) with |z - centre_z| <= depth_band_m
// (centre_z <= 0: every point); empty when no point gives a word.
std::vector<float> Phrase(const OrganizedCloud& cloud, const cv::Mat& mask, cv::Rect region, int stride,
                          double centre_z, double depth_band_m, double radius_m, int bins,
                          const fast3d::DepthScaleFunction& depth_scale, const Vocabulary& vocabulary,
                          cv::Mat* raw_histograms = nullptr, int word_step_px = 1);

}  // namespace testbed::rococo
