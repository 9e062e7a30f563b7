#include "detectors/gt_oracle.h"

#include <filesystem>
#include <set>

#include "sim/bop_dataset.h"
#include "sim/frame.h"

namespace testbed {

void GroundTruthOracle::Add(int scene_id, int im_id, std::vector<OracleInstance> instances) {
  images_[{scene_id, im_id}] = std::move(instances);
}

const std::vector<OracleInstance>* GroundTruthOracle::Find(int scene_id, int im_id) const {
  auto it = images_.find({scene_id, im_id});
  return it == images_.end() ? nullptr : &it->second;
}

std::vector<int> GroundTruthOracle::ObjectIds() const {
  std::set<int> ids;
  for (const auto& kv : images_)
    for (const OracleInstance& o : kv.second) ids.insert(o.obj_id);
  return {ids.begin(), ids.end()};
}

std::vector<OracleInstance> GroundTruthOracle::FromFrame(const FrameGroundTruth& gt) {
  // The targets as the BOP writer lists them (test_targets_bop19.json: the objects with a
  // target instance at least kBopTargetMinVisibFract visible), then every GT of those
  // objects, as FromBop reads them back.
  std::set<int> target_objects;
  for (const InstanceGt& g : gt.instances) {
    if (g.is_target && g.visib_fract >= kBopTargetMinVisibFract) target_objects.insert(g.obj_id);
  }
  std::vector<OracleInstance> out;
  for (const InstanceGt& g : gt.instances) {
    if (!target_objects.count(g.obj_id)) continue;
    out.push_back({g.gt_id, g.obj_id, g.cam_from_obj, g.visib_fract, g.bbox_visib});
  }
  return out;
}

GroundTruthOracle GroundTruthOracle::FromBop(const BopReader& reader, const std::string& split) {
  std::set<std::tuple<int, int, int>> targets;
  const bool have_targets = std::filesystem::exists(reader.Root() / "test_targets_bop19.json");
  if (have_targets) {
    for (const BopTarget& t : reader.Targets()) targets.insert({t.scene_id, t.im_id, t.obj_id});
  }
  GroundTruthOracle o;
  for (int scene_id : reader.Scenes(split)) {
    const BopScene s = reader.LoadScene(split, scene_id);
    for (const auto& [im_id, img] : s.images) {
      std::vector<OracleInstance> v;
      for (const BopGt& g : img.gts) {
        if (have_targets && !targets.count({scene_id, im_id, g.obj_id})) continue;
        v.push_back({g.gt_id, g.obj_id, g.cam_from_obj, g.has_info ? g.visib_fract : 1.0,
                     g.bbox_visib});
      }
      o.Add(scene_id, im_id, std::move(v));
    }
  }
  return o;
}

}  // namespace testbed
