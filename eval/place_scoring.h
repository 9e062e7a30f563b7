#pragma once
// Paper 001's place-localisation measure (issue 13). A place is a poster prop of a places
// preset (obj_id kFirstPosterPropId + k, scenes/props.h); posters are modelled in the world
// frame, so a GT or estimated cam_from_obj of a poster is the camera's cam_from_world and
// its error is the error of the estimated camera pose, the same as the error of the
// estimated relative pose (reference camera from query camera) against the simulator's
// true camera displacement when the reference camera is known exactly (as in training).
//
// Per image: the GT place is the most visible poster GT (visib_fract >= visib_min when
// scene_gt_info is present); the estimate is the top-scored estimate naming a poster.
// Position error |c_est - c_gt| (camera centres in the poster frame, metres), angle error
// of R_est^T R_gt (degrees). Localised: the right place within trans_m and rot_deg.
//
//   PlaceTotals t;  for (each image) AddPlaceImage(img, estimates, opt, &t);
//   std::optional<PlaceScores> s = FinishPlaces(t);   // absent: no image shows a place
#include <map>
#include <optional>
#include <vector>

#include "eval/results_io.h"
#include "sim/bop_dataset.h"

namespace testbed {

struct PlaceOptions {
  double trans_m = 0.10, rot_deg = 10;
  // "Precise": within the accuracy of the paper's Fig. 8 grid (errors of a few mm) with
  // margin; tells a match that localises from one that only names the place.
  double precise_trans_m = 0.02, precise_rot_deg = 2;
  double visib_min = 0.1;
};

// Counts over a set of images: all of them (PlaceTotals) or one GT place's (Table II's
// per-place rows).
struct PlaceGroupTotals {
  int images = 0, estimated = 0, right_place = 0, localised = 0, precise = 0;
  std::vector<double> right_place_trans_m, right_place_rot_deg;
  double right_place_score_sum = 0;  // fast3d: the score is the RANSAC inlier count
  double time_sum_s = 0;
  int timed = 0;  // images with a known time (an image without estimates has none)
};

// All images with a GT place (`images`; `estimated`: with a place estimate), plus what only
// the whole set has.
struct PlaceTotals : PlaceGroupTotals {
  int wrong_place = 0;
  int false_localisations = 0;  // place estimates in images without a GT place
  std::map<int, PlaceGroupTotals> by_place;  // GT place obj_id -> its images
};

// The rates of a set of images: localised / images, matched (any place estimate) / images
// (Table I "% matched"), precise (right place within precise_trans_m and precise_rot_deg) /
// images; median errors of its right-place estimates, their mean score (fast3d: inliers,
// "points matched") and the mean time of its images with a known time. Per place: Table II's
// row ("times" = images).
struct PlaceGroupScores {
  int images = 0, estimated = 0, localised = 0;
  double matched_rate = 0, localisation_rate = 0, precise_rate = 0;
  std::optional<double> median_position_error_m, median_angle_error_deg, mean_right_place_score;
  std::optional<double> mean_time_s;
};

struct PlaceScores : PlaceGroupScores {
  int right_place = 0, wrong_place = 0, false_localisations = 0;
  std::optional<double> mean_position_error_m, mean_angle_error_deg;  // over localised images
  std::map<int, PlaceGroupScores> by_place;  // GT place obj_id -> Table II's row
};

// What one image added: whether it shows a place (counts in `images`), and if so whether
// it got a place estimate (matched) and was localised. The per-knob place breakdown
// (MeasureScores::place_per_knob) counts these.
struct PlaceImageOutcome {
  bool has_place = false, matched = false, localised = false;
};

PlaceImageOutcome AddPlaceImage(const BopImage& img, const std::vector<const PoseEstimate*>& estimates,
                                const PlaceOptions& o, PlaceTotals* t);
std::optional<PlaceScores> FinishPlaces(const PlaceTotals& t, const PlaceOptions& o);

}  // namespace testbed
