#include "detectors/tod/recognition.h"

#include <time.h>

#include <algorithm>
#include <optional>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <complex>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/flann/dist.h>
#include <opencv2/flann/kdtree_index.h>
#include <opencv2/flann/lsh_index.h>

#include "core/random.h"
#include "core/parallel.h"

namespace testbed::tod {

// ---------------------------------------------------------------------------------------
// FeatureIndex

namespace {

// Query rows per parallel chunk (fixed, so results never depend on the thread count).
constexpr int kQueryChunk = 256;

// The LSH search below is compiled for the popcnt instruction (every x86-64 CPU since
// 2008); without it __builtin_popcountll is a libgcc call.
#if defined(__GNUC__) && defined(__x86_64__)
#pragma GCC push_options
#pragma GCC target("popcnt")
#define TOD_POPCNT_PUSHED 1
#endif

// Hamming distance of two binary descriptors of `bytes` bytes (multiple of 8 in the
// fast path).
inline int Hamming(const std::uint8_t* a, const std::uint8_t* b, int bytes) {
  int d = 0, i = 0;
  for (; i + 8 <= bytes; i += 8) {
    std::uint64_t x, y;
    std::memcpy(&x, a + i, 8);
    std::memcpy(&y, b + i, 8);
    d += __builtin_popcountll(x ^ y);
  }
  for (; i < bytes; ++i) d += __builtin_popcount(static_cast<unsigned>(a[i] ^ b[i]));
  return d;
}

// Keeps the k smallest (distance, row) pairs, ascending.
struct TopK {
  int k;
  std::vector<std::pair<float, int>> items;
  explicit TopK(int k_) : k(k_) { items.reserve(static_cast<size_t>(k_) + 1); }
  void Add(float d, int row) {
    if (static_cast<int>(items.size()) == k && !(std::make_pair(d, row) < items.back())) return;
    auto it = std::upper_bound(items.begin(), items.end(), std::make_pair(d, row));
    items.insert(it, {d, row});
    if (static_cast<int>(items.size()) > k) items.pop_back();
  }
};

// Multi-probe LSH (FLANN's LshIndex: per table a key of key_bits descriptor bits drawn
// at random; a query visits its bucket and those whose keys differ in up to
// multi_probe bits; candidates are ranked by exact Hamming distance) on flat tables: per
// table the rows sorted by key and an open-addressing hash from key to that run.
class LshTables {
 public:
  LshTables(const cv::Mat& d, int tables, int key_bits, int multi_probe, std::uint64_t seed)
      : data_(d), bytes_(d.cols), rows_(d.rows) {
    key_bits = std::clamp(key_bits, 1, std::min(32, 8 * bytes_));
    RandomStream rng(seed);
    // Probe masks: every combination of up to multi_probe of the key bits.
    masks_.push_back(0);
    std::vector<std::uint32_t> level{0};
    for (int l = 0; l < multi_probe; ++l) {
      std::vector<std::uint32_t> next;
      for (std::uint32_t m : level) {
        const int from = m == 0 ? 0 : 32 - __builtin_clz(m);
        for (int b = from; b < key_bits; ++b) next.push_back(m | (1u << b));
      }
      for (std::uint32_t m : next) masks_.push_back(m);
      level = std::move(next);
    }
    for (int t = 0; t < tables; ++t) {
      Table tab;
      // key_bits distinct bit positions (partial Fisher-Yates on 0 .. 8*bytes-1).
      std::vector<int> pos(static_cast<size_t>(8 * bytes_));
      for (size_t i = 0; i < pos.size(); ++i) pos[i] = static_cast<int>(i);
      for (int i = 0; i < key_bits; ++i) {
        const int j = static_cast<int>(rng.UniformInt(i, static_cast<int>(pos.size()) - 1));
        std::swap(pos[static_cast<size_t>(i)], pos[static_cast<size_t>(j)]);
      }
      tab.bits.assign(pos.begin(), pos.begin() + key_bits);
      std::vector<std::pair<std::uint32_t, int>> keyed(static_cast<size_t>(rows_));
      for (int r = 0; r < rows_; ++r) keyed[static_cast<size_t>(r)] = {Key(tab, d.ptr<std::uint8_t>(r)), r};
      std::sort(keyed.begin(), keyed.end());
      tab.rows.resize(keyed.size());
      // The descriptors again, in bucket order: a bucket's candidates are contiguous.
      tab.desc.resize(keyed.size() * static_cast<size_t>(bytes_));
      size_t distinct = 0;
      for (size_t i = 0; i < keyed.size(); ++i) {
        tab.rows[i] = keyed[i].second;
        std::memcpy(&tab.desc[i * static_cast<size_t>(bytes_)], d.ptr<std::uint8_t>(keyed[i].second),
                    static_cast<size_t>(bytes_));
        if (i == 0 || keyed[i].first != keyed[i - 1].first) ++distinct;
      }
      // Occupancy bitmap over all 2^key_bits keys (<= 2 MB): most probes hit no bucket
      // and are answered from it without touching the (much larger) hash slots.
      if (key_bits <= 24) {
        tab.present.assign((size_t{1} << key_bits) / 64 + 1, 0);
        for (const auto& kr : keyed) tab.present[kr.first >> 6] |= std::uint64_t{1} << (kr.first & 63);
      }
      int log2 = 4;
      while ((size_t{1} << log2) < 2 * distinct + 1) ++log2;
      tab.shift = 32 - log2;
      tab.slots.assign(size_t{1} << log2, Slot{0, -1, 0});
      for (size_t i = 0; i < keyed.size();) {
        size_t j = i;
        while (j < keyed.size() && keyed[j].first == keyed[i].first) ++j;
        size_t h = Hash(tab, keyed[i].first);
        while (tab.slots[h].begin >= 0) h = (h + 1) & (tab.slots.size() - 1);
        tab.slots[h] = Slot{keyed[i].first, static_cast<int>(i), static_cast<int>(j - i)};
        i = j;
      }
      tables_.push_back(std::move(tab));
    }
  }

  // Neighbours of query rows [begin, end). Visited rows are marked in a per-thread
  // array with a per-query mark (no clearing between queries or calls).
  void Search(const cv::Mat& q, int begin, int end, int k,
              std::vector<std::vector<std::pair<int, float>>>* out) const {
    thread_local std::vector<std::uint32_t> stamp_store;
    thread_local std::uint32_t mark = 0;
    std::vector<std::uint32_t>* stamp = &stamp_store;
    if (stamp->size() < static_cast<size_t>(rows_)) stamp->resize(static_cast<size_t>(rows_), 0);
    for (int i = begin; i < end; ++i) {
      if (++mark == 0) {  // wrapped: forget every mark
        std::fill(stamp->begin(), stamp->end(), 0u);
        mark = 1;
      }
      const std::uint8_t* qd = q.ptr<std::uint8_t>(i);
      TopK top(k);
      for (const Table& tab : tables_) {
        const std::uint32_t key = Key(tab, qd);
        for (std::uint32_t m : masks_) {
          const Slot* s = Find(tab, key ^ m);
          if (!s) continue;
          for (int e = s->begin; e < s->begin + s->count; ++e) {
            const int r = tab.rows[static_cast<size_t>(e)];
            if ((*stamp)[static_cast<size_t>(r)] == mark) continue;
            (*stamp)[static_cast<size_t>(r)] = mark;
            top.Add(static_cast<float>(Hamming(qd, &tab.desc[static_cast<size_t>(e) * bytes_], bytes_)), r);
          }
        }
      }
      auto& o = (*out)[static_cast<size_t>(i)];
      for (const auto& [dist, r] : top.items) o.emplace_back(r, dist);
    }
  }

 private:
  struct Slot {
    std::uint32_t key;
    int begin;  // -1: empty
    int count;
  };
  struct Table {
    std::vector<int> bits;
    std::vector<int> rows;  // sorted by key
    std::vector<std::uint8_t> desc;  // rows' descriptors, same order
    std::vector<std::uint64_t> present;  // bit per key: has a bucket (empty: not kept)
    std::vector<Slot> slots;
    int shift = 28;
  };
  static std::uint32_t Key(const Table& t, const std::uint8_t* d) {
    std::uint32_t key = 0;
    for (size_t j = 0; j < t.bits.size(); ++j) {
      const int b = t.bits[j];
      key |= static_cast<std::uint32_t>((d[b >> 3] >> (b & 7)) & 1u) << j;
    }
    return key;
  }
  static size_t Hash(const Table& t, std::uint32_t key) {
    return static_cast<size_t>((key * 0x9E3779B1u) >> t.shift);
  }
  static const Slot* Find(const Table& t, std::uint32_t key) {
    if (!t.present.empty() && !((t.present[key >> 6] >> (key & 63)) & 1u)) return nullptr;
    size_t h = Hash(t, key);
    while (true) {
      const Slot& s = t.slots[h];
      if (s.begin < 0) return nullptr;
      if (s.key == key) return &s;
      h = (h + 1) & (t.slots.size() - 1);
    }
  }

  cv::Mat data_;
  int bytes_, rows_;
  std::vector<std::uint32_t> masks_;
  std::vector<Table> tables_;
};

#ifdef TOD_POPCNT_PUSHED
#pragma GCC pop_options
#endif

}  // namespace

struct FeatureIndex::Impl {
  cv::Mat descriptors;
  MatchOptions options;
  bool binary = true;
  std::unique_ptr<LshTables> lsh;
  std::unique_ptr<cvflann::Matrix<float>> data;
  std::unique_ptr<cvflann::KDTreeIndex<cvflann::L2<float>>> kdtree;
  // "flann_lsh": OpenCV's own cvflann::LshIndex over the binary descriptors.
  std::unique_ptr<cvflann::Matrix<unsigned char>> bdata;
  std::unique_ptr<cvflann::LshIndex<cvflann::Hamming<unsigned char>>> flann_lsh;
};

namespace {

// Builds a cvflann::LshIndex deterministically. Each LshTable draws its key bits with
// cv::randShuffle, i.e. from cv::theRNG() (thread-local, so indices built in parallel do
// not disturb each other): seed it for the build and restore it. OpenCV builds with
// OPENCV_FLANN_USE_STD_RAND use std::random_shuffle (the C rand() global state) instead:
// seed that under a mutex, so concurrent builds of this code cannot interleave their draws.
void BuildFlannLsh(cvflann::LshIndex<cvflann::Hamming<unsigned char>>& index, std::uint64_t seed) {
  const cv::RNG saved = cv::theRNG();
  cv::theRNG() = cv::RNG(seed | 1);
#ifdef OPENCV_FLANN_USE_STD_RAND
  static std::mutex rand_mutex;
  std::lock_guard<std::mutex> lock(rand_mutex);
  std::srand(static_cast<unsigned>(seed ^ (seed >> 32)));
#endif
  try {
    index.buildIndex();
  } catch (...) {
    cv::theRNG() = saved;
    throw;
  }
  cv::theRNG() = saved;
}

}  // namespace

FeatureIndex::FeatureIndex(cv::Mat descriptors, const MatchOptions& o, std::uint64_t seed)
    : impl_(std::make_unique<Impl>()) {
  impl_->descriptors = descriptors.isContinuous() ? descriptors : descriptors.clone();
  impl_->options = o;
  const int type = impl_->descriptors.type();
  if (type != CV_8U && type != CV_32F) throw std::invalid_argument("tod: descriptors must be CV_8U or CV_32F");
  impl_->binary = type == CV_8U;
  if ((o.matcher == "lsh" || o.matcher == "flann_lsh") && !impl_->binary)
    throw std::invalid_argument("tod: matcher '" + o.matcher + "' needs binary (ORB) descriptors");
  if (o.matcher == "kdtree" && impl_->binary)
    throw std::invalid_argument("tod: matcher 'kdtree' needs float (SIFT) descriptors");
  if (o.matcher != "lsh" && o.matcher != "flann_lsh" && o.matcher != "kdtree" && o.matcher != "bf")
    throw std::invalid_argument("tod: unknown matcher '" + o.matcher + "'");
  if (o.matcher == "bf" || impl_->descriptors.rows == 0) return;
  if (o.matcher == "lsh") {
    impl_->lsh = std::make_unique<LshTables>(impl_->descriptors, o.lsh_tables, o.lsh_key_bits, o.lsh_multi_probe,
                                             seed);
    return;
  }
  if (o.matcher == "flann_lsh") {
    // Key bits as for "lsh": 1 .. min(32, descriptor bits) (FLANN's keys are 32-bit).
    const int key_bits = std::clamp(o.lsh_key_bits, 1, std::min(32, 8 * impl_->descriptors.cols));
    impl_->bdata = std::make_unique<cvflann::Matrix<unsigned char>>(
        impl_->descriptors.ptr<unsigned char>(), static_cast<size_t>(impl_->descriptors.rows),
        static_cast<size_t>(impl_->descriptors.cols));
    impl_->flann_lsh = std::make_unique<cvflann::LshIndex<cvflann::Hamming<unsigned char>>>(
        *impl_->bdata, cvflann::LshIndexParams(std::max(1, o.lsh_tables), key_bits, std::max(0, o.lsh_multi_probe)));
    BuildFlannLsh(*impl_->flann_lsh, seed);
    return;
  }
  impl_->data = std::make_unique<cvflann::Matrix<float>>(impl_->descriptors.ptr<float>(),
                                                         static_cast<size_t>(impl_->descriptors.rows),
                                                         static_cast<size_t>(impl_->descriptors.cols));
  impl_->kdtree = std::make_unique<cvflann::KDTreeIndex<cvflann::L2<float>>>(
      *impl_->data, cvflann::KDTreeIndexParams(o.kdtree_trees));
  // The trees' random split choices draw from cv::theRNG() (thread-local): seed it so the
  // index, and every result, is a pure function of the inputs.
  const cv::RNG saved = cv::theRNG();
  cv::theRNG() = cv::RNG(seed | 1);
  impl_->kdtree->buildIndex();
  cv::theRNG() = saved;
}

FeatureIndex::~FeatureIndex() = default;

std::vector<std::vector<std::pair<int, float>>> FeatureIndex::Knn(const cv::Mat& query_in, int k) const {
  std::vector<std::vector<std::pair<int, float>>> out(static_cast<size_t>(query_in.rows));
  if (query_in.rows == 0 || impl_->descriptors.rows == 0 || k <= 0) return out;
  if (query_in.type() != impl_->descriptors.type() || query_in.cols != impl_->descriptors.cols)
    throw std::invalid_argument("tod: query descriptors do not match the index's type");
  k = std::min(k, impl_->descriptors.rows);
  const cv::Mat query = query_in.isContinuous() ? query_in : query_in.clone();
  const int chunks = (query.rows + kQueryChunk - 1) / kQueryChunk;
  const MatchOptions& o = impl_->options;
  auto sort_row = [](std::vector<std::pair<int, float>>& v) {
    std::sort(v.begin(), v.end(), [](const auto& a, const auto& b) {
      return a.second != b.second ? a.second < b.second : a.first < b.first;
    });
  };
  ParallelFor(static_cast<std::size_t>(chunks), o.threads, [&](std::size_t ci) {
    const int c = static_cast<int>(ci);
    const int begin = c * kQueryChunk, end = std::min(query.rows, begin + kQueryChunk);
    if (impl_->lsh) {
      impl_->lsh->Search(query, begin, end, k, &out);
      return;
    }
    const cv::Mat q = query.rowRange(begin, end);
    if (impl_->flann_lsh) {
      // FLANN's LshIndex::knnSearch only reads the index (tables, xor masks, dataset;
      // a KNNUniqueResultSet per call), so the chunks may search it concurrently. Each
      // query is answered on its own: chunking does not change a result.
      cvflann::Matrix<unsigned char> qm(const_cast<unsigned char*>(q.ptr<unsigned char>()),
                                        static_cast<size_t>(q.rows), static_cast<size_t>(q.cols));
      std::vector<int> idx(static_cast<size_t>(q.rows) * k, -1), dist(static_cast<size_t>(q.rows) * k, 0);
      cvflann::Matrix<int> im(idx.data(), static_cast<size_t>(q.rows), static_cast<size_t>(k));
      cvflann::Matrix<int> dm(dist.data(), static_cast<size_t>(q.rows), static_cast<size_t>(k));
      impl_->flann_lsh->knnSearch(qm, im, dm, k, cvflann::SearchParams());
      for (int i = 0; i < q.rows; ++i) {
        auto& row = out[static_cast<size_t>(begin + i)];
        for (int j = 0; j < k; ++j) {
          const int r = idx[static_cast<size_t>(i) * k + j];
          if (r < 0 || r >= impl_->descriptors.rows) continue;  // fewer than k candidates
          row.emplace_back(r, static_cast<float>(dist[static_cast<size_t>(i) * k + j]));
        }
        sort_row(row);
      }
      return;
    }
    if (o.matcher == "bf") {
      cv::BFMatcher bf(impl_->binary ? cv::NORM_HAMMING : cv::NORM_L2, false);
      std::vector<std::vector<cv::DMatch>> m;
      bf.knnMatch(q, impl_->descriptors, m, k);
      for (size_t i = 0; i < m.size(); ++i) {
        auto& row = out[static_cast<size_t>(begin) + i];
        for (const cv::DMatch& d : m[i]) row.emplace_back(d.trainIdx, d.distance);
        sort_row(row);
      }
      return;
    }
    // KD-tree (float descriptors): FLANN returns squared L2.
    cv::Mat qc = q.clone();
    cvflann::Matrix<float> qm(qc.ptr<float>(), static_cast<size_t>(qc.rows), static_cast<size_t>(qc.cols));
    std::vector<int> idx(static_cast<size_t>(qc.rows) * k, -1);
    std::vector<float> dist(static_cast<size_t>(qc.rows) * k, 0);
    cvflann::Matrix<int> im(idx.data(), static_cast<size_t>(qc.rows), static_cast<size_t>(k));
    cvflann::Matrix<float> dm(dist.data(), static_cast<size_t>(qc.rows), static_cast<size_t>(k));
    impl_->kdtree->knnSearch(qm, im, dm, k, cvflann::SearchParams(o.kdtree_checks));
    for (int i = 0; i < qc.rows; ++i) {
      auto& row = out[static_cast<size_t>(begin + i)];
      for (int j = 0; j < k; ++j) {
        const int r = idx[static_cast<size_t>(i) * k + j];
        if (r < 0 || r >= impl_->descriptors.rows) continue;
        row.emplace_back(r, std::sqrt(std::max(0.0f, dist[static_cast<size_t>(i) * k + j])));
      }
      sort_row(row);
    }
  });
  return out;
}

// ---------------------------------------------------------------------------------------
// Matching

std::vector<Correspondence> MatchFeatures(const FeatureIndex& index, const std::vector<std::pair<int, int>>& owners,
                                          const cv::Mat& query_descriptors, const MatchOptions& o) {
  const auto knn = index.Knn(query_descriptors, o.knn);
  // For each train row the closest query feature (ties: lower query index).
  std::map<int, std::pair<float, int>> best;  // train row -> (distance, query)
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
      const std::pair<float, int> cand{d, static_cast<int>(qi)};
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

// Rotation vector (CV_64F 3x1 or 1x3) to matrix, without cv::Rodrigues' Mat traffic.
Eigen::Matrix3d RodriguesToMatrix(const cv::Mat& rvec) {
  cv::Mat v;
  if (rvec.type() == CV_64F) {
    v = rvec;
  } else {
    rvec.convertTo(v, CV_64F);
  }
  const double* d = v.ptr<double>();
  const Eigen::Vector3d w(d[0], d[1], d[2]);
  const double angle = w.norm();
  if (!(angle > 1e-12)) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

// cv::solvePnP (iterative, from `start`) on the 3D-2D pairs; nullopt when OpenCV fails or
// throws. Finite / range checks are the caller's.
std::optional<PoseHyp> IterativePnP(const std::vector<cv::Point3d>& op, const std::vector<cv::Point2d>& ip,
                                    const cv::Matx33d& Kcv, const PoseHyp& start) {
  cv::Mat R(3, 3, CV_64F), rvec, tvec(3, 1, CV_64F);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R.at<double>(r, c) = start.R(r, c);
    tvec.at<double>(r) = start.t(r);
  }
  cv::Rodrigues(R, rvec);
  bool solved = false;
  try {
    solved = cv::solvePnP(op, ip, Kcv, cv::noArray(), rvec, tvec, true, cv::SOLVEPNP_ITERATIVE);
  } catch (const cv::Exception&) {
    solved = false;
  }
  if (!solved) return std::nullopt;
  PoseHyp h;
  h.R = RodriguesToMatrix(rvec);
  for (int r = 0; r < 3; ++r) h.t(r) = tvec.at<double>(r);
  return h;
}

// Grunert's P3P in the formulation of Haralick et al. (1994, "Review and analysis of
// solutions of the three point perspective pose estimation problem"): unit bearing
// vectors j and object points p give a quartic in the depth ratio s3 / s1 (solved via
// its companion matrix, Newton-polished); each positive root's depths give the camera
// points, and the pose follows from the 3-point absolute orientation (Kabsch). Up to 4
// solutions; x_cam = R p + t. A few microseconds, against ~25 for cv::solveP3P, whose
// Mat conversions, undistortion and re-projection dominated the RANSAC loop.
int GrunertP3P(const Eigen::Vector3d j[3], const Eigen::Vector3d p[3], Eigen::Matrix3d Rs[4], Eigen::Vector3d ts[4]) {
  const double a2 = (p[1] - p[2]).squaredNorm(), b2 = (p[0] - p[2]).squaredNorm(), c2 = (p[0] - p[1]).squaredNorm();
  if (b2 < 1e-18) return 0;
  const double ca = j[1].dot(j[2]), cb = j[0].dot(j[2]), cg = j[0].dot(j[1]);
  const double amc = (a2 - c2) / b2, apc = (a2 + c2) / b2, bmc = (b2 - c2) / b2, bma = (b2 - a2) / b2;
  double A[5];
  A[4] = (amc - 1) * (amc - 1) - 4 * c2 / b2 * ca * ca;
  A[3] = 4 * (amc * (1 - amc) * cb - (1 - apc) * ca * cg + 2 * c2 / b2 * ca * ca * cb);
  A[2] = 2 * (amc * amc - 1 + 2 * amc * amc * cb * cb + 2 * bmc * ca * ca - 4 * apc * ca * cb * cg + 2 * bma * cg * cg);
  A[1] = 4 * (-amc * (1 + amc) * cb + 2 * a2 / b2 * cg * cg * cb - (1 - apc) * ca * cg);
  A[0] = (1 + amc) * (1 + amc) - 4 * a2 / b2 * cg * cg;
  if (std::abs(A[4]) < 1e-14) return 0;
  Eigen::Matrix4d C = Eigen::Matrix4d::Zero();
  for (int i = 0; i < 4; ++i) C(0, i) = -A[3 - i] / A[4];
  C(1, 0) = C(2, 1) = C(3, 2) = 1;
  Eigen::EigenSolver<Eigen::Matrix4d> es(C, false);
  int n = 0;
  for (int r = 0; r < 4; ++r) {
    const std::complex<double> z = es.eigenvalues()(r);
    if (std::abs(z.imag()) > 1e-6 * std::max(1.0, std::abs(z.real()))) continue;
    double v = z.real();
    // Newton polish.
    for (int it = 0; it < 2; ++it) {
      double f = (((A[4] * v + A[3]) * v + A[2]) * v + A[1]) * v + A[0];
      double df = ((4 * A[4] * v + 3 * A[3]) * v + 2 * A[2]) * v + A[1];
      if (std::abs(df) > 1e-14) v -= f / df;
    }
    if (v <= 0) continue;
    const double den = 2 * (cg - v * ca);
    if (std::abs(den) < 1e-14) continue;
    const double u = ((-1 + amc) * v * v - 2 * amc * cb * v + 1 + amc) / den;
    if (u <= 0) continue;
    const double q = 1 + v * v - 2 * v * cb;
    if (q <= 1e-14) continue;
    const double s1 = std::sqrt(b2 / q), s2 = u * s1, s3 = v * s1;
    const Eigen::Vector3d X[3] = {s1 * j[0], s2 * j[1], s3 * j[2]};
    const Eigen::Vector3d pc = (p[0] + p[1] + p[2]) / 3, xc = (X[0] + X[1] + X[2]) / 3;
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    for (int k = 0; k < 3; ++k) H += (p[k] - pc) * (X[k] - xc).transpose();
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
    if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) D(2, 2) = -1;
    Rs[n] = svd.matrixV() * D * svd.matrixU().transpose();
    ts[n] = xc - Rs[n] * pc;
    ++n;
  }
  return n;
}

bool InRange(const PoseHyp& h, const PoseOptions& o) {
  const double d = h.t.norm();
  return h.t.z() > 0 && d >= o.min_distance_m && d <= o.max_distance_m && std::isfinite(d);
}

}  // namespace

std::vector<Guess> EstimateGuesses(const std::vector<Correspondence>& corr, const std::vector<int>& subset,
                                   const std::vector<cv::KeyPoint>& keypoints, const Modelbase& mb,
                                   const CameraIntrinsics& K, const PoseOptions& o, std::uint64_t seed,
                                   const std::vector<Eigen::Isometry3d>* initial, long long* samples) {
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
  std::vector<Eigen::Vector3d> bearing(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d& x = q[static_cast<size_t>(i)];
    bearing[static_cast<size_t>(i)] = Eigen::Vector3d((x.x() - K.cx) / K.fx, (x.y() - K.cy) / K.fy, 1).normalized();
  }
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
    const double log_fail = std::log(std::clamp(1.0 - o.confidence, 1e-12, 1.0 - 1e-12));
    long long it = 0;
    for (; it < iters; ++it) {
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
      const Eigen::Vector3d jb[3] = {bearing[static_cast<size_t>(s[0])], bearing[static_cast<size_t>(s[1])],
                                     bearing[static_cast<size_t>(s[2])]};
      const Eigen::Vector3d pb[3] = {p[static_cast<size_t>(s[0])], p[static_cast<size_t>(s[1])],
                                     p[static_cast<size_t>(s[2])]};
      Eigen::Matrix3d Rs[4];
      Eigen::Vector3d ts[4];
      const int ns = GrunertP3P(jb, pb, Rs, ts);
      for (int k = 0; k < ns; ++k) {
        PoseHyp h;
        h.R = Rs[k];
        h.t = ts[k];
        if (!h.R.allFinite() || !h.t.allFinite() || !InRange(h, o)) continue;
        {
          const Eigen::Vector3d x = h.R * p[static_cast<size_t>(s[3])] + h.t;
          if (x.z() <= 1e-6) continue;
          const double du = K.fx * x.x() / x.z() + K.cx - q[static_cast<size_t>(s[3])].x();
          const double dv = K.fy * x.y() / x.z() + K.cy - q[static_cast<size_t>(s[3])].y();
          if (du * du + dv * dv > thr2) continue;
        }
        const int c = count(h, pool, nullptr);
        if (c > best_count) {
          best_count = c;
          best = h;
          const double w = static_cast<double>(c) / m;
          const double denom = std::log(std::max(1e-12, 1.0 - w * w * w * w));
          if (denom < 0) {
            const double need_it = std::ceil(log_fail / denom);
            iters = std::min<long long>(iters, static_cast<long long>(std::max(need_it, 1.0)) + it + 1);
          }
        }
      }
    }
    if (samples) *samples += it;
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
      const std::optional<PoseHyp> solved = IterativePnP(op, ip, Kcv, best);
      if (!solved) break;
      const PoseHyp& h = *solved;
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
        const std::optional<PoseHyp> solved = IterativePnP(op, ip, Kcv, best);
        if (solved && solved->R.allFinite() && solved->t.allFinite() && InRange(*solved, o)) {
          const PoseHyp& h = *solved;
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

namespace {

double ProcessCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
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
  using Clock = std::chrono::steady_clock;
  auto secs = [](Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); };
  const double cpu0 = ProcessCpuSeconds();
  const auto t0 = Clock::now();
  RecognitionResult r;
  r.query = ExtractFeatures(image, orb);
  const auto t1 = Clock::now();
  r.stats.query_features = static_cast<int>(r.query.keypoints.size());
  r.stats.time_features_s = secs(t0, t1);
  if (r.query.keypoints.empty()) {
    r.stats.time_total_s = secs(t0, Clock::now());
    r.stats.cpu_total_s = ProcessCpuSeconds() - cpu0;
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
  const auto t4 = Clock::now();
  r.stats.time_refine_s = secs(t3, t4);
  r.stats.accepted = static_cast<int>(r.accepted.size());
  r.stats.time_total_s = secs(t0, t4);
  r.stats.cpu_total_s = ProcessCpuSeconds() - cpu0;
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
