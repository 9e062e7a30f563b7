#include "sim/scene_stats.h"

#include <cmath>
#include <fstream>
#include <set>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "sim/occlusion_targeting.h"

namespace testbed {

bool ClutterOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (!(canny_low >= 0 && canny_low <= canny_high))
    return fail("ClutterOptions.canny_low = " + std::to_string(canny_low) + ": must be in [0, canny_high]");
  if (canny_aperture != 3 && canny_aperture != 5 && canny_aperture != 7)
    return fail("ClutterOptions.canny_aperture = " + std::to_string(canny_aperture) + ": must be 3, 5 or 7");
  if (target_dilate_px < 0)
    return fail("ClutterOptions.target_dilate_px = " + std::to_string(target_dilate_px) + ": must be >= 0");
  return true;
}

ClutterResult ClutterFraction(const cv::Mat& color, const cv::Mat& target_mask,
                              const ClutterOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument(error);
  if (color.type() != CV_8UC3) throw std::invalid_argument("ClutterFraction: color must be CV_8UC3");
  if (target_mask.type() != CV_8U || target_mask.size() != color.size())
    throw std::invalid_argument("ClutterFraction: target_mask must be CV_8U of the colour image's size");
  cv::Mat grey, edges, grown;
  cv::cvtColor(color, grey, cv::COLOR_BGR2GRAY);
  cv::Canny(grey, edges, options.canny_low, options.canny_high, options.canny_aperture);
  if (options.target_dilate_px > 0) {
    const int k = 2 * options.target_dilate_px + 1;
    cv::dilate(target_mask, grown, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(k, k)));
  } else {
    grown = target_mask;
  }
  ClutterResult r;
  r.edge_pixels = cv::countNonZero(edges);
  cv::Mat off_target = edges.clone();
  off_target.setTo(0, grown != 0);
  r.edge_pixels_clutter = cv::countNonZero(off_target);
  r.fraction = r.edge_pixels > 0 ? static_cast<double>(r.edge_pixels_clutter) / r.edge_pixels : 0.0;
  return r;
}

cv::Mat TargetMask(const FrameGroundTruth& gt, const cv::Size& size) {
  cv::Mat mask = cv::Mat::zeros(size, CV_8U);
  for (const InstanceGt& g : gt.instances) {
    if (!g.is_target || g.mask_visib.empty()) continue;
    mask.setTo(255, g.mask_visib != 0);
  }
  return mask;
}

FrameStats ComputeFrameStats(const Frame& frame, const Scene& scene, const ClutterOptions& options) {
  FrameStats fs;
  fs.objects = static_cast<int>(scene.instances.size());
  for (const ObjectInstance& inst : scene.instances) (inst.is_target ? fs.targets : fs.distractors)++;
  for (const InstanceGt& g : frame.gt.instances) {
    if (!g.is_target) continue;
    TargetStats t;
    t.gt_id = g.gt_id;
    t.obj_id = g.obj_id;
    t.visib_fract = g.visib_fract;
    t.distance_m = g.cam_from_obj.translation().norm();
    t.in_view = g.px_count_all > 0;
    fs.target_stats.push_back(t);
  }
  const Eigen::Vector3d eye = frame.image.world_from_cam.translation();
  fs.camera_distance_m = eye.norm();
  fs.camera_elevation_deg = std::atan2(eye.z(), eye.head<2>().norm()) * 180.0 / M_PI;
  if (!frame.image.color.empty()) {
    fs.has_clutter = true;
    fs.clutter = ClutterFraction(frame.image.color, TargetMask(frame.gt, frame.image.color.size()), options);
  }
  return fs;
}

namespace {

nlohmann::json SceneKnobsJson(const Scene& scene) {
  int duplicates = 0;  // target instances of an id seen before
  std::set<int> target_ids;
  for (const ObjectInstance& inst : scene.instances) {
    if (inst.is_target && !target_ids.insert(inst.obj_id).second) ++duplicates;
  }
  nlohmann::json lights = nlohmann::json::array();
  for (const Light& l : scene.lights) {
    lights.push_back({{"type", l.type == Light::Type::kPoint ? "point" : "directional"},
                      {"direction", {l.direction.x(), l.direction.y(), l.direction.z()}},
                      {"intensity", l.intensity}});
  }
  return {{"support_texture", scene.support.texture},
          {"background", {scene.background.x(), scene.background.y(), scene.background.z()}},
          {"ambient", scene.ambient},
          {"duplicates", duplicates},
          {"lights", lights}};
}

nlohmann::json FramesJson(const std::vector<FrameStats>& frames) {
  nlohmann::json fr = nlohmann::json::array();
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const FrameStats& f = frames[k];
    nlohmann::json t = nlohmann::json::array();
    for (const TargetStats& ts : f.target_stats) {
      t.push_back({{"gt_id", ts.gt_id}, {"obj_id", ts.obj_id}, {"visib_fract", ts.visib_fract},
                   {"distance", ts.distance_m}, {"in_view", ts.in_view}});
    }
    nlohmann::json fj = {{"im_id", k},
                         {"camera_distance", f.camera_distance_m},
                         {"camera_elevation_deg", f.camera_elevation_deg},
                         {"targets", t}};
    if (f.has_clutter) {
      fj["clutter"] = f.clutter.fraction;
      fj["edge_pixels"] = f.clutter.edge_pixels;
    }
    fr.push_back(fj);
  }
  return fr;
}

}  // namespace

std::string SceneStatsJsonText(const SceneStatsInput& in) {
  const Scene& scene = *in.scene;
  int targets = 0;
  for (const ObjectInstance& inst : scene.instances) targets += inst.is_target;
  nlohmann::json j = {{"scene_id", in.scene_id},
                      {"scene_seed", in.scene_seed},
                      {"objects", scene.instances.size()},
                      {"targets", targets},
                      {"distractors", static_cast<int>(scene.instances.size()) - targets},
                      {"knobs", SceneKnobsJson(scene)}};
  if (in.targeting) {
    j["occlusion_targeting"] = {{"attempts", in.targeting->attempts},
                                {"chosen", in.targeting->chosen},
                                {"in_range", in.targeting->in_range},
                                {"fraction_in_range", in.targeting->fraction_in_range}};
  }
  j["frames"] = in.frames ? FramesJson(*in.frames) : nlohmann::json::array();
  if (!in.scene_knob.empty()) j["knobs"]["scene"] = in.scene_knob;
  return j.dump(2) + "\n";
}

void WriteSceneStats(const std::filesystem::path& file, const SceneStatsInput& input) {
  const std::string text = SceneStatsJsonText(input);
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path());
  const std::filesystem::path tmp = file.string() + ".tmp";
  {
    std::ofstream out(tmp);
    if (!out) throw std::runtime_error(file.string() + ": cannot open for writing");
    out << text;
    if (!out) throw std::runtime_error(file.string() + ": write failed");
  }
  std::filesystem::rename(tmp, file);
}

}  // namespace testbed
