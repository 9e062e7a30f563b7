#include "detectors/edgelets/edgelets_detector.h"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cctype>
#include <cmath>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "core/random.h"
#include "detectors/edgelets/depth_regions.h"
#include "detectors/edgelets/model.h"
#include "detectors/edgelets/placement.h"
#include "detectors/edgelets/search.h"

namespace testbed {

using edgelets::kPi;

const std::vector<ParamSpec>& EdgeletsParamSpecs() {
  static const std::vector<ParamSpec> specs = {
      // Training (paper IV: views coarsely sampled around the viewing hemisphere).
      ParamSpec::Int("views", 40, "training views per object on the viewing hemisphere", 1, 5000),
      ParamSpec::Number("view_radius_m", 1.0, "training camera distance, metres", 0.1, 10),
      ParamSpec::Number("edgelet_length_px", 10, "maximum edgelet length along an LSD line, pixels (paper: 10)", 1, 200),
      ParamSpec::Number("min_segment_px", 5, "LSD segments shorter than this are dropped, pixels", 0, 200),
      ParamSpec::Number("lsd_scale", 0.8, "LSD image scale (OpenCV / LSD default 0.8)", 0.1, 1),
      ParamSpec::Bool("silhouette_from_mask", true, "not in the paper: training views take their outline's edgelets from the mask (LSD on it), the interior's from the colour image; the training renderer's grey background can match an object's grey level and hide its silhouette"),
      ParamSpec::Bool("contrast_in_training", true, "min_contrast applies to the training views too (else to test images only)"),
      ParamSpec::Number("min_contrast", 0, "not in the paper: LSD segments with a smaller mean grey-level difference across them (2 px each side) are dropped, 0-255 (0: keep all)", 0, 255),
      // Constellations and paths (III-A, III-C).
      ParamSpec::Int("n_edgelets", 5, "edgelets per constellation (paper: 5)", 4, 8),
      ParamSpec::Int("paths", 6, "fixed paths used (paper: up to 6)", 1, 100),
      ParamSpec::Int("random_paths", 100, "random paths ranked by constellations found (paper: 100)", 1, 100000),
      ParamSpec::Number("epsilon", 0.02, "path angle tolerance, fraction of a full turn (paper: 0.02)", 1e-4, 0.25),
      ParamSpec::Number("min_turn_deg", 30, "random paths turn by at least this (and at most 180 minus it), degrees", 0, 89),
      ParamSpec::Int("path_seed", 1, "seed of the random paths", 0, 9.0e15),
      ParamSpec::Int("max_per_start", 16, "training: constellations stored per start edgelet and branch", 1, 100000),
      ParamSpec::Number("phi_tolerance", 0.02, "T_phi: relative-orientation tolerance, fraction of a full turn", 1e-4, 0.25),
      ParamSpec::Number("delta_tolerance", 0.2, "T_delta: tolerance on ln(relative length)", 1e-3, 5),
      ParamSpec::Number("min_link_px", 4, "shortest vector between consecutive edgelets, pixels", 0, 1000),
      ParamSpec::Number("max_link_px", 250, "longest vector between consecutive edgelets, pixels", 1, 10000),
      // Matching and verification (III-B, eq. 1-3).
      ParamSpec::Number("beta_px", 10, "beta: closest-edgelet cut-off and miss penalty (eq. 1, 3)", 0.1, 1000),
      ParamSpec::Number("lambda_px_per_rad", 10, "lambda: weight of the orientation term of eq. 2, px per radian", 0, 1000),
      ParamSpec::Number("alpha", 4.5, "alpha: a detection when E < alpha", 0, 1000),
      ParamSpec::Int("ice_iterations", 5, "iterative closest edgelet iterations", 0, 100),
      ParamSpec::Int("max_entries_per_match", 16, "library entries verified per test constellation", 1, 100000),
      ParamSpec::Int("max_candidate_tries", 8, "cone candidates tried per step of a pursued constellation", 1, 100000),
      ParamSpec::String("explain", "first", "first: a detection's explained edgelets leave every further search (the paper) | best (not in the paper): they only stop new starting pairs, and the detections explaining most test edgelets win at the end"),
      ParamSpec::Number("max_claimed_fraction", 0.3, "explain best: a detection is dropped when more of its explained edgelets belong to a kept one", 0, 1),
      ParamSpec::Bool("explain_pairs", false, "explain best: explained edgelets cannot be either edgelet of a new starting pair (still ICE and path candidates)"),
      ParamSpec::Bool("backtrack", false, "not in the paper: a pair's constellation is completed depth first over the cone candidates (the paper: greedy, the first candidate whose partial descriptor matches is final)"),
      ParamSpec::Number("min_scale", 0.4, "affine maps scaling less than this are rejected", 0.01, 100),
      ParamSpec::Number("max_scale", 2.5, "affine maps scaling more than this are rejected", 0.01, 100),
      ParamSpec::Number("max_anisotropy", 1.8, "affine maps with a larger singular-value ratio are rejected", 1, 100),
      ParamSpec::Number("min_matched_fraction", 0.5, "view edgelets with a correspondence, at least this fraction", 0, 1),
      ParamSpec::Int("min_matched", 10, "view edgelets with a correspondence, at least this many", 0, 100000),
      ParamSpec::Number("nms_iou", 0.5, "same-object boxes overlapping more: the costlier goes", 0, 1),
      // Anytime.
      ParamSpec::Number("time_budget_ms", 200, "anytime budget per image, ms (0: search everything)", 0, 1e9),
      ParamSpec::String("budget_clock", "wall",
                        "wall: the budget is wall-clock time from the start of Detect (the paper) | work: a "
                        "deterministic count of search work units, work_units_per_ms per ms (machine-independent)"),
      ParamSpec::Number("work_units_per_ms", 6000, "budget_clock work: work units per millisecond (measured on the 2-core test machine)", 1, 1e9),
      // Depth (IV-D).
      ParamSpec::Bool("background_subtraction", false, "search only the foreground regions of depth background subtraction (one empty frame per scene)"),
      ParamSpec::Number("bg_threshold_m", 0.015, "foreground: nearer than the background by this (plus 1 % of depth), metres", 0, 10),
      ParamSpec::Int("region_margin_px", 12, "search regions grow by this, pixels", 0, 1000),
      ParamSpec::Int("min_region_px", 150, "smaller foreground components are ignored, pixels", 0, 1e9),
      ParamSpec::Bool("pose_from_depth", true, "6D pose from the scene depth under the detection (else from the affine scale)"),
      ParamSpec::Int("icp_iterations", 30, "not in the paper: ICP of the view's points onto the scene depth after placement (0: off)", 0, 1000),
      ParamSpec::Number("icp_max_distance_m", 0.02, "ICP correspondence distance, metres", 0.001, 1),
      ParamSpec::Int("seed", 0, "seed of the pair order (combined with scene and image ids)", 0, 9.0e15),
      ParamSpec::String("only_objects", "",
                        "comma-separated object ids: train (and search) only these of the library's targets (library-size "
                        "experiments); empty: all"),
      ParamSpec::Bool("cache", true, "keep the training views' edgelets under TrainingRenderer::CachePath"),
      ParamSpec::Int("threads", 0, "training threads (0 = all cores); results do not depend on it", 0, 1024),
  };
  return specs;
}

namespace {

void Require(bool ok, const std::string& key, const std::string& constraint, const std::string& got) {
  if (!ok) throw std::invalid_argument("detector 'edgelets': parameter '" + key + "': " + constraint + " (got " + got + ")");
}

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

double Since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// CPU seconds of the calling thread (load-independent, for calibrating work units).
double ThreadCpuS() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

struct CallStats {
  int edgelets = 0, searched = 0, regions = 0, detections = 0;
  edgelets::SearchStats search;
  long long work = 0;
  double extract_s = 0, search_s = 0, pose_s = 0, total_s = 0;
  double cpu_extract_s = 0, cpu_search_s = 0;
};

double Iou(const std::array<double, 4>& a, const std::array<double, 4>& b) {
  const double x0 = std::max(a[0], b[0]), y0 = std::max(a[1], b[1]);
  const double x1 = std::min(a[0] + a[2], b[0] + b[2]), y1 = std::min(a[1] + a[3], b[1] + b[3]);
  const double inter = std::max(0.0, x1 - x0) * std::max(0.0, y1 - y0);
  const double uni = a[2] * a[3] + b[2] * b[3] - inter;
  return uni > 0 ? inter / uni : 0;
}

}  // namespace

struct EdgeletsDetector::Impl {
  edgelets::TrainOptions train;
  edgelets::EdgeletOptions test_edgelets;  // train.edgelets, min_contrast always applied
  edgelets::SearchOptions search;
  edgelets::RegionOptions regions;
  edgelets::PlacementOptions placement;
  edgelets::EdgeletModel model;
  double budget_ms = 200, work_per_ms = 6000, nms_iou = 0.5;
  bool wall = true, background = false, pose_from_depth = true;
  std::uint64_t seed = 0;
  std::map<int, cv::Mat> backgrounds;  // scene id -> background depth
  double train_s = 0;
  bool loaded_from_cache = false;
  mutable std::mutex mutex;
  mutable std::map<std::pair<int, int>, CallStats> calls;

  Detections Run(const Capture& capture, CallStats* st) const;
  std::vector<char> SearchMask(const Capture& capture, const std::vector<edgelets::Edgelet>& e, CallStats* st) const;
  Detection ToDetection(const edgelets::Hit& hit, const SensorImage& image, bool refine) const;
};

EdgeletsDetector::EdgeletsDetector(DetectorParams params) : params_(std::move(params)), impl_(std::make_unique<Impl>()) {
  const DetectorParams& p = params_;
  Impl& m = *impl_;
  const std::string clock = p.String("budget_clock");
  Require(clock == "wall" || clock == "work", "budget_clock", "must be wall or work", "'" + clock + "'");
  const std::string explain = p.String("explain");
  Require(explain == "first" || explain == "best", "explain", "must be first or best", "'" + explain + "'");
  Require(p.Number("max_link_px") > p.Number("min_link_px"), "max_link_px", "must exceed min_link_px",
          Num(p.Number("max_link_px")));
  Require(p.Number("max_scale") > p.Number("min_scale"), "max_scale", "must exceed min_scale", Num(p.Number("max_scale")));
  Require(p.Int("paths") <= p.Int("random_paths"), "paths", "cannot exceed random_paths", std::to_string(p.Int("paths")));
  for (char ch : p.String("only_objects"))
    Require(std::isdigit(static_cast<unsigned char>(ch)) || ch == ',' || ch == ' ', "only_objects",
            "must be comma-separated integers", "'" + p.String("only_objects") + "'");
  m.train.views = static_cast<int>(p.Int("views"));
  m.train.view_radius_m = p.Number("view_radius_m");
  m.train.edgelets.max_length_px = p.Number("edgelet_length_px");
  m.train.edgelets.min_segment_px = p.Number("min_segment_px");
  m.train.edgelets.lsd_scale = p.Number("lsd_scale");
  m.test_edgelets = m.train.edgelets;
  m.train.edgelets.mask_silhouette = p.Bool("silhouette_from_mask");
  m.test_edgelets.min_contrast = p.Number("min_contrast");
  m.train.edgelets.min_contrast = p.Bool("contrast_in_training") ? p.Number("min_contrast") : 0.0;
  m.train.n = static_cast<int>(p.Int("n_edgelets"));
  m.train.paths = static_cast<int>(p.Int("paths"));
  m.train.random_paths = static_cast<int>(p.Int("random_paths"));
  m.train.eps_rad = p.Number("epsilon") * 2 * kPi;
  m.train.min_turn_rad = p.Number("min_turn_deg") * kPi / 180;
  m.train.path_seed = static_cast<std::uint64_t>(p.Int("path_seed"));
  m.train.max_per_start = static_cast<int>(p.Int("max_per_start"));
  m.train.tolerance.phi_rad = p.Number("phi_tolerance") * 2 * kPi;
  m.train.tolerance.delta = p.Number("delta_tolerance");
  m.train.min_link_px = m.search.min_link_px = p.Number("min_link_px");
  m.train.max_link_px = m.search.max_link_px = p.Number("max_link_px");
  m.train.threads = static_cast<int>(p.Int("threads"));
  m.search.eps_rad = m.train.eps_rad;
  m.search.beta_px = p.Number("beta_px");
  m.search.lambda_px_per_rad = p.Number("lambda_px_per_rad");
  m.search.alpha = p.Number("alpha");
  m.search.ice_iterations = static_cast<int>(p.Int("ice_iterations"));
  m.search.max_entries_per_match = static_cast<int>(p.Int("max_entries_per_match"));
  m.search.max_candidate_tries = static_cast<int>(p.Int("max_candidate_tries"));
  m.search.backtrack = p.Bool("backtrack");
  m.search.explain_best = p.String("explain") == "best";
  m.search.max_claimed_fraction = p.Number("max_claimed_fraction");
  m.search.explain_pairs = p.Bool("explain_pairs");
  m.search.min_scale = p.Number("min_scale");
  m.search.max_scale = p.Number("max_scale");
  m.search.max_anisotropy = p.Number("max_anisotropy");
  m.search.min_matched_fraction = p.Number("min_matched_fraction");
  m.search.min_matched = static_cast<int>(p.Int("min_matched"));
  m.nms_iou = p.Number("nms_iou");
  m.budget_ms = p.Number("time_budget_ms");
  m.wall = clock == "wall";
  m.work_per_ms = p.Number("work_units_per_ms");
  m.background = p.Bool("background_subtraction");
  m.regions.min_diff_m = p.Number("bg_threshold_m");
  m.regions.margin_px = static_cast<int>(p.Int("region_margin_px"));
  m.regions.min_area_px = static_cast<int>(p.Int("min_region_px"));
  m.pose_from_depth = p.Bool("pose_from_depth");
  m.placement.icp_iterations = static_cast<int>(p.Int("icp_iterations"));
  m.placement.icp_max_distance_m = p.Number("icp_max_distance_m");
  m.seed = static_cast<std::uint64_t>(p.Int("seed"));
}

EdgeletsDetector::~EdgeletsDetector() = default;

std::string EdgeletsDetector::Description() const {
  return "paper 000 edgelet constellations: LSD edgelets, fixed paths, hash libraries, affine + ICE, anytime";
}

namespace {

// The library's ids, restricted to the comma-separated list `only` (empty: all).
std::vector<int> TrainIds(const ModelLibrary& library, const std::string& only) {
  std::vector<int> ids = library.Ids();
  if (only.empty()) return ids;
  std::vector<int> keep;
  std::stringstream ss(only);
  std::string tok;
  while (std::getline(ss, tok, ',')) {
    int id = 0;
    try {
      id = std::stoi(tok);
    } catch (const std::exception&) {
      Require(false, "only_objects", "must be comma-separated integers", "'" + only + "'");
    }
    if (std::find(ids.begin(), ids.end(), id) != ids.end()) keep.push_back(id);
  }
  std::sort(keep.begin(), keep.end());
  keep.erase(std::unique(keep.begin(), keep.end()), keep.end());
  return keep;
}

}  // namespace

void EdgeletsDetector::Train(const ModelLibrary& library, const TrainingRenderer& renderer) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<int> ids = TrainIds(library, params_.String("only_objects"));
  std::string file;
  if (params_.Bool("cache")) {
    // The views depend on these parameters and the renderer's camera only.
    const DetectorParams& p = params_;
    const CameraIntrinsics& k = renderer.Options().intrinsics;
    std::ostringstream key;
    key << "views=" << p.Int("views") << ";radius=" << p.Number("view_radius_m") << ";len=" << p.Number("edgelet_length_px")
        << ";min_seg=" << p.Number("min_segment_px") << ";lsd=" << p.Number("lsd_scale") << ";K=" << k.width << "x" << k.height << "," << k.fx << "," << k.fy << ","
        << k.cx << "," << k.cy << ";format=2";
    if (impl_->train.edgelets.min_contrast > 0) key << ";contrast=" << impl_->train.edgelets.min_contrast;
    if (impl_->train.edgelets.mask_silhouette) key << ";silhouette=mask";
    file = (renderer.CachePath(Name(), key.str(), ids) / "views.bin").string();
  }
  impl_->model = edgelets::TrainEdgeletModel(renderer, ids, impl_->train, file, &impl_->loaded_from_cache);
  impl_->train_s = Since(t0);
}

BackgroundRequest EdgeletsDetector::Background() const { return {impl_->background ? 1 : 0}; }

void EdgeletsDetector::LearnBackground(int scene_id, const std::vector<Capture>& empty_frames) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->backgrounds[scene_id] = edgelets::BackgroundDepth(empty_frames);
}

std::vector<char> EdgeletsDetector::Impl::SearchMask(const Capture& capture, const std::vector<edgelets::Edgelet>& e,
                                                     CallStats* st) const {
  std::vector<char> alive(e.size(), 1);
  if (!background) return alive;
  cv::Mat bg;
  {
    std::lock_guard<std::mutex> lock(mutex);
    auto it = backgrounds.find(capture.SceneId());
    if (it != backgrounds.end()) bg = it->second;
  }
  const cv::Mat& depth = capture.Image(0).depth;
  if (bg.empty() || depth.empty() || bg.size() != depth.size()) return alive;
  const edgelets::ForegroundRegions r = edgelets::FindForegroundRegions(depth, bg, regions);
  st->regions = static_cast<int>(r.boxes.size());
  for (std::size_t i = 0; i < e.size(); ++i) {
    const cv::Point p(static_cast<int>(e[i].x), static_cast<int>(e[i].y));
    bool in = false;
    for (const cv::Rect& b : r.boxes) in |= b.contains(p);
    alive[i] = in;
  }
  return alive;
}

Detection EdgeletsDetector::Impl::ToDetection(const edgelets::Hit& hit, const SensorImage& image, bool refine) const {
  const edgelets::ViewModel& view = model.views[hit.view];
  const edgelets::ViewPose& vp = model.poses[hit.view];
  Detection d;
  d.obj_id = view.obj_id;
  d.score = 1.0 - hit.cost / std::max(1e-9, search.alpha);
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  for (const Eigen::Vector2d& o : view.outline) {
    const Eigen::Vector2d q = hit.affine.leftCols<2>() * o + hit.affine.col(2);
    x0 = std::min(x0, q.x()), y0 = std::min(y0, q.y()), x1 = std::max(x1, q.x()), y1 = std::max(y1, q.y());
  }
  if (x1 >= x0) d.box = std::array<double, 4>{x0, y0, x1 - x0 + 1, y1 - y0 + 1};
  std::optional<Eigen::Isometry3d> pose;
  if (pose_from_depth) pose = edgelets::PlaceInDepth(vp, hit.affine, image.depth, image.intrinsics, placement);
  if (refine && pose && d.box) pose = edgelets::RefineByIcp(vp, *pose, image.depth, image.intrinsics, *d.box, placement);
  if (!pose) pose = edgelets::PlaceByScale(vp, hit.affine, image.intrinsics);
  d.cam_from_obj = pose;
  d.world_position = image.world_from_cam * (*pose * vp.centre_in_obj);
  d.sensor = image.camera;
  d.time_s = hit.found_s;
  return d;
}

Detections EdgeletsDetector::Impl::Run(const Capture& capture, CallStats* st) const {
  const auto t0 = std::chrono::steady_clock::now();
  Detections out;
  const SensorImage& image = capture.Image(0);
  if (image.color.empty()) return out;
  edgelets::Budget budget;
  budget.start = t0;
  budget.wall = wall;
  if (budget_ms > 0) {
    budget.deadline = t0 + std::chrono::microseconds(static_cast<long long>(budget_ms * 1000));
    budget.work_limit = static_cast<long long>(budget_ms * work_per_ms);
  }
  const double cpu0 = ThreadCpuS();
  cv::Mat gray;
  cv::cvtColor(image.color, gray, cv::COLOR_BGR2GRAY);
  const std::vector<edgelets::Edgelet> e = edgelets::ExtractEdgelets(gray, test_edgelets);
  std::vector<char> alive = SearchMask(capture, e, st);
  st->edgelets = static_cast<int>(e.size());
  st->searched = static_cast<int>(std::count(alive.begin(), alive.end(), 1));
  st->extract_s = Since(t0);
  const double cpu1 = ThreadCpuS();
  st->cpu_extract_s = cpu1 - cpu0;
  const auto t1 = std::chrono::steady_clock::now();
  const std::uint64_t key = HashKey({seed, static_cast<std::uint64_t>(capture.SceneId()), static_cast<std::uint64_t>(capture.ImId())});
  std::vector<edgelets::Hit> hits = edgelets::Search(e, &alive, model.libraries, model.views, search, key, &budget, &st->search);
  st->work = budget.work;
  st->search_s = Since(t1);
  st->cpu_search_s = ThreadCpuS() - cpu1;
  const auto t2 = std::chrono::steady_clock::now();
  std::stable_sort(hits.begin(), hits.end(), [](const edgelets::Hit& a, const edgelets::Hit& b) { return a.cost < b.cost; });
  for (const edgelets::Hit& h : hits) {
    // Anytime: on the wall clock, once the budget is spent the poses go unrefined.
    const bool refine = !wall || budget_ms <= 0 || std::chrono::steady_clock::now() < budget.deadline;
    Detection d = ToDetection(h, image, refine);
    bool dup = false;
    for (const Detection& k : out.detections)
      dup |= k.obj_id == d.obj_id && d.box && k.box && Iou(*d.box, *k.box) > nms_iou;
    if (!dup) out.detections.push_back(std::move(d));
  }
  out.stopped_at_budget = st->search.stopped_at_budget;
  st->detections = static_cast<int>(out.detections.size());
  st->pose_s = Since(t2);
  st->total_s = Since(t0);
  return out;
}

Detections EdgeletsDetector::Detect(const Capture& capture) const {
  CallStats st;
  Detections d = impl_->Run(capture, &st);
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->calls[{capture.SceneId(), capture.ImId()}] = st;
  return d;
}

std::string EdgeletsDetector::StatisticsJson() const {
  const Impl& m = *impl_;
  nlohmann::json tr;
  long long entries = 0, edgelets = 0;
  for (const auto& lib : m.model.libraries) entries += static_cast<long long>(lib.Size());
  for (const auto& v : m.model.views) edgelets += static_cast<long long>(v.edgelets.size());
  const double nv = std::max<double>(1, m.model.views.size());
  tr = {{"views", m.model.views.size()}, {"mean_edgelets_per_view", edgelets / nv},
        {"library_entries", entries}, {"paths", m.model.libraries.size()},
        {"best_path_constellations", m.model.ranking.empty() ? 0 : m.model.ranking[0].constellations},
        {"time_render_s", m.model.seconds_render}, {"time_edgelets_s", m.model.seconds_edgelets},
        {"time_paths_s", m.model.seconds_paths}, {"time_libraries_s", m.model.seconds_libraries},
        {"time_total_s", m.train_s}, {"loaded_from_cache", m.loaded_from_cache ? 1 : 0}};
  std::lock_guard<std::mutex> lock(m.mutex);
  const double n = std::max<double>(1, m.calls.size());
  double sum[14] = {0};
  std::vector<double> totals;
  for (const auto& [k, c] : m.calls) {
    const double v[14] = {double(c.edgelets), double(c.searched), double(c.regions), double(c.search.pairs),
                          double(c.search.constellations), double(c.search.verifications), double(c.detections),
                          c.search.stopped_at_budget ? 1.0 : 0.0, c.extract_s, c.search_s, c.pose_s, double(c.work),
                          c.cpu_extract_s, c.cpu_search_s};
    for (int i = 0; i < 14; ++i) sum[i] += v[i];
    totals.push_back(c.total_s);
  }
  std::sort(totals.begin(), totals.end());
  nlohmann::json de = {{"images", m.calls.size()}, {"mean_edgelets", sum[0] / n}, {"mean_searched_edgelets", sum[1] / n},
                       {"mean_regions", sum[2] / n}, {"mean_pairs", sum[3] / n}, {"mean_constellations", sum[4] / n},
                       {"mean_verifications", sum[5] / n}, {"mean_detections", sum[6] / n},
                       {"stopped_at_budget_fraction", sum[7] / n}, {"mean_time_extract_s", sum[8] / n},
                       {"mean_time_search_s", sum[9] / n}, {"mean_time_pose_s", sum[10] / n},
                       {"mean_work_units", sum[11] / n}, {"mean_cpu_extract_s", sum[12] / n},
                       {"mean_cpu_search_s", sum[13] / n},
                       {"median_time_total_s", totals.empty() ? 0.0 : totals[totals.size() / 2]}};
  return nlohmann::json{{"training", tr}, {"detection", de}}.dump();
}

}  // namespace testbed
