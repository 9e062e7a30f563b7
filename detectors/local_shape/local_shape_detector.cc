#include "detectors/local_shape/local_shape_detector.h"

#include <chrono>
#include <map>
#include <set>
#include <tuple>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <sstream>
#include <stdexcept>

#include "core/parallel.h"
#include "core/random.h"
#include "detectors/local_shape/matching.h"
#include "detectors/local_shape/matching_benchmark.h"
#include "detectors/local_shape/pipeline.h"
#include "models/shape_catalogue.h"

namespace testbed {

using local_shape::Descriptor;
using local_shape::ModelData;
using local_shape::PipelineOptions;

const std::vector<ParamSpec>& LocalShapeParamSpecs() {
  static const std::vector<ParamSpec> specs = {
      ParamSpec::String("descriptor", "rops", "si | 3dsc | fpfh | usc | shot | rops (PCL; paper 002's radius multipliers)"),
      ParamSpec::Number("resolution_m", 0.002, "mesh resolution scaled by the descriptor's radius multiplier, metres", 1e-4, 0.05),
      ParamSpec::Number("model_resolution_m", 0.003, "longest model mesh edge after subdivision, metres (mean edge then ~ the scene mesh resolution)", 1e-4, 0.05),
      ParamSpec::Int("model_views", 42, "view-sphere renders that find the model's visible surface (the paper's 360-degree scan); 0 keeps every face", 0, 10000),
      ParamSpec::Int("model_seeds", 1000, "voxel-grid seeds per model (paper: about 1000)", 10, 100000),
      ParamSpec::Number("scene_seed_factor", 0.5, "scene seed voxel = factor x the models' median seed voxel (paper: doubled target resolution)", 0.05, 4),
      ParamSpec::Int("scene_stride_px", 1, "depth pixel stride of the scene mesh (1: a 640 x 480 view is already coarser than the paper's 0.25-decimated 9.1 MP scan; 2 = a 0.25 decimation of it)", 1, 16),
      ParamSpec::Number("max_edge_factor", 4, "scene mesh: drop triangles with an edge longer than factor x the median edge", 1, 100),
      ParamSpec::Number("table_margin_m", 0.004, "drop scene points below this world height (support plane at z = 0); 0 keeps them", 0, 0.1),
      ParamSpec::Int("flann_trees", 4, "FLANN randomized k-d trees (paper: 4)", 1, 64),
      ParamSpec::Int("flann_checks", 512, "FLANN search checks (paper: 512)", 1, 1000000),
      ParamSpec::Number("top_fraction", 0.1, "RANSAC samples from the best fraction of correspondences (paper: 10 %)", 0.001, 1),
      ParamSpec::Int("ransac_iterations", 5000, "RANSAC hypotheses per object", 1, 10000000),
      ParamSpec::Number("inlier_threshold_m", 0.005, "RANSAC inlier distance, metres", 1e-4, 0.1),
      ParamSpec::Number("min_inlier_fraction", 0.01, "accept a pose with at least this fraction of the model's seeds as inliers (paper: 1 %)", 0, 1),
      ParamSpec::Int("icp_iterations", 150, "ICP iterations on the seeds (paper: 150)", 0, 100000),
      ParamSpec::Number("icp_max_distance_m", 0.005, "ICP correspondence distance, metres", 1e-4, 0.1),
      ParamSpec::Bool("remove_detected", false, "remove each detected object's scene seeds before the next model (paper's second experiment)"),
      ParamSpec::Bool("cache", true, "load / store each model's seeds and descriptors under CacheRoot()/local_shape/SHA-1(model, descriptor, model parameters)"),
      ParamSpec::Int("seed", 0, "random seed (RANSAC, FLANN trees)"),
      ParamSpec::Int("threads", 0, "threads per Detect / Train (0 = all cores); results do not depend on it", 0, 1024),
  };
  return specs;
}

namespace {

PipelineOptions OptionsFrom(const DetectorParams& p) {
  PipelineOptions o;
  try {
    o.descriptor = local_shape::ParseDescriptor(p.String("descriptor"));
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("detector 'local-shape': parameter 'descriptor': " + std::string(e.what()));
  }
  o.resolution_m = p.Number("resolution_m");
  o.model_resolution_m = p.Number("model_resolution_m");
  o.model_seeds = static_cast<int>(p.Int("model_seeds"));
  o.model_views = static_cast<int>(p.Int("model_views"));
  o.scene_seed_factor = p.Number("scene_seed_factor");
  o.scene.stride_px = static_cast<int>(p.Int("scene_stride_px"));
  o.scene.max_edge_factor = p.Number("max_edge_factor");
  o.scene.table_margin_m = p.Number("table_margin_m");
  o.flann_trees = static_cast<int>(p.Int("flann_trees"));
  o.flann_checks = static_cast<int>(p.Int("flann_checks"));
  o.recognition.top_fraction = p.Number("top_fraction");
  o.recognition.ransac_iterations = static_cast<int>(p.Int("ransac_iterations"));
  o.recognition.inlier_threshold_m = p.Number("inlier_threshold_m");
  o.recognition.min_inlier_fraction = p.Number("min_inlier_fraction");
  o.recognition.icp_iterations = static_cast<int>(p.Int("icp_iterations"));
  o.recognition.icp_max_distance_m = p.Number("icp_max_distance_m");
  o.remove_detected = p.Bool("remove_detected");
  o.threads = static_cast<int>(p.Int("threads"));
  return o;
}

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Sums of one Detect call's numbers (means are taken over calls).
struct DetectTotals {
  long long calls = 0;
  double scene_points = 0, scene_triangles = 0, scene_seeds = 0, scene_resolution_m = 0, matches = 0,
         accepted = 0, ransac_iterations = 0, models_searched = 0;
  double time_cloud_s = 0, time_mesh_s = 0, time_seeds_s = 0, time_describe_s = 0, time_match_s = 0,
         time_ransac_s = 0, time_icp_s = 0, time_total_s = 0;
};

}  // namespace

struct LocalShapeDetector::Impl {
  PipelineOptions options;
  std::uint64_t seed = 0;
  std::vector<ModelData> models;
  double scene_voxel_m = 0;
  double train_s = 0;
  bool cache = true;
  int loaded_from_cache = 0;
  mutable std::mutex mutex;
  mutable DetectTotals totals;
};

LocalShapeDetector::LocalShapeDetector(DetectorParams params) : params_(std::move(params)), impl_(new Impl) {
  impl_->options = OptionsFrom(params_);
  impl_->seed = static_cast<std::uint64_t>(params_.Int("seed"));
  impl_->cache = params_.Bool("cache");
}

LocalShapeDetector::~LocalShapeDetector() = default;

std::string LocalShapeDetector::Description() const {
  return "paper 002 local shape descriptors (" + local_shape::DescriptorLabel(impl_->options.descriptor) +
         "): scene mesh, voxel seeds, FLANN ratio matching, weighted RANSAC + ICP";
}

void LocalShapeDetector::Train(const ModelLibrary& library, const TrainingRenderer& renderer) {
  const auto t0 = std::chrono::steady_clock::now();
  Impl& m = *impl_;
  const std::vector<int> ids = library.Ids();
  m.models.assign(ids.size(), ModelData());
  PipelineOptions inner = m.options;
  inner.threads = 1;  // parallel over models
  std::vector<int> loaded(ids.size(), 0);
  ParallelFor(ids.size(), m.options.threads, [&](std::size_t i) {
    const auto model = library.Get(ids[i]);
    std::filesystem::path file;
    if (m.cache) {
      file = renderer.CacheRoot() / "local_shape" / local_shape::ModelCacheKey(*model, inner, &renderer) / "model.bin";
      if (local_shape::LoadModelData(file, &m.models[i]) && m.models[i].obj_id == ids[i]) {
        loaded[i] = 1;
        return;
      }
    }
    m.models[i] = local_shape::LearnModel(*model, inner, &renderer);
    if (m.cache) local_shape::SaveModelData(m.models[i], file);
  });
  m.loaded_from_cache = 0;
  for (int l : loaded) m.loaded_from_cache += l;
  std::vector<double> voxels;
  for (const ModelData& md : m.models) voxels.push_back(md.seed_voxel_m);
  m.scene_voxel_m = local_shape::SceneSeedVoxel(m.options, voxels);
  m.train_s = Seconds(t0);
}

Detections LocalShapeDetector::Detect(const Capture& capture) const { return DetectModels(capture, nullptr); }

Detections LocalShapeDetector::DetectModels(const Capture& capture, const std::set<int>* obj_ids) const {
  const auto t0 = std::chrono::steady_clock::now();
  const Impl& m = *impl_;
  Detections out;
  // The models searched, in id order: all, or those named by `obj_ids`.
  std::vector<std::size_t> sel;
  for (std::size_t i = 0; i < m.models.size(); ++i)
    if (!obj_ids || obj_ids->count(m.models[i].obj_id)) sel.push_back(i);
  const SensorImage& image = capture.Image(0);
  const local_shape::SceneData scene = local_shape::DescribeScene(image, m.options, m.scene_voxel_m);
  auto t1 = std::chrono::steady_clock::now();
  const std::uint64_t key = HashKey({m.seed, static_cast<std::uint64_t>(capture.SceneId()),
                                     static_cast<std::uint64_t>(capture.ImId()), 0x10CA15ull});
  const local_shape::ApproxIndex index(scene.descriptors, m.options.flann_trees, key);
  std::vector<std::vector<local_shape::Match>> matches(m.models.size());
  ParallelFor(sel.size(), m.options.threads, [&](std::size_t j) {
    matches[sel[j]] = index.Search(m.models[sel[j]].descriptors, m.options.flann_checks);
  });
  const double time_match_s = Seconds(t1);
  local_shape::SceneSeeds seeds(scene.seed_points);
  std::vector<local_shape::PoseResult> poses(m.models.size());
  auto recognise = [&](std::size_t i) {
    poses[i] = local_shape::RecognizeObject(m.models[i].seed_points, seeds, matches[i], m.options.recognition,
                                            HashKey({key, static_cast<std::uint64_t>(m.models[i].obj_id)}));
  };
  if (m.options.remove_detected) {
    for (std::size_t i : sel) {
      recognise(i);
      if (!poses[i].accepted) continue;
      std::vector<Eigen::Vector3f> placed;
      const Eigen::Isometry3f pose = poses[i].scene_from_model.cast<float>();
      for (const Eigen::Vector3f& p : m.models[i].seed_points) placed.push_back(pose * p);
      seeds.RemoveNear(placed, m.options.recognition.inlier_threshold_m);
    }
  } else {
    ParallelFor(sel.size(), m.options.threads, [&](std::size_t j) { recognise(sel[j]); });
  }
  DetectTotals call;
  call.models_searched = static_cast<double>(sel.size());
  for (std::size_t i : sel) {
    const local_shape::PoseResult& r = poses[i];
    call.matches += static_cast<double>(matches[i].size());
    call.ransac_iterations += r.iterations;
    call.time_ransac_s += r.time_ransac_s;
    call.time_icp_s += r.time_icp_s;
    if (!r.accepted) continue;
    Detection d;
    d.obj_id = m.models[i].obj_id;
    d.score = r.inliers;
    d.cam_from_obj = r.scene_from_model;
    d.sensor = image.camera;
    out.detections.push_back(d);
  }
  call.accepted = static_cast<double>(out.detections.size());
  call.scene_points = static_cast<double>(scene.surface.positions.size());
  call.scene_triangles = static_cast<double>(scene.surface.triangles.size());
  call.scene_seeds = static_cast<double>(scene.seeds.size());
  call.scene_resolution_m = scene.resolution_m;
  call.time_cloud_s = scene.time_cloud_s;
  call.time_mesh_s = scene.time_mesh_s;
  call.time_seeds_s = scene.time_seeds_s;
  call.time_describe_s = scene.time_describe_s;
  call.time_match_s = time_match_s;
  call.time_total_s = Seconds(t0);
  std::lock_guard<std::mutex> lock(m.mutex);
  DetectTotals& t = m.totals;
  ++t.calls;
  t.scene_points += call.scene_points, t.scene_triangles += call.scene_triangles, t.scene_seeds += call.scene_seeds;
  t.scene_resolution_m += call.scene_resolution_m, t.matches += call.matches, t.accepted += call.accepted;
  t.ransac_iterations += call.ransac_iterations, t.models_searched += call.models_searched;
  t.time_cloud_s += call.time_cloud_s, t.time_mesh_s += call.time_mesh_s, t.time_seeds_s += call.time_seeds_s;
  t.time_describe_s += call.time_describe_s, t.time_match_s += call.time_match_s;
  t.time_ransac_s += call.time_ransac_s, t.time_icp_s += call.time_icp_s, t.time_total_s += call.time_total_s;
  return out;
}

std::string LocalShapeDetector::StatisticsJson() const {
  const Impl& m = *impl_;
  std::lock_guard<std::mutex> lock(m.mutex);
  double seeds = 0, voxel = 0, valid = 0;
  for (const ModelData& md : m.models) {
    seeds += static_cast<double>(md.seeds.size());
    voxel += md.seed_voxel_m;
    for (int r = 0; r < md.descriptors.rows; ++r) valid += local_shape::RowIsValid(md.descriptors, r) ? 1 : 0;
  }
  const double nm = std::max<double>(1, static_cast<double>(m.models.size()));
  const DetectTotals& t = m.totals;
  const double n = std::max<double>(1, static_cast<double>(t.calls));
  std::ostringstream s;
  s.precision(9);
  s << "{\"train\": {\"models\": " << m.models.size() << ", \"mean_model_seeds\": " << seeds / nm
    << ", \"mean_valid_descriptors\": " << valid / nm << ", \"mean_model_seed_voxel_m\": " << voxel / nm
    << ", \"scene_seed_voxel_m\": " << m.scene_voxel_m << ", \"radius_m\": " << m.options.RadiusM()
    << ", \"loaded_from_cache\": " << m.loaded_from_cache << ", \"time_train_s\": " << m.train_s << "}, \"detect\": {\"calls\": " << t.calls
    << ", \"mean_scene_points\": " << t.scene_points / n << ", \"mean_scene_triangles\": " << t.scene_triangles / n
    << ", \"mean_scene_seeds\": " << t.scene_seeds / n << ", \"mean_scene_resolution_m\": " << t.scene_resolution_m / n
    << ", \"mean_models_searched\": " << t.models_searched / n << ", \"mean_matches\": " << t.matches / n << ", \"mean_accepted\": " << t.accepted / n
    << ", \"mean_ransac_iterations\": " << t.ransac_iterations / n << ", \"mean_time_cloud_s\": " << t.time_cloud_s / n
    << ", \"mean_time_mesh_s\": " << t.time_mesh_s / n << ", \"mean_time_seeds_s\": " << t.time_seeds_s / n
    << ", \"mean_time_describe_s\": " << t.time_describe_s / n << ", \"mean_time_match_s\": " << t.time_match_s / n
    << ", \"mean_time_ransac_s\": " << t.time_ransac_s / n << ", \"mean_time_icp_s\": " << t.time_icp_s / n
    << ", \"mean_time_total_s\": " << t.time_total_s / n << "}}";
  return s.str();
}

// ---- local-shape-targets: the view's annotated objects as the queries (reference) ----

LocalShapeTargetsDetector::LocalShapeTargetsDetector(DetectorParams params,
                                                     std::shared_ptr<const GroundTruthOracle> oracle)
    : learner_(std::move(params)), oracle_(std::move(oracle)) {
  if (!oracle_) throw std::invalid_argument("detector 'local-shape-targets': needs a ground-truth oracle");
}

LocalShapeTargetsDetector::~LocalShapeTargetsDetector() = default;

std::string LocalShapeTargetsDetector::Description() const {
  return "paper 002 recognition (" + local_shape::DescriptorLabel(learner_.Internals().options.descriptor) + ", " +
         kReferenceNote + ": only which objects are in the view): the view's objects as the query models";
}

void LocalShapeTargetsDetector::Train(const ModelLibrary& library, const TrainingRenderer& renderer) {
  learner_.Train(library, renderer);
}

Detections LocalShapeTargetsDetector::Detect(const Capture& capture) const {
  std::set<int> ids;
  if (const std::vector<OracleInstance>* gts = oracle_->Find(capture.SceneId(), capture.ImId()))
    for (const OracleInstance& g : *gts) ids.insert(g.obj_id);
  return learner_.DetectModels(capture, &ids);
}

// ---- local-shape-matching: the feature-matching benchmark (reference) ----

struct LocalShapeMatchingBenchmark::State {
  std::map<int, std::string> group_of;  // obj_id -> group name ("other" outside the set)
  mutable std::mutex mutex;
  // (scene, image, gt_id) -> that instance's matches: pooled in key order.
  mutable std::map<std::tuple<int, int, int>, local_shape::ObjectMatches> objects;
  mutable double time_s = 0;
};

LocalShapeMatchingBenchmark::LocalShapeMatchingBenchmark(DetectorParams params,
                                                         std::shared_ptr<const GroundTruthOracle> oracle)
    : params_(std::move(params)), oracle_(std::move(oracle)), state_(new State) {
  if (!oracle_) throw std::invalid_argument("detector 'local-shape-matching': needs a ground-truth oracle");
  learner_ = std::make_unique<LocalShapeDetector>(params_);
}

LocalShapeMatchingBenchmark::~LocalShapeMatchingBenchmark() = default;

std::string LocalShapeMatchingBenchmark::Description() const {
  return "paper 002 feature-matching benchmark (" +
         local_shape::DescriptorLabel(learner_->Internals().options.descriptor) + ", " + kReferenceNote +
         "): exact ratio matching against the GT-moved target seeds, PRC and AUC";
}

void LocalShapeMatchingBenchmark::Train(const ModelLibrary& library, const TrainingRenderer& renderer) {
  learner_->Train(library, renderer);
  for (int id : library.Ids()) {
    const std::optional<ShapeGroup> g = PaperShapeGroup(library.Get(id)->name);
    state_->group_of[id] = g ? ShapeGroupName(*g) : "other";
  }
}

Detections LocalShapeMatchingBenchmark::Detect(const Capture& capture) const {
  const auto t0 = std::chrono::steady_clock::now();
  const LocalShapeDetector::Impl& m = learner_->Internals();
  const std::vector<OracleInstance>* gts = oracle_->Find(capture.SceneId(), capture.ImId());
  if (!gts || gts->empty()) return {};
  const Mesh mesh = local_shape::SceneMesh(capture.Image(0), m.options);
  std::vector<const ModelData*> models;
  std::vector<Eigen::Isometry3d> poses;
  std::vector<int> gt_ids;
  for (const OracleInstance& g : *gts) {
    for (const ModelData& md : m.models) {
      if (md.obj_id != g.obj_id) continue;
      models.push_back(&md), poses.push_back(g.cam_from_obj), gt_ids.push_back(g.gt_id);
    }
  }
  std::vector<local_shape::ObjectMatches> matched = local_shape::MatchObjectsWithGt(models, mesh, poses, m.options, {});
  std::vector<std::pair<int, local_shape::ObjectMatches>> found;
  for (size_t k = 0; k < matched.size(); ++k) found.emplace_back(gt_ids[k], std::move(matched[k]));
  std::lock_guard<std::mutex> lock(state_->mutex);
  for (auto& [gt_id, om] : found) state_->objects[{capture.SceneId(), capture.ImId(), gt_id}] = std::move(om);
  state_->time_s += Seconds(t0);
  return {};
}

namespace {

struct Pool {
  std::vector<local_shape::ScoredMatch> matches;
  int possible = 0, objects = 0;
  double occlusion = 0, clutter = 0;
};

std::string PrcJson(const Pool& p) {
  const local_shape::Prc prc = local_shape::ComputePrc(p.matches, p.possible);
  std::ostringstream s;
  s.precision(9);
  const double n = std::max(1, p.objects);
  s << "{\"objects\": " << p.objects << ", \"matches\": " << prc.matches << ", \"possible\": " << prc.possible
    << ", \"correct\": " << prc.correct << ", \"auc\": " << prc.auc
    << ", \"precision_top_1pct\": " << prc.PrecisionAtTop(0.01)
    << ", \"precision\": " << (prc.matches > 0 ? static_cast<double>(prc.correct) / prc.matches : 0.0)
    << ", \"recall\": " << (prc.possible > 0 ? static_cast<double>(prc.correct) / prc.possible : 0.0)
    << ", \"mean_occlusion\": " << p.occlusion / n << ", \"mean_clutter\": " << p.clutter / n << ", \"prc\": {";
  // The curve at fixed 1 - precision levels: the highest recall reached at or below it.
  const int levels[] = {50, 60, 70, 80, 85, 90, 95, 98, 100};
  for (size_t k = 0; k < std::size(levels); ++k) {
    double best = 0;
    for (const local_shape::PrcPoint& c : prc.curve)
      if (c.one_minus_precision <= levels[k] / 100.0 + 1e-12) best = std::max(best, c.recall);
    char key[32];
    std::snprintf(key, sizeof key, "recall_at_1mp_%03d", levels[k]);
    s << (k ? ", " : "") << "\"" << key << "\": " << best;
  }
  s << "}}";
  return s.str();
}

}  // namespace

std::string LocalShapeMatchingBenchmark::StatisticsJson() const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  Pool all;
  std::map<std::string, Pool> groups;
  for (const auto& [key, om] : state_->objects) {
    const auto it = state_->group_of.find(om.obj_id);
    Pool* pools[2] = {&all, &groups[it == state_->group_of.end() ? "other" : it->second]};
    for (Pool* p : pools) {
      p->matches.insert(p->matches.end(), om.scored.begin(), om.scored.end());
      p->possible += om.possible;
      ++p->objects;
      p->occlusion += om.occlusion;
      p->clutter += om.clutter;
    }
  }
  std::string prc = PrcJson(all);
  prc.pop_back();  // the closing brace: groups go inside
  std::ostringstream s;
  s << "{\"matching\": " << prc << ", \"groups\": {";
  bool first = true;
  for (const auto& [name, pool] : groups) {
    s << (first ? "" : ", ") << "\"" << name << "\": " << PrcJson(pool);
    first = false;
  }
  s << "}, \"time_detect_s\": " << state_->time_s << "}, \"learner\": " << learner_->StatisticsJson() << "}";
  return s.str();
}

}  // namespace testbed
