// Paper 004's merging and segmentation (section 4.3): the voxel merge of four views of a
// box equals the box's voxels; two items 15 cm apart give two segments, 5 cm apart one
// (the paper's limit: items need one empty 10 cm voxel between them); ground projection
// and contour stages on hand-made grids.
#include <gtest/gtest.h>

#include <set>

#include <opencv2/core.hpp>

#include "detectors/background.h"
#include "detectors/detector.h"
#include "detectors/workspace/pipeline.h"
#include "detectors/workspace/voxel_segmentation.h"
#include "tests/detectors/sharework_test_scene.h"

namespace testbed {
namespace {

using namespace sharework;
using namespace sharework_test;

// Foreground = the box's own pixels (the GT instance mask stands in for background
// subtraction, which is not under test here).
std::vector<ForegroundFrame> BoxFrames(const ModelLibrary& lib, const Scene& scene, const SegmentationOptions& o) {
  std::vector<ForegroundFrame> out;
  for (const Frame& f : RenderFrames(lib, scene)) {
    const cv::Mat mask = f.gt.instance_ids > 0;
    out.push_back(ForegroundPoints(mask, f.image.depth, f.image.intrinsics, f.image.world_from_cam, o));
  }
  return out;
}

TEST(ShareworkVoxelMerge, FourViewsOfABoxEqualTheBoxVoxels) {
  // Faces 2.5 cm or more from the cell boundaries (x, y at -1.25 + 0.1 k, z at 0.01 + 0.1 k).
  const Eigen::Vector3f size(0.35f, 0.25f, 0.15f);
  ModelLibrary lib;
  lib.Add(BoxModel(1, size));
  const SegmentationOptions o;
  const std::vector<ForegroundFrame> frames = BoxFrames(lib, ShopScene({At(1, 0, 0)}), o);
  VoxelGrid grid(o);
  int inside = 0;
  for (const auto& f : frames) {
    ASSERT_GT(f.points.size(), 100u);
    inside += grid.Add(f.points);
  }
  EXPECT_GT(inside, 1000);
  // The box's voxels: cells its visible surface (top and four sides above z_min) passes through.
  std::set<int> expected;
  const float hx = size.x() / 2, hy = size.y() / 2, h = size.z();
  for (float a = -hx; a <= hx; a += 0.005f)
    for (float b = -hy; b <= hy; b += 0.005f) expected.insert(grid.CellOf({a, b, h - 1e-4f}));
  for (float z = static_cast<float>(o.z_min_m) + 1e-4f; z < h; z += 0.005f) {
    for (float a = -hx; a <= hx; a += 0.005f) {
      expected.insert(grid.CellOf({a, -hy, z}));
      expected.insert(grid.CellOf({a, hy, z}));
    }
    for (float b = -hy; b <= hy; b += 0.005f) {
      expected.insert(grid.CellOf({-hx, b, z}));
      expected.insert(grid.CellOf({hx, b, z}));
    }
  }
  expected.erase(-1);
  const std::vector<int> occupied = grid.OccupiedCells();
  const std::set<int> occupied_set(occupied.begin(), occupied.end());
  EXPECT_EQ(occupied_set.size(), occupied.size()) << "duplicate voxels";
  for (int c : occupied) EXPECT_TRUE(expected.count(c)) << "voxel " << c << " is not on the box";
  // Holes: expected voxels the four views missed; none may touch another (a hole larger
  // than one voxel).
  std::vector<Eigen::Vector3i> holes;
  for (int c : expected)
    if (!occupied_set.count(c)) holes.push_back(grid.CellCoords(c));
  for (std::size_t i = 0; i < holes.size(); ++i)
    for (std::size_t j = i + 1; j < holes.size(); ++j)
      EXPECT_GT((holes[i] - holes[j]).cwiseAbs().maxCoeff(), 1) << "adjacent holes";
  EXPECT_LE(holes.size(), expected.size() / 10);
}

// Two boxes with a gap centred on x = 0 (a cell boundary pair at -0.05 / 0.05).
int SegmentsForGap(double gap_m) {
  const Eigen::Vector3f size(0.20f, 0.12f, 0.10f);
  ModelLibrary lib;
  lib.Add(BoxModel(1, size));
  lib.Add(BoxModel(2, size, {0.1f, 0.3f, 0.8f}));
  const double cx = 0.5 * gap_m + 0.5 * size.x();
  const SegmentationOptions o;
  const std::vector<ForegroundFrame> frames = BoxFrames(lib, ShopScene({At(1, -cx, 0.02), At(2, cx, 0.02)}), o);
  std::vector<const ForegroundFrame*> set;
  for (const auto& f : frames) set.push_back(&f);
  return static_cast<int>(SegmentFrames(set, o).size());
}

TEST(ShareworkSegmentation, ItemsFifteenCentimetresApartGiveTwoSegments) { EXPECT_EQ(SegmentsForGap(0.15), 2); }

TEST(ShareworkSegmentation, ItemsFiveCentimetresApartGiveOneSegment) { EXPECT_EQ(SegmentsForGap(0.05), 1); }

// The same two cases through the whole detector: background learnt from empty renders,
// MOG2 foreground, merge, contours; segments counted by their world centroids.
int DetectorSegments(double gap_m) {
  const Eigen::Vector3f size(0.20f, 0.12f, 0.10f);
  ModelLibrary lib;
  lib.Add(BoxModel(1, size));
  lib.Add(BoxModel(2, size, {0.1f, 0.3f, 0.8f}));
  const double cx = 0.5 * gap_m + 0.5 * size.x();
  const Scene scene = ShopScene({At(1, -cx, 0.02), At(2, cx, 0.02)});
  auto d = MakeDetector("sharework", R"({"classify": false, "background_frames": 4, "threads": 2})");
  BackgroundOptions bo;
  bo.frames = 4;
  bo.threads = 2;
  d->LearnBackground(0, RenderBackground(lib, scene, 0, bo));
  const Detections dets = d->Detect(RenderCapture(lib, scene));
  std::vector<Eigen::Vector3d> centres;
  for (const Detection& det : dets.detections) {
    EXPECT_TRUE(det.world_position.has_value());
    bool seen = false;
    for (const auto& c : centres) seen = seen || (c - *det.world_position).norm() < 1e-9;
    if (!seen) centres.push_back(*det.world_position);
  }
  return static_cast<int>(centres.size());
}

TEST(ShareworkSegmentation, DetectorSeparatesFifteenButNotFiveCentimetres) {
  EXPECT_EQ(DetectorSegments(0.15), 2);
  EXPECT_EQ(DetectorSegments(0.05), 1);
}

TEST(ShareworkSegmentation, ContoursOfHandMadeGrid) {
  SegmentationOptions o;
  o.roi_size_m = {1.0, 1.0};
  VoxelGrid grid(o);
  // Blob A: 2 x 2 columns; blob B: one column three cells away; a lone voxel below the
  // 50-point minimum.
  std::vector<Eigen::Vector3f> pts;
  auto fill = [&](float x, float y, int n) {
    for (int i = 0; i < n; ++i) pts.emplace_back(x + 0.001f * (i % 10), y + 0.001f * (i / 10), 0.05f);
  };
  // (A off the grid's outer ring: segments there cross the ROI wall and are dropped.)
  fill(-0.35f, -0.35f, 30), fill(-0.25f, -0.35f, 30), fill(-0.35f, -0.25f, 30), fill(-0.25f, -0.25f, 30);
  fill(0.05f, 0.05f, 60);
  fill(0.35f, -0.45f, 10);
  grid.Add(pts);
  EXPECT_EQ(grid.OccupiedCells().size(), 6u);
  const GroundProjection gp = ProjectToGround(grid, o);
  EXPECT_EQ(gp.s, 4);
  EXPECT_EQ(cv::countNonZero(gp.image), 6 * 16);
  const ContourLabels cl = FindItemContours(gp, o);
  EXPECT_EQ(cl.num_outer, 3);
  ForegroundFrame f;
  f.points = pts;
  const std::vector<const ForegroundFrame*> set = {&f};
  const std::vector<Segment> segs = SegmentFrames(set, o);
  ASSERT_EQ(segs.size(), 2u);  // the 10-point one is dropped
  std::multiset<int> sizes = {segs[0].points, segs[1].points};
  EXPECT_EQ(sizes, (std::multiset<int>{60, 120}));
}

// Occupied columns that touch only at a corner: Canny leaves a one-pixel gap in the edge
// ring there and findContours traces an open curve of area ~0; the segment must still be
// the whole connected blob (before the fix the second block's 120 points were lost).
TEST(ShareworkSegmentation, ColumnsTouchingAtACornerGiveOneSegmentWithAllPoints) {
  SegmentationOptions o;
  o.roi_size_m = {1.0, 1.0};
  VoxelGrid grid(o);
  std::vector<Eigen::Vector3f> pts;
  auto fill = [&](int ix, int iy) {  // 30 points in column (ix, iy) of the grid
    for (int i = 0; i < 30; ++i)
      pts.emplace_back(-0.5f + 0.1f * ix + 0.03f + 0.002f * (i % 10), -0.5f + 0.1f * iy + 0.03f + 0.002f * (i / 10), 0.05f);
  };
  for (int c : {2, 3})
    for (int r : {2, 3}) fill(c, r);  // block A: columns 2-3 x 2-3
  for (int c : {4, 5, 6})
    for (int r : {4, 5}) fill(c, r);  // block B: columns 4-6 x 4-5, touching A at one corner
  grid.Add(pts);
  const GroundProjection gp = ProjectToGround(grid, o);
  const ContourLabels cl = FindItemContours(gp, o);
  EXPECT_EQ(cl.num_outer, 1);
  ForegroundFrame f;
  f.points = pts;
  const std::vector<const ForegroundFrame*> set = {&f};
  const std::vector<Segment> segs = SegmentFrames(set, o);
  ASSERT_EQ(segs.size(), 1u);
  EXPECT_EQ(segs[0].points, 10 * 30);
}

// The rejection rules (SegmentationOptions): an object reaching into the ROI across its
// side wall (the walking person's arm and torso), one reaching the top voxel layer (a
// standing person) and one hovering over the table (a hand) are dropped; an item resting
// on the table is kept, and with the rules off all four are segments.
TEST(ShareworkSegmentation, SegmentsOfAPersonReachingInAreDropped) {
  SegmentationOptions o;
  o.roi_size_m = {1.0, 1.0};  // grid x, y from -0.5 (10 x 10 columns), z from 0.01 (10 layers)
  std::vector<Eigen::Vector3f> pts;
  auto column = [&](int ix, int iy, float z0, float z1) {  // 60 points in column (ix, iy), z0..z1
    for (int i = 0; i < 60; ++i)
      pts.emplace_back(-0.45f + 0.1f * ix + 0.001f * (i % 10), -0.45f + 0.1f * iy, z0 + (z1 - z0) * i / 59.0f);
  };
  column(4, 4, 0.02f, 0.15f);  // item on the table: kept
  column(0, 7, 0.30f, 0.50f);  // arm across the side wall x = -0.5 (column 0), over the table
  column(1, 7, 0.30f, 0.50f);
  column(7, 1, 0.02f, 0.98f);  // a standing person inside the ROI: reaches the top layer
  column(7, 7, 0.25f, 0.35f);  // a hand hovering 25 cm over the table
  ForegroundFrame f;
  f.points = pts;
  const std::vector<const ForegroundFrame*> set = {&f};
  SegmentationTimes t;
  const std::vector<Segment> segs = SegmentFrames(set, o, &t);
  ASSERT_EQ(segs.size(), 1u);
  EXPECT_EQ(segs[0].points, 60);
  EXPECT_NEAR(segs[0].centroid_m.x(), -0.05, 0.01);
  EXPECT_EQ(t.dropped_border, 1);
  EXPECT_EQ(t.dropped_ceiling, 1);
  EXPECT_EQ(t.dropped_floating, 1);
  o.reject_roi_border = o.reject_roi_ceiling = false;
  o.max_base_height_m = 10;
  EXPECT_EQ(SegmentFrames(set, o).size(), 4u);
}

TEST(ShareworkSegmentation, OptionsNameTheBrokenField) {
  SegmentationOptions o;
  o.subpixels = 15;
  std::string error;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("subpixels"), std::string::npos) << error;
  o = {};
  o.z_max_m = 0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("z_max_m"), std::string::npos) << error;
}

}  // namespace
}  // namespace testbed
