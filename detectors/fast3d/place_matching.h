#pragma once
// Paper 001 III-D / III-E: a place's model (its reference view's descriptors and 3D
// points in a FLANN k-d tree searched best-bin-first) and the localisation of a query
// against it: nearest neighbours with Lowe's ratio test, RANSAC over Horn's absolute
// orientation, at least `min_inliers` consistent pairs. The pose is ref_from_query: the
// query camera in the reference camera's frame (the relative camera displacement).
//
//   PlaceModel m = BuildPlaceModel(0, ref_features, ref_cam_from_world, {});
//   PlaceMatch r = MatchPlace(m, query_features, {}, seed);
#include <Eigen/Geometry>
#include <memory>
#include <vector>

#include "detectors/fast3d/features.h"
#include "detectors/fast3d/horn.h"

namespace testbed::fast3d {

struct MatchOptions {
  int trees = 4;         // randomised k-d trees
  int checks = 32;       // leaves visited (best-bin-first)
  double ratio = 0.8;    // nearest / second-nearest distance
  RigidRansacOptions ransac;
};

struct PlaceModel {
  int place = 0;
  Eigen::Isometry3d cam_from_world = Eigen::Isometry3d::Identity();  // the reference view
  PlaceFeatures features;
  std::shared_ptr<void> index;  // cv::flann::Index (opaque here)
};

struct PlaceMatch {
  bool found = false;
  int place = 0;
  int correspondences = 0, inliers = 0;
  Eigen::Isometry3d ref_from_query = Eigen::Isometry3d::Identity();
  std::vector<cv::Point2f> inlier_pixels;  // in the query image
};

PlaceModel BuildPlaceModel(int place, PlaceFeatures features, const Eigen::Isometry3d& cam_from_world,
                           const MatchOptions& o);
// Thread-safe (the index is only searched).
PlaceMatch MatchPlace(const PlaceModel& model, const PlaceFeatures& query, const MatchOptions& o,
                      std::uint64_t seed);

}  // namespace testbed::fast3d
