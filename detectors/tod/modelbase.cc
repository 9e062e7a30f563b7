#include "detectors/tod/modelbase.h"


#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "models/model_library.h"

namespace testbed::tod {

cv::Mat EmptyDescriptors(const OrbOptions& o) {
  return o.extractor == "sift" ? cv::Mat(0, 128, CV_32F) : cv::Mat(0, 32, CV_8U);
}

Features ExtractFeatures(const cv::Mat& image, const OrbOptions& o, const cv::Mat& mask) {
  Features f;
  if (image.empty()) return f;
  if (o.extractor != "orb" && o.extractor != "sift")
    throw std::invalid_argument("tod: unknown feature extractor '" + o.extractor + "'");
  cv::Mat gray;
  if (image.channels() == 3) {
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  } else {
    gray = image;
  }
  if (o.extractor == "sift") {
    // OpenCV defaults otherwise (3 layers per octave, contrast 0.04, edge 10, sigma 1.6).
    cv::Ptr<cv::SIFT> sift = cv::SIFT::create(o.n_features);
    sift->detectAndCompute(gray, mask, f.keypoints, f.descriptors);
    if (f.descriptors.empty()) {
      f.keypoints.clear();
      f.descriptors = EmptyDescriptors(o);
    }
    return f;
  }
  cv::Ptr<cv::ORB> orb = cv::ORB::create(o.n_features, static_cast<float>(o.scale_factor), o.octaves,
                                         o.edge_threshold, 0, 2, cv::ORB::HARRIS_SCORE,
                                         o.edge_threshold, o.fast_threshold);
  orb->detectAndCompute(gray, mask, f.keypoints, f.descriptors);
  if (f.descriptors.empty()) {
    f.keypoints.clear();
    f.descriptors = EmptyDescriptors(o);
  }
  return f;
}

namespace {

// Median of the valid depths in the 3x3 neighbourhood of (u, v) inside the mask; 0 if
// fewer than 5 are valid.
float RobustDepth(const cv::Mat& depth, const cv::Mat& mask, int u, int v) {
  float vals[9];
  int n = 0;
  for (int dv = -1; dv <= 1; ++dv) {
    for (int du = -1; du <= 1; ++du) {
      const int x = u + du, y = v + dv;
      if (x < 0 || y < 0 || x >= depth.cols || y >= depth.rows) continue;
      if (!mask.empty() && mask.at<std::uint8_t>(y, x) == 0) continue;
      const float z = depth.at<float>(y, x);
      if (z > 0 && std::isfinite(z)) vals[n++] = z;
    }
  }
  if (n < 5) return 0;
  std::nth_element(vals, vals + n / 2, vals + n);
  return vals[n / 2];
}

}  // namespace

ObjectModel BuildObjectModel(int obj_id, const std::vector<LearnedView>& views, const OrbOptions& options,
                             double image_scale) {
  ObjectModel m;
  m.obj_id = obj_id;
  std::vector<cv::Mat> descs;
  for (std::size_t vi = 0; vi < views.size(); ++vi) {
    const LearnedView& v = views[vi];
    cv::Mat color = v.color, depth = v.depth, mask = v.mask;
    CameraIntrinsics K = v.intrinsics;
    if (color.empty() || depth.empty() || mask.empty()) {
      m.features_per_view.push_back(0);
      continue;
    }
    if (std::abs(image_scale - 1.0) > 1e-9) {
      cv::resize(v.color, color, cv::Size(), image_scale, image_scale, cv::INTER_AREA);
      cv::resize(v.depth, depth, color.size(), 0, 0, cv::INTER_NEAREST);
      cv::resize(v.mask, mask, color.size(), 0, 0, cv::INTER_NEAREST);
      // Pixel centres: x' + 0.5 = s (x + 0.5).
      K.fx *= image_scale;
      K.fy *= image_scale;
      K.cx = (K.cx + 0.5) * image_scale - 0.5;
      K.cy = (K.cy + 0.5) * image_scale - 0.5;
    }
    const Features f = ExtractFeatures(color, options, mask);
    const Eigen::Isometry3d obj_from_cam = v.cam_from_obj.inverse();
    int kept = 0;
    for (std::size_t k = 0; k < f.keypoints.size(); ++k) {
      const cv::Point2f& pt = f.keypoints[k].pt;
      const int u = static_cast<int>(std::lround(pt.x)), w = static_cast<int>(std::lround(pt.y));
      if (u < 0 || w < 0 || u >= depth.cols || w >= depth.rows) continue;
      if (mask.at<std::uint8_t>(w, u) == 0) continue;
      const float z = RobustDepth(depth, mask, u, w);
      if (z <= 0) continue;
      const Eigen::Vector3d p_cam = K.Unproject(Eigen::Vector2d(pt.x, pt.y), static_cast<double>(z));
      const Eigen::Vector3d p = obj_from_cam * p_cam;
      m.points.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
      m.view_of.push_back(static_cast<int>(vi));
      descs.push_back(f.descriptors.row(static_cast<int>(k)));
      ++kept;
    }
    m.features_per_view.push_back(kept);
  }
  if (!descs.empty()) {
    cv::vconcat(descs, m.descriptors);
  } else {
    m.descriptors = EmptyDescriptors(options);
  }
  return m;
}

LearnedView LearnedViewFromTraining(const TrainingView& view, int view_index) {
  LearnedView v;
  v.obj_id = view.obj_id;
  v.view_index = view_index;
  v.color = view.image.color;
  v.depth = view.image.depth;
  v.intrinsics = view.image.intrinsics;
  v.mask = view.mask;
  v.cam_from_obj = view.cam_from_obj;
  v.cam_from_obj_exact = view.cam_from_obj;
  return v;
}

std::vector<LearnedView> LearnedViewsFromTraining(const std::vector<TrainingView>& views) {
  std::vector<LearnedView> out;
  out.reserve(views.size());
  for (std::size_t i = 0; i < views.size(); ++i) out.push_back(LearnedViewFromTraining(views[i], static_cast<int>(i)));
  return out;
}

namespace {
template <typename T>
void AppendRaw(std::string& s, const std::vector<T>& v) {
  const std::uint64_t n = v.size();
  s.append(reinterpret_cast<const char*>(&n), sizeof(n));
  if (!v.empty()) s.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}
}  // namespace

std::string ModelFingerprint(const ModelLibrary& library, int obj_id) {
  const auto m = library.Get(obj_id);
  std::string s = "model " + std::to_string(obj_id) + " " + m->name + "\n";
  AppendRaw(s, m->mesh.positions);
  AppendRaw(s, m->mesh.uvs);
  AppendRaw(s, m->mesh.colors);
  AppendRaw(s, m->mesh.triangles);
  AppendRaw(s, m->mesh.face_material);
  for (const Material& mat : m->mesh.materials) {
    s.append(reinterpret_cast<const char*>(mat.base_color.data()), 3 * sizeof(float));
    if (mat.texture) {
      s += "tex " + std::to_string(mat.texture->width) + "x" + std::to_string(mat.texture->height);
      AppendRaw(s, mat.texture->rgb);
    }
  }
  return s;
}

namespace {
constexpr char kMagicV1[8] = {'T', 'O', 'D', 'M', 'B', '0', '0', '1'};  // ORB only
// v2: per object the descriptor type (CV_8U or CV_32F) and width before the bytes.
constexpr char kMagic[8] = {'T', 'O', 'D', 'M', 'B', '0', '0', '2'};

template <typename T>
void Put(std::ofstream& f, const T& v) {
  f.write(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <typename T>
void PutVec(std::ofstream& f, const std::vector<T>& v) {
  Put<std::uint64_t>(f, v.size());
  if (!v.empty()) f.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(v.size() * sizeof(T)));
}
template <typename T>
bool Get(std::ifstream& f, T* v) {
  return static_cast<bool>(f.read(reinterpret_cast<char*>(v), sizeof(T)));
}
template <typename T>
bool GetVec(std::ifstream& f, std::vector<T>* v, std::uint64_t max_n = 1ull << 28) {
  std::uint64_t n = 0;
  if (!Get(f, &n) || n > max_n) return false;
  v->resize(n);
  return n == 0 || static_cast<bool>(f.read(reinterpret_cast<char*>(v->data()), static_cast<std::streamsize>(n * sizeof(T))));
}
}  // namespace

void SaveModelbase(const Modelbase& mb, const std::filesystem::path& file) {
  const std::filesystem::path tmp = file.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw std::runtime_error("tod: cannot write modelbase cache " + tmp.string());
    // ORB-only modelbases keep the v1 layout (readable by earlier builds sharing the cache).
    bool v1 = true;
    for (const ObjectModel& o : mb.objects)
      v1 = v1 && (o.descriptors.cols == 0 || (o.descriptors.type() == CV_8U && o.descriptors.cols == 32));
    const char* magic = v1 ? kMagicV1 : kMagic;
    f.write(magic, sizeof(kMagic));
    Put<std::uint64_t>(f, mb.objects.size());
    for (const ObjectModel& o : mb.objects) {
      Put<std::int32_t>(f, o.obj_id);
      PutVec(f, o.points);
      PutVec(f, o.view_of);
      PutVec(f, o.features_per_view);
      if (!v1) {  // (an object without any descriptor matrix is stored as 0 x 32 binary)
        Put<std::int32_t>(f, o.descriptors.cols == 0 ? CV_8U : o.descriptors.type());
        Put<std::int32_t>(f, o.descriptors.cols == 0 ? 32 : o.descriptors.cols);
      }
      std::vector<std::uint8_t> d(o.descriptors.total() * o.descriptors.elemSize());
      if (!d.empty()) {
        cv::Mat c = o.descriptors.isContinuous() ? o.descriptors : o.descriptors.clone();
        std::copy(c.data, c.data + d.size(), d.begin());
      }
      PutVec(f, d);
      const std::int32_t ints[4] = {o.views_rendered, o.views_posed, o.views_fallback, o.views_failed};
      f.write(reinterpret_cast<const char*>(ints), sizeof(ints));
      const double dbl[3] = {o.median_translation_error_m, o.median_rotation_error_deg, o.learn_seconds};
      f.write(reinterpret_cast<const char*>(dbl), sizeof(dbl));
    }
    f.write(magic, sizeof(kMagic));  // trailer: detects truncation
    if (!f) throw std::runtime_error("tod: cannot write modelbase cache " + tmp.string());
  }
  std::filesystem::rename(tmp, file);
}

bool LoadModelbase(const std::filesystem::path& file, Modelbase* mb) {
  std::ifstream f(file, std::ios::binary);
  if (!f) return false;
  char magic[8];
  if (!f.read(magic, 8)) return false;
  const bool v1 = std::equal(magic, magic + 8, kMagicV1);
  if (!v1 && !std::equal(magic, magic + 8, kMagic)) return false;
  std::uint64_t n = 0;
  if (!Get(f, &n) || n > 100000) return false;
  Modelbase out;
  for (std::uint64_t i = 0; i < n; ++i) {
    ObjectModel o;
    std::int32_t id = 0;
    if (!Get(f, &id)) return false;
    o.obj_id = id;
    std::vector<std::uint8_t> d;
    if (!GetVec(f, &o.points) || !GetVec(f, &o.view_of) || !GetVec(f, &o.features_per_view)) return false;
    std::int32_t type = CV_8U, cols = 32;
    if (!v1 && (!Get(f, &type) || !Get(f, &cols))) return false;
    if ((type != CV_8U && type != CV_32F) || cols <= 0 || cols > 4096) return false;
    if (!GetVec(f, &d)) return false;
    const std::size_t elem = type == CV_32F ? 4 : 1;
    if (d.size() != o.points.size() * static_cast<std::size_t>(cols) * elem || o.view_of.size() != o.points.size())
      return false;
    o.descriptors = cv::Mat(static_cast<int>(o.points.size()), cols, type);
    if (!d.empty()) std::copy(d.begin(), d.end(), o.descriptors.data);
    std::int32_t ints[4];
    double dbl[3];
    if (!f.read(reinterpret_cast<char*>(ints), sizeof(ints)) || !f.read(reinterpret_cast<char*>(dbl), sizeof(dbl)))
      return false;
    o.views_rendered = ints[0];
    o.views_posed = ints[1];
    o.views_fallback = ints[2];
    o.views_failed = ints[3];
    o.median_translation_error_m = dbl[0];
    o.median_rotation_error_deg = dbl[1];
    o.learn_seconds = dbl[2];
    out.objects.push_back(std::move(o));
  }
  if (!f.read(magic, 8) || !std::equal(magic, magic + 8, v1 ? kMagicV1 : kMagic)) return false;
  *mb = std::move(out);
  return true;
}

}  // namespace testbed::tod
