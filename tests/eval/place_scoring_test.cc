// Paper 001's place measure (eval/place_scoring.*): the per-place rows of Table II.
#include "eval/place_scoring.h"

#include <gtest/gtest.h>

#include <cmath>

#include "scenes/props.h"

namespace testbed {
namespace {

Eigen::Isometry3d CamAt(double x) {
  Eigen::Isometry3d world_from_cam = Eigen::Isometry3d::Identity();
  world_from_cam.translation() = Eigen::Vector3d(x, 0, -1);
  return world_from_cam.inverse();
}

BopImage ImageOfPlace(int place, double cam_x) {
  BopImage img;
  BopGt g;
  g.obj_id = kFirstPosterPropId + place;
  g.cam_from_obj = CamAt(cam_x);
  img.gts.push_back(g);
  return img;
}

PoseEstimate Estimate(int place, double cam_x, double score, double time_s) {
  PoseEstimate e;
  e.obj_id = kFirstPosterPropId + place;
  e.cam_from_obj = CamAt(cam_x);
  e.score = score;
  e.time_s = time_s;
  return e;
}

TEST(PlaceScoring, RowsPerGtPlaceCountTheirOwnImages) {
  const PlaceOptions o;
  PlaceTotals t;
  // Place 0: 4 images: exact (10 inliers), 5 mm off (20 inliers), 5 cm off (30), nothing.
  const PoseEstimate a = Estimate(0, 0.0, 10, 0.2), b = Estimate(0, 0.005, 20, 0.4), c = Estimate(0, 0.05, 30, 0.6);
  AddPlaceImage(ImageOfPlace(0, 0.0), {&a}, o, &t);
  AddPlaceImage(ImageOfPlace(0, 0.0), {&b}, o, &t);
  AddPlaceImage(ImageOfPlace(0, 0.0), {&c}, o, &t);
  AddPlaceImage(ImageOfPlace(0, 0.0), {}, o, &t);
  // Place 2: 2 images, one named as place 1 (wrong), one not matched.
  const PoseEstimate w = Estimate(1, 0.0, 7, 1.0);
  AddPlaceImage(ImageOfPlace(2, 0.0), {&w}, o, &t);
  AddPlaceImage(ImageOfPlace(2, 0.0), {}, o, &t);

  const auto s = FinishPlaces(t, o);
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->images, 6);
  ASSERT_EQ(s->by_place.size(), 2u);
  const PlaceGroupScores& p0 = s->by_place.at(kFirstPosterPropId);
  EXPECT_EQ(p0.images, 4);
  EXPECT_DOUBLE_EQ(p0.matched_rate, 0.75);
  EXPECT_DOUBLE_EQ(p0.localisation_rate, 0.75);  // 5 cm is within 10 cm
  EXPECT_DOUBLE_EQ(p0.precise_rate, 0.5);        // 5 cm is not within 2 cm
  ASSERT_TRUE(p0.median_position_error_m.has_value());
  EXPECT_NEAR(*p0.median_position_error_m, 0.005, 1e-12);
  ASSERT_TRUE(p0.mean_right_place_score.has_value());
  EXPECT_DOUBLE_EQ(*p0.mean_right_place_score, 20);
  ASSERT_TRUE(p0.mean_time_s.has_value());
  EXPECT_NEAR(*p0.mean_time_s, 0.4, 1e-12);  // the unmatched image has no time

  const PlaceGroupScores& p2 = s->by_place.at(kFirstPosterPropId + 2);
  EXPECT_EQ(p2.images, 2);
  EXPECT_DOUBLE_EQ(p2.matched_rate, 0.5);  // a wrong place is still a match
  EXPECT_DOUBLE_EQ(p2.localisation_rate, 0);
  EXPECT_FALSE(p2.median_position_error_m.has_value());
  EXPECT_FALSE(p2.mean_right_place_score.has_value());
  EXPECT_FALSE(s->by_place.count(kFirstPosterPropId + 1));  // no image shows place 1
}

}  // namespace
}  // namespace testbed
