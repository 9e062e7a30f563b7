#pragma once
// "tod": paper 003's textured object detection (TOD / CLUTSEG) as a Detector.
//
// Train: per object of the library, training views from LearnViews (the fiducial board
// before a simulated Kinect v1, detectors/tod/learning.h; param `poses` = "fiducials" |
// "gt"), or, for fast tests, straight from the TrainingRenderer's turntable (`poses` =
// "renderer"); ORB model features inside each view's mask tied to their 3D points in
// object coordinates; the modelbase is cached under
// TrainingRenderer::CacheRoot() / "tod" / SHA-1(feature params, learning params, models).
// Detect: ORB query features on the colour image of sensor 0, LSH matching (param
// `matcher`: "lsh", own multi-probe LSH, default; "flann_lsh", OpenCV's FLANN LshIndex;
// or "bf"), iterated RANSAC-PnP per object, ranking by inliers, refinement against the
// guessed object's model, rejection below accept_threshold; one guess per capture as the
// thesis (or all accepted guesses with `all_guesses`). Detection score = inlier count of
// the refined guess.
//
// Thread-safe and deterministic after Train: RANSAC draws are seeded from (seed,
// scene id, image id, object). One Detect call runs its per-object RANSAC and its
// matching chunks on up to param `threads` threads; results do not depend on it.
// Param `features` = "sift" swaps ORB for cv::SIFT (matcher kdtree or bf); inconsistent
// parameter sets make the constructor throw std::invalid_argument naming the keys. OpenCV stays inside detectors/tod/*.cc.
//
//   auto d = MakeDetector("tod", R"({"views": 16, "poses": "gt"})");
//   d->Train(library, renderer);
//   TodDetector& tod = static_cast<TodDetector&>(*d);
//   TodRecognitionStats st;
//   Detections dets = tod.DetectWithStats(capture, &st);
#include <memory>
#include <string>
#include <vector>

#include "detectors/detector.h"

namespace testbed {

const std::vector<ParamSpec>& TodParamSpecs();

// Per object of the modelbase (the thesis' learning statistics).
struct TodObjectStats {
  int obj_id = 0;
  int views = 0;            // views the model was built from
  int views_failed = 0;     // views dropped by learning (no pose)
  int views_fallback = 0;   // poses found by the dithered fallback
  int features = 0;         // model features
  int min_features_per_view = 0, max_features_per_view = 0;
  double mean_features_per_view = 0;
  double median_translation_error_m = 0, median_rotation_error_deg = 0;  // learned poses
};

struct TodModelbaseStats {
  std::string cache_file;
  std::string key;          // SHA-1 hex
  bool loaded_from_cache = false;
  double seconds = 0;       // Train wall time (learning + features, or cache load)
  int features = 0;
  std::vector<TodObjectStats> objects;
  std::string Json() const;
};

// Per Detect call (the thesis' recognition statistics).
struct TodRecognitionStats {
  int scene_id = 0, im_id = 0;
  int query_features = 0;
  int detect_correspondences = 0;
  int initial_guesses = 0;
  std::vector<int> initial_guess_inliers;  // ranked, descending
  int refinements = 0;
  int refine_correspondences = 0;
  int refine_inliers = 0;   // of the returned (first accepted) guess; 0 if none
  int accepted = 0;
  int obj_id = 0;           // of the returned guess; 0 if none
  int ransac_iterations = 0;  // P3P samples drawn, detection + refinement
  // Wall times per stage (time_features_s: query feature extraction), and the process
  // CPU time of the call (all threads; compare with time_total_s on a loaded machine).
  double time_features_s = 0, time_detect_match_s = 0, time_detect_pose_s = 0, time_refine_s = 0,
         time_total_s = 0, cpu_total_s = 0;
  std::string Json() const;  // one line
};

class TodDetector : public Detector {
 public:
  explicit TodDetector(DetectorParams params);
  ~TodDetector() override;
  std::string Name() const override { return "tod"; }
  std::string Description() const override;
  const DetectorParams& Params() const override { return params_; }
  void Train(const ModelLibrary& library, const TrainingRenderer& renderer) override;
  Detections Detect(const Capture& capture) const override;
  // Detect, and the statistics of this call (stats may be null).
  Detections DetectWithStats(const Capture& capture, TodRecognitionStats* stats) const;

  const TodModelbaseStats& ModelbaseStats() const;
  // Every Detect call so far, in (scene, image) order; and their summary as JSON
  // (means of the counts incl. query keypoints, mean stage times incl. feature
  // extraction, median wall and CPU time). Also appended as JSON lines to the file of
  // param `stats_file` when it is set.
  std::vector<TodRecognitionStats> RecognitionStats() const;
  std::string RecognitionSummaryJson() const;
  // {"learning": modelbase totals, features per view, per object {"ID": ...};
  //  "recognition": RecognitionSummaryJson()} (numbers only, for the experiment DB).
  std::string StatisticsJson() const override;

  struct Impl;

 private:
  DetectorParams params_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace testbed
