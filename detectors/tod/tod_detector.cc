#include "detectors/tod/tod_detector.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include <opencv2/core.hpp>

#include "detectors/tod/learning.h"
#include "detectors/tod/modelbase.h"
#include "detectors/tod/recognition.h"
#include "models/model_library.h"
#include "core/random.h"
#include "core/sha1.h"

namespace testbed {

const std::vector<ParamSpec>& TodParamSpecs() {
  static const std::vector<ParamSpec> specs = {
      // Feature extraction (thesis table 4.1; the same for modelbase and query).
      ParamSpec::String("features", "orb",
                        "feature extractor: orb (binary descriptors; matcher lsh, flann_lsh or bf) | sift (cv::SIFT, float "
                        "descriptors; matcher kdtree or bf)"),
      ParamSpec::Int("n_features", 5000, "ORB / SIFT: desired number of features per image", 1, 1000000),
      ParamSpec::Int("octaves", 3, "ORB: pyramid levels", 1, 16),
      ParamSpec::Number("scale_factor", 1.2, "ORB: scale between pyramid levels", 1.01, 4),
      // Matching and pose estimation (thesis table 4.2).
      ParamSpec::String("matcher", "lsh",
                        "nearest-neighbour search: lsh (multi-probe LSH, own flat-table implementation of FLANN's "
                        "LshIndex, ORB) | flann_lsh (OpenCV's FLANN multi-probe LshIndex, same lsh_* params, ORB) | "
                        "kdtree (FLANN randomised KD-trees, SIFT) | bf (brute force, either)"),
      ParamSpec::Int("lsh_table_number", 12, "LSH: hash tables", 1, 64),
      ParamSpec::Int("lsh_key_size", 20, "LSH: bits per hash key", 4, 32),
      ParamSpec::Int("lsh_multi_probe_level", 1,
                     "LSH: multi-probe level (1: the buckets one bit away; 2 was 5-10x slower on the "
                     "groceries' ORB descriptors and no more accurate)", 0, 4),
      ParamSpec::Int("kdtree_trees", 4, "KD-tree: randomised trees (FLANN default)", 1, 64),
      ParamSpec::Int("kdtree_checks", 32, "KD-tree: leaves checked per query (FLANN default)", 1, 1000000),
      ParamSpec::Int("detect_knn", 3, "detection: neighbours per query feature", 1, 50),
      ParamSpec::Bool("detect_do_ratio_test", false, "detection: ratio test on the neighbours"),
      ParamSpec::Number("detect_ratio_threshold", 0.8, "detection: ratio-test threshold", 0, 1),
      ParamSpec::Int("detect_ransac_iterations_count", 1000, "detection: RANSAC iterations (upper bound)", 1, 10000000),
      ParamSpec::Number("detect_max_projection_error", 7, "detection: inlier reprojection error, pixels", 0.01, 1000),
      ParamSpec::Int("detect_min_inliers_count", 8, "detection: inliers for a guess", 4, 1000000),
      ParamSpec::Int("refine_knn", 3, "refinement: neighbours per query feature", 1, 50),
      ParamSpec::Int("refine_ransac_iterations_count", 1000, "refinement: RANSAC iterations (upper bound)", 1, 10000000),
      ParamSpec::Number("refine_max_projection_error", 5, "refinement: inlier reprojection error, pixels", 0.01, 1000),
      ParamSpec::Int("refine_min_inliers_count", 17, "refinement: inliers for a refined guess", 4, 1000000),
      ParamSpec::Int("projection_error_reference_width", 1280,
                     "image width the projection errors are given for (thesis: 1280x1024 Kinect colour); they "
                     "scale with query width / this; 0 = use as given", 0, 100000),
      ParamSpec::Bool("depth_correction", true,
                      "not in the thesis: scale the returned pose's translation by the median measured / "
                      "predicted depth at its inliers (the capture's depth image)"),
      ParamSpec::Number("accept_threshold", 10, "reject refined guesses with fewer inliers", 0, 1e9),
      ParamSpec::Bool("all_guesses", false, "return every accepted refined guess, not only the scene's one"),
      ParamSpec::Number("max_distance_m", 4.0,
                        "a-priori range of the object origin from the camera, metres (thesis 4.4.2)", 0.1, 1000),
      ParamSpec::Int("max_guesses_per_object", 3,
                   "guesses per object and stage (the thesis iterates until RANSAC fails; at 640x480 the "
                   "objects are small and the later calls yield only chance consensus sets)", 1, 10000),
      ParamSpec::Int("seed", 0, "RANSAC seed (combined with scene and image ids)", 0, 9.0e15),
      ParamSpec::Int("threads", 0,
                     "threads inside one Detect call (per-object RANSAC, matching chunks; 0 = all cores); "
                     "results do not depend on it", 0, 1024),
      // Learning.
      ParamSpec::String("poses", "fiducials",
                        "training-view poses: fiducials (board + chessboards, thesis) | gt (same views, exact "
                        "poses) | renderer (TrainingRenderer turntable, no board; fast tests)"),
      ParamSpec::Int("views", 64, "training views per object (thesis 60-70)", 1, 10000),
      ParamSpec::Int("learn_seed", 1, "seed of the training views' rendering and noise", 0, 9.0e15),
      ParamSpec::Number("learn_elevation_deg", 35, "training camera elevation above the board, degrees", 0, 89),
      ParamSpec::Number("learn_distance_m", 1.0, "training camera to object distance, metres", 0.2, 5),
      ParamSpec::Bool("match_query_scale", true,
                      "resize training images to the query camera's focal length (the thesis' views and queries "
                      "came from one camera; here training colour is 1280x1024 and queries 640x480)"),
      ParamSpec::Bool("cache", true, "load / store the modelbase under CacheRoot()/tod/SHA-1"),
      ParamSpec::String("stats_file", "", "append per-capture recognition statistics (JSON lines) to this file"),
  };
  return specs;
}

namespace {

void Require(bool ok, const std::string& key, const std::string& constraint, const std::string& got) {
  if (!ok) {
    throw std::invalid_argument("detector 'tod': parameter '" + key + "': " + constraint + " (got " + got + ")");
  }
}

// A constraint between several keys; `keys` is the comma-separated list.
void RequireKeys(bool ok, const std::string& keys, const std::string& constraint, const std::string& got) {
  if (!ok) {
    throw std::invalid_argument("detector 'tod': parameters '" + keys + "': " + constraint + " (got " + got + ")");
  }
}

}  // namespace

struct TodDetector::Impl {
  tod::OrbOptions orb;
  tod::RecognitionOptions rec_options;
  std::unique_ptr<tod::Recognizer> recognizer;
  std::map<int, Eigen::AlignedBox3d> boxes;  // obj id -> model bounding box
  TodModelbaseStats mb_stats;
  std::uint64_t seed = 0;
  int reference_width = 1280;
  bool depth_correction = true;
  std::string stats_file;
  mutable std::mutex mutex;
  mutable std::map<std::pair<int, int>, TodRecognitionStats> runs;
};

TodDetector::TodDetector(DetectorParams params) : params_(std::move(params)), impl_(std::make_unique<Impl>()) {
  const DetectorParams& p = params_;
  const std::string features = p.String("features");
  Require(features == "orb" || features == "sift", "features", "must be orb or sift", "'" + features + "'");
  const std::string matcher = p.String("matcher");
  Require(matcher == "lsh" || matcher == "flann_lsh" || matcher == "kdtree" || matcher == "bf", "matcher",
          "must be lsh, flann_lsh, kdtree or bf", "'" + matcher + "'");
  // Cross-key consistency (a parameter optimiser uses construction as its validity test).
  RequireKeys(!(features == "sift" && matcher == "lsh"), "features, matcher",
              "lsh needs binary descriptors (orb); use kdtree or bf with sift", features + " + " + matcher);
  RequireKeys(!(features == "sift" && matcher == "flann_lsh"), "features, matcher",
              "flann_lsh needs binary descriptors (orb); use kdtree or bf with sift", features + " + " + matcher);
  // FLANN's LshIndex allocates 2^lsh_key_size bits per table (512 MB at 32 bits).
  RequireKeys(!(matcher == "flann_lsh" && p.Int("lsh_key_size") > 24), "matcher, lsh_key_size",
              "flann_lsh allocates 2^lsh_key_size bits per table: at most 24 bits",
              std::to_string(p.Int("lsh_key_size")));
  RequireKeys(!(features == "orb" && matcher == "kdtree"), "features, matcher",
              "kdtree needs float descriptors (sift); use lsh, flann_lsh or bf with orb", features + " + " + matcher);
  RequireKeys(!p.Bool("detect_do_ratio_test") || p.Int("detect_knn") >= 2, "detect_do_ratio_test, detect_knn",
              "the ratio test needs detect_knn >= 2", "knn " + std::to_string(p.Int("detect_knn")));
  RequireKeys(p.Int("detect_min_inliers_count") >= 4 && p.Int("refine_min_inliers_count") >= 4,
              "detect_min_inliers_count, refine_min_inliers_count", "a PnP pose needs >= 4 inliers",
              std::to_string(p.Int("detect_min_inliers_count")) + ", " +
                  std::to_string(p.Int("refine_min_inliers_count")));
  RequireKeys(p.Int("lsh_multi_probe_level") <= p.Int("lsh_key_size"), "lsh_multi_probe_level, lsh_key_size",
              "cannot flip more bits than the key has",
              std::to_string(p.Int("lsh_multi_probe_level")) + " > " + std::to_string(p.Int("lsh_key_size")));
  const std::string poses = p.String("poses");
  Require(poses == "fiducials" || poses == "gt" || poses == "renderer", "poses", "must be fiducials, gt or renderer",
          "'" + poses + "'");
  Impl& m = *impl_;
  m.orb.extractor = features;
  m.orb.n_features = static_cast<int>(p.Int("n_features"));
  m.orb.octaves = static_cast<int>(p.Int("octaves"));
  m.orb.scale_factor = p.Number("scale_factor");
  tod::MatchOptions mo;
  mo.matcher = matcher;
  mo.lsh_tables = static_cast<int>(p.Int("lsh_table_number"));
  mo.lsh_key_bits = static_cast<int>(p.Int("lsh_key_size"));
  mo.lsh_multi_probe = static_cast<int>(p.Int("lsh_multi_probe_level"));
  mo.kdtree_trees = static_cast<int>(p.Int("kdtree_trees"));
  mo.kdtree_checks = static_cast<int>(p.Int("kdtree_checks"));
  m.rec_options.detect_match = mo;
  m.rec_options.detect_match.knn = static_cast<int>(p.Int("detect_knn"));
  m.rec_options.detect_match.ratio_test = p.Bool("detect_do_ratio_test");
  m.rec_options.detect_match.ratio_threshold = p.Number("detect_ratio_threshold");
  m.rec_options.refine_match = mo;
  m.rec_options.refine_match.knn = static_cast<int>(p.Int("refine_knn"));
  m.rec_options.refine_match.ratio_test = false;
  auto pose = [&](const std::string& stage) {
    tod::PoseOptions po;
    po.ransac_iterations = static_cast<int>(p.Int(stage + "_ransac_iterations_count"));
    po.max_projection_error_px = p.Number(stage + "_max_projection_error");
    po.min_inliers = static_cast<int>(p.Int(stage + "_min_inliers_count"));
    po.max_distance_m = p.Number("max_distance_m");
    po.max_guesses_per_object = static_cast<int>(p.Int("max_guesses_per_object"));
    return po;
  };
  m.reference_width = static_cast<int>(p.Int("projection_error_reference_width"));
  m.depth_correction = p.Bool("depth_correction");
  m.rec_options.detect_pose = pose("detect");
  m.rec_options.refine_pose = pose("refine");
  m.rec_options.accept_threshold = p.Number("accept_threshold");
  m.rec_options.all_guesses = p.Bool("all_guesses");
  m.rec_options.threads = static_cast<int>(p.Int("threads"));
  m.seed = static_cast<std::uint64_t>(p.Int("seed"));
  m.stats_file = p.String("stats_file");
}

TodDetector::~TodDetector() = default;

std::string TodDetector::Description() const {
  return "paper 003 TOD / CLUTSEG: ORB (or SIFT) features, LSH (or KD-tree) matching, iterated RANSAC-PnP per "
         "object, refinement";
}

namespace {

// What Train learns from: the tod parameters that shape the modelbase.
struct TrainSetup {
  std::string poses;  // "fiducials" | "gt" | "renderer"
  int views = 0;
  bool match_scale = false;
  CameraIntrinsics query_k;
  LearnOptions learn;
};

TrainSetup MakeTrainSetup(const DetectorParams& p, const TrainingRenderer& renderer) {
  TrainSetup t;
  t.poses = p.String("poses");
  t.views = static_cast<int>(p.Int("views"));
  t.match_scale = p.Bool("match_query_scale");
  t.query_k = renderer.Options().intrinsics;
  LearnOptions& lo = t.learn;
  lo.poses = t.poses == "gt" ? LearnPoses::kGroundTruth : LearnPoses::kFiducials;
  lo.views = t.views;
  lo.seed = static_cast<std::uint64_t>(p.Int("learn_seed"));
  lo.threads = renderer.Options().threads;
  lo.elevation_deg = p.Number("learn_elevation_deg");
  lo.distance_m = p.Number("learn_distance_m");
  return t;
}

// Cache key: what the modelbase depends on (not the matching / pose parameters), SHA-1.
std::string ModelbaseKey(const TrainSetup& t, const tod::OrbOptions& orb, const TrainingRenderer& renderer,
                         const ModelLibrary& library, const std::vector<int>& ids) {
  const LearnOptions& lo = t.learn;
  const CameraIntrinsics& query_k = t.query_k;
  std::ostringstream key;
  key.precision(17);
  // The feature line names the extractor (ORB keys are those of the ORB-only versions, so
  // their caches stay valid).
  key << "tod-modelbase v1\n";
  if (orb.extractor == "orb") {
    key << "orb " << orb.n_features << " " << orb.octaves << " " << orb.scale_factor << " "
        << orb.edge_threshold << " " << orb.fast_threshold;
  } else {
    key << "features " << orb.extractor << " " << orb.n_features << " opencv-defaults";
  }
  key << "\nposes " << t.poses << " views " << t.views
      << " learn_seed " << lo.seed << " elevation " << lo.elevation_deg << " distance " << lo.distance_m
      << " colour " << lo.color_width << "x" << lo.color_height << " depth " << lo.depth_width << "x"
      << lo.depth_height << " fallback " << lo.dithered_fallback << "\nmatch_query_scale " << t.match_scale;
  if (t.match_scale || t.poses == "renderer") {
    key << " query_k " << query_k.width << "x" << query_k.height << " " << query_k.fx << " " << query_k.fy << " "
        << query_k.cx << " " << query_k.cy;
  }
  if (t.poses == "renderer") {
    const TrainingRenderOptions& ro = renderer.Options();
    key << "\nrenderer bg " << ro.background.transpose() << " ambient " << ro.ambient;
  }
  key << "\n";
  std::string key_bytes = key.str();
  for (int id : ids) key_bytes += tod::ModelFingerprint(library, id);
  return Sha1Hex(key_bytes);
}

// Learns one object's model: its views (rendered or from the learning rig), features.
tod::ObjectModel LearnObject(const TrainSetup& t, const tod::OrbOptions& orb, const ModelLibrary& library,
                             const TrainingRenderer& renderer, int id) {
  const auto ts = std::chrono::steady_clock::now();
  const LearnOptions& lo = t.learn;
  std::vector<LearnedView> lv;
  LearnStats st;
  if (t.poses == "renderer") {
    lv = tod::LearnedViewsFromTraining(renderer.Turntable(id, t.views, lo.elevation_deg, lo.distance_m));
    st.views_rendered = st.views_posed = static_cast<int>(lv.size());
  } else {
    lv = LearnViews(library, id, lo, &st);
  }
  double scale = 1.0;
  if (t.match_scale && !lv.empty() && lv[0].intrinsics.fx > 0) {
    scale = std::min(1.0, t.query_k.fx / lv[0].intrinsics.fx);
  }
  tod::ObjectModel om = tod::BuildObjectModel(id, lv, orb, scale);
  om.views_rendered = st.views_rendered;
  om.views_posed = st.views_posed;
  om.views_fallback = st.views_fallback;
  om.views_failed = st.views_failed;
  om.median_translation_error_m = st.median_translation_error_m;
  om.median_rotation_error_deg = st.median_rotation_error_deg;
  om.learn_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count();
  return om;
}

TodObjectStats ObjectStats(const tod::ObjectModel& o) {
  TodObjectStats s;
  s.obj_id = o.obj_id;
  s.views = static_cast<int>(o.features_per_view.size());
  s.views_failed = o.views_failed;
  s.views_fallback = o.views_fallback;
  s.features = o.NumFeatures();
  if (!o.features_per_view.empty()) {
    s.min_features_per_view = *std::min_element(o.features_per_view.begin(), o.features_per_view.end());
    s.max_features_per_view = *std::max_element(o.features_per_view.begin(), o.features_per_view.end());
    s.mean_features_per_view = static_cast<double>(s.features) / o.features_per_view.size();
  }
  s.median_translation_error_m = o.median_translation_error_m;
  s.median_rotation_error_deg = o.median_rotation_error_deg;
  return s;
}

}  // namespace

void TodDetector::Train(const ModelLibrary& library, const TrainingRenderer& renderer) {
  const auto t0 = std::chrono::steady_clock::now();
  const DetectorParams& p = params_;
  Impl& m = *impl_;
  const TrainSetup setup = MakeTrainSetup(p, renderer);
  const std::vector<int> ids = library.Ids();
  m.mb_stats = TodModelbaseStats();
  m.mb_stats.key = ModelbaseKey(setup, m.orb, renderer, library, ids);
  const std::filesystem::path dir = renderer.CacheRoot() / "tod" / m.mb_stats.key;
  const std::filesystem::path file = dir / "modelbase.bin";
  m.mb_stats.cache_file = file.string();

  tod::Modelbase mb;
  const bool use_cache = p.Bool("cache");
  if (use_cache && tod::LoadModelbase(file, &mb)) {
    m.mb_stats.loaded_from_cache = true;
  } else {
    mb = tod::Modelbase();
    for (int id : ids) mb.objects.push_back(LearnObject(setup, m.orb, library, renderer, id));
    if (use_cache) {
      std::filesystem::create_directories(dir);
      tod::SaveModelbase(mb, file);
    }
  }
  m.boxes.clear();
  for (int id : ids) {
    const auto model = library.Get(id);
    m.boxes[id] = Eigen::AlignedBox3d(model->info.min, model->info.min + model->info.size);
  }
  m.mb_stats.features = mb.NumFeatures();
  for (const tod::ObjectModel& o : mb.objects) m.mb_stats.objects.push_back(ObjectStats(o));
  m.recognizer = std::make_unique<tod::Recognizer>(std::move(mb), m.rec_options, HashKey({m.seed, 0x70D}));
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    m.runs.clear();
  }
  m.mb_stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

Detections TodDetector::Detect(const Capture& capture) const { return DetectWithStats(capture, nullptr); }

namespace {

// Depth correction (Kinect mode has depth): at 640x480 a flat face's PnP depth is weakly
// constrained; scale the translation by the median ratio of measured to predicted depth
// at the inliers (projections are unchanged by that scaling). `gi`: g's index in
// r.accepted.
void CorrectDepth(const cv::Mat& depth, const tod::RecognitionResult& r, const tod::Modelbase& mb, size_t gi,
                  tod::Guess* guess) {
  tod::Guess& g = *guess;
  const auto& corr = r.refine_correspondences[gi];
  const tod::ObjectModel& om = mb.objects[static_cast<size_t>(g.object)];
  std::vector<double> ratio;
  for (int i : g.inliers) {
    const tod::Correspondence& c = corr[static_cast<size_t>(i)];
    const cv::Point2f q = r.query.keypoints[static_cast<size_t>(c.query)].pt;
    const int u = static_cast<int>(std::lround(q.x)), v = static_cast<int>(std::lround(q.y));
    if (u < 0 || v < 0 || u >= depth.cols || v >= depth.rows) continue;
    const float zm = depth.at<float>(v, u);
    const cv::Point3f& P = om.points[static_cast<size_t>(c.model)];
    const double zp = (g.cam_from_obj * Eigen::Vector3d(P.x, P.y, P.z)).z();
    if (zm > 0 && zp > 0) ratio.push_back(zm / zp);
  }
  if (ratio.size() >= 8) {
    std::nth_element(ratio.begin(), ratio.begin() + ratio.size() / 2, ratio.end());
    const double k = ratio[ratio.size() / 2];
    if (k > 0.5 && k < 2.0) g.cam_from_obj.translation() *= k;
  }
}

// The image box [x, y, w, h] of the model box's projected corners; none when a corner is
// not in front of the camera.
std::optional<std::array<double, 4>> ProjectedBox(const Eigen::AlignedBox3d& box, const Eigen::Isometry3d& cam_from_obj,
                                                  const CameraIntrinsics& k) {
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d corner = box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(c));
    const Eigen::Vector3d x = cam_from_obj * corner;
    if (x.z() <= 1e-6) return std::nullopt;
    const Eigen::Vector2d px = k.Project(x);
    const double u = px.x(), v = px.y();
    x0 = std::min(x0, u);
    y0 = std::min(y0, v);
    x1 = std::max(x1, u);
    y1 = std::max(y1, v);
  }
  return std::array<double, 4>{x0, y0, x1 - x0, y1 - y0};
}

TodRecognitionStats RunStats(const Capture& capture, const tod::RecognitionResult& r) {
  TodRecognitionStats s;
  s.scene_id = capture.SceneId();
  s.im_id = capture.ImId();
  s.query_features = r.stats.query_features;
  s.detect_correspondences = r.stats.detect_correspondences;
  s.initial_guesses = r.stats.initial_guesses;
  s.initial_guess_inliers = r.stats.initial_guess_inliers;
  s.refinements = r.stats.refinements;
  s.refine_correspondences = r.stats.refine_correspondences;
  s.refine_inliers = r.stats.refine_inliers;
  s.accepted = r.stats.accepted;
  s.obj_id = r.accepted.empty() ? 0 : r.accepted[0].obj_id;
  s.time_features_s = r.stats.time_features_s;
  s.time_detect_match_s = r.stats.time_detect_match_s;
  s.time_detect_pose_s = r.stats.time_detect_pose_s;
  s.time_refine_s = r.stats.time_refine_s;
  s.time_total_s = r.stats.time_total_s;
  s.cpu_total_s = r.stats.cpu_total_s;
  s.ransac_iterations = r.stats.ransac_iterations;
  return s;
}

}  // namespace

Detections TodDetector::DetectWithStats(const Capture& capture, TodRecognitionStats* stats_out) const {
  const Impl& m = *impl_;
  if (!m.recognizer) throw std::logic_error("detector 'tod': Detect before Train");
  const SensorImage& im = capture.Image(0);
  const std::uint64_t seed =
      HashKey({m.seed, static_cast<std::uint64_t>(capture.SceneId()), static_cast<std::uint64_t>(capture.ImId())});
  Detections out;
  tod::RecognitionResult r;
  const double px_scale =
      m.reference_width > 0 ? static_cast<double>(im.color.cols) / m.reference_width : 1.0;
  if (!im.color.empty()) r = m.recognizer->Recognize(im.color, im.intrinsics, m.orb, seed, px_scale);
  for (tod::Guess& g : r.accepted) {
    if (m.depth_correction && !im.depth.empty() && im.depth.size() == im.color.size()) {
      CorrectDepth(im.depth, r, m.recognizer->Models(), static_cast<size_t>(&g - r.accepted.data()), &g);
    }
    Detection d;
    d.obj_id = g.obj_id;
    d.score = g.NumInliers();
    d.cam_from_obj = g.cam_from_obj;
    d.sensor = im.camera;
    d.world_position = im.world_from_cam * g.cam_from_obj.translation();
    auto it = m.boxes.find(g.obj_id);
    if (it != m.boxes.end()) d.box = ProjectedBox(it->second, g.cam_from_obj, im.intrinsics);
    d.time_s = r.stats.time_total_s;
    out.detections.push_back(std::move(d));
  }
  const TodRecognitionStats s = RunStats(capture, r);
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    m.runs[{s.scene_id, s.im_id}] = s;
    if (!m.stats_file.empty()) {
      std::ofstream f(m.stats_file, std::ios::app);
      if (f) f << s.Json() << "\n";
    }
  }
  if (stats_out) *stats_out = s;
  return out;
}

const TodModelbaseStats& TodDetector::ModelbaseStats() const { return impl_->mb_stats; }

std::vector<TodRecognitionStats> TodDetector::RecognitionStats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  std::vector<TodRecognitionStats> out;
  for (const auto& [k, s] : impl_->runs) out.push_back(s);
  return out;
}

std::string TodDetector::RecognitionSummaryJson() const {
  const std::vector<TodRecognitionStats> runs = RecognitionStats();
  nlohmann::json j;
  j["captures"] = runs.size();
  j["feature_type"] = impl_->orb.extractor == "sift" ? 1 : 0;  // numbers only: 0 = orb, 1 = sift
  if (!runs.empty()) {
    double qf = 0, dc = 0, ig = 0, rc = 0, ri = 0, acc = 0, init_top = 0, tf = 0, tdm = 0, tdp = 0, tr = 0,
           it = 0;
    std::vector<double> times, cpu;
    for (const auto& s : runs) {
      qf += s.query_features;
      dc += s.detect_correspondences;
      ig += s.initial_guesses;
      rc += s.refine_correspondences;
      ri += s.refine_inliers;
      acc += s.accepted > 0;
      init_top += s.initial_guess_inliers.empty() ? 0 : s.initial_guess_inliers[0];
      times.push_back(s.time_total_s);
      cpu.push_back(s.cpu_total_s);
      tf += s.time_features_s;
      tdm += s.time_detect_match_s;
      tdp += s.time_detect_pose_s;
      tr += s.time_refine_s;
      it += s.ransac_iterations;
    }
    const double n = static_cast<double>(runs.size());
    std::sort(times.begin(), times.end());
    std::sort(cpu.begin(), cpu.end());
    j["mean_query_features"] = qf / n;  // query keypoints per image
    j["mean_time_features_s"] = tf / n;  // feature extraction per image
    j["mean_time_detect_match_s"] = tdm / n;
    j["mean_time_detect_pose_s"] = tdp / n;
    j["mean_time_refine_s"] = tr / n;
    j["mean_ransac_iterations"] = it / n;
    j["median_cpu_s"] = cpu[cpu.size() / 2];
    j["mean_detect_correspondences"] = dc / n;
    j["mean_initial_guesses"] = ig / n;
    j["mean_top_initial_guess_inliers"] = init_top / n;
    j["mean_refine_correspondences"] = rc / n;
    j["mean_refine_inliers"] = ri / n;
    j["fraction_with_guess"] = acc / n;
    j["median_time_s"] = times[times.size() / 2];
  }
  return j.dump();
}

std::string TodDetector::StatisticsJson() const {
  const TodModelbaseStats& mb = ModelbaseStats();
  nlohmann::json learning = {{"seconds", mb.seconds},
                             {"loaded_from_cache", mb.loaded_from_cache ? 1 : 0},
                             {"features", mb.features}};
  int views = 0, failed = 0, fallback = 0, fmin = 0, fmax = 0;
  double fsum = 0;
  nlohmann::json objects = nlohmann::json::object();
  for (const TodObjectStats& o : mb.objects) {
    views += o.views;
    failed += o.views_failed;
    fallback += o.views_fallback;
    fsum += o.mean_features_per_view * o.views;
    if (o.views > 0) {
      fmin = (fmin == 0 || o.min_features_per_view < fmin) ? o.min_features_per_view : fmin;
      fmax = std::max(fmax, o.max_features_per_view);
    }
    objects[std::to_string(o.obj_id)] = {{"views", o.views},
                                         {"views_failed", o.views_failed},
                                         {"views_fallback", o.views_fallback},
                                         {"features", o.features},
                                         {"mean_features_per_view", o.mean_features_per_view},
                                         {"median_translation_error_m", o.median_translation_error_m},
                                         {"median_rotation_error_deg", o.median_rotation_error_deg}};
  }
  learning["views"] = views;
  learning["views_failed"] = failed;
  learning["views_fallback"] = fallback;
  learning["features_per_view"] = {{"min", fmin}, {"mean", views > 0 ? fsum / views : 0.0}, {"max", fmax}};
  learning["objects"] = objects;
  nlohmann::json j = {{"learning", learning}, {"recognition", nlohmann::json::parse(RecognitionSummaryJson())}};
  return j.dump();
}

std::string TodRecognitionStats::Json() const {
  nlohmann::json j = {{"scene_id", scene_id},
                      {"im_id", im_id},
                      {"query_features", query_features},
                      {"detect_correspondences", detect_correspondences},
                      {"initial_guesses", initial_guesses},
                      {"initial_guess_inliers", initial_guess_inliers},
                      {"refinements", refinements},
                      {"refine_correspondences", refine_correspondences},
                      {"refine_inliers", refine_inliers},
                      {"accepted", accepted},
                      {"obj_id", obj_id},
                      {"ransac_iterations", ransac_iterations},
                      {"cpu_s", cpu_total_s},
                      {"time_s",
                       {{"features", time_features_s},
                        {"detect_match", time_detect_match_s},
                        {"detect_pose", time_detect_pose_s},
                        {"refine", time_refine_s},
                        {"total", time_total_s}}}};
  return j.dump();
}

std::string TodModelbaseStats::Json() const {
  nlohmann::json objs = nlohmann::json::array();
  for (const TodObjectStats& o : objects) {
    objs.push_back({{"obj_id", o.obj_id},
                    {"views", o.views},
                    {"views_failed", o.views_failed},
                    {"views_fallback", o.views_fallback},
                    {"features", o.features},
                    {"features_per_view", {{"min", o.min_features_per_view},
                                           {"mean", o.mean_features_per_view},
                                           {"max", o.max_features_per_view}}},
                    {"median_translation_error_m", o.median_translation_error_m},
                    {"median_rotation_error_deg", o.median_rotation_error_deg}});
  }
  nlohmann::json j = {{"cache_file", cache_file}, {"key", key},         {"loaded_from_cache", loaded_from_cache},
                      {"seconds", seconds},       {"features", features}, {"objects", objs}};
  return j.dump();
}

}  // namespace testbed
