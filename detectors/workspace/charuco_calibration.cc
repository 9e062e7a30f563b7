#include "detectors/workspace/charuco_calibration.h"

#include <chrono>
#include <cmath>

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

namespace testbed::sharework {

CharucoBoardSpec CharucoBoardSpec::Large() { return {9, 6, 0.245, 0.18, cv::aruco::DICT_4X4_50}; }
CharucoBoardSpec CharucoBoardSpec::A0() { return {7, 5, 0.165, 0.12, cv::aruco::DICT_4X4_50}; }

namespace {

cv::Ptr<cv::aruco::CharucoBoard> MakeBoard(const CharucoBoardSpec& b) {
  return cv::aruco::CharucoBoard::create(b.squares_x, b.squares_y, static_cast<float>(b.square_m),
                                         static_cast<float>(b.marker_m), cv::aruco::getPredefinedDictionary(b.dictionary));
}

Eigen::Matrix3d KOf(const CameraIntrinsics& k) {
  Eigen::Matrix3d m;
  m << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1;
  return m;
}

}  // namespace

cv::Mat BoardImage(const CharucoBoardSpec& board, double px_per_m) {
  cv::Mat img;
  MakeBoard(board)->draw(cv::Size(static_cast<int>(std::lround(board.SizeX() * px_per_m)),
                                  static_cast<int>(std::lround(board.SizeY() * px_per_m))),
                         img, 0, 1);
  return img;
}

cv::Mat RenderBoard(const CharucoBoardSpec& board, const Eigen::Isometry3d& world_from_board, const SensorImage& view,
                    double px_per_m) {
  const cv::Mat board_img = BoardImage(board, px_per_m);
  const Eigen::Isometry3d cam_from_board = view.world_from_cam.inverse() * world_from_board;
  const Eigen::Matrix3d r = cam_from_board.linear();
  const Eigen::Vector3d t = cam_from_board.translation();
  cv::Mat out = view.color.clone();
  const Eigen::Vector3d n = r.col(2);
  if (n.dot(t) <= 0) return out;  // the camera sees the board's back (the print faces -z)
  // Board image pixel centre (u, v) -> board point (x, y) = ((u + 0.5) sx, (v + 0.5) sy).
  const double sx = board.SizeX() / board_img.cols, sy = board.SizeY() / board_img.rows;
  Eigen::Matrix3d a;
  a << sx, 0, 0.5 * sx, 0, sy, 0.5 * sy, 0, 0, 1;
  Eigen::Matrix3d rt;
  rt.col(0) = r.col(0);
  rt.col(1) = r.col(1);
  rt.col(2) = t;
  const Eigen::Matrix3d h = KOf(view.intrinsics) * rt * a;
  cv::Mat hm;
  cv::eigen2cv(h, hm);
  cv::Mat warped, cover;
  cv::warpPerspective(board_img, warped, hm, out.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
  cv::warpPerspective(cv::Mat(board_img.size(), CV_8U, cv::Scalar(255)), cover, hm, out.size(), cv::INTER_NEAREST,
                      cv::BORDER_CONSTANT, 0);
  const Eigen::Matrix3d k_inv = KOf(view.intrinsics).inverse();
  const double nt = n.dot(t);
  for (int y = 0; y < out.rows; ++y) {
    const uchar* c = cover.ptr<uchar>(y);
    const uchar* w = warped.ptr<uchar>(y);
    const float* d = view.depth.empty() ? nullptr : view.depth.ptr<float>(y);
    cv::Vec3b* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < out.cols; ++x) {
      if (!c[x]) continue;
      const Eigen::Vector3d ray = k_inv * Eigen::Vector3d(x, y, 1);
      const double z_board = nt / n.dot(ray);
      if (d && d[x] > 0 && d[x] < z_board - 0.02) continue;  // something in front of the board
      const uchar g = static_cast<uchar>(20 + 0.8 * w[x]);
      o[x] = cv::Vec3b(g, g, g);
    }
  }
  return out;
}

BoardObservation DetectBoard(const CharucoBoardSpec& spec, const cv::Mat& bgr, const CameraIntrinsics& k) {
  BoardObservation o;
  const cv::Ptr<cv::aruco::CharucoBoard> board = MakeBoard(spec);
  cv::Mat gray;
  cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
  cv::aruco::detectMarkers(gray, board->dictionary, corners, ids, params);
  o.markers = static_cast<int>(ids.size());
  if (ids.size() < 2) return o;
  cv::Mat km;
  cv::eigen2cv(KOf(k), km);
  const cv::Mat dist = cv::Mat::zeros(1, 5, CV_64F);
  std::vector<cv::Point2f> ch_corners;
  std::vector<int> ch_ids;
  cv::aruco::interpolateCornersCharuco(corners, ids, gray, board, ch_corners, ch_ids, km, dist);
  o.corners = static_cast<int>(ch_ids.size());
  if (ch_ids.size() < 6) return o;
  cv::Vec3d rvec, tvec;
  if (!cv::aruco::estimatePoseCharucoBoard(ch_corners, ch_ids, board, km, dist, rvec, tvec)) return o;
  std::vector<cv::Point3f> obj;
  for (int id : ch_ids) obj.push_back(board->chessboardCorners[static_cast<std::size_t>(id)]);
  std::vector<cv::Point2f> proj;
  cv::projectPoints(obj, rvec, tvec, km, dist, proj);
  double sq = 0;
  for (std::size_t i = 0; i < proj.size(); ++i) sq += std::pow(cv::norm(proj[i] - ch_corners[i]), 2);
  o.reprojection_px = std::sqrt(sq / proj.size());
  cv::Mat rm;
  cv::Rodrigues(rvec, rm);
  Eigen::Matrix3d r;
  cv::cv2eigen(rm, r);
  o.cam_from_board.linear() = r;
  o.cam_from_board.translation() = Eigen::Vector3d(tvec[0], tvec[1], tvec[2]);
  o.found = true;
  return o;
}

NetworkCalibration ChainCalibration(const std::vector<std::vector<BoardObservation>>& obs,
                                    const Eigen::Isometry3d& world_from_board0) {
  const std::size_t cams = obs.size(), boards = cams > 0 ? obs[0].size() : 0;
  NetworkCalibration n;
  n.world_from_cam.resize(cams);
  n.reprojection_px.assign(cams, 0);
  n.hops.assign(cams, 0);
  n.world_from_board.resize(boards);
  std::vector<int> board_hops(boards, 0);
  if (boards == 0) return n;
  n.world_from_board[0] = world_from_board0;
  for (bool changed = true; changed;) {
    changed = false;
    for (std::size_t c = 0; c < cams; ++c) {  // cameras from known boards
      if (n.world_from_cam[c]) continue;
      int best = -1;
      for (std::size_t b = 0; b < boards; ++b)
        if (n.world_from_board[b] && obs[c][b].found && (best < 0 || obs[c][b].corners > obs[c][best].corners))
          best = static_cast<int>(b);
      if (best < 0) continue;
      n.world_from_cam[c] = *n.world_from_board[best] * obs[c][best].cam_from_board.inverse();
      n.reprojection_px[c] = obs[c][best].reprojection_px;
      n.hops[c] = board_hops[best] + 1;
      changed = true;
    }
    for (std::size_t b = 0; b < boards; ++b) {  // boards from calibrated cameras
      if (n.world_from_board[b]) continue;
      int best = -1;
      for (std::size_t c = 0; c < cams; ++c)
        if (n.world_from_cam[c] && obs[c][b].found && (best < 0 || obs[c][b].corners > obs[best][b].corners))
          best = static_cast<int>(c);
      if (best < 0) continue;
      n.world_from_board[b] = *n.world_from_cam[best] * obs[best][b].cam_from_board;
      board_hops[b] = n.hops[best];
      changed = true;
    }
  }
  return n;
}

CharucoBoardSpec BoardOf(const std::string& name) {
  return name == "a0" ? CharucoBoardSpec::A0() : CharucoBoardSpec::Large();
}

std::vector<Eigen::Isometry3d> BoardLayout(const std::string& name, double table_height_m) {
  const CharucoBoardSpec b = BoardOf(name);
  // Lying print side up: board x = world x, board y = -world y, board z into the table.
  auto at = [&](double cx, double cy, double z) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
    t.translation() = Eigen::Vector3d(cx - 0.5 * b.SizeX(), cy + 0.5 * b.SizeY(), z);
    return t;
  };
  std::vector<Eigen::Isometry3d> layout = {at(0, 0, 0.002)};
  if (name == "a0") {
    const double floor_z = -table_height_m + 0.002;
    for (const auto& xy : {Eigen::Vector2d(2.2, 0), Eigen::Vector2d(-2.2, 0), Eigen::Vector2d(0, 1.5),
                           Eigen::Vector2d(0, -1.5)})
      layout.push_back(at(xy.x(), xy.y(), floor_z));
  }
  return layout;
}

}  // namespace testbed::sharework

namespace testbed {

void CalibrateSceneCameras(ShareworkDetector::Impl& m, const Capture& frame, ShareworkDetector::Impl::SceneState* st) {
  using namespace sharework;
  const auto t0 = std::chrono::steady_clock::now();
  const CharucoBoardSpec board = BoardOf(m.board);
  const std::vector<Eigen::Isometry3d> layout = BoardLayout(m.board);
  const std::size_t cams = st->cameras.size();
  std::vector<std::vector<BoardObservation>> obs(cams, std::vector<BoardObservation>(layout.size()));
  for (std::size_t c = 0; c < cams; ++c)
    for (std::size_t b = 0; b < layout.size(); ++b)
      obs[c][b] = DetectBoard(board, RenderBoard(board, layout[b], frame.Image(c)), frame.Image(c).intrinsics);
  const NetworkCalibration net = ChainCalibration(obs, layout[0]);
  std::lock_guard<std::mutex> lock(m.mutex);
  for (std::size_t c = 0; c < cams; ++c) {
    auto& cam = st->cameras[c];
    if (!net.world_from_cam[c]) {
      ++m.stats.calibration_failures;
      continue;
    }
    cam.used_world_from_cam = *net.world_from_cam[c];
    const double pos_mm = 1000 * (cam.used_world_from_cam.translation() - cam.given_world_from_cam.translation()).norm();
    const Eigen::AngleAxisd d(cam.used_world_from_cam.linear().transpose() * cam.given_world_from_cam.linear());
    const double rot_deg = std::abs(d.angle()) * 180 / M_PI;
    ++m.stats.calibrated_cameras;
    m.stats.calib_reprojection_px_sum += net.reprojection_px[c];
    m.stats.calib_position_mm_sum += pos_mm;
    m.stats.calib_rotation_deg_sum += rot_deg;
    m.stats.calib_position_mm_max = std::max(m.stats.calib_position_mm_max, pos_mm);
    m.stats.calib_rotation_deg_max = std::max(m.stats.calib_rotation_deg_max, rot_deg);
  }
  m.stats.calibration_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace testbed
