#include "detectors/tod/recognition.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <set>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/flann/lsh_index.h>
#include <opencv2/flann/dist.h>

#include "models/random.h"

namespace testbed::tod {

// ---------------------------------------------------------------------------------------
// FeatureIndex

struct FeatureIndex::Impl {
  cv::Mat descriptors;
  bool brute_force = false;
  std::unique_ptr<cvflann::Matrix<unsigned char>> data;
  std::unique_ptr<cvflann::LshIndex<cvflann::Hamming<unsigned char>>> lsh;
};

FeatureIndex::FeatureIndex(cv::Mat descriptors, const MatchOptions& o, std::uint64_t seed)
    : impl_(std::make_unique<Impl>()) {
  impl_->descriptors = descriptors.isContinuous() ? descriptors : descriptors.clone();
  impl_->brute_force = o.matcher == "bf";
  if (impl_->brute_force || impl_->descriptors.rows == 0) return;
  impl_->data = std::make_unique<cvflann::Matrix<unsigned char>>(
      impl_->descriptors.data, static_cast<size_t>(impl_->descriptors.rows),
      static_cast<size_t>(impl_->descriptors.cols));
  impl_->lsh = std::make_unique<cvflann::LshIndex<cvflann::Hamming<unsigned char>>>(
      *impl_->data, cvflann::LshIndexParams(o.lsh_tables, o.lsh_key_bits, o.lsh_multi_probe));
  // The tables' bit selection draws from cv::theRNG() (thread-local): seed it so the
  // index, and every result, is a pure function of the inputs.
  const cv::RNG saved = cv::theRNG();
  cv::theRNG() = cv::RNG(seed | 1);
  impl_->lsh->buildIndex();
  cv::theRNG() = saved;
}

FeatureIndex::~FeatureIndex() = default;

std::vector<std::vector<std::pair<int, int>>> FeatureIndex::Knn(const cv::Mat& query, int k) const {
  std::vector<std::vector<std::pair<int, int>>> out(static_cast<size_t>(query.rows));
  if (query.rows == 0 || impl_->descriptors.rows == 0 || k <= 0) return out;
  k = std::min(k, impl_->descriptors.rows);
  if (impl_->brute_force) {
    cv::BFMatcher bf(cv::NORM_HAMMING, false);
    std::vector<std::vector<cv::DMatch>> m;
    bf.knnMatch(query, impl_->descriptors, m, k);
    for (size_t i = 0; i < m.size() && i < out.size(); ++i) {
      for (const cv::DMatch& d : m[i]) out[i].emplace_back(d.trainIdx, static_cast<int>(std::lround(d.distance)));
    }
    return out;
  }
  cv::Mat q = query.isContinuous() ? query : query.clone();
  cvflann::Matrix<unsigned char> qm(q.data, static_cast<size_t>(q.rows), static_cast<size_t>(q.cols));
  std::vector<int> idx(static_cast<size_t>(q.rows) * k), dist(static_cast<size_t>(q.rows) * k);
  cvflann::Matrix<int> im(idx.data(), static_cast<size_t>(q.rows), static_cast<size_t>(k));
  cvflann::Matrix<int> dm(dist.data(), static_cast<size_t>(q.rows), static_cast<size_t>(k));
  impl_->lsh->knnSearch(qm, im, dm, k, cvflann::SearchParams());
  for (int i = 0; i < q.rows; ++i) {
    for (int j = 0; j < k; ++j) {
      const int r = idx[static_cast<size_t>(i) * k + j];
      if (r < 0 || r >= impl_->descriptors.rows) continue;
      out[static_cast<size_t>(i)].emplace_back(r, dist[static_cast<size_t>(i) * k + j]);
    }
    std::sort(out[static_cast<size_t>(i)].begin(), out[static_cast<size_t>(i)].end(),
              [](const auto& a, const auto& b) { return a.second != b.second ? a.second < b.second : a.first < b.first; });
  }
  return out;
}

// ---------------------------------------------------------------------------------------
// Matching

std::vector<Correspondence> MatchFeatures(const FeatureIndex& index, const std::vector<std::pair<int, int>>& owners,
                                          const cv::Mat& query_descriptors, const MatchOptions& o) {
  const auto knn = index.Knn(query_descriptors, o.knn);
  // For each train row the closest query feature (ties: lower query index).
  std::map<int, std::pair<int, int>> best;  // train row -> (distance, query)
  for (size_t qi = 0; qi < knn.size(); ++qi) {
    const auto& nb = knn[qi];
    size_t keep = nb.size();
    if (o.ratio_test) {
      if (nb.size() < 2) continue;
      // Lowe's test generalised to k neighbours: neighbour j survives if it is clearly
      // closer than the farthest one retrieved (k = 2: the classic test).
      keep = 0;
      const double far = nb.back().second;
      while (keep + 1 < nb.size() && nb[keep].second < o.ratio_threshold * far) ++keep;
    }
    for (size_t j = 0; j < keep; ++j) {
      const auto [row, d] = nb[j];
      auto it = best.find(row);
      const std::pair<int, int> cand{d, static_cast<int>(qi)};
      if (it == best.end() || cand < it->second) best[row] = cand;
    }
  }
  std::vector<Correspondence> out;
  out.reserve(best.size());
  for (const auto& [row, dq] : best) {
    Correspondence c;
    c.query = dq.second;
    c.object = owners[static_cast<size_t>(row)].first;
    c.model = owners[static_cast<size_t>(row)].second;
    c.distance = dq.first;
    out.push_back(c);
  }
  std::sort(out.begin(), out.end(), [](const Correspondence& a, const Correspondence& b) {
    if (a.query != b.query) return a.query < b.query;
    if (a.object != b.object) return a.object < b.object;
    return a.model < b.model;
  });
  return out;
}

// ---------------------------------------------------------------------------------------
// Pose estimation

namespace {

struct PoseHyp {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
};

Eigen::Matrix3d RodriguesToMatrix(const cv::Mat& rvec) {
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix3d out;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out(r, c) = R.at<double>(r, c);
  return out;
}

bool InRange(const PoseHyp& h, const PoseOptions& o) {
  const double d = h.t.norm();
  return h.t.z() > 0 && d >= o.min_distance_m && d <= o.max_distance_m && std::isfinite(d);
}

}  // namespace

std::vector<Guess> EstimateGuesses(const std::vector<Correspondence>& corr, const std::vector<int>& subset,
                                   const std::vector<cv::KeyPoint>& keypoints, const Modelbase& mb,
                                   const CameraIntrinsics& K, const PoseOptions& o, std::uint64_t seed,
                                   const std::vector<Eigen::Isometry3d>* initial) {
  std::vector<Guess> guesses;
  const int n = static_cast<int>(subset.size());
  if (n < 4) return guesses;
  std::vector<Eigen::Vector2d> q(static_cast<size_t>(n));
  std::vector<Eigen::Vector3d> p(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const Correspondence& c = corr[static_cast<size_t>(subset[static_cast<size_t>(i)])];
    const cv::Point2f& kp = keypoints[static_cast<size_t>(c.query)].pt;
    q[static_cast<size_t>(i)] = Eigen::Vector2d(kp.x, kp.y);
    const cv::Point3f& pt = mb.objects[static_cast<size_t>(c.object)].points[static_cast<size_t>(c.model)];
    p[static_cast<size_t>(i)] = Eigen::Vector3d(pt.x, pt.y, pt.z);
  }
  const cv::Matx33d Kcv(K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1);
  const double thr2 = o.max_projection_error_px * o.max_projection_error_px;

  auto count = [&](const PoseHyp& h, const std::vector<int>& pool, std::vector<int>* inl) {
    int cnt = 0;
    for (int i : pool) {
      const Eigen::Vector3d x = h.R * p[static_cast<size_t>(i)] + h.t;
      if (x.z() <= 1e-6) continue;
      const double du = K.fx * x.x() / x.z() + K.cx - q[static_cast<size_t>(i)].x();
      const double dv = K.fy * x.y() / x.z() + K.cy - q[static_cast<size_t>(i)].y();
      if (du * du + dv * dv <= thr2) {
        ++cnt;
        if (inl) inl->push_back(i);
      }
    }
    return cnt;
  };

  RandomStream rng(seed);
  std::vector<int> pool(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) pool[static_cast<size_t>(i)] = i;
  const int need = std::max(4, o.min_inliers);
  while (static_cast<int>(guesses.size()) < o.max_guesses_per_object && static_cast<int>(pool.size()) >= need) {
    const int m = static_cast<int>(pool.size());
    PoseHyp best;
    int best_count = 0;
    long long iters = o.ransac_iterations;
    if (initial) {
      // The guesses being refined are scored first in every call.
      for (const Eigen::Isometry3d& x : *initial) {
        PoseHyp h;
        h.R = x.linear();
        h.t = x.translation();
        if (!InRange(h, o)) continue;
        const int c = count(h, pool, nullptr);
        if (c > best_count) {
          best_count = c;
          best = h;
        }
      }
    }
    for (long long it = 0; it < iters; ++it) {
      // A P4P sample (as posest): three points solve P3P, the fourth must agree before
      // a hypothesis is scored on the whole pool (a T(1,1) pre-test).
      int s[4];
      bool ok = false;
      for (int attempt = 0; attempt < 10 && !ok; ++attempt) {
        for (int k = 0; k < 4; ++k) s[k] = pool[static_cast<size_t>(rng.UniformInt(0, m - 1))];
        const Eigen::Vector2d a = q[s[1]] - q[s[0]], b = q[s[2]] - q[s[0]];
        const double area2 = std::abs(a.x() * b.y() - a.y() * b.x());
        const Eigen::Vector3d A = p[s[1]] - p[s[0]], B = p[s[2]] - p[s[0]];
        ok = s[0] != s[1] && s[1] != s[2] && s[0] != s[2] && s[3] != s[0] && s[3] != s[1] && s[3] != s[2] &&
             area2 > 4.0 && A.cross(B).norm() > 1e-6 && (q[s[3]] - q[s[0]]).squaredNorm() > 1.0;
      }
      if (!ok) continue;
      std::vector<cv::Point3d> op(3);
      std::vector<cv::Point2d> ip(3);
      for (int k = 0; k < 3; ++k) {
        op[static_cast<size_t>(k)] = cv::Point3d(p[s[k]].x(), p[s[k]].y(), p[s[k]].z());
        ip[static_cast<size_t>(k)] = cv::Point2d(q[s[k]].x(), q[s[k]].y());
      }
      std::vector<cv::Mat> rvecs, tvecs;
      int ns = 0;
      try {
        ns = cv::solveP3P(op, ip, Kcv, cv::noArray(), rvecs, tvecs, cv::SOLVEPNP_AP3P);
      } catch (const cv::Exception&) {
        ns = 0;
      }
      for (int k = 0; k < ns; ++k) {
        PoseHyp h;
        h.R = RodriguesToMatrix(rvecs[static_cast<size_t>(k)]);
        for (int r = 0; r < 3; ++r) h.t(r) = tvecs[static_cast<size_t>(k)].at<double>(r);
        if (!h.R.allFinite() || !h.t.allFinite() || !InRange(h, o)) continue;
        const std::vector<int> fourth{s[3]};
        if (count(h, fourth, nullptr) == 0) continue;
        const int c = count(h, pool, nullptr);
        if (c > best_count) {
          best_count = c;
          best = h;
          const double w = static_cast<double>(c) / m;
          const double denom = std::log(std::max(1e-12, 1.0 - w * w * w * w));
          if (denom < 0) {
            const double need_it = std::ceil(std::log(0.01) / denom);
            iters = std::min<long long>(iters, static_cast<long long>(std::max(need_it, 1.0)) + it + 1);
          }
        }
      }
    }
    if (best_count < o.min_inliers) break;
    std::vector<int> inl;
    count(best, pool, &inl);
    // Iterative PnP on the consensus set (thesis: cv::solvePnP on the largest set).
    for (int round = 0; round < 2 && static_cast<int>(inl.size()) >= 4; ++round) {
      std::vector<cv::Point3d> op;
      std::vector<cv::Point2d> ip;
      for (int i : inl) {
        op.emplace_back(p[static_cast<size_t>(i)].x(), p[static_cast<size_t>(i)].y(), p[static_cast<size_t>(i)].z());
        ip.emplace_back(q[static_cast<size_t>(i)].x(), q[static_cast<size_t>(i)].y());
      }
      cv::Mat R(3, 3, CV_64F), rvec, tvec(3, 1, CV_64F);
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) R.at<double>(r, c) = best.R(r, c);
        tvec.at<double>(r) = best.t(r);
      }
      cv::Rodrigues(R, rvec);
      bool solved = false;
      try {
        solved = cv::solvePnP(op, ip, Kcv, cv::noArray(), rvec, tvec, true, cv::SOLVEPNP_ITERATIVE);
      } catch (const cv::Exception&) {
        solved = false;
      }
      if (!solved) break;
      PoseHyp h;
      h.R = RodriguesToMatrix(rvec);
      for (int r = 0; r < 3; ++r) h.t(r) = tvec.at<double>(r);
      if (!h.R.allFinite() || !h.t.allFinite() || !InRange(h, o)) break;
      std::vector<int> inl2;
      count(h, pool, &inl2);
      if (inl2.size() < inl.size()) break;
      best = h;
      inl = std::move(inl2);
    }
    if (static_cast<int>(inl.size()) < o.min_inliers) break;
    // Polish: one more iterative PnP on the inliers within half the threshold (a wide
    // RANSAC threshold admits near-miss false matches that bias the least squares); the
    // guess keeps the inlier set at the full threshold.
    {
      std::vector<cv::Point3d> op;
      std::vector<cv::Point2d> ip;
      for (int i : inl) {
        const Eigen::Vector3d x = best.R * p[static_cast<size_t>(i)] + best.t;
        const double du = K.fx * x.x() / x.z() + K.cx - q[static_cast<size_t>(i)].x();
        const double dv = K.fy * x.y() / x.z() + K.cy - q[static_cast<size_t>(i)].y();
        if (du * du + dv * dv > thr2 / 4) continue;
        op.emplace_back(p[static_cast<size_t>(i)].x(), p[static_cast<size_t>(i)].y(), p[static_cast<size_t>(i)].z());
        ip.emplace_back(q[static_cast<size_t>(i)].x(), q[static_cast<size_t>(i)].y());
      }
      if (op.size() >= 6) {
        cv::Mat R(3, 3, CV_64F), rvec, tvec(3, 1, CV_64F);
        for (int r = 0; r < 3; ++r) {
          for (int c = 0; c < 3; ++c) R.at<double>(r, c) = best.R(r, c);
          tvec.at<double>(r) = best.t(r);
        }
        cv::Rodrigues(R, rvec);
        bool solved = false;
        try {
          solved = cv::solvePnP(op, ip, Kcv, cv::noArray(), rvec, tvec, true, cv::SOLVEPNP_ITERATIVE);
        } catch (const cv::Exception&) {
          solved = false;
        }
        PoseHyp h;
        if (solved) {
          h.R = RodriguesToMatrix(rvec);
          for (int r = 0; r < 3; ++r) h.t(r) = tvec.at<double>(r);
        }
        if (solved && h.R.allFinite() && h.t.allFinite() && InRange(h, o)) {
          std::vector<int> inl2;
          count(h, pool, &inl2);
          if (static_cast<int>(inl2.size()) >= o.min_inliers && inl2.size() * 10 >= inl.size() * 9) {
            best = h;
            inl = std::move(inl2);
          }
        }
      }
    }
    Guess g;
    g.object = corr[static_cast<size_t>(subset[static_cast<size_t>(inl[0])])].object;
    g.obj_id = mb.objects[static_cast<size_t>(g.object)].obj_id;
    g.cam_from_obj.linear() = best.R;
    g.cam_from_obj.translation() = best.t;
    for (int i : inl) g.inliers.push_back(subset[static_cast<size_t>(i)]);
    std::sort(g.inliers.begin(), g.inliers.end());
    guesses.push_back(std::move(g));
    // The next RANSAC call runs on the correspondences not yet used.
    std::vector<char> used(static_cast<size_t>(n), 0);
    for (int i : inl) used[static_cast<size_t>(i)] = 1;
    std::vector<int> rest;
    for (int i : pool)
      if (!used[static_cast<size_t>(i)]) rest.push_back(i);
    pool = std::move(rest);
  }
  return guesses;
}

// ---------------------------------------------------------------------------------------
// Recognizer

Recognizer::Recognizer(Modelbase modelbase, RecognitionOptions options, std::uint64_t index_seed)
    : modelbase_(std::move(modelbase)), options_(std::move(options)) {
  std::vector<cv::Mat> all;
  for (size_t o = 0; o < modelbase_.objects.size(); ++o) {
    const ObjectModel& m = modelbase_.objects[o];
    std::vector<std::pair<int, int>> owners;
    for (int r = 0; r < m.NumFeatures(); ++r) {
      owners.emplace_back(static_cast<int>(o), r);
      all_owners_.emplace_back(static_cast<int>(o), r);
    }
    if (m.NumFeatures() > 0) all.push_back(m.descriptors);
    per_object_.push_back(std::make_unique<FeatureIndex>(
        m.NumFeatures() > 0 ? m.descriptors : cv::Mat(0, 32, CV_8U), options_.refine_match,
        HashKey({index_seed, 2, o})));
    per_object_owners_.push_back(std::move(owners));
  }
  cv::Mat all_desc(0, 32, CV_8U);
  if (!all.empty()) cv::vconcat(all, all_desc);
  all_ = std::make_unique<FeatureIndex>(all_desc, options_.detect_match, HashKey({index_seed, 1}));
}

Recognizer::~Recognizer() = default;

RecognitionResult Recognizer::Recognize(const cv::Mat& image, const CameraIntrinsics& K, const OrbOptions& orb,
                                        std::uint64_t seed, double pixel_scale) const {
  PoseOptions detect_pose = options_.detect_pose, refine_pose = options_.refine_pose;
  detect_pose.max_projection_error_px *= pixel_scale;
  refine_pose.max_projection_error_px *= pixel_scale;
  using Clock = std::chrono::steady_clock;
  auto secs = [](Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); };
  const auto t0 = Clock::now();
  RecognitionResult r;
  r.query = ExtractFeatures(image, orb);
  const auto t1 = Clock::now();
  r.stats.query_features = static_cast<int>(r.query.keypoints.size());
  r.stats.time_features_s = secs(t0, t1);
  if (r.query.keypoints.empty()) {
    r.stats.time_total_s = secs(t0, Clock::now());
    return r;
  }

  // Detection step: all objects at once.
  r.detect_correspondences = MatchFeatures(*all_, all_owners_, r.query.descriptors, options_.detect_match);
  const auto t2 = Clock::now();
  r.stats.detect_correspondences = static_cast<int>(r.detect_correspondences.size());
  r.stats.time_detect_match_s = secs(t1, t2);
  std::vector<std::vector<int>> by_object(modelbase_.objects.size());
  for (size_t i = 0; i < r.detect_correspondences.size(); ++i)
    by_object[static_cast<size_t>(r.detect_correspondences[i].object)].push_back(static_cast<int>(i));
  for (size_t o = 0; o < by_object.size(); ++o) {
    std::vector<Guess> g = EstimateGuesses(r.detect_correspondences, by_object[o], r.query.keypoints, modelbase_, K,
                                           detect_pose, HashKey({seed, 1, o}));
    for (Guess& x : g) r.initial_guesses.push_back(std::move(x));
  }
  // Ranking r_S = |S| (stable: ties keep object order, then RANSAC order).
  std::stable_sort(r.initial_guesses.begin(), r.initial_guesses.end(),
                   [](const Guess& a, const Guess& b) { return a.NumInliers() > b.NumInliers(); });
  const auto t3 = Clock::now();
  r.stats.time_detect_pose_s = secs(t2, t3);
  r.stats.initial_guesses = static_cast<int>(r.initial_guesses.size());
  for (const Guess& g : r.initial_guesses) r.stats.initial_guess_inliers.push_back(g.NumInliers());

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
    std::vector<Guess> rg = EstimateGuesses(rc, all_idx, r.query.keypoints, modelbase_, K, refine_pose,
                                            HashKey({seed, 2, o}), &seeds);
    std::stable_sort(rg.begin(), rg.end(), [](const Guess& a, const Guess& b) { return a.NumInliers() > b.NumInliers(); });
    for (Guess& x : rg) {
      if (x.NumInliers() < options_.accept_threshold) break;
      if (r.accepted.empty()) r.stats.refine_inliers = x.NumInliers();
      r.accepted.push_back(std::move(x));
      r.refine_correspondences.push_back(rc);
      if (!options_.all_guesses) break;  // the refined guess: the best one
    }
  }
  const auto t4 = Clock::now();
  r.stats.time_refine_s = secs(t3, t4);
  r.stats.accepted = static_cast<int>(r.accepted.size());
  r.stats.time_total_s = secs(t0, t4);
  return r;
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
      const cv::Point2f pr(static_cast<float>(K.fx * x.x() / x.z() + K.cx), static_cast<float>(K.fy * x.y() / x.z() + K.cy));
      cv::circle(out, q, 3, col, 1);
      cv::line(out, q, pr, cv::Scalar(0, 0, 255), 1);
    }
    // Object axes (5 cm).
    auto proj = [&](const Eigen::Vector3d& p) {
      const Eigen::Vector3d x = g.cam_from_obj * p;
      return cv::Point(static_cast<int>(K.fx * x.x() / x.z() + K.cx), static_cast<int>(K.fy * x.y() / x.z() + K.cy));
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
