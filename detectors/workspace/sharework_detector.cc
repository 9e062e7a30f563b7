#include "detectors/workspace/sharework_detector.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <filesystem>

#include "core/parallel.h"
#include "core/random.h"
#include "detectors/workspace/charuco_calibration.h"
#include "detectors/workspace/detector_impl.h"

namespace testbed {

using namespace sharework;

namespace {

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void Require(bool ok, const std::string& key, const std::string& what) {
  if (!ok) throw std::invalid_argument("detector 'sharework': parameter '" + key + "': " + what);
}

}  // namespace

const std::vector<ParamSpec>& ShareworkParamSpecs() {
  static const std::vector<ParamSpec> specs = {
      ParamSpec::Int("seed", 0, "random seed (ESF sampling, training placements)", 0, 1e15),
      ParamSpec::Int("threads", 0, "threads (0 = all cores); results do not depend on it", 0, 256),
      ParamSpec::Int("background_frames", 1000,
                     "empty frames per scene for the background (paper ~1000), derived from one render per camera "
                     "(BackgroundRequest::colour_only)", 2, 5000),
      ParamSpec::Number("background_flicker_std", 0.02,
                        "relative std of the hall lighting per background frame (the paper gives none: 2 % [design])",
                        0, 1),
      ParamSpec::Bool("background_stream", true,
                      "background frames handed over one at a time (memory flat; false: all at once)"),
      ParamSpec::Int("mog_history", 1000, "MOG2 history (paper: ~1000 images)", 1, 100000),
      ParamSpec::Number("mog_var_threshold", 16, "MOG2 squared Mahalanobis threshold", 0.1, 1000),
      ParamSpec::Int("mog_mixtures", 5, "MOG2 Gaussians per pixel", 1, 10),
      ParamSpec::Int("min_intensity_sum", 30, "R+G+B below which chromaticity is taken as grey", 0, 765),
      ParamSpec::Bool("flicker_filter", true, "mask pixels that flicker in the background frames"),
      ParamSpec::Int("flicker_window", 5, "flicker observation window in frames (paper: 5)", 2, 1000),
      ParamSpec::Number("flicker_delay_fraction", 0.25, "leading fraction of background frames not observed", 0,
                        0.95),
      ParamSpec::Number("flicker_threshold", 0.5, "flicker probability that masks a pixel", 0.01, 1),
      ParamSpec::Number("voxel_size_m", 0.10, "world voxel side (paper: 0.1 m)", 0.005, 1),
      ParamSpec::Int("subpixels", 16, "sub-pixels per projected voxel, a square number (paper: 16)", 1, 1024),
      ParamSpec::Number("canny_low", 40, "Canny lower threshold (paper: 40)", 0, 1000),
      ParamSpec::Number("canny_high", 80, "Canny upper threshold (paper: 80)", 0, 1000),
      ParamSpec::Int("closing_kernel_px", 2, "elliptic closing kernel size (paper: 2)", 1, 64),
      ParamSpec::Number("min_contour_area_px", 8, "smallest kept contour region, sub-pixels (a one-voxel blob: ~30)", 0, 1e9),
      ParamSpec::Int("min_segment_points", 50, "smallest kept segment in points (paper: 50)", 1, 10000000),
      ParamSpec::Int("min_voxel_points", 1, "points for a voxel to be occupied", 1, 100000),
      ParamSpec::Number("roi_center_x_m", 0, "ROI centre x (world)", -100, 100),
      ParamSpec::Number("roi_center_y_m", 0, "ROI centre y (world)", -100, 100),
      ParamSpec::Number("roi_size_x_m", 2.5, "ROI size x (paper: 2.5 x 2 m around the table)", 0.05, 100),
      ParamSpec::Number("roi_size_y_m", 2.0, "ROI size y", 0.05, 100),
      ParamSpec::Number("z_min_m", 0.01, "projection height range: lowest z above the table top", -10, 10),
      ParamSpec::Number("z_max_m", 1.0, "projection height range: highest z", -10, 10),
      ParamSpec::Bool("reject_roi_border", true,
                      "drop segments crossing the ROI's side walls (objects reaching in from outside: the person)"),
      ParamSpec::Bool("reject_roi_ceiling", true,
                      "drop segments reaching the top voxel layer (taller than the projection height)"),
      ParamSpec::Number("max_base_height_m", 0.10,
                        "drop segments whose lowest point is higher above the table top (not resting on it)", -10,
                        10),
      ParamSpec::Bool("classify", true, "classify segments (else obj_id = the first trained class, score 1)"),
      ParamSpec::String("multiview", "concat_voxel", "multi-view strategy: fusion | concat | concat_voxel"),
      ParamSpec::Number("classify_leaf_m", 0.01, "voxel filter leaf for concat_voxel", 0.001, 0.5),
      ParamSpec::Int("trees", 100, "random forest trees", 1, 5000),
      ParamSpec::Int("max_depth", 25, "random forest depth", 1, 100),
      ParamSpec::Int("train_placements", 12, "training placements per item (paper: 3730 segments of 9 items)", 1,
                     100000),
      ParamSpec::Number("train_mount_height_m", 1.8, "training rig: camera height above the table", 0.1, 20),
      ParamSpec::Number("train_floor_x_m", 8, "training rig: floor size x (cameras at the corners)", 0.5, 100),
      ParamSpec::Number("train_floor_y_m", 5, "training rig: floor size y", 0.5, 100),
      ParamSpec::Number("train_area_x_m", 1.4, "training placements: area x on the table", 0, 10),
      ParamSpec::Number("train_area_y_m", 0.7, "training placements: area y on the table", 0, 10),
      ParamSpec::String("train_sensor", "run",
                        "sensor of the training placements: run = the run's cameras' (the closed loop tells it; "
                        "ideal when not told), or a sensor preset name / file. Ideal: the item alone "
                        "(TrainingRenderer); other: the item on the table of train_preset's empty hall, captured "
                        "through the sensor"),
      ParamSpec::String("train_preset", "shopfloor_items",
                        "scene preset whose empty hall, rig cameras and lights the sensor-path training uses"),
      ParamSpec::String("train_cache", "", "classifier cache: \"\" = the renderer's cache root, \"none\" = off"),
      ParamSpec::String("extrinsics", "given", "camera extrinsics: given (the rig's) | charuco (estimated)"),
      ParamSpec::String("board", "large", "ChArUco board: large (2.23 x 1.5 m) | a0 (DIN A0)"),
      ParamSpec::Number("sync_max_age_s", 0, "approximate-time sync: oldest frame used vs the pivot (0 = any)", 0,
                        1e6),
      ParamSpec::String("debug_dir", "", "write each cycle's stage images (foreground masks, ground projection, "
                        "edges, closed, labels) to this folder (\"\" = off)"),
      ParamSpec::Int("mask_dilate_px", 0, "dilation of the segment masks in the image (0: tuned on seeds 2-6)", 0, 50),
  };
  return specs;
}

ShareworkDetector::ShareworkDetector(DetectorParams p) : params_(std::move(p)), impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.seed = static_cast<std::uint64_t>(params_.Int("seed"));
  m.threads = static_cast<int>(params_.Int("threads"));
  m.background_frames = static_cast<int>(params_.Int("background_frames"));
  m.background_stream = params_.Bool("background_stream");
  m.background_flicker_std = params_.Number("background_flicker_std");
  m.bg.history = static_cast<int>(params_.Int("mog_history"));
  m.bg.var_threshold = params_.Number("mog_var_threshold");
  m.bg.mixtures = static_cast<int>(params_.Int("mog_mixtures"));
  m.bg.min_intensity_sum = static_cast<int>(params_.Int("min_intensity_sum"));
  m.bg.flicker_filter = params_.Bool("flicker_filter");
  m.bg.flicker_window = static_cast<int>(params_.Int("flicker_window"));
  m.bg.flicker_delay_fraction = params_.Number("flicker_delay_fraction");
  m.bg.flicker_threshold = params_.Number("flicker_threshold");
  m.seg.voxel_size_m = params_.Number("voxel_size_m");
  m.seg.subpixels = static_cast<int>(params_.Int("subpixels"));
  m.seg.canny_low = params_.Number("canny_low");
  m.seg.canny_high = params_.Number("canny_high");
  m.seg.closing_kernel_px = static_cast<int>(params_.Int("closing_kernel_px"));
  m.seg.min_contour_area_px = params_.Number("min_contour_area_px");
  m.seg.min_segment_points = static_cast<int>(params_.Int("min_segment_points"));
  m.seg.min_voxel_points = static_cast<int>(params_.Int("min_voxel_points"));
  m.seg.roi_center_m = {params_.Number("roi_center_x_m"), params_.Number("roi_center_y_m")};
  m.seg.roi_size_m = {params_.Number("roi_size_x_m"), params_.Number("roi_size_y_m")};
  m.seg.z_min_m = params_.Number("z_min_m");
  m.seg.z_max_m = params_.Number("z_max_m");
  m.seg.reject_roi_border = params_.Bool("reject_roi_border");
  m.seg.reject_roi_ceiling = params_.Bool("reject_roi_ceiling");
  m.seg.max_base_height_m = params_.Number("max_base_height_m");
  m.classify = params_.Bool("classify");
  m.leaf_m = params_.Number("classify_leaf_m");
  m.forest.trees = static_cast<int>(params_.Int("trees"));
  m.forest.max_depth = static_cast<int>(params_.Int("max_depth"));
  m.classifier = std::make_unique<SegmentClassifier>(m.forest);
  m.train_placements = static_cast<int>(params_.Int("train_placements"));
  m.mount_height_m = params_.Number("train_mount_height_m");
  m.floor_x_m = params_.Number("train_floor_x_m");
  m.floor_y_m = params_.Number("train_floor_y_m");
  m.area_x_m = params_.Number("train_area_x_m");
  m.area_y_m = params_.Number("train_area_y_m");
  m.train_cache = params_.String("train_cache");
  m.train_sensor = params_.String("train_sensor");
  m.train_preset = params_.String("train_preset");
  if (m.train_sensor != "run") {
    try {
      (void)LoadSensorPreset(m.train_sensor);  // fails now, not in Train
    } catch (const std::exception& e) {
      Require(false, "train_sensor", e.what());
    }
  }
  m.extrinsics = params_.String("extrinsics");
  m.board = params_.String("board");
  m.sync_max_age_s = params_.Number("sync_max_age_s");
  m.mask_dilate_px = static_cast<int>(params_.Int("mask_dilate_px"));
  m.debug_dir = params_.String("debug_dir");
  std::string error;
  const int s = static_cast<int>(std::lround(std::sqrt(double(m.seg.subpixels))));
  Require(s * s == m.seg.subpixels, "subpixels", "must be a square number (got " + std::to_string(m.seg.subpixels) + ")");
  Require(m.seg.z_max_m > m.seg.z_min_m, "z_max_m", "must be > z_min_m");
  Require(m.seg.canny_high >= m.seg.canny_low, "canny_high", "must be >= canny_low");
  Require(m.seg.max_base_height_m > m.seg.z_min_m, "max_base_height_m", "must be > z_min_m (else every segment is dropped)");
  Require(m.seg.IsValid(&error), "voxel_size_m", error);
  try {
    m.strategy = ParseMultiViewStrategy(params_.String("multiview"));
  } catch (const std::invalid_argument& e) {
    Require(false, "multiview", e.what());
  }
  Require(m.extrinsics == "given" || m.extrinsics == "charuco", "extrinsics",
          "must be given or charuco (got " + m.extrinsics + ")");
  Require(m.board == "large" || m.board == "a0", "board", "must be large or a0 (got " + m.board + ")");
}

ShareworkDetector::~ShareworkDetector() = default;

std::string ShareworkDetector::Description() const {
  return "paper 004 SHAREWORK: rg-chromaticity MOG2 background, 10 cm world voxel merge, ground-plane contours, "
         "ESF + random forest";
}

BackgroundRequest ShareworkDetector::Background() const {
  BackgroundRequest r;
  r.frames = impl_->background_frames;
  r.streamed = impl_->background_stream;
  r.flicker_std = impl_->background_flicker_std;
  r.colour_only = true;  // frame 0's depth only (ChArUco occlusion); the MOG2 learns colour
  return r;
}

void ShareworkDetector::SetRunSensor(const SensorPreset& sensor) { impl_->run_sensor = sensor; }

void ShareworkDetector::Train(const ModelLibrary& library, const TrainingRenderer& renderer) {
  if (impl_->classify) TrainShareworkClassifier(*impl_, params_.CanonicalJson(), library, renderer);
}

void ShareworkDetector::LearnBackground(int scene_id, const std::vector<Capture>& frames) {
  // Streamed: one capture per call, background_frames calls; else all frames at once.
  const int total = impl_->background_stream && frames.size() == 1 ? impl_->background_frames
                                                                   : static_cast<int>(frames.size());
  for (const Capture& f : frames) LearnBackgroundFrame(scene_id, f, total);
}

void ShareworkDetector::LearnBackgroundFrame(int scene_id, const Capture& frame, int total_frames) {
  Impl& m = *impl_;
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t cams = frame.NumImages();
  auto it = m.scenes.find(scene_id);
  if (it == m.scenes.end() || it->second.background_done) {  // the scene's first frame
    Impl::SceneState st;
    st.cameras.resize(cams);
    for (std::size_t c = 0; c < cams; ++c) {
      const SensorImage& img = frame.Image(c);
      Impl::CameraState& cs = st.cameras[c];
      cs.name = img.camera;
      cs.given_world_from_cam = cs.used_world_from_cam = img.world_from_cam;
      cs.background = std::make_unique<CameraBackground>(m.bg);
    }
    if (m.extrinsics == "charuco") CalibrateSceneCameras(m, frame, &st);
    for (std::size_t c = 0; c < cams; ++c) {
      const cv::Rect roi = ProjectedRoi(m.seg, frame.Image(c).intrinsics, st.cameras[c].used_world_from_cam);
      st.cameras[c].background->Begin(frame.Image(c).color.size(), roi, total_frames);
      m.stats.roi_fraction_sum += double(roi.area()) / (double(frame.Image(c).color.total()) + 1e-12);
    }
    it = m.scenes.insert_or_assign(scene_id, std::move(st)).first;
  }
  Impl::SceneState& st = it->second;
  // One camera per task: its own MOG2 over the ROI's image rect, frames in time order.
  ParallelFor(cams, m.threads, [&](std::size_t c) { st.cameras[c].background->AddFrame(frame.Image(c).color); });
  m.stats.background_frames++;
  if (st.cameras.empty() || st.cameras[0].background->FramesAdded() >= total_frames) {
    for (Impl::CameraState& cs : st.cameras) m.stats.flicker_fraction_sum += cs.background->Finish().flicker_fraction;
    st.background_done = true;
    m.stats.background_scenes++;
    m.stats.background_cameras += static_cast<int>(cams);
  }
  m.stats.background_learn_s += SecondsSince(t0);
}

namespace {

// The rig camera an image comes from: the nearest camera centre (cameras of later time
// steps are the same fixed cameras under other names), or -1 beyond 5 cm.
int RigCameraOf(const ShareworkDetector::Impl::SceneState& st, const SensorImage& img) {
  int best = -1;
  double best_d = 0.05;
  for (std::size_t c = 0; c < st.cameras.size(); ++c) {
    const double d = (st.cameras[c].given_world_from_cam.translation() - img.world_from_cam.translation()).norm();
    if (d <= best_d) best = static_cast<int>(c), best_d = d;
  }
  return best;
}

// The approximate-time set for `pivot`: from every camera the frame nearest in time
// (not older than max_age_s when > 0).
std::vector<const ForegroundFrame*> SynchronisedSet(const ShareworkDetector::Impl::SceneState& st, double pivot,
                                                    double max_age_s, double* spread_s) {
  std::vector<const ForegroundFrame*> set;
  for (const auto& cam : st.cameras) {
    const ForegroundFrame* best = nullptr;
    for (const ForegroundFrame& f : cam.recent)
      if (!best || std::abs(f.stamp_s - pivot) < std::abs(best->stamp_s - pivot)) best = &f;
    if (!best || (max_age_s > 0 && std::abs(best->stamp_s - pivot) > max_age_s)) continue;
    *spread_s = std::max(*spread_s, std::abs(best->stamp_s - pivot));
    set.push_back(best);
  }
  return set;
}


// The classes of the segments and their masks in the capture's images (5, and the
// results the closed loop scores: a mask per segment and image).
Detections DetectionsFromSegments(const ShareworkDetector::Impl& m, const Capture& capture,
                                  const std::vector<int>& rig_of, const std::vector<const ForegroundFrame*>& set,
                                  const std::vector<Segment>& segments,
                                  std::chrono::steady_clock::time_point t_start) {
  ShareworkStats& stats = m.stats;
  Detections out;
  auto t0 = std::chrono::steady_clock::now();
  std::vector<ClassVote> votes(segments.size());
  for (std::size_t s = 0; s < segments.size(); ++s) {
    stats.segment_points += segments[s].points;
    if (!m.classify || !m.classifier->Trained()) continue;
    const std::uint64_t key = HashKey({m.seed, static_cast<std::uint64_t>(capture.SceneId()),
                                       static_cast<std::uint64_t>(capture.ImId()), s});
    votes[s] = m.classifier->PredictFused(DescribeSegment(segments[s], set, m.strategy, m.leaf_m, key));
  }
  stats.classify_s += SecondsSince(t0);
  t0 = std::chrono::steady_clock::now();
  for (std::size_t k = 0; k < capture.NumImages(); ++k) {
    const SensorImage& img = capture.Image(k);
    std::size_t f = set.size();
    for (std::size_t i = 0; i < set.size(); ++i)
      if (set[i]->rig_camera == rig_of[k] && set[i]->stamp_s == img.timestamp_s) f = i;
    if (f == set.size()) continue;
    for (std::size_t s = 0; s < segments.size(); ++s) {
      if (segments[s].members[f].empty()) {
        ++stats.masks_empty;
        continue;
      }
      cv::Mat mask = cv::Mat::zeros(img.color.size(), CV_8U);
      for (int i : segments[s].members[f]) mask.data[set[f]->pixels[static_cast<std::size_t>(i)]] = 255;
      if (m.mask_dilate_px > 0) {
        const int d = 2 * m.mask_dilate_px + 1;
        cv::dilate(mask, mask, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(d, d)));
      }
      const cv::Rect box = cv::boundingRect(mask);
      Detection det;
      det.obj_id = votes[s].obj_id > 0 ? votes[s].obj_id : (m.classes.empty() ? 1 : m.classes.front());
      det.score = votes[s].obj_id > 0 ? votes[s].fraction : 1.0;
      det.mask = mask;
      det.box = std::array<double, 4>{double(box.x), double(box.y), double(box.width), double(box.height)};
      det.world_position = segments[s].centroid_m;
      det.sensor = img.camera;
      det.time_s = SecondsSince(t_start);
      out.detections.push_back(std::move(det));
    }
  }
  stats.masks_s += SecondsSince(t0);
  stats.total_s += SecondsSince(t_start);
  return out;
}

// debug_dir: the cycle's stage images, named scene_image_stage.png (foreground masks per
// rig camera of the merged set, cropped to the points' bounding box; the ground image,
// Canny edges, closing and contour labels, one colour per kept contour).
void WriteDebugImages(const std::string& dir, const Capture& capture, const std::vector<const ForegroundFrame*>& set,
                      const SegmentationDebug& d) {
  std::filesystem::create_directories(dir);
  char prefix[64];
  std::snprintf(prefix, sizeof prefix, "/%06d_%06d_", capture.SceneId(), capture.ImId());
  const std::string p = dir + prefix;
  for (const ForegroundFrame* f : set) {
    cv::Mat mask = cv::Mat::zeros(f->size, CV_8U);
    for (int i : f->pixels) mask.data[i] = 255;
    const cv::Rect r = cv::boundingRect(mask);
    if (r.area() > 0) cv::imwrite(p + "fg_cam" + std::to_string(f->rig_camera) + ".png", mask(r));
  }
  cv::imwrite(p + "ground.png", d.ground);
  cv::imwrite(p + "edges.png", d.edges);
  cv::imwrite(p + "closed.png", d.closed);
  cv::Mat colour(d.labels.size(), CV_8UC3, cv::Scalar(0, 0, 0));
  for (int y = 0; y < d.labels.rows; ++y)
    for (int x = 0; x < d.labels.cols; ++x) {
      const int l = d.labels.at<int>(y, x);
      if (l >= 0) colour.at<cv::Vec3b>(y, x) = cv::Vec3b(60 + 97 * l % 196, 60 + 53 * l % 196, 255 - 71 * l % 196);
    }
  cv::imwrite(p + "labels.png", colour);
}

}  // namespace

Detections ShareworkDetector::Detect(const Capture& capture) const {
  const Impl& m = *impl_;
  const auto t_start = std::chrono::steady_clock::now();
  std::lock_guard<std::mutex> lock(m.mutex);  // Sequential: one capture at a time anyway
  ShareworkStats& stats = m.stats;
  ++stats.captures;
  auto it = const_cast<Impl&>(m).scenes.find(capture.SceneId());
  if (it == m.scenes.end() || !it->second.background_done) {
    ++stats.captures_without_background;
    return {};
  }
  Impl::SceneState& st = it->second;
  // Prefilter the arriving images (4.2) into their cameras' queues.
  std::vector<int> rig_of(capture.NumImages(), -1);
  double pivot = 0;
  for (std::size_t k = 0; k < capture.NumImages(); ++k) {
    const SensorImage& img = capture.Image(k);
    const int r = RigCameraOf(st, img);
    rig_of[k] = r;
    pivot = std::max(pivot, img.timestamp_s);
    if (r < 0) continue;
    Impl::CameraState& cam = st.cameras[static_cast<std::size_t>(r)];
    auto t0 = std::chrono::steady_clock::now();
    const cv::Mat fg = cam.background->Foreground(img.color);
    stats.mog_s += SecondsSince(t0);
    t0 = std::chrono::steady_clock::now();
    ForegroundFrame f = ForegroundPoints(fg, img.depth, img.intrinsics, cam.used_world_from_cam, m.seg);
    f.rig_camera = r;
    f.stamp_s = img.timestamp_s;
    stats.cloud_s += SecondsSince(t0);
    stats.foreground_points += static_cast<long long>(f.points.size());
    ++stats.frames_prefiltered;
    cam.recent.push_back(std::move(f));
    while (cam.recent.size() > 3) cam.recent.pop_front();
  }
  // Merge, voxelise, project, contours, back-project (4.3).
  double spread = 0;
  const std::vector<const ForegroundFrame*> set = SynchronisedSet(st, pivot, m.sync_max_age_s, &spread);
  stats.sync_spread_max_s = std::max(stats.sync_spread_max_s, spread);
  SegmentationTimes t;
  SegmentationDebug debug;
  const std::vector<Segment> segments = SegmentFrames(set, m.seg, &t, m.debug_dir.empty() ? nullptr : &debug);
  if (!m.debug_dir.empty()) WriteDebugImages(m.debug_dir, capture, set, debug);
  ++stats.cycles;
  stats.cycle_cameras += static_cast<int>(set.size());
  stats.voxel_s += t.voxel_s;
  stats.projection_s += t.projection_s;
  stats.contours_s += t.contours_s;
  stats.backprojection_s += t.backprojection_s;
  stats.segments_dropped_small += t.dropped_small;
  stats.segments_dropped_border += t.dropped_border;
  stats.segments_dropped_ceiling += t.dropped_ceiling;
  stats.segments_dropped_floating += t.dropped_floating;
  stats.segments += static_cast<int>(segments.size());
  return DetectionsFromSegments(m, capture, rig_of, set, segments, t_start);
}

std::string ShareworkDetector::StatisticsJson() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  const ShareworkStats& s = impl_->stats;
  auto per = [](double v, int n) { return n > 0 ? v / n : 0.0; };
  nlohmann::json j;
  j["train"] = {{"placements", s.train_placements}, {"segments", s.train_segments},
                {"placements_without_segment", s.train_placements_without_segment},
                {"from_cache", s.train_from_cache ? 1 : 0}, {"in_hall", s.train_in_hall ? 1 : 0},
                {"time_s", s.train_time_s}};
  j["background"] = {{"scenes", s.background_scenes}, {"frames", s.background_frames},
                     {"learn_time_s", s.background_learn_s},
                     {"flicker_fraction", per(s.flicker_fraction_sum, s.background_cameras)},
                     {"roi_image_fraction", per(s.roi_fraction_sum, s.background_cameras)}};
  if (s.calibrated_cameras + s.calibration_failures > 0) {
    j["calibration"] = {{"cameras", s.calibrated_cameras}, {"failures", s.calibration_failures},
                        {"reprojection_px", per(s.calib_reprojection_px_sum, s.calibrated_cameras)},
                        {"position_error_mm", per(s.calib_position_mm_sum, s.calibrated_cameras)},
                        {"rotation_error_deg", per(s.calib_rotation_deg_sum, s.calibrated_cameras)},
                        {"position_error_max_mm", s.calib_position_mm_max},
                        {"rotation_error_max_deg", s.calib_rotation_deg_max}, {"time_s", s.calibration_s}};
  }
  const double prefilter = per(s.mog_s + s.cloud_s, s.frames_prefiltered);
  const double post = per(s.voxel_s + s.projection_s + s.contours_s + s.backprojection_s + s.classify_s, s.cycles);
  j["detect"] = {{"captures", s.captures}, {"captures_without_background", s.captures_without_background},
                 {"cycles", s.cycles}, {"mean_cameras_per_cycle", per(s.cycle_cameras, s.cycles)},
                 {"segments", s.segments}, {"segments_per_cycle", per(s.segments, s.cycles)},
                 {"segments_dropped_small", s.segments_dropped_small},
                 {"segments_dropped_roi_border", s.segments_dropped_border},
                 {"segments_dropped_roi_ceiling", s.segments_dropped_ceiling},
                 {"segments_dropped_not_on_table", s.segments_dropped_floating},
                 {"mean_points_per_segment", per(double(s.segment_points), s.segments)},
                 {"mean_foreground_points_per_frame", per(double(s.foreground_points), s.frames_prefiltered)},
                 {"masks_empty", s.masks_empty}, {"sync_spread_max_s", s.sync_spread_max_s}};
  // Stage times: per camera frame (prefilter) and per merged cycle (the rest); the cycle
  // of one synchronised 4-camera capture is 4 prefilters + merge-to-classes.
  j["stage"] = {{"rg_mog_per_frame_s", per(s.mog_s, s.frames_prefiltered)},
                {"cloud_per_frame_s", per(s.cloud_s, s.frames_prefiltered)},
                {"voxel_per_cycle_s", per(s.voxel_s, s.cycles)},
                {"projection_per_cycle_s", per(s.projection_s, s.cycles)},
                {"contours_per_cycle_s", per(s.contours_s, s.cycles)},
                {"backprojection_per_cycle_s", per(s.backprojection_s, s.cycles)},
                {"classify_per_cycle_s", per(s.classify_s, s.cycles)},
                {"masks_per_cycle_s", per(s.masks_s, s.cycles)}};
  j["cycle_time_4cams_s"] = 4 * prefilter + post;
  j["time_total_s"] = s.total_s;
  return j.dump();
}

}  // namespace testbed
