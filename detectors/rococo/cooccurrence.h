#pragma once
// Paper 001 IV: receptive-field co-occurrence histograms (RFCH, after Ekvall and Kragic).
// Every pixel becomes a 5-vector (hue, saturation, value, gradient magnitude, Laplacian
// of the value channel, each scaled to about [0, 1]); an object's reference pixels are
// clustered by k-means (cv::kmeans); a query pixel takes the index of its nearest
// cluster, or none when it is farther than that cluster's radius (the paper's filtering
// of pixels that do not belong to the reference clusters, Fig. 6). The co-occurrence
// histogram counts unordered index pairs (c1, c2) of pixels at distance d (direction
// ignored: 4 directions per distance) in distance bins; windows are read from integral
// images, one per (c1, c2, d) bin, and normalised by the window's pair count, so a
// window half covered by the object's colours scores about half. Matching: histogram
// intersection.
//
//   ClusterSet c = LearnClusters(features_of_reference_pixels, 8, seed);
//   CooccurrenceIntegral ch(AssignClusters(PixelFeatures(bgr), c), c.size(), {1, 2, 4});
//   double s = HistogramIntersection(ch.Window(rect), reference_histogram);
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace testbed::rococo {

// CV_32FC(5) features of a CV_8UC3 BGR image.
cv::Mat PixelFeatures(const cv::Mat& bgr);

struct ClusterSet {
  cv::Mat centres;             // K x 5 CV_32F
  std::vector<float> radius;   // per cluster: distance within which a pixel belongs
  int size() const { return centres.rows; }
};

// `samples` N x 5 CV_32F. radius = radius_scale x the RMS distance of the members (at
// least min_radius).
ClusterSet LearnClusters(const cv::Mat& samples, int k, std::uint64_t seed, double radius_scale = 2.0,
                         double min_radius = 0.05);
// CV_8U index map; 255 = no cluster.
cv::Mat AssignClusters(const cv::Mat& features, const ClusterSet& clusters);
// Rows of `features` (CV_32FC5) where `mask` != 0, as N x 5, every `stride`-th pixel.
cv::Mat MaskedSamples(const cv::Mat& features, const cv::Mat& mask, int stride);

class CooccurrenceIntegral {
 public:
  CooccurrenceIntegral(const cv::Mat& index_map, int clusters, const std::vector<int>& distances_px);
  int Bins() const { return bins_; }
  // Normalised histogram of the pixel pairs that start in `window` (clipped to the image).
  std::vector<float> Window(cv::Rect window) const;
  // HistogramIntersection(Window(window), reference) without building the histogram.
  double Intersection(cv::Rect window, const std::vector<float>& reference) const;

 private:
  int clusters_ = 0, bins_ = 0, w_ = 0, h_ = 0, directions_ = 0;
  std::vector<int> pair_bin_;         // (c1, c2) -> bin offset / distance bins
  std::vector<std::int32_t> integral_;  // (h + 1) x (w + 1) x bins
};

double HistogramIntersection(const std::vector<float>& a, const std::vector<float>& b);

}  // namespace testbed::rococo
