#pragma once
// Paper 001 III-E: Horn's closed-form absolute orientation with unit quaternions (B. K. P.
// Horn, "Closed-form solution of absolute orientation using unit quaternions", JOSA A 4(4),
// 1987) and the RANSAC of III-D around it (3-pair samples, at least `min_inliers`
// consistent pairs, else "no match").
//
//   Eigen::Isometry3d ref_from_query;
//   if (HornAbsoluteOrientation(query_points, ref_points, &ref_from_query)) ...
//   RigidRansacResult r = RansacRigid(query_points, ref_points, {});
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

namespace testbed::fast3d {

// dst_from_src minimising sum_i |dst_i - dst_from_src * src_i|^2 (equal weights). Needs
// >= 3 pairs that are not collinear; returns false otherwise (output untouched).
bool HornAbsoluteOrientation(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                             Eigen::Isometry3d* dst_from_src);

struct RigidRansacOptions {
  int iterations = 500;     // 3-pair samples drawn
  double inlier_m = 0.03;   // |dst - T src| of an inlier, metres
  int min_inliers = 4;      // paper: at least four reliable pairs, else no match
  std::uint64_t seed = 1;
};

struct RigidRansacResult {
  bool found = false;
  Eigen::Isometry3d dst_from_src = Eigen::Isometry3d::Identity();  // refit on the inliers
  std::vector<int> inliers;  // indices into src / dst
  int iterations = 0;
};

// Deterministic for a given options.seed. src.size() must equal dst.size().
RigidRansacResult RansacRigid(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                              const RigidRansacOptions& options);

}  // namespace testbed::fast3d
