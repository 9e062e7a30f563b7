#include "detectors/tod/feature_index.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <stdexcept>

#include <opencv2/features2d.hpp>
#include <opencv2/flann/dist.h>
#include <opencv2/flann/kdtree_index.h>
#include <opencv2/flann/lsh_index.h>

#include "core/parallel.h"
#include "core/random.h"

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

}  // namespace testbed::tod
