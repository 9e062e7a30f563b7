#include "detectors/edgelets/model.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>

#include <opencv2/imgproc.hpp>

#include "core/parallel.h"
#include "core/random.h"

namespace testbed::edgelets {
namespace {

double Since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

ViewPose PoseOfView(const TrainingView& v, const Eigen::Vector3d& centre_in_obj) {
  ViewPose p;
  p.cam_from_obj = v.cam_from_obj;
  p.centre_in_obj = centre_in_obj;
  p.centre_px = v.image.intrinsics.Project(v.cam_from_obj * centre_in_obj);
  // A grid of about 200 object pixels with their depth.
  const cv::Rect box = cv::boundingRect(v.mask);
  const int step = std::max(1, static_cast<int>(std::sqrt(box.area() / 200.0)));
  for (int y = box.y; y < box.y + box.height; y += step) {
    for (int x = box.x; x < box.x + box.width; x += step) {
      if (v.mask.at<unsigned char>(y, x) == 0 || v.image.depth.empty()) continue;
      const float z = v.image.depth.at<float>(y, x);
      if (!(z > 0)) continue;
      p.sample_px.emplace_back(x, y);
      p.sample_depth_m.push_back(z);
      const Eigen::Vector3d in_cam = v.image.intrinsics.Unproject(Eigen::Vector2d(x, y), double(z));
      p.points_obj.push_back((v.cam_from_obj.inverse() * in_cam).cast<float>());
    }
  }
  return p;
}

}  // namespace

void AddTrainingView(const TrainingView& v, const EdgeletOptions& options, EdgeletModel* model) {
  cv::Mat gray;
  cv::cvtColor(v.image.color, gray, cv::COLOR_BGR2GRAY);
  // Silhouette edges lie on the mask border: keep edgelets within 2 px of the object.
  cv::Mat near;
  cv::dilate(v.mask, near, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5)));
  ViewModel view;
  view.obj_id = v.obj_id;
  if (options.mask_silhouette) {
    // Interior edges (more than 3 px inside the mask) from the colour image, the outline
    // from the (slightly blurred, for sub-pixel LSD) mask, whatever the background.
    cv::Mat inner, soft;
    cv::erode(v.mask, inner, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(7, 7)));
    view.edgelets = ExtractEdgelets(gray, options, inner);
    cv::GaussianBlur(v.mask, soft, cv::Size(3, 3), 0);
    EdgeletOptions outline = options;
    outline.min_contrast = 0;
    const std::vector<Edgelet> s = ExtractEdgelets(soft, outline, near);
    view.edgelets.insert(view.edgelets.end(), s.begin(), s.end());
  } else {
    view.edgelets = ExtractEdgelets(gray, options, near);
  }
  if (view.edgelets.size() > 65535) view.edgelets.resize(65535);  // entries hold 16-bit indices
  std::vector<cv::Point> pts;
  cv::findNonZero(v.mask, pts);
  std::vector<cv::Point> hull;
  if (!pts.empty()) cv::convexHull(pts, hull);
  for (const cv::Point& h : hull) view.outline.emplace_back(h.x, h.y);
  model->views.push_back(std::move(view));
  model->poses.push_back(PoseOfView(v, Eigen::Vector3d::Zero()));
}

void BuildLibraries(const TrainOptions& o, EdgeletModel* model) {
  const auto t0 = std::chrono::steady_clock::now();
  const int nviews = static_cast<int>(model->views.size());
  // Rank random paths by the constellations they find over all training views.
  std::vector<PathRank> ranks(o.random_paths);
  ParallelFor(ranks.size(), o.threads, [&](std::size_t k) {
    ranks[k].path = RandomPath(o.n, o.min_turn_rad, HashKey({o.path_seed, 0xDA7Bull, k}));
    long long count = 0;
    for (int v = 0; v < nviews; ++v) {
      NeighbourIndex index(model->views[v].edgelets, o.min_link_px, o.max_link_px);
      count += ForEachConstellation(index, model->views[v].edgelets, ranks[k].path, o.eps_rad, o.max_per_start,
                                    [](const int*) {});
    }
    ranks[k].constellations = count;
  });
  std::stable_sort(ranks.begin(), ranks.end(),
                   [](const PathRank& a, const PathRank& b) { return a.constellations > b.constellations; });
  model->ranking = ranks;
  model->seconds_paths = Since(t0);
  const auto t1 = std::chrono::steady_clock::now();
  const int chosen = std::min<int>(o.paths, static_cast<int>(ranks.size()));
  model->libraries.clear();
  for (int k = 0; k < chosen; ++k) model->libraries.emplace_back(ranks[k].path, o.tolerance);
  ParallelFor(chosen, o.threads, [&](std::size_t k) {
    PathLibrary& lib = model->libraries[k];
    for (int v = 0; v < nviews; ++v) {
      const std::vector<Edgelet>& e = model->views[v].edgelets;
      NeighbourIndex index(e, o.min_link_px, o.max_link_px);
      ForEachConstellation(index, e, lib.GetPath(), o.eps_rad, o.max_per_start, [&](const int* idx) {
        double desc[kMaxDims];
        Descriptor(e, idx, o.n, desc);
        lib.Add(v, idx, desc);
      });
    }
  });
  model->seconds_libraries = Since(t1);
}

namespace {

template <typename T>
void Put(std::ofstream& f, const T& v) {
  f.write(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <typename T>
void PutVec(std::ofstream& f, const std::vector<T>& v) {
  Put<std::uint64_t>(f, v.size());
  if (!v.empty()) f.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(sizeof(T) * v.size()));
}
template <typename T>
bool Get(std::ifstream& f, T* v) {
  return static_cast<bool>(f.read(reinterpret_cast<char*>(v), sizeof(T)));
}
template <typename T>
bool GetVec(std::ifstream& f, std::vector<T>* v) {
  std::uint64_t n = 0;
  if (!Get(f, &n) || n > (1ull << 28)) return false;
  v->resize(n);
  return n == 0 || static_cast<bool>(f.read(reinterpret_cast<char*>(v->data()), static_cast<std::streamsize>(sizeof(T) * n)));
}
constexpr std::uint64_t kMagic = 0xED6E1E75000002ull;

}  // namespace

void SaveViews(const EdgeletModel& model, const std::string& file) {
  const std::string tmp = file + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary);
    Put(f, kMagic);
    Put<std::uint64_t>(f, model.views.size());
    for (std::size_t i = 0; i < model.views.size(); ++i) {
      const ViewModel& v = model.views[i];
      const ViewPose& p = model.poses[i];
      Put(f, v.obj_id);
      PutVec(f, v.edgelets);
      PutVec(f, v.outline);
      Put(f, p.cam_from_obj.matrix().eval());
      Put(f, p.centre_in_obj);
      Put(f, p.centre_px);
      PutVec(f, p.sample_px);
      PutVec(f, p.sample_depth_m);
      PutVec(f, p.points_obj);
    }
  }
  std::filesystem::rename(tmp, file);
}

bool LoadViews(const std::string& file, EdgeletModel* model) {
  std::ifstream f(file, std::ios::binary);
  std::uint64_t magic = 0, n = 0;
  if (!f || !Get(f, &magic) || magic != kMagic || !Get(f, &n)) return false;
  model->views.resize(n);
  model->poses.resize(n);
  for (std::uint64_t i = 0; i < n; ++i) {
    ViewModel& v = model->views[i];
    ViewPose& p = model->poses[i];
    Eigen::Matrix4d m;
    if (!Get(f, &v.obj_id) || !GetVec(f, &v.edgelets) || !GetVec(f, &v.outline) || !Get(f, &m) ||
        !Get(f, &p.centre_in_obj) || !Get(f, &p.centre_px) || !GetVec(f, &p.sample_px) || !GetVec(f, &p.sample_depth_m) ||
        !GetVec(f, &p.points_obj))
      return false;
    p.cam_from_obj.matrix() = m;
  }
  return true;
}

EdgeletModel TrainEdgeletModel(const TrainingRenderer& renderer, const std::vector<int>& obj_ids,
                               const TrainOptions& o, const std::string& cache_file, bool* loaded) {
  EdgeletModel model;
  if (loaded) *loaded = false;
  if (!cache_file.empty() && LoadViews(cache_file, &model)) {
    if (loaded) *loaded = true;
    BuildLibraries(o, &model);
    return model;
  }
  model = EdgeletModel();
  for (int id : obj_ids) {
    auto t0 = std::chrono::steady_clock::now();
    std::vector<TrainingView> views = renderer.ViewSphere(id, o.views, o.view_radius_m, true);
    model.seconds_render += Since(t0);
    t0 = std::chrono::steady_clock::now();
    const auto m = renderer.Library().Get(id);
    const Eigen::Vector3d centre = m->info.min + 0.5 * m->info.size;
    for (const TrainingView& v : views) {
      AddTrainingView(v, o.edgelets, &model);
      model.poses.back() = PoseOfView(v, centre);
    }
    model.seconds_edgelets += Since(t0);
  }
  if (!cache_file.empty()) SaveViews(model, cache_file);
  BuildLibraries(o, &model);
  return model;
}

}  // namespace testbed::edgelets
