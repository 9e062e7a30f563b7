#pragma once
// Paper 002's feature-matching benchmark (4.1) for one object in one view, given its
// ground-truth pose (an evaluation harness: the detector never calls it). Query seeds =
// the model's voxel seeds found in the view; target seeds = the scene-mesh vertices nearest the GT-moved
// query seeds (within `target_distance_m`); exact L2 nearest / second-nearest matching
// of each such query against the object's target descriptors; a match is correct when its
// target lies within `correct_distance_m` of the GT-moved query seed. Occlusion and
// clutter as the paper's equations 1 and 2 (visible = query seeds with a scene vertex
// within target_distance_m).
//
//   ObjectMatches om = MatchObjectWithGt(model, scene_mesh, cam_from_obj, options, {});
//   Prc prc = ComputePrc(om.scored, om.possible);
#include <Eigen/Geometry>
#include <vector>

#include "detectors/local_shape/matching.h"
#include "detectors/local_shape/pipeline.h"

namespace testbed {
namespace local_shape {

struct GtMatchOptions {
  double target_distance_m = 0.004;   // query seed -> nearest scene vertex (2 x resolution)
  double correct_distance_m = 0.005;  // matched target within this of the true position
};

struct ObjectMatches {
  int obj_id = 0;
  int query_seeds = 0, target_seeds = 0, possible = 0;
  double occlusion = 0, clutter = 0;  // paper eq. 1 and 2
  std::vector<ScoredMatch> scored;
};

ObjectMatches MatchObjectWithGt(const ModelData& model, const Mesh& scene_mesh, const Eigen::Isometry3d& cam_from_obj,
                                const PipelineOptions& o, const GtMatchOptions& g);

// MatchObjectWithGt for every object of one view (models[k] at cam_from_obj[k]), the same
// results: one k-d tree over the scene mesh, and for the descriptors whose value at a seed
// does not depend on the call's other seeds (SI, FPFH, SHOT, ROPS) one description of the
// union of all objects' target vertices (FPFH's SPFH of a point is then computed once).
std::vector<ObjectMatches> MatchObjectsWithGt(const std::vector<const ModelData*>& models, const Mesh& scene_mesh,
                                              const std::vector<Eigen::Isometry3d>& cam_from_obj,
                                              const PipelineOptions& o, const GtMatchOptions& g);

}  // namespace local_shape
}  // namespace testbed
