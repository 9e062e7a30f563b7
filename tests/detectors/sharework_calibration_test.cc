// Paper 004's network calibration (section 3.3): ChArUco boards rendered into the empty
// shop floor's camera views, detected with OpenCV aruco, chained to one world frame.
#include <gtest/gtest.h>

#include "core/random.h"
#include "detectors/workspace/charuco_calibration.h"
#include "tests/detectors/sharework_test_scene.h"

namespace testbed {
namespace {

using namespace sharework;
using namespace sharework_test;

double RotationErrorDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180 / M_PI;
}

// Noise-free 2K renders of the empty table, the large (2.23 x 1.5 m) board lying on it.
TEST(ShareworkCalibration, NoiseFreeRendersRecoverPosesWithin5mmAnd02deg) {
  ModelLibrary lib;
  const Scene scene = ShopScene({}, 2208, 1208);
  const std::vector<Frame> frames = RenderFrames(lib, scene);
  const CharucoBoardSpec board = CharucoBoardSpec::Large();
  const std::vector<Eigen::Isometry3d> layout = BoardLayout("large");
  ASSERT_EQ(layout.size(), 1u);
  std::vector<std::vector<BoardObservation>> obs;
  for (const Frame& f : frames) {
    obs.push_back({DetectBoard(board, RenderBoard(board, layout[0], f.image), f.image.intrinsics)});
    EXPECT_TRUE(obs.back()[0].found) << f.image.camera << ": markers " << obs.back()[0].markers;
    EXPECT_GE(obs.back()[0].corners, 20);
    EXPECT_LT(obs.back()[0].reprojection_px, 0.5);
  }
  const NetworkCalibration net = ChainCalibration(obs, layout[0]);
  for (std::size_t c = 0; c < frames.size(); ++c) {
    ASSERT_TRUE(net.world_from_cam[c].has_value()) << c;
    const Eigen::Isometry3d& truth = frames[c].image.world_from_cam;
    EXPECT_LT((net.world_from_cam[c]->translation() - truth.translation()).norm(), 0.005) << c;
    EXPECT_LT(RotationErrorDeg(*net.world_from_cam[c], truth), 0.2) << c;
    EXPECT_EQ(net.hops[c], 1);
  }
}

// The board the camera sees is the one drawn: its pose comes back in the camera frame.
TEST(ShareworkCalibration, BoardFacingCameraGivesItsPose) {
  SensorImage view;
  view.intrinsics.width = 1280, view.intrinsics.height = 960;
  view.intrinsics.fx = view.intrinsics.fy = 1000, view.intrinsics.cx = 639.5, view.intrinsics.cy = 479.5;
  view.color = cv::Mat(960, 1280, CV_8UC3, cv::Scalar(128, 128, 128));
  const CharucoBoardSpec board = CharucoBoardSpec::A0();
  RandomStream rng(4);
  for (int trial = 0; trial < 5; ++trial) {
    // Camera 2.5-3 m in front of the print (the board's -z side), tilted 30-50 deg (frontal views leave the tilt ill-conditioned).
    const Eigen::Vector3d centre(0.5 * board.SizeX(), 0.5 * board.SizeY(), 0);
    const double a = rng.Uniform(0, 2 * M_PI), tilt = rng.Uniform(30, 50) * M_PI / 180, d = rng.Uniform(2.5, 3.0);
    const Eigen::Vector3d eye =
        centre + d * Eigen::Vector3d(std::sin(tilt) * std::cos(a), std::sin(tilt) * std::sin(a), -std::cos(tilt));
    view.world_from_cam = LookAt(eye, centre, Eigen::Vector3d::UnitY());
    const BoardObservation o = DetectBoard(board, RenderBoard(board, Eigen::Isometry3d::Identity(), view), view.intrinsics);
    ASSERT_TRUE(o.found) << trial;
    const Eigen::Isometry3d truth = view.world_from_cam.inverse();
    EXPECT_LT((o.cam_from_board.translation() - truth.translation()).norm(), 0.005) << trial;
    EXPECT_LT(RotationErrorDeg(o.cam_from_board, truth), 0.2) << trial;
  }
}

// Pairwise chaining: a camera that does not see the anchor board is calibrated through a
// second board that a calibrated camera sees (exact observations: exact result).
TEST(ShareworkCalibration, ChainingThroughASecondBoardIsExact) {
  RandomStream rng(11);
  auto random_pose = [&]() {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = Eigen::AngleAxisd(rng.Uniform(0, 3), Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()).normalized())
                     .toRotationMatrix();
    t.translation() = Eigen::Vector3d(rng.Uniform(-4, 4), rng.Uniform(-3, 3), rng.Uniform(0, 3));
    return t;
  };
  const std::vector<Eigen::Isometry3d> cams = {random_pose(), random_pose(), random_pose()};
  const std::vector<Eigen::Isometry3d> boards = {random_pose(), random_pose(), random_pose()};
  // Camera 0 sees boards 0, 1; camera 1 sees 1, 2; camera 2 sees only board 2.
  const bool sees[3][3] = {{true, true, false}, {false, true, true}, {false, false, true}};
  std::vector<std::vector<BoardObservation>> obs(3, std::vector<BoardObservation>(3));
  for (int c = 0; c < 3; ++c)
    for (int b = 0; b < 3; ++b) {
      obs[c][b].found = sees[c][b];
      obs[c][b].corners = 30;
      obs[c][b].cam_from_board = cams[c].inverse() * boards[b];
    }
  const NetworkCalibration net = ChainCalibration(obs, boards[0]);
  for (int c = 0; c < 3; ++c) {
    ASSERT_TRUE(net.world_from_cam[c].has_value()) << c;
    EXPECT_LT((net.world_from_cam[c]->matrix() - cams[c].matrix()).norm(), 1e-9) << c;
    EXPECT_EQ(net.hops[c], c + 1);
  }
  // Without the link board 1 camera 1 and 2 stay uncalibrated.
  for (auto& row : obs) row[1].found = false;
  const NetworkCalibration cut = ChainCalibration(obs, boards[0]);
  EXPECT_TRUE(cut.world_from_cam[0].has_value());
  EXPECT_FALSE(cut.world_from_cam[1].has_value());
  EXPECT_FALSE(cut.world_from_cam[2].has_value());
}

}  // namespace
}  // namespace testbed
