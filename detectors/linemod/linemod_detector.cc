#include "detectors/linemod/linemod_detector.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <mutex>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/rgbd/linemod.hpp>

#include "core/parallel.h"
#include "core/sha1.h"
#include "detectors/ppf/ppf_model.h"
#include "detectors/ppf/ppf_verify.h"

namespace testbed {

const std::vector<ParamSpec>& LinemodParamSpecs() {
  static const std::vector<ParamSpec> specs = [] {
    std::vector<ParamSpec> s = {
      ParamSpec::Int("views", 162, "training views per object on the upper view sphere (templates)", 1, 100000),
      ParamSpec::Number("view_distance_m", 0.8, "training view distance, metres (LINEMOD templates are scale-specific)", 0.05, 20),
      ParamSpec::String("modalities", "color+depth", "color+depth | color | depth: ColorGradient and / or DepthNormal"),
      ParamSpec::Int("num_features", 63, "features per template and modality (OpenCV default 63; views with fewer candidates are rejected)", 4, 1000),
      ParamSpec::Int("t_fine", 5, "LINEMOD spread T at pyramid level 0 (OpenCV default 5)", 1, 16),
      ParamSpec::Int("t_coarse", 8, "LINEMOD spread T at pyramid level 1 (OpenCV default 8)", 1, 16),
      ParamSpec::Number("match_threshold", 80, "LINEMOD similarity threshold, percent", 0, 100),
      ParamSpec::Int("matches_per_object", 5, "best template matches per object that are verified", 1, 1000),
      ParamSpec::Number("model_sampling_rel", 0.03, "model points for re-scoring and ICP: voxel / diameter", 0.005, 0.5),
      ParamSpec::Int("scene_stride_px", 2, "depth pixel stride of the ICP scene cloud", 1, 16),
      ParamSpec::Number("table_margin_m", 0.005, "ICP scene: drop points below this world height; 0 keeps them", 0, 0.1),
    };
    for (ParamSpec& v : ppf::VerifyParamSpecs()) s.push_back(std::move(v));
    s.push_back(ParamSpec::Bool("cache", true, "load / store the templates under CacheRoot()/linemod/SHA-1"));
    s.push_back(ParamSpec::Int("threads", 0, "threads per Detect (0 = all cores); results do not depend on it", 0, 1024));
    return s;
  }();
  return specs;
}

namespace {

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct TemplateInfo {
  Eigen::Isometry3d cam_from_obj = Eigen::Isometry3d::Identity();
  cv::Rect box;
  cv::Mat depth_crop;  // CV_32F metres inside the box, 0 outside the mask
};

cv::Mat DepthMm(const cv::Mat& depth_m) {
  cv::Mat mm;
  depth_m.convertTo(mm, CV_16U, 1000.0);  // saturates; 0 stays invalid
  return mm;
}

struct DetectTotals {
  long long calls = 0;
  double matches = 0, hypotheses = 0, icp_runs = 0, icp_residual = 0, icp_converged = 0, detections = 0;
  double time_prepare_s = 0, time_match_s = 0, time_rescore_s = 0, time_icp_s = 0, time_total_s = 0;
};

std::string RequireModalities(const std::string& m) {
  if (m != "color+depth" && m != "color" && m != "depth")
    throw std::invalid_argument("detector 'linemod': parameter 'modalities': one of color+depth, color, depth (got " +
                                m + ")");
  return m;
}

}  // namespace

struct LinemodDetector::Impl {
  std::string modalities;
  int views = 162, num_features = 63, t_fine = 5, t_coarse = 8, matches_per_object = 5, stride = 2, threads = 0;
  double distance_m = 0.8, match_threshold = 80, sampling_rel = 0.03, table_margin_m = 0.005;
  bool cache = true;
  ppf::VerifyOptions verify;
  cv::Ptr<cv::linemod::Detector> detector;
  std::map<int, std::vector<TemplateInfo>> templates;  // by obj_id, index = template_id
  std::map<int, ppf::PpfModel> models;                 // points / normals for verification
  CameraIntrinsics train_k;
  int views_rejected = 0, loaded_from_cache = 0;
  double time_train_s = 0;
  mutable std::mutex mutex;
  mutable DetectTotals totals;

  cv::Ptr<cv::linemod::Detector> MakeLinemod() const {
    std::vector<cv::Ptr<cv::linemod::Modality>> mods;
    const std::size_t nf = static_cast<std::size_t>(num_features);
    // OpenCV's defaults but for the feature count: ColorGradient(10, 63, 55), DepthNormal(2000, 50, 63, 2).
    if (modalities != "depth") mods.push_back(cv::makePtr<cv::linemod::ColorGradient>(10.0f, nf, 55.0f));
    if (modalities != "color") mods.push_back(cv::makePtr<cv::linemod::DepthNormal>(2000, 50, nf, 2));
    return cv::makePtr<cv::linemod::Detector>(mods, std::vector<int>{t_fine, t_coarse});
  }
  std::vector<cv::Mat> Sources(const SensorImage& image, int pad_w, int pad_h) const;
  void TrainObject(const Model& model, const TrainingRenderer& renderer);
  bool LoadObject(const std::filesystem::path& file, int id);
  void SaveObject(const std::filesystem::path& file, int id) const;
  bool PoseFromMatch(const cv::linemod::Match& match, const SensorImage& image, Eigen::Isometry3d* pose) const;
};

std::vector<cv::Mat> LinemodDetector::Impl::Sources(const SensorImage& image, int pad_w, int pad_h) const {
  std::vector<cv::Mat> src;
  auto pad = [&](const cv::Mat& m) {
    cv::Mat out;
    cv::copyMakeBorder(m, out, 0, pad_h - m.rows, 0, pad_w - m.cols, cv::BORDER_CONSTANT, cv::Scalar::all(0));
    return out;
  };
  if (modalities != "depth") src.push_back(pad(image.color));
  if (modalities != "color") src.push_back(pad(DepthMm(image.depth)));
  return src;
}

void LinemodDetector::Impl::TrainObject(const Model& model, const TrainingRenderer& renderer) {
  const std::string cls = std::to_string(model.id);
  std::vector<TemplateInfo>& list = templates[model.id];
  for (const TrainingView& v : renderer.ViewSphere(model.id, views, distance_m, true)) {
    cv::Rect box;
    const int tid = detector->addTemplate(Sources(v.image, v.image.depth.cols, v.image.depth.rows), cls, v.mask, &box);
    if (tid < 0) {
      ++views_rejected;
      continue;
    }
    TemplateInfo info;
    info.cam_from_obj = v.cam_from_obj;
    info.box = box;
    info.depth_crop = cv::Mat::zeros(box.size(), CV_32F);
    v.image.depth(box).copyTo(info.depth_crop, v.mask(box));
    if (static_cast<int>(list.size()) != tid) throw std::logic_error("linemod: template ids out of order");
    list.push_back(info);
  }
}

void LinemodDetector::Impl::SaveObject(const std::filesystem::path& file, int id) const {
  const std::filesystem::path tmp = file.string() + ".tmp.yml.gz";
  {
    cv::FileStorage fs(tmp.string(), cv::FileStorage::WRITE);
    fs << "linemod" << "{";
    detector->writeClass(std::to_string(id), fs);
    fs << "}";
    fs << "templates" << "[";
    for (const TemplateInfo& t : templates.at(id)) {
      cv::Mat pose(4, 4, CV_64F);
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) pose.at<double>(r, c) = t.cam_from_obj.matrix()(r, c);
      fs << "{" << "pose" << pose << "box" << t.box << "depth" << t.depth_crop << "}";
    }
    fs << "]";
  }
  std::filesystem::rename(tmp, file);
}

bool LinemodDetector::Impl::LoadObject(const std::filesystem::path& file, int id) {
  if (!std::filesystem::exists(file)) return false;
  cv::FileStorage fs(file.string(), cv::FileStorage::READ);
  if (!fs.isOpened() || fs["linemod"].empty()) return false;
  std::vector<TemplateInfo> list;
  for (const cv::FileNode& n : fs["templates"]) {
    TemplateInfo t;
    cv::Mat pose;
    n["pose"] >> pose;
    n["box"] >> t.box;
    n["depth"] >> t.depth_crop;
    if (pose.rows != 4 || pose.cols != 4) return false;
    Eigen::Matrix4d m4;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) m4(r, c) = pose.at<double>(r, c);
    t.cam_from_obj.matrix() = m4;
    list.push_back(t);
  }
  if (detector->readClass(fs["linemod"], std::to_string(id)) != std::to_string(id)) return false;
  if (detector->numTemplates(std::to_string(id)) != static_cast<int>(list.size())) return false;
  templates[id] = std::move(list);
  return true;
}

bool LinemodDetector::Impl::PoseFromMatch(const cv::linemod::Match& match, const SensorImage& image,
                                          Eigen::Isometry3d* pose) const {
  const std::vector<TemplateInfo>& list = templates.at(std::stoi(match.class_id));
  if (match.template_id < 0 || match.template_id >= static_cast<int>(list.size())) return false;
  const TemplateInfo& t = list[static_cast<std::size_t>(match.template_id)];
  std::vector<float> dz;
  for (int r = 0; r < t.depth_crop.rows; ++r) {
    for (int c = 0; c < t.depth_crop.cols; ++c) {
      const float d = t.depth_crop.at<float>(r, c);
      const int u = match.x + c, v = match.y + r;
      if (!(d > 0) || u < 0 || v < 0 || u >= image.depth.cols || v >= image.depth.rows) continue;
      const float z = image.depth.at<float>(v, u);
      if (z > 0) dz.push_back(z - d);
    }
  }
  if (dz.empty()) return false;
  std::nth_element(dz.begin(), dz.begin() + static_cast<std::ptrdiff_t>(dz.size() / 2), dz.end());
  const Eigen::Vector3d t_train = t.cam_from_obj.translation();
  const Eigen::Vector2d origin_px = train_k.Project(t_train);
  const Eigen::Vector2d px = Eigen::Vector2d(match.x, match.y) + (origin_px - Eigen::Vector2d(t.box.x, t.box.y));
  const Eigen::Vector3d t_scene = image.intrinsics.Unproject(px, t_train.z() + dz[dz.size() / 2]);
  const Eigen::Matrix3d turn =
      Eigen::Quaterniond::FromTwoVectors(t_train.normalized(), t_scene.normalized()).toRotationMatrix();
  *pose = Eigen::Isometry3d::Identity();
  pose->linear() = turn * t.cam_from_obj.linear();
  pose->translation() = t_scene;
  return true;
}

LinemodDetector::LinemodDetector(DetectorParams params) : params_(std::move(params)), impl_(new Impl) {
  Impl& m = *impl_;
  const DetectorParams& p = params_;
  m.modalities = RequireModalities(p.String("modalities"));
  m.views = static_cast<int>(p.Int("views"));
  m.distance_m = p.Number("view_distance_m");
  m.num_features = static_cast<int>(p.Int("num_features"));
  m.t_fine = static_cast<int>(p.Int("t_fine"));
  m.t_coarse = static_cast<int>(p.Int("t_coarse"));
  m.match_threshold = p.Number("match_threshold");
  m.matches_per_object = static_cast<int>(p.Int("matches_per_object"));
  m.sampling_rel = p.Number("model_sampling_rel");
  m.stride = static_cast<int>(p.Int("scene_stride_px"));
  m.table_margin_m = p.Number("table_margin_m");
  m.verify = ppf::VerifyOptionsFrom(p, m.matches_per_object);
  m.cache = p.Bool("cache");
  m.threads = static_cast<int>(p.Int("threads"));
}

LinemodDetector::~LinemodDetector() = default;

std::string LinemodDetector::Description() const {
  return "OpenCV LINEMOD (" + impl_->modalities + "): view-sphere templates, pose from the best template, ICP on depth";
}

void LinemodDetector::Train(const ModelLibrary& library, const TrainingRenderer& renderer) {
  const auto t0 = std::chrono::steady_clock::now();
  Impl& m = *impl_;
  m.detector = m.MakeLinemod();
  m.templates.clear();
  m.models.clear();
  m.views_rejected = m.loaded_from_cache = 0;
  m.train_k = renderer.Options().intrinsics;
  const TrainingRenderOptions& ro = renderer.Options();
  for (int id : library.Ids()) {
    const auto model = library.Get(id);
    std::ostringstream key;
    key.precision(17);
    key << "linemod v1 " << params_.CanonicalJson() << "\nk " << ro.intrinsics.width << "x" << ro.intrinsics.height
        << " " << ro.intrinsics.fx << " " << ro.intrinsics.fy << " " << ro.intrinsics.cx << " " << ro.intrinsics.cy
        << " bg " << ro.background.transpose() << " ambient " << ro.ambient << "\nmodel " << id << " " << model->name;
    std::string bytes = key.str();
    bytes.append(reinterpret_cast<const char*>(model->mesh.positions.data()), model->mesh.positions.size() * 12);
    bytes.append(reinterpret_cast<const char*>(model->mesh.triangles.data()), model->mesh.triangles.size() * 12);
    const std::filesystem::path dir = renderer.CacheRoot() / "linemod" / Sha1Hex(bytes);
    const std::filesystem::path file = dir / "templates.yml.gz";
    if (m.cache && m.LoadObject(file, id)) {
      ++m.loaded_from_cache;
    } else {
      m.TrainObject(*model, renderer);
      if (m.cache && m.templates.count(id)) {
        std::filesystem::create_directories(dir);
        m.SaveObject(file, id);
      }
    }
    ppf::PpfModel pm;
    pm.obj_id = id;
    pm.diameter_m = model->info.diameter;
    std::vector<Eigen::Vector3f> dp, dn;
    ppf::SampleMeshSurface(model->mesh, m.sampling_rel * pm.diameter_m / 3, &dp, &dn);
    ppf::NormalAwareSample(dp, dn, m.sampling_rel * pm.diameter_m, 30, &pm.points, &pm.normals);
    m.models[id] = std::move(pm);
  }
  m.time_train_s = Seconds(t0);
  std::lock_guard<std::mutex> lock(m.mutex);
  m.totals = DetectTotals();
}

Detections LinemodDetector::Detect(const Capture& capture) const {
  const auto t0 = std::chrono::steady_clock::now();
  const Impl& m = *impl_;
  const SensorImage& image = capture.Image(0);
  Detections out;
  if (!m.detector || (m.modalities != "depth" && image.color.empty()) || image.depth.empty()) return out;
  // match asserts sizes divisible by T at each pyramid level: pad to lcm(T0, 2 T1).
  const int step = std::lcm(m.t_fine, 2 * m.t_coarse);
  const int pad_w = (image.depth.cols + step - 1) / step * step, pad_h = (image.depth.rows + step - 1) / step * step;
  const ppf::SceneCloud scene = ppf::PrepareScene(image, m.stride, m.table_margin_m);
  DetectTotals call;
  call.time_prepare_s = Seconds(t0);
  auto t1 = std::chrono::steady_clock::now();
  std::vector<cv::linemod::Match> matches;
  m.detector->match(m.Sources(image, pad_w, pad_h), static_cast<float>(m.match_threshold), matches);
  call.time_match_s = Seconds(t1);
  call.matches = static_cast<double>(matches.size());
  std::vector<int> ids;
  for (const auto& kv : m.models) ids.push_back(kv.first);
  std::vector<std::vector<ppf::Verified>> found(ids.size());
  std::vector<ppf::VerifyStats> vs(ids.size());
  std::vector<double> hyps(ids.size(), 0);
  ParallelFor(ids.size(), m.threads, [&](std::size_t k) {
    const std::string cls = std::to_string(ids[k]);
    std::vector<Eigen::Isometry3d> poses;
    for (const cv::linemod::Match& x : matches) {  // similarity-descending
      if (x.class_id != cls) continue;
      Eigen::Isometry3d pose;
      if (m.PoseFromMatch(x, image, &pose)) poses.push_back(pose);
      if (static_cast<int>(poses.size()) >= m.matches_per_object) break;
    }
    hyps[k] = static_cast<double>(poses.size());
    found[k] = ppf::Verify(m.models.at(ids[k]), poses, scene, m.verify, &vs[k]);
  });
  for (std::size_t k = 0; k < ids.size(); ++k) {
    call.hypotheses += hyps[k], call.icp_runs += vs[k].icp_runs, call.icp_residual += vs[k].icp_residual;
    call.icp_converged += vs[k].icp_converged;
    call.time_rescore_s += vs[k].time_rescore_s, call.time_icp_s += vs[k].time_icp_s;
    ppf::AppendDetections(found[k], ids[k], image.camera, &out);
  }
  call.detections = static_cast<double>(out.detections.size());
  call.time_total_s = Seconds(t0);
  std::lock_guard<std::mutex> lock(m.mutex);
  DetectTotals& t = m.totals;
  ++t.calls;
  t.matches += call.matches, t.hypotheses += call.hypotheses, t.icp_runs += call.icp_runs;
  t.icp_residual += call.icp_residual, t.icp_converged += call.icp_converged, t.detections += call.detections;
  t.time_prepare_s += call.time_prepare_s, t.time_match_s += call.time_match_s;
  t.time_rescore_s += call.time_rescore_s, t.time_icp_s += call.time_icp_s, t.time_total_s += call.time_total_s;
  return out;
}

std::string LinemodDetector::StatisticsJson() const {
  const Impl& m = *impl_;
  std::lock_guard<std::mutex> lock(m.mutex);
  std::size_t templates = 0;
  for (const auto& kv : m.templates) templates += kv.second.size();
  const DetectTotals& t = m.totals;
  const double n = std::max<double>(1, static_cast<double>(t.calls));
  std::ostringstream s;
  s.precision(9);
  s << "{\"train\": {\"models\": " << m.models.size() << ", \"templates\": " << templates
    << ", \"views_rejected\": " << m.views_rejected << ", \"loaded_from_cache\": " << m.loaded_from_cache
    << ", \"time_train_s\": " << m.time_train_s << "}, \"detect\": {\"calls\": " << t.calls
    << ", \"mean_matches\": " << t.matches / n << ", \"mean_hypotheses\": " << t.hypotheses / n
    << ", \"mean_icp_runs\": " << t.icp_runs / n
    << ", \"icp_converged_fraction\": " << (t.icp_runs > 0 ? t.icp_converged / t.icp_runs : 0)
    << ", \"mean_icp_residual\": " << (t.icp_converged > 0 ? t.icp_residual / t.icp_converged : 0)
    << ", \"mean_detections\": " << t.detections / n << ", \"mean_time_prepare_s\": " << t.time_prepare_s / n
    << ", \"mean_time_match_s\": " << t.time_match_s / n << ", \"mean_time_rescore_s\": " << t.time_rescore_s / n
    << ", \"mean_time_icp_s\": " << t.time_icp_s / n << ", \"mean_time_total_s\": " << t.time_total_s / n << "}}";
  return s.str();
}

}  // namespace testbed
