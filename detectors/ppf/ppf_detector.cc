#include "detectors/ppf/ppf_detector.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <limits>
#include <mutex>
#include <sstream>
#include <stdexcept>

#include <opencv2/core.hpp>
#include <opencv2/surface_matching.hpp>
#include <opencv2/surface_matching/ppf_helpers.hpp>

#include "core/parallel.h"
#include "core/sha1.h"
#include "detectors/ppf/ppf_model.h"
#include "detectors/ppf/ppf_verify.h"
#include "sim/depth_cloud.h"

namespace testbed {

namespace {

std::vector<ParamSpec> CommonSpecs() {
  std::vector<ParamSpec> s = {
      ParamSpec::Number("sampling_rel", 0.05, "model (and scene) sampling step / model diameter (Drost: 0.05)", 0.01, 0.5),
      ParamSpec::Number("distance_rel", 0.05, "feature distance step / model diameter (Drost: 0.05)", 0.01, 0.5),
      ParamSpec::Int("num_angles", 30, "angle bins over 2 pi for the features and alpha (Drost: 30 = 12 deg)", 4, 32),
      ParamSpec::Int("scene_stride_px", 2, "depth pixel stride of the scene cloud", 1, 16),
      ParamSpec::Number("table_margin_m", 0.005, "drop scene points below this world height (support plane z = 0); 0 keeps them", 0, 0.1),
      ParamSpec::Number("cluster_distance_rel", 0.1, "pose clustering translation threshold / diameter (Drost: 0.1)", 0.001, 1),
      ParamSpec::Number("cluster_angle_deg", 12, "pose clustering rotation threshold, degrees (Drost: the angle step)", 0.1, 180),
      ParamSpec::Int("clusters", 20, "best pose clusters per object that are re-scored", 1, 10000),
  };
  for (ParamSpec& v : ppf::VerifyParamSpecs()) s.push_back(std::move(v));
  s.push_back(ParamSpec::Int("threads", 0, "threads per Detect / Train (0 = all cores); results do not depend on it", 0, 1024));
  return s;
}

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string Fingerprint(const Model& model) {
  std::string s = "model " + std::to_string(model.id) + " " + model.name + "\n";
  auto raw = [&s](const auto& v) {
    s.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(v[0]));
  };
  raw(model.mesh.positions);
  raw(model.mesh.normals);
  raw(model.mesh.triangles);
  return s;
}

struct DetectTotals {
  long long calls = 0;
  double scene_points = 0, sampled_points = 0, reference_points = 0, votes = 0, clusters = 0, icp_runs = 0,
         icp_residual = 0, icp_converged = 0, detections = 0;
  double time_cloud_s = 0, time_sample_s = 0, time_vote_s = 0, time_cluster_s = 0, time_rescore_s = 0,
         time_icp_s = 0, time_total_s = 0;
};

}  // namespace

namespace ppf {

SceneCloud PrepareScene(const SensorImage& image, int stride, double table_margin_m) {
  SceneCloud s;
  s.intrinsics = image.intrinsics;
  const OrganizedCloud cloud = DepthToCloud(image);
  s.normal_image = cloud.normals;
  s.depth.assign(static_cast<std::size_t>(cloud.width) * cloud.height, 0.f);
  const Eigen::Isometry3f wfc = image.world_from_cam.cast<float>();
  s.support_m = table_margin_m;
  if (table_margin_m > 0) s.height.assign(s.depth.size(), std::numeric_limits<float>::infinity());
  for (int v = 0; v < cloud.height; ++v)
    for (int u = 0; u < cloud.width; ++u) {
      if (!cloud.Valid(u, v)) continue;
      s.depth[cloud.Index(u, v)] = cloud.Point(u, v).z();
      if (table_margin_m > 0) s.height[cloud.Index(u, v)] = (wfc * cloud.Point(u, v)).z();
    }
  for (int v = 0; v < cloud.height; v += stride) {
    for (int u = 0; u < cloud.width; u += stride) {
      if (!cloud.Valid(u, v) || std::isnan(cloud.Normal(u, v).x())) continue;
      const Eigen::Vector3f& p = cloud.Point(u, v);
      if (table_margin_m > 0 && (wfc * p).z() < table_margin_m) continue;
      s.points.push_back(p);
      s.normals.push_back(cloud.Normal(u, v));
    }
  }
  return s;
}

namespace {

cv::Mat ToMat(const std::vector<Eigen::Vector3f>& p, const std::vector<Eigen::Vector3f>& n) {
  cv::Mat m(static_cast<int>(p.size()), 6, CV_32F);
  for (int i = 0; i < m.rows; ++i) {
    float* row = m.ptr<float>(i);
    for (int k = 0; k < 3; ++k) row[k] = p[i][k], row[3 + k] = n[i][k];
  }
  return m;
}

Eigen::Isometry3d FromMatx(const cv::Matx44d& m) {
  Eigen::Matrix4d e;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) e(r, c) = m(r, c);
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  // Nearest rotation (OpenCV's clustering averages unnormalised quaternions; ICP too
  // accumulates drift): the SVD projection onto SO(3).
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(e.topLeftCorner<3, 3>(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
  if (R.determinant() < 0) {
    Eigen::Matrix3d U = svd.matrixU();
    U.col(2) *= -1;
    R = U * svd.matrixV().transpose();
  }
  out.linear() = R;
  out.translation() = e.topRightCorner<3, 1>();
  return out;
}

}  // namespace

// ICP of the model's camera-facing points at `start` onto the scene points near it.
bool RefineIcp(const ppf::PpfModel& m, const SceneCloud& scene, const Eigen::Isometry3d& start,
               const VerifyOptions& o, Eigen::Isometry3d* refined, double* residual) {
  std::vector<Eigen::Vector3f> mp, mn, sp, sn;
  ppf::FacingPoints(m, start, &mp, &mn);
  Eigen::Vector3f mean = Eigen::Vector3f::Zero();
  for (const Eigen::Vector3f& p : mp) mean += p;
  if (mp.size() < 6) return false;
  mean /= static_cast<float>(mp.size());
  const float r2 = static_cast<float>(std::pow(0.75 * m.diameter_m, 2));
  for (std::size_t i = 0; i < scene.points.size(); ++i) {
    if ((scene.points[i] - mean).squaredNorm() > r2) continue;
    sp.push_back(scene.points[i]);
    sn.push_back(scene.normals[i]);
  }
  if (sp.size() < 6) return false;
  cv::ppf_match_3d::ICP icp(o.icp_iterations, static_cast<float>(o.icp_tolerance), 2.5f, o.icp_levels);
  cv::Matx44d pose;
  if (icp.registerModelToScene(ToMat(mp, mn), ToMat(sp, sn), *residual, pose) != 0) return false;
  *refined = FromMatx(pose) * start;
  return true;
}

// Re-scores the hypotheses, refines the best by ICP, keeps the separated top_n that
// pass the threshold, best first.
std::vector<ParamSpec> VerifyParamSpecs() {
  return {
      ParamSpec::Int("icp_candidates", 3, "best re-scored hypotheses per object refined by ICP (0: no ICP)", 0, 1000),
      ParamSpec::Int("icp_iterations", 50, "OpenCV ICP iterations per level", 1, 10000),
      ParamSpec::Int("icp_levels", 3, "OpenCV ICP pyramid levels (issue 16: 8 levels diverge, 3 converge)", 1, 10),
      ParamSpec::Number("icp_tolerance", 0.005, "OpenCV ICP relative residual change that stops it", 1e-6, 1),
      ParamSpec::Number("rescore_tau_rel", 0.03, "re-scoring: depth agreement threshold / diameter", 0.001, 1),
      ParamSpec::Number("rescore_normal_deg", 25, "re-scoring: an inlier's observed normal within this angle of the model's, degrees", 0, 180),
      ParamSpec::Bool("rescore_boundary", true, "re-scoring: times the fraction of the silhouette where the observed surface steps back (a face laid onto a larger surface has no depth edge; not in Vidal 2018)"),
      ParamSpec::Number("score_threshold", 0.45, "keep poses whose score (inliers - violations) / facing points is at least this", -1, 1),
      ParamSpec::Int("top_n", 1, "poses per object at most (separated by half a diameter)", 1, 100),
  };
}

VerifyOptions VerifyOptionsFrom(const DetectorParams& p, int clusters) {
  VerifyOptions o;
  o.clusters = clusters;
  o.icp_candidates = static_cast<int>(p.Int("icp_candidates"));
  o.icp_iterations = static_cast<int>(p.Int("icp_iterations"));
  o.icp_levels = static_cast<int>(p.Int("icp_levels"));
  o.icp_tolerance = p.Number("icp_tolerance");
  o.tau_rel = p.Number("rescore_tau_rel");
  o.score_threshold = p.Number("score_threshold");
  o.max_normal_deg = p.Number("rescore_normal_deg");
  o.top_n = static_cast<int>(p.Int("top_n"));
  o.boundary = p.Bool("rescore_boundary");
  return o;
}

std::vector<Verified> Verify(const ppf::PpfModel& m, const std::vector<Eigen::Isometry3d>& hyps,
                             const SceneCloud& scene, const VerifyOptions& o, VerifyStats* st) {
  const double tau = o.tau_rel * m.diameter_m;
  auto t0 = std::chrono::steady_clock::now();
  std::vector<Verified> v;
  for (std::size_t i = 0; i < hyps.size() && static_cast<int>(i) < o.clusters; ++i)
    v.push_back({hyps[i], ppf::Rescore(m, hyps[i], scene.depth, scene.normal_image, scene.intrinsics, tau, o.max_normal_deg, scene.height, scene.support_m, o.boundary)});
  auto by_score = [](const Verified& a, const Verified& b) { return a.rescore.score > b.rescore.score; };
  std::stable_sort(v.begin(), v.end(), by_score);
  st->time_rescore_s += Seconds(t0);
  t0 = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < v.size() && static_cast<int>(i) < o.icp_candidates; ++i) {
    Eigen::Isometry3d refined;
    double residual = 0;
    if (!RefineIcp(m, scene, v[i].cam_from_obj, o, &refined, &residual)) continue;
    ++st->icp_runs;
    if (std::isfinite(residual) && residual < 1) st->icp_residual += residual, ++st->icp_converged;
    const ppf::RescoreResult r = ppf::Rescore(m, refined, scene.depth, scene.normal_image, scene.intrinsics, tau, o.max_normal_deg, scene.height, scene.support_m, o.boundary);
    if (r.score >= v[i].rescore.score) v[i] = {refined, r};
  }
  st->time_icp_s += Seconds(t0);
  std::stable_sort(v.begin(), v.end(), by_score);
  std::vector<Verified> out;
  for (const Verified& c : v) {
    if (c.rescore.score < o.score_threshold || static_cast<int>(out.size()) >= o.top_n) break;
    bool apart = true;
    for (const Verified& k : out)
      if ((k.cam_from_obj.translation() - c.cam_from_obj.translation()).norm() < 0.5 * m.diameter_m) apart = false;
    if (apart) out.push_back(c);
  }
  return out;
}

}  // namespace ppf

using ppf::FromMatx;
using ppf::SceneCloud;
using ppf::ToMat;
using ppf::Verified;
using ppf::VerifyOptions;
using ppf::VerifyStats;

const std::vector<ParamSpec>& PpfParamSpecs() {
  static const std::vector<ParamSpec> specs = [] {
    std::vector<ParamSpec> s = CommonSpecs();
    s.push_back(ParamSpec::Number("normal_cluster_deg", 30, "Vidal's normal-aware sampling: normals further apart than this stay separate points in a voxel (180: plain voxel mean)", 0, 180));
    s.push_back(ParamSpec::Int("ref_step", 5, "every k-th sampled scene point is a reference point (Drost: 1/5)", 1, 1000));
    s.push_back(ParamSpec::Bool("spread", true, "Vidal's neighbour spreading of the feature keys"));
    s.push_back(ParamSpec::Int("max_key_entries", 256, "a feature key with more model pairs votes with every k-th, weighted k (0: all, Drost); not in the papers", 0, 100000000));
    s.push_back(ParamSpec::Bool("skip_coplanar", true, "leave out coplanar point pairs (box faces: most of the table, only the plane's orientation; not in Drost / Vidal)"));
    s.push_back(ParamSpec::Bool("cache", true, "load / store the PPF tables under CacheRoot()/ppf/SHA-1"));
    return s;
  }();
  return specs;
}

const std::vector<ParamSpec>& PpfOpencvParamSpecs() {
  static const std::vector<ParamSpec> specs = [] {
    std::vector<ParamSpec> s = CommonSpecs();
    s.push_back(ParamSpec::Number("train_grid_rel", 0.05, "grid of the model samples before trainModel / box diagonal (issue 16: raw dense samples do not finish)", 0.005, 0.5));
    s.push_back(ParamSpec::Number("scene_sample_step_rel", 0.2, "PPF3DDetector::match relativeSceneSampleStep (OpenCV: 1/5)", 0.001, 1));
    s.push_back(ParamSpec::Number("scene_distance_rel", 0.03, "PPF3DDetector::match relativeSceneDistance (OpenCV: 0.03)", 0.001, 1));
    return s;
  }();
  return specs;
}

struct PpfDetector::Impl {
  bool opencv = false;
  ppf::PpfTrainOptions train;
  ppf::PpfMatchOptions match;
  VerifyOptions verify;
  int stride = 2, threads = 0;
  double table_margin_m = 0.005, train_grid_rel = 0.05, scene_step_rel = 0.2, scene_distance_rel = 0.03;
  bool cache = true;
  std::vector<ppf::PpfModel> models;  // own tables, or points / normals only (opencv)
  std::vector<std::unique_ptr<cv::ppf_match_3d::PPF3DDetector>> cv_models;
  std::vector<std::unique_ptr<std::mutex>> cv_mutex;  // PPF3DDetector::match is not const
  TrainInfo train_info;
  mutable std::mutex mutex;
  mutable DetectTotals totals;

  std::vector<Eigen::Isometry3d> Hypotheses(std::size_t k, const SceneCloud& scene, int threads,
                                            DetectTotals* call) const;
};

PpfDetector::PpfDetector(DetectorParams params, bool opencv) : params_(std::move(params)), impl_(new Impl) {
  Impl& m = *impl_;
  const DetectorParams& p = params_;
  m.opencv = opencv;
  m.train.sampling_rel = p.Number("sampling_rel");
  m.train.distance_rel = p.Number("distance_rel");
  m.train.num_angles = static_cast<int>(p.Int("num_angles"));
  m.stride = static_cast<int>(p.Int("scene_stride_px"));
  m.table_margin_m = p.Number("table_margin_m");
  m.match.cluster_distance_rel = p.Number("cluster_distance_rel");
  m.match.cluster_angle_deg = p.Number("cluster_angle_deg");
  m.match.max_clusters = static_cast<int>(p.Int("clusters"));
  m.verify = ppf::VerifyOptionsFrom(p, m.match.max_clusters);
  m.threads = static_cast<int>(p.Int("threads"));
  if (opencv) {
    m.train.normal_cluster_deg = 30;
    m.train_grid_rel = p.Number("train_grid_rel");
    m.scene_step_rel = p.Number("scene_sample_step_rel");
    m.scene_distance_rel = p.Number("scene_distance_rel");
    m.cache = false;
  } else {
    m.train.normal_cluster_deg = p.Number("normal_cluster_deg");
    m.match.ref_step = static_cast<int>(p.Int("ref_step"));
    m.match.spread = p.Bool("spread");
    m.match.max_key_entries = static_cast<int>(p.Int("max_key_entries"));
    m.train.skip_coplanar = p.Bool("skip_coplanar");
    m.cache = p.Bool("cache");
  }
}

PpfDetector::~PpfDetector() = default;

std::string PpfDetector::Name() const { return impl_->opencv ? "ppf_opencv" : "ppf"; }

std::string PpfDetector::Description() const {
  return impl_->opencv ? "OpenCV PPF3DDetector (surface_matching) mended: gridded model, relative pose clustering, "
                         "orthonormalised poses, camera-facing ICP; view-dependent re-scoring"
                       : "point-pair features (Drost 2010 + Vidal 2018): normal-aware sampling, spread voting, "
                         "view-dependent re-scoring, OpenCV ICP";
}

PpfDetector::TrainInfo PpfDetector::LastTrain() const { return impl_->train_info; }

namespace {

std::string TrainKey(const Model& model, const ppf::PpfTrainOptions& t) {
  std::ostringstream s;
  s.precision(17);
  s << "ppf model v3 sampling " << t.sampling_rel << " distance " << t.distance_rel << " angles " << t.num_angles
    << " normal_cluster " << t.normal_cluster_deg << " coplanar " << t.skip_coplanar << " diameter " << model.info.diameter << "\n";
  return Sha1Hex(s.str() + Fingerprint(model));
}

// OpenCV's model: dense samples on a grid of grid_rel x the box diagonal, trained.
std::unique_ptr<cv::ppf_match_3d::PPF3DDetector> TrainOpencv(const Model& model, const ppf::PpfTrainOptions& t,
                                                             double grid_rel, double* points) {
  std::vector<Eigen::Vector3f> dp, dn, gp, gn;
  ppf::SampleMeshSurface(model.mesh, t.sampling_rel * model.info.diameter / 3, &dp, &dn);
  ppf::NormalAwareSample(dp, dn, grid_rel * model.info.size.norm(), 180, &gp, &gn);
  auto d = std::make_unique<cv::ppf_match_3d::PPF3DDetector>(t.sampling_rel, t.distance_rel, t.num_angles);
  d->trainModel(ToMat(gp, gn));
  *points = static_cast<double>(gp.size());
  return d;
}

}  // namespace

void PpfDetector::Train(const ModelLibrary& library, const TrainingRenderer& renderer) {
  const auto t0 = std::chrono::steady_clock::now();
  Impl& m = *impl_;
  const std::vector<int> ids = library.Ids();
  m.models.assign(ids.size(), ppf::PpfModel());
  m.cv_models.clear();
  m.cv_models.resize(ids.size());
  m.cv_mutex.clear();
  for (std::size_t i = 0; i < ids.size(); ++i) m.cv_mutex.push_back(std::make_unique<std::mutex>());
  TrainInfo info;
  info.models = static_cast<int>(ids.size());
  info.cache_files.assign(ids.size(), "");
  std::vector<int> loaded(ids.size(), 0);
  std::vector<double> cv_points(ids.size(), 0);
  ParallelFor(ids.size(), m.threads, [&](std::size_t i) {
    const auto model = library.Get(ids[i]);
    if (m.opencv) {
      m.cv_models[i] = TrainOpencv(*model, m.train, m.train_grid_rel, &cv_points[i]);
      ppf::PpfTrainOptions pts_only = m.train;
      m.models[i].obj_id = ids[i];
      m.models[i].diameter_m = model->info.diameter;
      m.models[i].options = pts_only;
      std::vector<Eigen::Vector3f> dp, dn;
      ppf::SampleMeshSurface(model->mesh, m.models[i].SamplingM() / 3, &dp, &dn);
      ppf::NormalAwareSample(dp, dn, m.models[i].SamplingM(), 30, &m.models[i].points, &m.models[i].normals);
      return;
    }
    const std::filesystem::path dir = renderer.CacheRoot() / "ppf" / TrainKey(*model, m.train);
    const std::filesystem::path file = dir / "model.bin";
    info.cache_files[i] = file.string();
    if (m.cache && ppf::LoadPpfModel(file, &m.models[i]) && m.models[i].obj_id == ids[i]) {
      loaded[i] = 1;
      return;
    }
    m.models[i] = ppf::TrainPpfModel(ids[i], model->mesh, model->info.diameter, m.train);
    if (m.cache) {
      std::filesystem::create_directories(dir);
      const std::filesystem::path tmp = dir / ("model.bin.tmp" + std::to_string(ids[i]));
      ppf::SavePpfModel(m.models[i], tmp);
      std::filesystem::rename(tmp, file);
    }
  });
  for (std::size_t i = 0; i < ids.size(); ++i) {
    info.loaded_from_cache += loaded[i];
    info.model_points += m.opencv ? cv_points[i] : static_cast<double>(m.models[i].points.size());
    info.pairs += static_cast<double>(m.models[i].entries.size());
  }
  info.time_train_s = Seconds(t0);
  m.train_info = info;
  std::lock_guard<std::mutex> lock(m.mutex);
  m.totals = DetectTotals();
}

std::vector<Eigen::Isometry3d> PpfDetector::Impl::Hypotheses(std::size_t k, const SceneCloud& scene, int inner_threads,
                                                             DetectTotals* call) const {
  const ppf::PpfModel& model = models[k];
  std::vector<Eigen::Isometry3d> out;
  if (!opencv) {
    auto t0 = std::chrono::steady_clock::now();
    std::vector<Eigen::Vector3f> sp, sn;
    ppf::NormalAwareSample(scene.points, scene.normals, model.SamplingM(), train.normal_cluster_deg, &sp, &sn);
    call->time_sample_s += Seconds(t0);
    call->sampled_points += static_cast<double>(sp.size());
    ppf::PpfMatchOptions mo = match;
    mo.threads = inner_threads;
    ppf::PpfMatchStats ms;
    for (const ppf::PpfHypothesis& h : ppf::MatchPpf(model, sp, sn, mo, &ms)) out.push_back(h.cam_from_obj);
    call->reference_points += ms.reference_points, call->votes += ms.votes, call->clusters += ms.clusters;
    call->time_vote_s += ms.time_vote_s, call->time_cluster_s += ms.time_cluster_s;
    return out;
  }
  auto t0 = std::chrono::steady_clock::now();
  std::vector<cv::ppf_match_3d::Pose3DPtr> results;
  {
    std::lock_guard<std::mutex> lock(*cv_mutex[k]);
    cv::ppf_match_3d::PPF3DDetector& d = *cv_models[k];
    d.setSearchParams(match.cluster_distance_rel * model.diameter_m, match.cluster_angle_deg * M_PI / 180, false);
    d.match(ToMat(scene.points, scene.normals), results, scene_step_rel, scene_distance_rel);
  }
  call->time_vote_s += Seconds(t0);
  call->clusters += static_cast<double>(results.size());
  for (const auto& r : results) out.push_back(FromMatx(r->pose));
  return out;
}

Detections PpfDetector::Detect(const Capture& capture) const {
  const auto t0 = std::chrono::steady_clock::now();
  const Impl& m = *impl_;
  const SensorImage& image = capture.Image(0);
  const SceneCloud scene = ppf::PrepareScene(image, m.stride, m.table_margin_m);
  DetectTotals call;
  call.time_cloud_s = Seconds(t0);
  call.scene_points = static_cast<double>(scene.points.size());
  const std::size_t n = m.models.size();
  // Objects and, inside each, reference points in parallel: one large model does not
  // leave the other cores idle at the end of an image (TBB balances the nested loops).
  const int inner = m.threads;
  std::vector<std::vector<Verified>> found(n);
  std::vector<DetectTotals> per(n);
  std::vector<VerifyStats> vs(n);
  ParallelFor(n, m.threads, [&](std::size_t k) {
    if (m.models[k].points.size() < 2 || scene.points.size() < 2) return;
    found[k] = ppf::Verify(m.models[k], m.Hypotheses(k, scene, inner, &per[k]), scene, m.verify, &vs[k]);
  });
  Detections out;
  for (std::size_t k = 0; k < n; ++k) {
    const DetectTotals& p = per[k];
    call.sampled_points += p.sampled_points, call.reference_points += p.reference_points, call.votes += p.votes;
    call.clusters += p.clusters, call.time_sample_s += p.time_sample_s, call.time_vote_s += p.time_vote_s;
    call.time_cluster_s += p.time_cluster_s, call.time_rescore_s += vs[k].time_rescore_s;
    call.time_icp_s += vs[k].time_icp_s, call.icp_runs += vs[k].icp_runs, call.icp_residual += vs[k].icp_residual;
    call.icp_converged += vs[k].icp_converged;
    ppf::AppendDetections(found[k], m.models[k].obj_id, image.camera, &out);
  }
  call.detections = static_cast<double>(out.detections.size());
  call.time_total_s = Seconds(t0);
  std::lock_guard<std::mutex> lock(m.mutex);
  DetectTotals& t = m.totals;
  ++t.calls;
  t.scene_points += call.scene_points, t.sampled_points += call.sampled_points;
  t.reference_points += call.reference_points, t.votes += call.votes, t.clusters += call.clusters;
  t.icp_runs += call.icp_runs, t.icp_residual += call.icp_residual, t.icp_converged += call.icp_converged, t.detections += call.detections;
  t.time_cloud_s += call.time_cloud_s, t.time_sample_s += call.time_sample_s, t.time_vote_s += call.time_vote_s;
  t.time_cluster_s += call.time_cluster_s, t.time_rescore_s += call.time_rescore_s;
  t.time_icp_s += call.time_icp_s, t.time_total_s += call.time_total_s;
  return out;
}

std::string PpfDetector::StatisticsJson() const {
  const Impl& m = *impl_;
  std::lock_guard<std::mutex> lock(m.mutex);
  const TrainInfo& i = m.train_info;
  const double nm = std::max(1, i.models);
  const DetectTotals& t = m.totals;
  const double n = std::max<double>(1, static_cast<double>(t.calls));
  std::ostringstream s;
  s.precision(9);
  s << "{\"train\": {\"models\": " << i.models << ", \"loaded_from_cache\": " << i.loaded_from_cache
    << ", \"mean_model_points\": " << i.model_points / nm << ", \"mean_model_pairs\": " << i.pairs / nm
    << ", \"time_train_s\": " << i.time_train_s << "}, \"detect\": {\"calls\": " << t.calls
    << ", \"mean_scene_points\": " << t.scene_points / n << ", \"mean_sampled_points\": " << t.sampled_points / n
    << ", \"mean_reference_points\": " << t.reference_points / n << ", \"mean_votes\": " << t.votes / n
    << ", \"mean_clusters\": " << t.clusters / n << ", \"mean_icp_runs\": " << t.icp_runs / n
    << ", \"icp_converged_fraction\": " << (t.icp_runs > 0 ? t.icp_converged / t.icp_runs : 0)
    << ", \"mean_icp_residual\": " << (t.icp_converged > 0 ? t.icp_residual / t.icp_converged : 0)
    << ", \"mean_detections\": " << t.detections / n << ", \"mean_time_cloud_s\": " << t.time_cloud_s / n
    << ", \"mean_time_sample_s\": " << t.time_sample_s / n << ", \"mean_time_vote_s\": " << t.time_vote_s / n
    << ", \"mean_time_cluster_s\": " << t.time_cluster_s / n << ", \"mean_time_rescore_s\": " << t.time_rescore_s / n
    << ", \"mean_time_icp_s\": " << t.time_icp_s / n << ", \"mean_time_total_s\": " << t.time_total_s / n << "}}";
  return s.str();
}

}  // namespace testbed
