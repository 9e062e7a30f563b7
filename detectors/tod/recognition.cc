#include "detectors/tod/recognition.h"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <set>

#include <opencv2/imgproc.hpp>

#include "core/cpu_time.h"
#include "core/parallel.h"
#include "core/random.h"

namespace testbed::tod {

// ---------------------------------------------------------------------------------------
// Recognizer

namespace {

double Seconds(Recognizer::Clock::time_point a, Recognizer::Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

cv::Mat EmptyLike(const Modelbase& mb) {
  for (const ObjectModel& m : mb.objects)
    if (m.descriptors.cols > 0) return cv::Mat(0, m.descriptors.cols, m.descriptors.type());
  return cv::Mat(0, 32, CV_8U);
}

}  // namespace

Recognizer::Recognizer(Modelbase modelbase, RecognitionOptions options, std::uint64_t index_seed)
    : modelbase_(std::move(modelbase)), options_(std::move(options)) {
  options_.detect_match.threads = options_.refine_match.threads = options_.threads;
  const cv::Mat empty = EmptyLike(modelbase_);
  std::vector<cv::Mat> all;
  per_object_.resize(modelbase_.objects.size());
  for (size_t o = 0; o < modelbase_.objects.size(); ++o) {
    const ObjectModel& m = modelbase_.objects[o];
    std::vector<std::pair<int, int>> owners;
    for (int r = 0; r < m.NumFeatures(); ++r) {
      owners.emplace_back(static_cast<int>(o), r);
      all_owners_.emplace_back(static_cast<int>(o), r);
    }
    if (m.NumFeatures() > 0) all.push_back(m.descriptors);
    per_object_owners_.push_back(std::move(owners));
  }
  // The indices are independent: build them in parallel (each is seeded on its own).
  const int n = static_cast<int>(modelbase_.objects.size());
  ParallelFor(static_cast<std::size_t>(n + 1), options_.threads, [&](std::size_t ti) {
    const int t = static_cast<int>(ti);
    if (t == n) {
      cv::Mat all_desc = empty;
      if (!all.empty()) cv::vconcat(all, all_desc);
      all_ = std::make_unique<FeatureIndex>(all_desc, options_.detect_match, HashKey({index_seed, 1}));
      return;
    }
    const ObjectModel& m = modelbase_.objects[static_cast<size_t>(t)];
    per_object_[static_cast<size_t>(t)] = std::make_unique<FeatureIndex>(
        m.NumFeatures() > 0 ? m.descriptors : empty, options_.refine_match,
        HashKey({index_seed, 2, static_cast<std::uint64_t>(t)}));
  });
}

Recognizer::~Recognizer() = default;

RecognitionResult Recognizer::Recognize(const cv::Mat& image, const CameraIntrinsics& K, const OrbOptions& orb,
                                        std::uint64_t seed, double pixel_scale) const {
  PoseOptions detect_pose = options_.detect_pose, refine_pose = options_.refine_pose;
  detect_pose.max_projection_error_px *= pixel_scale;
  refine_pose.max_projection_error_px *= pixel_scale;
  const double cpu0 = ProcessCpuSeconds();
  const auto t0 = Clock::now();
  RecognitionResult r;
  r.query = ExtractFeatures(image, orb);
  const auto t1 = Clock::now();
  r.stats.query_features = static_cast<int>(r.query.keypoints.size());
  r.stats.time_features_s = Seconds(t0, t1);
  if (r.query.keypoints.empty()) {
    r.stats.time_total_s = Seconds(t0, Clock::now());
    r.stats.cpu_total_s = ProcessCpuSeconds() - cpu0;
    return r;
  }
  const auto t3 = DetectStage(K, detect_pose, seed, t1, &r);
  RefineStage(K, refine_pose, seed, &r);
  const auto t4 = Clock::now();
  r.stats.time_refine_s = Seconds(t3, t4);
  r.stats.accepted = static_cast<int>(r.accepted.size());
  r.stats.time_total_s = Seconds(t0, t4);
  r.stats.cpu_total_s = ProcessCpuSeconds() - cpu0;
  return r;
}

Recognizer::Clock::time_point Recognizer::DetectStage(const CameraIntrinsics& K, const PoseOptions& detect_pose,
                                                      std::uint64_t seed, Clock::time_point t1,
                                                      RecognitionResult* out) const {
  RecognitionResult& r = *out;
  // Detection step: all objects at once.
  r.detect_correspondences = MatchFeatures(*all_, all_owners_, r.query.descriptors, options_.detect_match);
  const auto t2 = Clock::now();
  r.stats.detect_correspondences = static_cast<int>(r.detect_correspondences.size());
  r.stats.time_detect_match_s = Seconds(t1, t2);
  std::vector<std::vector<int>> by_object(modelbase_.objects.size());
  for (size_t i = 0; i < r.detect_correspondences.size(); ++i)
    by_object[static_cast<size_t>(r.detect_correspondences[i].object)].push_back(static_cast<int>(i));
  // One RANSAC run per object, in parallel; each seeded by (seed, object) only.
  std::vector<std::vector<Guess>> per_object(by_object.size());
  std::vector<long long> samples(by_object.size(), 0);
  ParallelFor(by_object.size(), options_.threads, [&](std::size_t oi) {
    const size_t o = static_cast<size_t>(oi);
    per_object[o] = EstimateGuesses(r.detect_correspondences, by_object[o], r.query.keypoints, modelbase_, K,
                                    detect_pose, HashKey({seed, 1, o}), nullptr, &samples[o]);
  });
  for (size_t o = 0; o < per_object.size(); ++o) {
    for (Guess& x : per_object[o]) r.initial_guesses.push_back(std::move(x));
    r.stats.ransac_iterations += static_cast<int>(samples[o]);
  }
  // Ranking r_S = |S| (stable: ties keep object order, then RANSAC order).
  std::stable_sort(r.initial_guesses.begin(), r.initial_guesses.end(),
                   [](const Guess& a, const Guess& b) { return a.NumInliers() > b.NumInliers(); });
  const auto t3 = Clock::now();
  r.stats.time_detect_pose_s = Seconds(t2, t3);
  r.stats.initial_guesses = static_cast<int>(r.initial_guesses.size());
  for (const Guess& g : r.initial_guesses) r.stats.initial_guess_inliers.push_back(g.NumInliers());
  return t3;
}

void Recognizer::RefineStage(const CameraIntrinsics& K, const PoseOptions& refine_pose, std::uint64_t seed,
                             RecognitionResult* out) const {
  RecognitionResult& r = *out;
  // Refinement and rejection, in ranking order. Refinement depends only on the object
  // (its model against the whole query), so each object is refined at most once.
  std::set<int> refined;
  for (const Guess& g : r.initial_guesses) {
    if (!options_.all_guesses && !r.accepted.empty()) break;
    if (!refined.insert(g.object).second) continue;
    const size_t o = static_cast<size_t>(g.object);
    std::vector<Correspondence> rc =
        MatchFeatures(*per_object_[o], per_object_owners_[o], r.query.descriptors, options_.refine_match);
    ++r.stats.refinements;
    r.stats.refine_correspondences = static_cast<int>(rc.size());
    std::vector<int> all_idx(rc.size());
    for (size_t i = 0; i < rc.size(); ++i) all_idx[i] = static_cast<int>(i);
    // Seeds: the guess being refined (and, for all_guesses, every initial guess of its
    // object, so that each instance can be refined).
    std::vector<Eigen::Isometry3d> seeds{g.cam_from_obj};
    if (options_.all_guesses) {
      for (const Guess& h : r.initial_guesses)
        if (h.object == g.object && &h != &g) seeds.push_back(h.cam_from_obj);
    }
    long long n_samples = 0;
    std::vector<Guess> rg = EstimateGuesses(rc, all_idx, r.query.keypoints, modelbase_, K, refine_pose,
                                            HashKey({seed, 2, o}), &seeds, &n_samples);
    r.stats.ransac_iterations += static_cast<int>(n_samples);
    std::stable_sort(rg.begin(), rg.end(), [](const Guess& a, const Guess& b) { return a.NumInliers() > b.NumInliers(); });
    for (Guess& x : rg) {
      if (x.NumInliers() < options_.accept_threshold) break;
      if (r.accepted.empty()) r.stats.refine_inliers = x.NumInliers();
      r.accepted.push_back(std::move(x));
      r.refine_correspondences.push_back(rc);
      if (!options_.all_guesses) break;  // the refined guess: the best one
    }
  }
}

cv::Mat DrawRecognition(const cv::Mat& color, const RecognitionResult& r, const Modelbase& mb,
                        const CameraIntrinsics& K) {
  cv::Mat out = color.channels() == 3 ? color.clone() : cv::Mat();
  if (out.empty()) cv::cvtColor(color, out, cv::COLOR_GRAY2BGR);
  for (const cv::KeyPoint& k : r.query.keypoints) cv::circle(out, k.pt, 1, cv::Scalar(120, 120, 120), -1);
  const cv::Scalar colours[] = {{0, 255, 0}, {0, 200, 255}, {255, 0, 255}, {255, 255, 0}, {0, 0, 255}};
  for (size_t gi = 0; gi < r.accepted.size(); ++gi) {
    const Guess& g = r.accepted[gi];
    const cv::Scalar col = colours[std::min<size_t>(gi, 4)];
    const auto& corr = r.refine_correspondences[gi];
    for (int i : g.inliers) {
      const Correspondence& c = corr[static_cast<size_t>(i)];
      const cv::Point2f q = r.query.keypoints[static_cast<size_t>(c.query)].pt;
      const cv::Point3f& P = mb.objects[static_cast<size_t>(c.object)].points[static_cast<size_t>(c.model)];
      const Eigen::Vector3d x = g.cam_from_obj * Eigen::Vector3d(P.x, P.y, P.z);
      const Eigen::Vector2d px = K.Project(x);
      const cv::Point2f pr(static_cast<float>(px.x()), static_cast<float>(px.y()));
      cv::circle(out, q, 3, col, 1);
      cv::line(out, q, pr, cv::Scalar(0, 0, 255), 1);
    }
    // Object axes (5 cm).
    auto proj = [&](const Eigen::Vector3d& p) {
      const Eigen::Vector2d px = K.Project(g.cam_from_obj * p);
      return cv::Point(static_cast<int>(px.x()), static_cast<int>(px.y()));
    };
    const cv::Point o = proj(Eigen::Vector3d::Zero());
    cv::line(out, o, proj(Eigen::Vector3d(0.05, 0, 0)), cv::Scalar(0, 0, 255), 2);
    cv::line(out, o, proj(Eigen::Vector3d(0, 0.05, 0)), cv::Scalar(0, 255, 0), 2);
    cv::line(out, o, proj(Eigen::Vector3d(0, 0, 0.05)), cv::Scalar(255, 0, 0), 2);
    cv::putText(out, std::to_string(g.obj_id) + " (" + std::to_string(g.NumInliers()) + ")", o + cv::Point(5, -5),
                cv::FONT_HERSHEY_SIMPLEX, 0.5, col, 1);
  }
  return out;
}

}  // namespace testbed::tod
