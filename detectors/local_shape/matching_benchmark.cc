#include "detectors/local_shape/matching_benchmark.h"

#include <algorithm>
#include <map>

namespace testbed {
namespace local_shape {

ObjectMatches MatchObjectWithGt(const ModelData& model, const Mesh& scene_mesh, const Eigen::Isometry3d& cam_from_obj,
                                const PipelineOptions& o, const GtMatchOptions& g) {
  ObjectMatches om;
  om.obj_id = model.obj_id;
  om.query_seeds = static_cast<int>(model.seed_points.size());
  const SceneSeeds scene(scene_mesh.positions);
  const Eigen::Isometry3f cfo = cam_from_obj.cast<float>();
  std::vector<Eigen::Vector3f> moved;
  std::vector<int> target_of(model.seed_points.size(), -1);
  std::map<int, int> target_row;  // scene vertex -> row of the target descriptors
  std::vector<int> targets;
  for (size_t i = 0; i < model.seed_points.size(); ++i) {
    moved.push_back(cfo * model.seed_points[i]);
    const std::vector<int> near = scene.Within(moved.back(), g.target_distance_m);
    if (near.empty()) continue;
    int best = near[0];
    for (int j : near)
      if ((scene_mesh.positions[static_cast<size_t>(j)] - moved.back()).squaredNorm() <
          (scene_mesh.positions[static_cast<size_t>(best)] - moved.back()).squaredNorm())
        best = j;
    target_of[i] = best;
    if (target_row.emplace(best, static_cast<int>(targets.size())).second) targets.push_back(best);
  }
  for (int t : target_of) om.possible += t >= 0 ? 1 : 0;
  om.target_seeds = static_cast<int>(targets.size());
  om.occlusion = om.query_seeds > 0 ? 1.0 - static_cast<double>(om.possible) / om.query_seeds : 1.0;
  const size_t scene_points = VoxelSeeds(scene_mesh.positions, model.seed_voxel_m).size();
  om.clutter = scene_points > 0 ? 1.0 - static_cast<double>(om.possible) / static_cast<double>(scene_points) : 1.0;
  if (targets.empty()) return om;
  const cv::Mat target_desc = ComputeDescriptors(scene_mesh, targets, o.descriptor, o.RadiusM(), o.threads,
                                                 2 * o.resolution_m);
  // Queries: the seeds found in the target (the paper's possible matches); the others
  // (self-occluded or occluded) have no true partner.
  cv::Mat queries(model.descriptors.rows, model.descriptors.cols, CV_32F, cv::Scalar(0));
  for (size_t i = 0; i < target_of.size(); ++i)
    if (target_of[i] >= 0) model.descriptors.row(static_cast<int>(i)).copyTo(queries.row(static_cast<int>(i)));
  const float c2 = static_cast<float>(g.correct_distance_m * g.correct_distance_m);
  for (const Match& m : RatioMatchExact(queries, target_desc)) {
    const Eigen::Vector3f& hit = scene_mesh.positions[static_cast<size_t>(targets[static_cast<size_t>(m.target)])];
    om.scored.push_back({m.ratio, (hit - moved[static_cast<size_t>(m.query)]).squaredNorm() <= c2, m.distance});
  }
  return om;
}

}  // namespace local_shape
}  // namespace testbed
