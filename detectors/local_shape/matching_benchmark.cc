#include "detectors/local_shape/matching_benchmark.h"

#include <algorithm>
#include <map>

namespace testbed {
namespace local_shape {

namespace {

// One object's query seeds moved by the GT pose and their target vertices (phase 1).
struct GtTargets {
  ObjectMatches om;
  std::vector<Eigen::Vector3f> moved;
  std::vector<int> target_of;  // per query seed: scene vertex or -1
  std::vector<int> targets;    // distinct scene vertices, in first-use order
};

GtTargets SelectTargets(const ModelData& model, const Mesh& scene_mesh, const SceneSeeds& scene,
                        const Eigen::Isometry3d& cam_from_obj, const GtMatchOptions& g) {
  GtTargets t;
  ObjectMatches& om = t.om;
  om.obj_id = model.obj_id;
  om.query_seeds = static_cast<int>(model.seed_points.size());
  const Eigen::Isometry3f cfo = cam_from_obj.cast<float>();
  t.target_of.assign(model.seed_points.size(), -1);
  std::map<int, int> target_row;  // scene vertex -> row of the target descriptors
  for (size_t i = 0; i < model.seed_points.size(); ++i) {
    t.moved.push_back(cfo * model.seed_points[i]);
    const std::vector<int> near = scene.Within(t.moved.back(), g.target_distance_m);
    if (near.empty()) continue;
    int best = near[0];
    for (int j : near)
      if ((scene_mesh.positions[static_cast<size_t>(j)] - t.moved.back()).squaredNorm() <
          (scene_mesh.positions[static_cast<size_t>(best)] - t.moved.back()).squaredNorm())
        best = j;
    t.target_of[i] = best;
    if (target_row.emplace(best, static_cast<int>(t.targets.size())).second) t.targets.push_back(best);
  }
  for (int v : t.target_of) om.possible += v >= 0 ? 1 : 0;
  om.target_seeds = static_cast<int>(t.targets.size());
  om.occlusion = om.query_seeds > 0 ? 1.0 - static_cast<double>(om.possible) / om.query_seeds : 1.0;
  const size_t scene_points = VoxelSeeds(scene_mesh.positions, model.seed_voxel_m).size();
  om.clutter = scene_points > 0 ? 1.0 - static_cast<double>(om.possible) / static_cast<double>(scene_points) : 1.0;
  return t;
}

// Phase 2: the exact ratio matches of the found query seeds against `target_desc` (one row
// per t.targets entry).
void ScoreMatches(const ModelData& model, const Mesh& scene_mesh, const cv::Mat& target_desc, const GtMatchOptions& g,
                  GtTargets* t) {
  // Queries: the seeds found in the target (the paper's possible matches); the others
  // (self-occluded or occluded) have no true partner.
  cv::Mat queries(model.descriptors.rows, model.descriptors.cols, CV_32F, cv::Scalar(0));
  for (size_t i = 0; i < t->target_of.size(); ++i)
    if (t->target_of[i] >= 0) model.descriptors.row(static_cast<int>(i)).copyTo(queries.row(static_cast<int>(i)));
  const float c2 = static_cast<float>(g.correct_distance_m * g.correct_distance_m);
  for (const Match& m : RatioMatchExact(queries, target_desc)) {
    const Eigen::Vector3f& hit = scene_mesh.positions[static_cast<size_t>(t->targets[static_cast<size_t>(m.target)])];
    t->om.scored.push_back({m.ratio, (hit - t->moved[static_cast<size_t>(m.query)]).squaredNorm() <= c2, m.distance});
  }
}

// Descriptors whose value at a seed does not depend on the other seeds of the call: the
// targets of all objects of a view can be described in one call (FPFH then computes each
// point's SPFH once, not once per object). 3DSC and USC search a surface with the call's
// seeds put first (descriptors.cc), so they are described per object as before.
bool SeedIndependent(Descriptor d) { return d != Descriptor::k3DSC && d != Descriptor::kUSC; }

}  // namespace

ObjectMatches MatchObjectWithGt(const ModelData& model, const Mesh& scene_mesh, const Eigen::Isometry3d& cam_from_obj,
                                const PipelineOptions& o, const GtMatchOptions& g) {
  const SceneSeeds scene(scene_mesh.positions);
  GtTargets t = SelectTargets(model, scene_mesh, scene, cam_from_obj, g);
  if (t.targets.empty()) return t.om;
  const cv::Mat target_desc = ComputeDescriptors(scene_mesh, t.targets, o.descriptor, o.RadiusM(), o.threads,
                                                 2 * o.resolution_m);
  ScoreMatches(model, scene_mesh, target_desc, g, &t);
  return t.om;
}

std::vector<ObjectMatches> MatchObjectsWithGt(const std::vector<const ModelData*>& models, const Mesh& scene_mesh,
                                              const std::vector<Eigen::Isometry3d>& cam_from_obj,
                                              const PipelineOptions& o, const GtMatchOptions& g) {
  const SceneSeeds scene(scene_mesh.positions);
  std::vector<GtTargets> all;
  for (size_t k = 0; k < models.size(); ++k) all.push_back(SelectTargets(*models[k], scene_mesh, scene, cam_from_obj[k], g));
  const double thin = 2 * o.resolution_m;
  if (SeedIndependent(o.descriptor)) {
    std::vector<int> vertices;  // the union, ascending
    for (const GtTargets& t : all) vertices.insert(vertices.end(), t.targets.begin(), t.targets.end());
    std::sort(vertices.begin(), vertices.end());
    vertices.erase(std::unique(vertices.begin(), vertices.end()), vertices.end());
    if (!vertices.empty()) {
      const cv::Mat desc = ComputeDescriptors(scene_mesh, vertices, o.descriptor, o.RadiusM(), o.threads, thin);
      for (size_t k = 0; k < all.size(); ++k) {
        if (all[k].targets.empty()) continue;
        cv::Mat mine(static_cast<int>(all[k].targets.size()), desc.cols, CV_32F);
        for (size_t r = 0; r < all[k].targets.size(); ++r) {
          const long row = std::lower_bound(vertices.begin(), vertices.end(), all[k].targets[r]) - vertices.begin();
          desc.row(static_cast<int>(row)).copyTo(mine.row(static_cast<int>(r)));
        }
        ScoreMatches(*models[k], scene_mesh, mine, g, &all[k]);
      }
    }
  } else {
    for (size_t k = 0; k < all.size(); ++k) {
      if (all[k].targets.empty()) continue;
      const cv::Mat desc = ComputeDescriptors(scene_mesh, all[k].targets, o.descriptor, o.RadiusM(), o.threads, thin);
      ScoreMatches(*models[k], scene_mesh, desc, g, &all[k]);
    }
  }
  std::vector<ObjectMatches> out;
  for (GtTargets& t : all) out.push_back(std::move(t.om));
  return out;
}

}  // namespace local_shape
}  // namespace testbed
