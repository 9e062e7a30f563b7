#include "detectors/rococo/rococo_detector.h"

#include <algorithm>
#include <chrono>
#include <mutex>
#include <optional>
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "detectors/fast3d/depth_scale.h"
#include "detectors/rococo/cooccurrence.h"
#include "detectors/rococo/texture_shape.h"
#include "sim/depth_cloud.h"

namespace testbed {

using namespace rococo;

const std::vector<ParamSpec>& RococoParamSpecs() {
  static const std::vector<ParamSpec> specs = {
      ParamSpec::Int("clusters", 8, "k-means clusters of an object's receptive-field vectors (paper: not given)", 1, 32),
      ParamSpec::Int("distance_bins", 3, "co-occurrence distances 1, 2, 4, ... pixels of the half-size image", 1, 6),
      ParamSpec::Number("cluster_radius_scale", 2.0, "a pixel belongs to a cluster within this x its RMS radius", 0.1, 10),
      ParamSpec::Number("ch_threshold", 0.3, "co-occurrence histogram intersection of a hypothesis", 0, 1),
      ParamSpec::Int("stride_px", 4, "window grid step on the half-size image", 1, 64),
      ParamSpec::Int("candidates", 5, "best windows per object checked by texture / shape", 1, 100),
      ParamSpec::Number("texture_threshold", 2.5, "rococo: Haar texture distance (log variances) of a hypothesis", 0, 100),
      ParamSpec::Number("radius_mm", 25, "rococo3d: sphere radius of a shape word, mm", 2, 500),
      ParamSpec::Int("word_bins", 8, "rococo3d: distance-histogram bins of a word", 2, 64),
      ParamSpec::Int("vocabulary", 20, "rococo3d: words in the vocabulary (k-means)", 2, 1000),
      ParamSpec::Number("phrase_threshold", 0.5, "rococo3d: phrase intersection of a hypothesis", 0, 1),
      ParamSpec::Int("phrase_stride_px", 6, "rococo3d: pixel step of the phrase's points", 1, 64),
      ParamSpec::Int("word_step_px", 1, "rococo3d: pixel step inside a word's square (paper: every pixel)", 1, 64),
      ParamSpec::Number("phrase_core", 0.6,
                        "rococo3d: phrases over the central fraction (width and height) of the reference box and of "
                        "the query window, the same rule for both (keeps the table and the neighbours out)",
                        0.1, 1),
      ParamSpec::Int("training_views", 6, "turntable views per object", 1, 360),
      ParamSpec::Number("training_elevation_deg", 35, "turntable elevation", 0, 89),
      ParamSpec::Number("training_distance_m", 1.0, "turntable distance (paper: 523 mm; the Kinect sees from 0.8 m)", 0.3, 5),
      ParamSpec::Number("depth_scale_a", 0.001716, "scale-depth line y = a x + b: a (paper: 0.001716)", 1e-6, 1),
      ParamSpec::Number("depth_scale_b", 0.2735, "scale-depth line: b, mm per pixel (paper: 0.2735)", -100, 100),
      ParamSpec::String("stages", "",
                        "override of the registered mode: rfch | rococo | rococo3d (empty: the detector's own; lets one "
                        "experiment compare the three)"),
      ParamSpec::Int("seed", 1, "k-means seed", 0, 1e15),
  };
  return specs;
}

namespace {

struct ReferenceView {
  cv::Size box_half;           // object box on the half-size image
  double depth_m = 0;          // median depth of the object
  std::vector<float> ch;
  std::array<float, 9> texture{};
  std::vector<float> phrase;
};

struct ObjectModel {
  int obj_id = 0;
  double band_m = 0.1;  // depth band of the phrase's points around the window centre
  ClusterSet clusters;
  std::vector<ReferenceView> views;
};

struct Candidate {
  double score = 0;
  cv::Rect half_rect;
  int view = 0;
};

std::vector<int> Distances(int bins) {
  std::vector<int> d;
  for (int k = 0; k < bins; ++k) d.push_back(1 << k);
  return d;
}

cv::Mat Half(const cv::Mat& m, int interpolation) {
  cv::Mat h;
  cv::resize(m, h, cv::Size(m.cols / 2, m.rows / 2), 0, 0, interpolation);
  return h;
}

double MedianDepth(const cv::Mat& depth, const cv::Mat& mask) {
  std::vector<float> z;
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x)
      if (mask.at<unsigned char>(y, x) && depth.at<float>(y, x) > 0) z.push_back(depth.at<float>(y, x));
  if (z.empty()) return 0;
  std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
  return z[z.size() / 2];
}

// The central `fraction` (width and height) of `r`.
cv::Rect Core(const cv::Rect& r, double fraction) {
  const int w = std::max(1, static_cast<int>(r.width * fraction + 0.5)), h = std::max(1, static_cast<int>(r.height * fraction + 0.5));
  return cv::Rect(r.x + (r.width - w) / 2, r.y + (r.height - h) / 2, w, h);
}

double Iou(const cv::Rect& a, const cv::Rect& b) {
  const double i = (a & b).area();
  return i > 0 ? i / (a.area() + b.area() - i) : 0;
}

}  // namespace

struct RococoDetector::Impl {
  int clusters = 8, stride = 4, candidates = 5, word_bins = 8, vocabulary_size = 20, phrase_stride = 6, word_step = 1;
  double phrase_core = 0.6;
  std::vector<int> distances;
  double radius_scale = 2, ch_threshold = 0.3, texture_threshold = 2.5, radius_m = 0.025, phrase_threshold = 0.5;
  fast3d::DepthScaleFunction depth_scale;
  std::uint64_t seed = 1;
  std::vector<ObjectModel> objects;
  Vocabulary vocabulary;
  double time_train_s = 0;
  mutable std::mutex mutex;
  mutable double n_calls = 0, sum_features_s = 0, sum_search_s = 0, sum_verify_s = 0, sum_total_s = 0,
                 sum_detections = 0, sum_hypotheses = 0, sum_texture_rejected = 0, sum_shape_rejected = 0;

  std::vector<Candidate> Search(const ObjectModel& o, const cv::Mat& features_half, const cv::Mat& depth) const;
};

RococoDetector::RococoDetector(Mode mode, DetectorParams params)
    : mode_(mode),
      registered_name_(mode == Mode::kRfch ? "rfch" : mode == Mode::kRococo ? "rococo" : "rococo3d"),
      params_(std::move(params)),
      impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  const std::string stages = params_.String("stages");
  if (stages == "rfch") mode_ = Mode::kRfch;
  else if (stages == "rococo") mode_ = Mode::kRococo;
  else if (stages == "rococo3d") mode_ = Mode::kRococo3d;
  else if (!stages.empty())
    throw std::invalid_argument("detector '" + Name() + "': parameter 'stages': must be rfch, rococo, rococo3d or empty (got " +
                                stages + ")");
  m.clusters = static_cast<int>(params_.Int("clusters"));
  m.distances = Distances(static_cast<int>(params_.Int("distance_bins")));
  m.radius_scale = params_.Number("cluster_radius_scale");
  m.ch_threshold = params_.Number("ch_threshold");
  m.stride = static_cast<int>(params_.Int("stride_px"));
  m.candidates = static_cast<int>(params_.Int("candidates"));
  m.texture_threshold = params_.Number("texture_threshold");
  m.radius_m = 1e-3 * params_.Number("radius_mm");
  m.word_bins = static_cast<int>(params_.Int("word_bins"));
  m.vocabulary_size = static_cast<int>(params_.Int("vocabulary"));
  m.phrase_threshold = params_.Number("phrase_threshold");
  m.phrase_stride = static_cast<int>(params_.Int("phrase_stride_px"));
  m.word_step = static_cast<int>(params_.Int("word_step_px"));
  m.phrase_core = params_.Number("phrase_core");
  m.depth_scale.a = params_.Number("depth_scale_a");
  m.depth_scale.b = params_.Number("depth_scale_b");
  if (m.depth_scale.MmPerPixel(100) <= 0)
    throw std::invalid_argument("detector '" + Name() + "': parameter 'depth_scale_b': a * 100 mm + b must be > 0");
  m.seed = static_cast<std::uint64_t>(params_.Int("seed"));
}

RococoDetector::~RococoDetector() = default;

std::string RococoDetector::Name() const { return registered_name_; }

std::string RococoDetector::Description() const {
  switch (mode_) {
    case Mode::kRfch: return "paper 001 RFCH: receptive-field co-occurrence histograms, windowed intersection";
    case Mode::kRococo: return "paper 001 ROCOCO: RFCH + Haar-wavelet texture check";
    default: return "paper 001 ROCOCO+3D: ROCOCO + 3D distance-histogram words and phrases";
  }
}

namespace {

// One object's clusters and reference views (histogram, box, depth, texture); phrases later.
ObjectModel LearnObject(int obj_id, const std::vector<TrainingView>& views, int k, double radius_scale,
                        const std::vector<int>& distances, std::uint64_t seed) {
  ObjectModel o;
  o.obj_id = obj_id;
  cv::Mat samples(0, 5, CV_32F);
  std::vector<cv::Mat> half_features, half_masks;
  for (const TrainingView& v : views) {
    half_features.push_back(PixelFeatures(Half(v.image.color, cv::INTER_AREA)));
    half_masks.push_back(Half(v.mask, cv::INTER_NEAREST));
    samples.push_back(MaskedSamples(half_features.back(), half_masks.back(), 2));
  }
  if (samples.rows < k) return o;
  o.clusters = LearnClusters(samples, k, seed, radius_scale);
  for (std::size_t i = 0; i < views.size(); ++i) {
    const cv::Rect box = cv::boundingRect(half_masks[i]);
    const double z = MedianDepth(views[i].image.depth, views[i].mask);
    if (box.area() < 16 || !(z > 0)) continue;
    ReferenceView r;
    r.box_half = box.size();
    r.depth_m = z;
    const CooccurrenceIntegral ch(AssignClusters(half_features[i], o.clusters), o.clusters.size(), distances);
    r.ch = ch.Window(box);
    cv::Mat gray;
    cv::cvtColor(views[i].image.color, gray, cv::COLOR_BGR2GRAY);
    const cv::Rect full(2 * box.x, 2 * box.y, 2 * box.width, 2 * box.height);
    r.texture = HaarTexture(gray(full & cv::Rect(0, 0, gray.cols, gray.rows)));
    o.views.push_back(std::move(r));
  }
  return o;
}

}  // namespace

void RococoDetector::Train(const ModelLibrary& library, const TrainingRenderer& renderer) {
  const auto t0 = std::chrono::steady_clock::now();
  Impl& m = *impl_;
  m.objects.clear();
  std::vector<std::vector<TrainingView>> all_views;
  for (int id : library.Ids()) {
    std::vector<TrainingView> views = renderer.Turntable(id, static_cast<int>(params_.Int("training_views")),
                                                         params_.Number("training_elevation_deg"),
                                                         params_.Number("training_distance_m"));
    ObjectModel o = LearnObject(id, views, m.clusters, m.radius_scale, m.distances, m.seed);
    o.band_m = 0.6 * library.Get(id)->info.diameter;
    if (o.views.empty()) continue;
    m.objects.push_back(std::move(o));
    all_views.push_back(std::move(views));
  }
  if (mode_ == Mode::kRococo3d) {
    // Vocabulary over every object's words, then one phrase per reference view.
    cv::Mat raw(0, m.word_bins, CV_32F);
    std::vector<OrganizedCloud> clouds;
    for (const auto& views : all_views)
      for (const TrainingView& v : views) {
        clouds.push_back(DepthToCloud(v.image));
        Phrase(clouds.back(), v.mask, Core(cv::boundingRect(v.mask), m.phrase_core), m.phrase_stride, 0, 0, m.radius_m,
               m.word_bins, m.depth_scale, Vocabulary{}, &raw, m.word_step);
      }
    m.vocabulary = LearnVocabulary(raw, m.vocabulary_size, m.seed);
    std::size_t c = 0;
    for (std::size_t i = 0; i < m.objects.size(); ++i) {
      std::size_t k = 0;
      for (const TrainingView& v : all_views[i]) {
        const OrganizedCloud& cloud = clouds[c++];
        if (k >= m.objects[i].views.size()) continue;
        m.objects[i].views[k++].phrase = Phrase(cloud, v.mask, Core(cv::boundingRect(v.mask), m.phrase_core),
                                                m.phrase_stride, 0, 0, m.radius_m, m.word_bins, m.depth_scale,
                                                m.vocabulary, nullptr, m.word_step);
      }
    }
  }
  m.time_train_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::vector<Candidate> RococoDetector::Impl::Search(const ObjectModel& o, const cv::Mat& features_half,
                                                    const cv::Mat& depth) const {
  const CooccurrenceIntegral ch(AssignClusters(features_half, o.clusters), o.clusters.size(), distances);
  std::vector<Candidate> all;
  for (int y = 0; y < features_half.rows; y += stride)
    for (int x = 0; x < features_half.cols; x += stride) {
      const float z = depth.at<float>(std::min(depth.rows - 1, 2 * y), std::min(depth.cols - 1, 2 * x));
      if (!(z > 0)) continue;
      for (std::size_t v = 0; v < o.views.size(); ++v) {
        const ReferenceView& r = o.views[v];
        const double s = depth_scale.Scale(1000.0 * r.depth_m, 1000.0 * z);
        const int w = std::max(4, static_cast<int>(r.box_half.width * s + 0.5));
        const int h = std::max(4, static_cast<int>(r.box_half.height * s + 0.5));
        const cv::Rect rect(x - w / 2, y - h / 2, w, h);
        const double score = ch.Intersection(rect, r.ch);
        if (score >= ch_threshold) all.push_back({score, rect, static_cast<int>(v)});
      }
    }
  std::sort(all.begin(), all.end(), [](const Candidate& a, const Candidate& b) { return a.score > b.score; });
  std::vector<Candidate> kept;
  for (const Candidate& c : all) {
    if (static_cast<int>(kept.size()) >= candidates) break;
    bool overlaps = false;
    for (const Candidate& k : kept) overlaps = overlaps || Iou(c.half_rect, k.half_rect) > 0.3;
    if (!overlaps) kept.push_back(c);
  }
  return kept;
}

Detections RococoDetector::Detect(const Capture& capture) const {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const Impl& m = *impl_;
  const SensorImage& image = capture.Image(0);
  if (image.color.empty() || image.depth.empty() || image.color.size() != image.depth.size())
    throw std::invalid_argument(Name() + ": a capture needs colour and depth of one size");
  const cv::Mat features_half = PixelFeatures(Half(image.color, cv::INTER_AREA));
  cv::Mat gray;
  cv::cvtColor(image.color, gray, cv::COLOR_BGR2GRAY);
  OrganizedCloud cloud;
  if (mode_ == Mode::kRococo3d) cloud = DepthToCloud(image);
  const auto t1 = Clock::now();
  double search_s = 0, verify_s = 0;
  int hypotheses = 0, texture_rejected = 0, shape_rejected = 0;
  std::vector<std::pair<Detection, cv::Rect>> found;
  const cv::Rect frame(0, 0, image.color.cols, image.color.rows);
  for (const ObjectModel& o : m.objects) {
    const auto s0 = Clock::now();
    const std::vector<Candidate> cands = m.Search(o, features_half, image.depth);
    const auto s1 = Clock::now();
    hypotheses += static_cast<int>(cands.size());
    // One hypothesis per object: its verified window of the highest score (for rfch and
    // rococo the first verified one, the candidates being in co-occurrence order; for
    // rococo3d the score is co-occurrence x phrase intersection, so the shape re-ranks).
    std::optional<std::pair<Detection, cv::Rect>> best;
    for (const Candidate& c : cands) {
      const cv::Rect full = cv::Rect(2 * c.half_rect.x, 2 * c.half_rect.y, 2 * c.half_rect.width,
                                     2 * c.half_rect.height) & frame;
      if (full.area() < 16) continue;
      const ReferenceView& r = o.views[static_cast<std::size_t>(c.view)];
      double score = c.score;
      if (mode_ != Mode::kRfch && TextureDistance(HaarTexture(gray(full)), r.texture) > m.texture_threshold) {
        ++texture_rejected;
        continue;
      }
      if (mode_ == Mode::kRococo3d) {
        const cv::Point centre(full.x + full.width / 2, full.y + full.height / 2);
        const float z = image.depth.at<float>(centre);
        const std::vector<float> p = Phrase(cloud, cv::Mat(), Core(full, m.phrase_core), m.phrase_stride, z, o.band_m,
                                            m.radius_m, m.word_bins, m.depth_scale, m.vocabulary, nullptr, m.word_step);
        const double pi = p.empty() || r.phrase.empty() ? 0.0 : HistogramIntersection(p, r.phrase);
        if (pi < m.phrase_threshold) {
          ++shape_rejected;
          continue;
        }
        score *= pi;
      }
      Detection d;
      d.obj_id = o.obj_id;
      d.score = score;
      d.box = std::array<double, 4>{double(full.x), double(full.y), double(full.width), double(full.height)};
      d.sensor = image.camera;
      const cv::Point centre(full.x + full.width / 2, full.y + full.height / 2);
      const float z = image.depth.at<float>(centre);
      if (z > 0)
        d.world_position = image.world_from_cam * image.intrinsics.Unproject(Eigen::Vector2d(centre.x, centre.y), double(z));
      if (!best || d.score > best->first.score) best.emplace(std::move(d), full);
    }
    if (best) found.push_back(std::move(*best));
    search_s += std::chrono::duration<double>(s1 - s0).count();
    verify_s += std::chrono::duration<double>(Clock::now() - s1).count();
  }
  // One label per region: the higher score wins.
  std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) { return a.first.score > b.first.score; });
  Detections out;
  std::vector<cv::Rect> taken;
  for (auto& [d, rect] : found) {
    bool overlaps = false;
    for (const cv::Rect& t : taken) overlaps = overlaps || Iou(rect, t) > 0.5;
    if (overlaps) continue;
    taken.push_back(rect);
    out.detections.push_back(std::move(d));
  }
  const double total = std::chrono::duration<double>(Clock::now() - t0).count();
  std::lock_guard<std::mutex> lock(m.mutex);
  m.n_calls += 1;
  m.sum_features_s += std::chrono::duration<double>(t1 - t0).count();
  m.sum_search_s += search_s;
  m.sum_verify_s += verify_s;
  m.sum_total_s += total;
  m.sum_detections += static_cast<double>(out.detections.size());
  m.sum_hypotheses += hypotheses;
  m.sum_texture_rejected += texture_rejected;
  m.sum_shape_rejected += shape_rejected;
  return out;
}

std::string RococoDetector::StatisticsJson() const {
  const Impl& m = *impl_;
  nlohmann::json j;
  std::size_t views = 0;
  for (const ObjectModel& o : m.objects) views += o.views.size();
  j["training"] = {{"objects", m.objects.size()}, {"reference_views", views},
                   {"vocabulary", m.vocabulary.words.rows}, {"time_train_s", m.time_train_s}};
  std::lock_guard<std::mutex> lock(m.mutex);
  nlohmann::json q;
  q["captures"] = m.n_calls;
  if (m.n_calls > 0) {
    const double n = m.n_calls;
    q["mean_detections"] = m.sum_detections / n;
    q["mean_hypotheses"] = m.sum_hypotheses / n;
    q["mean_texture_rejected"] = m.sum_texture_rejected / n;
    q["mean_shape_rejected"] = m.sum_shape_rejected / n;
    q["mean_time_features_s"] = m.sum_features_s / n;
    q["mean_time_search_s"] = m.sum_search_s / n;
    q["mean_time_verify_s"] = m.sum_verify_s / n;
    q["mean_time_total_s"] = m.sum_total_s / n;
  }
  j["query"] = q;
  return j.dump();
}

}  // namespace testbed
