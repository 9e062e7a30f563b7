#pragma once
// GroundTruthOracle: per image, the true poses of the target objects. It exists for ONE
// purpose: the gt-perturbed reference detector (gt_perturbed.h), which calibrates the
// scoring by perturbing ground truth by known amounts. It is handed to that detector's
// constructor explicitly by the command that runs it (bench / detect); it never travels
// inside a Capture, and no pipeline detector can ask for it.
#include <Eigen/Geometry>
#include <array>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace testbed {

class BopReader;
struct FrameGroundTruth;

struct OracleInstance {
  int gt_id = 0;
  int obj_id = 0;
  Eigen::Isometry3d cam_from_obj = Eigen::Isometry3d::Identity();  // metres
  double visib_fract = 0;
  std::array<int, 4> bbox_visib{-1, -1, -1, -1};  // BOP convention (w = xmax - xmin)
};

class GroundTruthOracle {
 public:
  void Add(int scene_id, int im_id, std::vector<OracleInstance> instances);
  // nullptr when the image is unknown.
  const std::vector<OracleInstance>* Find(int scene_id, int im_id) const;
  std::vector<int> ObjectIds() const;  // every obj_id seen, ascending
  std::size_t NumImages() const { return images_.size(); }

  // The instances of a rendered frame that FromBop reads back once the frame is written:
  // every GT of the objects that are targets of the image (an is_target instance at least
  // kBopTargetMinVisibFract visible), so a closed loop in memory and one on a written
  // dataset hand the reference detectors the same ground truth.
  static std::vector<OracleInstance> FromFrame(const FrameGroundTruth& gt);
  // Every image of `split`: the GTs whose object is a target of that image
  // (test_targets_bop19.json when present, else every GT).
  static GroundTruthOracle FromBop(const BopReader& reader, const std::string& split);

 private:
  std::map<std::pair<int, int>, std::vector<OracleInstance>> images_;
};

}  // namespace testbed
