#include "detectors/fast3d/place_matching.h"

#include <opencv2/flann.hpp>

namespace testbed::fast3d {

PlaceModel BuildPlaceModel(int place, PlaceFeatures features, const Eigen::Isometry3d& cam_from_world,
                           const MatchOptions& o) {
  PlaceModel m;
  m.place = place;
  m.cam_from_world = cam_from_world;
  m.features = std::move(features);
  if (m.features.descriptors.rows >= 2) {
    m.index = std::make_shared<cv::flann::Index>(m.features.descriptors, cv::flann::KDTreeIndexParams(o.trees),
                                                 cvflann::FLANN_DIST_L2);
  }
  return m;
}

PlaceMatch MatchPlace(const PlaceModel& model, const PlaceFeatures& query, const MatchOptions& o,
                      std::uint64_t seed) {
  PlaceMatch r;
  r.place = model.place;
  if (!model.index || query.descriptors.rows == 0) return r;
  auto* index = static_cast<cv::flann::Index*>(model.index.get());
  cv::Mat idx, dist;
  index->knnSearch(query.descriptors, idx, dist, 2, cv::flann::SearchParams(o.checks));
  std::vector<Eigen::Vector3d> q, ref;
  std::vector<cv::Point2f> px;
  for (int i = 0; i < idx.rows; ++i) {
    // FLANN's L2 distances are squared.
    const float d1 = dist.at<float>(i, 0), d2 = dist.at<float>(i, 1);
    if (!(d1 < o.ratio * o.ratio * d2)) continue;
    q.push_back(query.points_in_cam[static_cast<std::size_t>(i)]);
    ref.push_back(model.features.points_in_cam[static_cast<std::size_t>(idx.at<int>(i, 0))]);
    px.push_back(query.pixels[static_cast<std::size_t>(i)]);
  }
  r.correspondences = static_cast<int>(q.size());
  RigidRansacOptions ro = o.ransac;
  ro.seed = seed;
  const RigidRansacResult rr = RansacRigid(q, ref, ro);
  r.inliers = static_cast<int>(rr.inliers.size());
  if (!rr.found) return r;
  r.found = true;
  r.ref_from_query = rr.dst_from_src;
  for (int i : rr.inliers) r.inlier_pixels.push_back(px[static_cast<std::size_t>(i)]);
  return r;
}

}  // namespace testbed::fast3d
