#include "detectors/ppf/ppf_model.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <chrono>
#include <cstring>
#include <fstream>
#include <limits>
#include <numeric>
#include <tuple>

#include "core/parallel.h"
#include "core/random.h"

namespace testbed {
namespace ppf {
namespace {

constexpr double kPi = 3.14159265358979323846;

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The rotation that takes unit `n` onto +x; the frame's origin is `p` (t = -R p).
Eigen::Matrix3f AlignToX(const Eigen::Vector3f& n) {
  const Eigen::Vector3f x = Eigen::Vector3f::UnitX();
  const Eigen::Vector3f axis = n.cross(x);
  const float s = axis.norm(), c = n.dot(x);
  if (s < 1e-7f) {
    if (c > 0) return Eigen::Matrix3f::Identity();
    return Eigen::AngleAxisf(static_cast<float>(kPi), Eigen::Vector3f::UnitY()).toRotationMatrix();
  }
  return Eigen::AngleAxisf(std::atan2(s, c), axis / s).toRotationMatrix();
}

std::uint32_t KeyOf(const std::array<int, 4>& b, int angle_bins) {
  return static_cast<std::uint32_t>(((b[0] * angle_bins + b[1]) * angle_bins + b[2]) * angle_bins + b[3]);
}

// The feature angles' bins without atan2: cos(angle) against the cosines of the half-
// bin boundaries (angle in [0, pi], half a bin = pi / num_angles). A table over cos
// finds the boundary below; one comparison settles the rest (a table cell spans at
// most one boundary). `Half(c)` = floor(angle / half bin) as from the angle itself.
class HalfBinOfCos {
 public:
  explicit HalfBinOfCos(int num_angles) : n_(num_angles) {
    const double w = kPi / num_angles;
    th_.assign(static_cast<std::size_t>(n_) + 2, -2.f);
    th_[0] = 2.f;  // never exceeded: half bin 0 needs no test
    for (int j = 1; j <= n_; ++j) th_[j] = static_cast<float>(std::cos(j * w));
    // th_[n_] = cos(pi) = -1 exactly only up to rounding: angle pi is half bin n_.
    th_[n_] = -1.f;
    lut_.resize(kCells + 1);
    for (int c = 0; c <= kCells; ++c) {
      const float lo = -1.f + 2.f * static_cast<float>(c) / kCells;  // the cell's lowest cos: its largest half bin
      int h = 0;
      while (h < n_ && lo <= th_[h + 1]) ++h;
      lut_[c] = static_cast<std::uint8_t>(h);
    }
  }
  int Half(float c) const {
    c = std::clamp(c, -1.f, 1.f);
    const int cell = static_cast<int>((c + 1.f) * (0.5f * kCells));
    const int h = lut_[cell];
    return h - (c > th_[h] ? 1 : 0);
  }

 private:
  static constexpr int kCells = 4096;
  int n_;
  std::vector<float> th_;
  std::vector<std::uint8_t> lut_;
};

// One scene pair's quantised feature: bins b and the neighbour nb on the nearer side
// per dimension (as FeatureKeys), or false when the pair does not vote (too far, or
// coplanar when skipped).
struct PairBins {
  std::array<int, 4> b, nb;
};

struct FeatureQuantiser {
  HalfBinOfCos half;
  float inv_d, max_d, cos_step, sin_half_step;
  bool skip_coplanar;
  int limit[4];
  FeatureQuantiser(const PpfModel& m)
      : half(m.options.num_angles),
        inv_d(static_cast<float>(1.0 / m.DistanceStepM())),
        max_d(static_cast<float>(m.diameter_m)),
        cos_step(static_cast<float>(std::cos(2 * kPi / m.options.num_angles))),
        sin_half_step(static_cast<float>(std::sin(kPi / m.options.num_angles))),
        skip_coplanar(m.options.skip_coplanar),
        limit{m.DistanceBins(), m.AngleBins(), m.AngleBins(), m.AngleBins()} {}
  // d = p2 - p1, len = |d| > 0.
  bool Quantise(const Eigen::Vector3f& n1, const Eigen::Vector3f& n2, const Eigen::Vector3f& d, float len,
                PairBins* q) const {
    const float inv_len = 1.f / len;
    const float c1 = n1.dot(d) * inv_len, c2 = n2.dot(d) * inv_len, c3 = n1.dot(n2);
    // Coplanar (as Coplanar()): normals within one bin, both within half a bin of
    // perpendicular to d.
    if (skip_coplanar && c3 > cos_step && std::abs(c1) < sin_half_step && std::abs(c2) < sin_half_step) return false;
    const float x0 = len * inv_d;
    const float fl = std::floor(x0);
    q->b[0] = std::min(static_cast<int>(fl), limit[0] - 1);
    q->nb[0] = (x0 - fl) < 0.5f ? q->b[0] - 1 : q->b[0] + 1;
    const int h[3] = {half.Half(c1), half.Half(c2), half.Half(c3)};
    for (int k = 1; k < 4; ++k) {
      q->b[k] = std::min(h[k - 1] >> 1, limit[k] - 1);
      q->nb[k] = (h[k - 1] & 1) == 0 ? q->b[k] - 1 : q->b[k] + 1;
    }
    return true;
  }
};

// Keys of `q` as FeatureKeys: the primary and, with `spread`, every combination of
// dimensions moved to their neighbour, primary first.
int PairKeys(const PairBins& q, int angle_bins, const int* limit, bool spread, std::uint32_t* keys) {
  keys[0] = KeyOf(q.b, angle_bins);
  if (!spread) return 1;
  // Every subset of the dimensions whose neighbour is inside the table: each valid
  // dimension doubles the list by its key offset (the order differs from a mask loop's;
  // voting does not depend on it).
  const int a = angle_bins;
  const int mult[4] = {a * a * a, a * a, a, 1};
  int n = 1;
  for (int k = 0; k < 4; ++k) {
    if (q.nb[k] < 0 || q.nb[k] >= limit[k]) continue;
    const std::uint32_t delta = static_cast<std::uint32_t>((q.nb[k] - q.b[k]) * mult[k]);
    for (int j = 0; j < n; ++j) keys[n + j] = keys[j] + delta;
    n *= 2;
  }
  return n;
}

// Angle about the x axis of a point (y, z) in a reference point's aligned frame.
float HalfPlaneAngle(float y, float z) { return std::atan2(z, y); }

struct VoxelKey {
  std::int64_t x, y, z;
  bool operator<(const VoxelKey& o) const { return std::tie(x, y, z) < std::tie(o.x, o.y, o.z); }
  bool operator==(const VoxelKey& o) const { return x == o.x && y == o.y && z == o.z; }
};

template <typename T>
void WriteVec(std::ofstream& f, const std::vector<T>& v) {
  const std::uint64_t n = v.size();
  f.write(reinterpret_cast<const char*>(&n), sizeof(n));
  f.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(n * sizeof(T)));
}

template <typename T>
bool ReadVec(std::ifstream& f, std::vector<T>* v) {
  std::uint64_t n = 0;
  if (!f.read(reinterpret_cast<char*>(&n), sizeof(n)) || n > (1ull << 34)) return false;
  v->resize(n);
  return static_cast<bool>(f.read(reinterpret_cast<char*>(v->data()), static_cast<std::streamsize>(n * sizeof(T))));
}

constexpr char kMagic[8] = {'P', 'P', 'F', 'M', 'O', 'D', '0', '3'};

}  // namespace

int PpfModel::DistanceBins() const { return static_cast<int>(std::floor(1.0 / options.distance_rel)) + 2; }
int PpfModel::AngleBins() const { return options.num_angles / 2 + 2; }
std::size_t PpfModel::NumKeys() const {
  const std::size_t a = static_cast<std::size_t>(AngleBins());
  return static_cast<std::size_t>(DistanceBins()) * a * a * a;
}

double RotationAngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const double c = std::clamp(((a.transpose() * b).trace() - 1) / 2, -1.0, 1.0);
  return std::acos(c) * 180 / kPi;
}

void NormalAwareSample(const std::vector<Eigen::Vector3f>& points, const std::vector<Eigen::Vector3f>& normals,
                       double voxel_m, double normal_cluster_deg, std::vector<Eigen::Vector3f>* out_points,
                       std::vector<Eigen::Vector3f>* out_normals) {
  out_points->clear();
  out_normals->clear();
  std::vector<std::pair<VoxelKey, int>> keyed(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3f& p = points[i];
    keyed[i] = {{static_cast<std::int64_t>(std::floor(p.x() / voxel_m)),
                 static_cast<std::int64_t>(std::floor(p.y() / voxel_m)),
                 static_cast<std::int64_t>(std::floor(p.z() / voxel_m))},
                static_cast<int>(i)};
  }
  std::sort(keyed.begin(), keyed.end(), [](const auto& a, const auto& b) {
    return a.first < b.first || (a.first == b.first && a.second < b.second);
  });
  const float cos_limit = static_cast<float>(std::cos(std::min(normal_cluster_deg, 180.0) * kPi / 180));
  struct Cluster {
    Eigen::Vector3f sum_p, sum_n, first_n;
    int count;
  };
  std::vector<Cluster> clusters;
  for (std::size_t a = 0; a < keyed.size();) {
    std::size_t b = a;
    while (b < keyed.size() && keyed[b].first == keyed[a].first) ++b;
    clusters.clear();
    for (std::size_t k = a; k < b; ++k) {
      const int i = keyed[k].second;
      Cluster* hit = nullptr;
      for (Cluster& c : clusters) {
        if (normal_cluster_deg >= 180 || c.first_n.dot(normals[i]) >= cos_limit) {
          hit = &c;
          break;
        }
      }
      if (!hit) {
        clusters.push_back({Eigen::Vector3f::Zero(), Eigen::Vector3f::Zero(), normals[i], 0});
        hit = &clusters.back();
      }
      hit->sum_p += points[i];
      hit->sum_n += normals[i];
      ++hit->count;
    }
    for (const Cluster& c : clusters) {
      const float nn = c.sum_n.norm();
      out_points->push_back(c.sum_p / static_cast<float>(c.count));
      out_normals->push_back(nn > 1e-6f ? Eigen::Vector3f(c.sum_n / nn) : c.first_n);
    }
    a = b;
  }
}

void SampleMeshSurface(const Mesh& mesh, double spacing_m, std::vector<Eigen::Vector3f>* points,
                       std::vector<Eigen::Vector3f>* normals) {
  points->clear();
  normals->clear();
  const bool has_normals = mesh.normals.size() == mesh.positions.size();
  const double inv_area = 1.0 / (spacing_m * spacing_m);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Eigen::Vector3i& tri = mesh.triangles[t];
    const Eigen::Vector3f &a = mesh.positions[tri[0]], &b = mesh.positions[tri[1]], &c = mesh.positions[tri[2]];
    const Eigen::Vector3f cr = (b - a).cross(c - a);
    const double area = 0.5 * cr.norm();
    if (area <= 0) continue;
    const Eigen::Vector3f face_n = cr.normalized();
    const double expected = area * inv_area;
    int n = static_cast<int>(std::floor(expected));
    if (UniformFromKey(HashKey({0x5A3Full, t})) < expected - n) ++n;
    for (int k = 0; k < n; ++k) {
      const double r1 = std::sqrt(UniformFromKey(HashKey({t, static_cast<std::uint64_t>(k), 1})));
      const double r2 = UniformFromKey(HashKey({t, static_cast<std::uint64_t>(k), 2}));
      const float wa = static_cast<float>(1 - r1), wb = static_cast<float>(r1 * (1 - r2)),
                  wc = static_cast<float>(r1 * r2);
      points->push_back(wa * a + wb * b + wc * c);
      Eigen::Vector3f nrm = face_n;
      if (has_normals) {
        const Eigen::Vector3f vn =
            wa * mesh.normals[tri[0]] + wb * mesh.normals[tri[1]] + wc * mesh.normals[tri[2]];
        if (vn.norm() > 1e-6f && vn.normalized().dot(face_n) > 0.5f) nrm = vn.normalized();
      }
      normals->push_back(nrm);
    }
  }
}

PpfModel TrainPpfModel(int obj_id, const Mesh& mesh, double diameter_m, const PpfTrainOptions& options) {
  PpfModel m;
  m.obj_id = obj_id;
  m.diameter_m = diameter_m;
  m.options = options;
  std::vector<Eigen::Vector3f> dense_p, dense_n;
  SampleMeshSurface(mesh, m.SamplingM() / 3, &dense_p, &dense_n);
  NormalAwareSample(dense_p, dense_n, m.SamplingM(), options.normal_cluster_deg, &m.points, &m.normals);
  // The same quantisation as the scene's (FeatureQuantiser, PairKeys), primary key only.
  const FeatureQuantiser fq(m);
  const int angle_bins = m.AngleBins();
  const float max_d2 = fq.max_d * fq.max_d;
  const std::size_t n = m.points.size();
  std::vector<std::pair<std::uint32_t, PpfEntry>> pairs;
  pairs.reserve(n * n / 2);
  for (std::size_t r = 0; r < n; ++r) {
    const Eigen::Matrix3f R = AlignToX(m.normals[r]);
    const Eigen::Vector3f ry = R.row(1).transpose(), rz = R.row(2).transpose();
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3f d = m.points[i] - m.points[r];
      const float len2 = d.squaredNorm();
      if (i == r || len2 <= 0 || len2 > max_d2) continue;
      PairBins q;
      if (!fq.Quantise(m.normals[r], m.normals[i], d, std::sqrt(len2), &q)) continue;
      std::uint32_t key;
      PairKeys(q, angle_bins, fq.limit, false, &key);
      pairs.push_back({key, {static_cast<std::int32_t>(r), HalfPlaneAngle(ry.dot(d), rz.dot(d))}});
    }
  }
  // Counting sort by key (stable: reference order within a key).
  m.key_offsets.assign(m.NumKeys() + 1, 0);
  for (const auto& p : pairs) ++m.key_offsets[p.first + 1];
  std::partial_sum(m.key_offsets.begin(), m.key_offsets.end(), m.key_offsets.begin());
  m.entries.resize(pairs.size());
  std::vector<std::uint32_t> fill(m.key_offsets.begin(), m.key_offsets.end() - 1);
  for (const auto& p : pairs) m.entries[fill[p.first]++] = p.second;
  return m;
}

void SavePpfModel(const PpfModel& m, const std::filesystem::path& file) {
  std::ofstream f(file, std::ios::binary);
  f.write(kMagic, sizeof(kMagic));
  const std::int32_t id = m.obj_id, na = m.options.num_angles;
  const double head[5] = {m.diameter_m, m.options.sampling_rel, m.options.distance_rel, m.options.normal_cluster_deg,
                          m.options.skip_coplanar ? 1.0 : 0.0};
  f.write(reinterpret_cast<const char*>(&id), sizeof(id));
  f.write(reinterpret_cast<const char*>(&na), sizeof(na));
  f.write(reinterpret_cast<const char*>(head), sizeof(head));
  WriteVec(f, m.points);
  WriteVec(f, m.normals);
  WriteVec(f, m.key_offsets);
  WriteVec(f, m.entries);
}

bool LoadPpfModel(const std::filesystem::path& file, PpfModel* m) {
  std::ifstream f(file, std::ios::binary);
  char magic[8];
  if (!f || !f.read(magic, sizeof(magic)) || std::memcmp(magic, kMagic, sizeof(kMagic)) != 0) return false;
  std::int32_t id = 0, na = 0;
  double head[5];
  if (!f.read(reinterpret_cast<char*>(&id), sizeof(id)) || !f.read(reinterpret_cast<char*>(&na), sizeof(na)) ||
      !f.read(reinterpret_cast<char*>(head), sizeof(head)))
    return false;
  PpfModel out;
  out.obj_id = id;
  out.options.num_angles = na;
  out.diameter_m = head[0];
  out.options.sampling_rel = head[1];
  out.options.distance_rel = head[2];
  out.options.normal_cluster_deg = head[3];
  out.options.skip_coplanar = head[4] != 0;
  if (!ReadVec(f, &out.points) || !ReadVec(f, &out.normals) || !ReadVec(f, &out.key_offsets) ||
      !ReadVec(f, &out.entries))
    return false;
  if (out.normals.size() != out.points.size() || out.key_offsets.size() != out.NumKeys() + 1 ||
      out.key_offsets.back() != out.entries.size())
    return false;
  *m = std::move(out);
  return true;
}

namespace {

struct RefPeak {
  Eigen::Isometry3d cam_from_obj = Eigen::Isometry3d::Identity();
  double votes = 0;
};

// Per-worker scratch of the voting.
struct VoteScratch {
  std::vector<std::uint32_t> accumulator;  // model points x num_angles (weighted votes)
  // Per key: {first entry, alpha_s bins voted (Vidal's flags)}; the key's entries end
  // where the next key's begin. One cache line gives both (the table's offsets are
  // copied in per model, the flags reset by the touched list).
  std::vector<std::array<std::uint32_t, 2>> keys;
  const PpfModel* keys_of = nullptr;
  std::vector<std::uint32_t> touched;
};

RefPeak VoteOneReference(const PpfModel& m, const FeatureQuantiser& fq, const std::vector<Eigen::Vector3f>& pts,
                         const std::vector<Eigen::Vector3f>& nrm, std::size_t r, bool spread, int max_key_entries,
                         VoteScratch* s, double* votes_cast) {
  const int na = m.options.num_angles, angle_bins = m.AngleBins();
  const float step = static_cast<float>(2 * kPi / na);
  const float inv_a = 1.0f / step, two_pi = static_cast<float>(2 * kPi), pi = static_cast<float>(kPi);
  const float max_d2 = fq.max_d * fq.max_d;
  const std::size_t nm = m.points.size();
  s->accumulator.assign(nm * static_cast<std::size_t>(na), 0u);
  if (s->keys_of != &m) {
    s->keys.resize(m.key_offsets.size());
    for (std::size_t k = 0; k < m.key_offsets.size(); ++k) s->keys[k] = {m.key_offsets[k], 0u};
    s->keys_of = &m;
  }
  const Eigen::Matrix3f Rs = AlignToX(nrm[r]);
  const Eigen::Vector3f ry = Rs.row(1).transpose(), rz = Rs.row(2).transpose();
  const Eigen::Vector3f pr = pts[r], nr = nrm[r];
  std::array<std::uint32_t, 2>* table = s->keys.data();
  const PpfEntry* entries = m.entries.data();
  std::uint32_t* acc = s->accumulator.data();
  std::uint32_t keys[16];
  double cast = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector3f d = pts[i] - pr;
    const float len2 = d.squaredNorm();
    if (i == r || len2 <= 0 || len2 > max_d2) continue;
    PairBins q;
    if (!fq.Quantise(nr, nrm[i], d, std::sqrt(len2), &q)) continue;
    const float alpha_s = HalfPlaneAngle(ry.dot(d), rz.dot(d));
    const int as_bin = std::min(na - 1, static_cast<int>((alpha_s + pi) * inv_a));
    const std::uint32_t as_flag = 1u << as_bin;
    const int nk = PairKeys(q, angle_bins, fq.limit, spread, keys);
    for (int k = 0; k < nk; ++k) {
      std::array<std::uint32_t, 2>* slot = table + keys[k];
      const std::uint32_t begin = (*slot)[0], end = slot[1][0];
      if (begin == end) continue;  // no model pair: nothing to vote, no flag to keep
      std::uint32_t& flag = (*slot)[1];
      if (flag & as_flag) continue;
      if (flag == 0) s->touched.push_back(keys[k]);
      flag |= as_flag;
      const std::uint32_t count = end - begin;
      const std::uint32_t stride =
          max_key_entries > 0 && count > static_cast<std::uint32_t>(max_key_entries)
              ? (count + static_cast<std::uint32_t>(max_key_entries) - 1) / static_cast<std::uint32_t>(max_key_entries)
              : 1;
      const std::uint32_t n_votes = (count + stride - 1) / stride;
      // Branch-free: theta = alpha_s - alpha_m wrapped into [0, 2 pi).
      auto vote = [&](std::uint32_t e) {
        float theta = alpha_s - entries[e].alpha;
        theta += theta < 0 ? two_pi : 0.f;
        const int bin = std::min(na - 1, static_cast<int>(theta * inv_a));
        acc[static_cast<std::size_t>(entries[e].ref) * na + bin] += stride;
      };
      if (stride == 1) {
        for (std::uint32_t e = begin; e < end; ++e) vote(e);
      } else {
        for (std::uint32_t e = begin + static_cast<std::uint32_t>((i + r) % stride); e < end; e += stride) vote(e);
      }
      cast += n_votes;
    }
  }
  for (std::uint32_t k : s->touched) s->keys[k][1] = 0;
  s->touched.clear();
  *votes_cast = cast;
  const auto best = std::max_element(s->accumulator.begin(), s->accumulator.end());
  RefPeak peak;
  peak.votes = static_cast<double>(*best);
  const std::size_t idx = static_cast<std::size_t>(best - s->accumulator.begin());
  if (peak.votes <= 0) return peak;
  const std::size_t mr = idx / na;
  const double theta = (static_cast<double>(idx % na) + 0.5) * step;
  // cam_from_obj = T_s^-1 Rx(theta) T_m, T_x = [R_x | -R_x p_x].
  Eigen::Isometry3d Tm = Eigen::Isometry3d::Identity(), Ts = Eigen::Isometry3d::Identity();
  Tm.linear() = AlignToX(m.normals[mr]).cast<double>();
  Tm.translation() = -(Tm.linear() * m.points[mr].cast<double>());
  Ts.linear() = Rs.cast<double>();
  Ts.translation() = -(Ts.linear() * pts[r].cast<double>());
  Eigen::Isometry3d Rx = Eigen::Isometry3d::Identity();
  Rx.linear() = Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitX()).toRotationMatrix();
  peak.cam_from_obj = Ts.inverse() * Rx * Tm;
  return peak;
}

}  // namespace

std::vector<PpfHypothesis> MatchPpf(const PpfModel& m, const std::vector<Eigen::Vector3f>& pts,
                                    const std::vector<Eigen::Vector3f>& nrm, const PpfMatchOptions& o,
                                    PpfMatchStats* stats) {
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::size_t> refs;
  for (std::size_t i = 0; i < pts.size(); i += static_cast<std::size_t>(std::max(1, o.ref_step))) refs.push_back(i);
  std::vector<RefPeak> peaks(refs.size());
  std::vector<double> cast(refs.size(), 0);
  std::vector<VoteScratch> scratch(ParallelWorkers(refs.size(), o.threads));
  if (!m.points.empty()) {
    const FeatureQuantiser fq(m);
    ParallelForWorkers(refs.size(), o.threads, [&](std::size_t w, std::size_t k) {
      peaks[k] = VoteOneReference(m, fq, pts, nrm, refs[k], o.spread, o.max_key_entries, &scratch[w], &cast[k]);
    });
  }
  const auto t1 = std::chrono::steady_clock::now();
  std::vector<std::size_t> order(peaks.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return peaks[a].votes > peaks[b].votes; });
  const double max_t = o.cluster_distance_rel * m.diameter_m;
  std::vector<PpfHypothesis> clusters;
  for (std::size_t k : order) {
    if (peaks[k].votes <= 0) break;
    bool merged = false;
    for (PpfHypothesis& c : clusters) {
      if ((c.cam_from_obj.translation() - peaks[k].cam_from_obj.translation()).norm() < max_t &&
          RotationAngleDeg(c.cam_from_obj.linear(), peaks[k].cam_from_obj.linear()) < o.cluster_angle_deg) {
        c.votes += peaks[k].votes;
        ++c.members;
        merged = true;
        break;
      }
    }
    if (!merged) clusters.push_back({peaks[k].cam_from_obj, peaks[k].votes, 1});
  }
  std::stable_sort(clusters.begin(), clusters.end(),
                   [](const PpfHypothesis& a, const PpfHypothesis& b) { return a.votes > b.votes; });
  if (static_cast<int>(clusters.size()) > o.max_clusters) clusters.resize(static_cast<std::size_t>(o.max_clusters));
  if (stats) {
    stats->reference_points += static_cast<double>(refs.size());
    stats->votes += std::accumulate(cast.begin(), cast.end(), 0.0);
    stats->hypotheses += static_cast<double>(peaks.size());
    stats->clusters += static_cast<double>(clusters.size());
    stats->time_vote_s += std::chrono::duration<double>(t1 - t0).count();
    stats->time_cluster_s += Seconds(t1);
  }
  return clusters;
}

namespace {

// The silhouette test of Rescore: all model points (front and back) projected into
// cells of about 1.5 projected sampling steps (so the silhouette has no holes); just
// outside each silhouette cell, the observed surface must step back by more than tau
// (ok), or lie in front (an occluder: no vote) or on the support plane (no vote);
// a surface continuing at the silhouette's depth is bad (a face laid onto a larger
// surface).
void BoundaryCheck(const PpfModel& m, const Eigen::Isometry3f& T, const std::vector<float>& depth,
                   const CameraIntrinsics& k, double tau_m, const std::vector<float>& height, double support_m,
                   RescoreResult* r) {
  struct Px {
    float u, v, z;
  };
  std::vector<Px> px;
  px.reserve(m.points.size());
  float z_min = std::numeric_limits<float>::infinity();
  for (const Eigen::Vector3f& q : m.points) {
    const Eigen::Vector3f p = T * q;
    if (p.z() <= 0) return;
    px.push_back({static_cast<float>(k.fx * p.x() / p.z() + k.cx), static_cast<float>(k.fy * p.y() / p.z() + k.cy), p.z()});
    z_min = std::min(z_min, p.z());
  }
  if (px.empty()) return;
  const float cell = std::max(4.f, 1.5f * static_cast<float>(k.fx * m.SamplingM()) / z_min);
  float u0 = px[0].u, v0 = px[0].v, u1 = u0, v1 = v0;
  for (const Px& q : px) u0 = std::min(u0, q.u), v0 = std::min(v0, q.v), u1 = std::max(u1, q.u), v1 = std::max(v1, q.v);
  // One empty cell of margin on each side.
  u0 -= cell, v0 -= cell;
  const int cw = static_cast<int>((u1 - u0) / cell) + 2, ch = static_cast<int>((v1 - v0) / cell) + 2;
  if (static_cast<double>(cw) * ch > 4e6) return;
  std::vector<float> front(static_cast<std::size_t>(cw) * ch, std::numeric_limits<float>::infinity());
  for (const Px& q : px) {
    float& f = front[static_cast<std::size_t>((q.v - v0) / cell) * cw + static_cast<std::size_t>((q.u - u0) / cell)];
    f = std::min(f, q.z);
  }
  const float tau = static_cast<float>(tau_m);
  for (int cy = 0; cy < ch; ++cy) {
    for (int cx = 0; cx < cw; ++cx) {
      const float zc = front[static_cast<std::size_t>(cy) * cw + cx];
      if (!std::isfinite(zc)) continue;
      const int dx[4] = {1, -1, 0, 0}, dy[4] = {0, 0, 1, -1};
      for (int d = 0; d < 4; ++d) {
        const int nx = cx + dx[d], ny = cy + dy[d];
        if (nx >= 0 && ny >= 0 && nx < cw && ny < ch && std::isfinite(front[static_cast<std::size_t>(ny) * cw + nx])) continue;
        const int u = static_cast<int>(std::lround(u0 + (nx + 0.5f) * cell)), v = static_cast<int>(std::lround(v0 + (ny + 0.5f) * cell));
        if (u < 0 || v < 0 || u >= k.width || v >= k.height) continue;
        const std::size_t idx = static_cast<std::size_t>(v) * k.width + u;
        const float z = depth[idx];
        if (!(z > 0) || z > zc + tau) {
          ++r->boundary_ok;
        } else if (z >= zc - tau && (height.empty() || height[idx] >= support_m)) {
          ++r->boundary_bad;
        }
      }
    }
  }
}

}  // namespace

RescoreResult Rescore(const PpfModel& m, const Eigen::Isometry3d& cam_from_obj, const std::vector<float>& depth,
                      const std::vector<Eigen::Vector3f>& normals, const CameraIntrinsics& k, double tau_m,
                      double max_normal_deg, const std::vector<float>& height, double support_m, bool boundary) {
  RescoreResult r;
  const float plane_m = static_cast<float>(std::min(support_m, 0.5 * tau_m));
  const Eigen::Isometry3f T = cam_from_obj.cast<float>();
  const float min_cos = static_cast<float>(std::cos(max_normal_deg * kPi / 180));
  struct Projected {
    int u, v;
    float z;
    Eigen::Vector3f n;
  };
  std::vector<Projected> pts;
  int u0 = k.width, v0 = k.height, u1 = -1, v1 = -1;
  for (std::size_t i = 0; i < m.points.size(); ++i) {
    const Eigen::Vector3f p = T * m.points[i], n = T.linear() * m.normals[i];
    if (p.z() <= 0 || n.dot(p) >= 0) continue;
    const int u = static_cast<int>(std::lround(k.fx * p.x() / p.z() + k.cx));
    const int v = static_cast<int>(std::lround(k.fy * p.y() / p.z() + k.cy));
    if (u < 0 || v < 0 || u >= k.width || v >= k.height) continue;
    pts.push_back({u, v, p.z(), n});
    u0 = std::min(u0, u), v0 = std::min(v0, v), u1 = std::max(u1, u), v1 = std::max(v1, v);
  }
  if (pts.empty()) return r;
  // The model's own z-buffer on cells of kCell px: facing points behind the model's
  // front surface (self-occlusion) do not count.
  constexpr int kCell = 4;
  const int cw = (u1 - u0) / kCell + 1, ch = (v1 - v0) / kCell + 1;
  std::vector<float> front(static_cast<std::size_t>(cw) * ch, std::numeric_limits<float>::infinity());
  auto cell = [&](const Projected& q) {
    return static_cast<std::size_t>((q.v - v0) / kCell) * cw + static_cast<std::size_t>((q.u - u0) / kCell);
  };
  for (const Projected& q : pts) front[cell(q)] = std::min(front[cell(q)], q.z);
  for (const Projected& q : pts) {
    if (q.z > front[cell(q)] + tau_m) continue;
    const std::size_t idx = static_cast<std::size_t>(q.v) * k.width + q.u;
    const float z = depth[idx];
    if (!(z > 0)) continue;
    ++r.facing;
    if (std::abs(z - q.z) < tau_m) {
      if ((height.empty() || height[idx] >= plane_m) && (normals.empty() || normals[idx].dot(q.n) >= min_cos)) ++r.inliers;
    } else if (q.z < z - tau_m) {
      ++r.violations;
    }
  }
  r.score = r.facing > 0 ? static_cast<double>(r.inliers - r.violations) / r.facing : 0;
  if (boundary) {
    BoundaryCheck(m, T, depth, k, tau_m, height, support_m, &r);
    if (r.boundary_ok + r.boundary_bad > 0)
      r.score *= static_cast<double>(r.boundary_ok) / (r.boundary_ok + r.boundary_bad);
  }
  return r;
}

void FacingPoints(const PpfModel& m, const Eigen::Isometry3d& cam_from_obj, std::vector<Eigen::Vector3f>* points,
                  std::vector<Eigen::Vector3f>* normals) {
  points->clear();
  normals->clear();
  const Eigen::Isometry3f T = cam_from_obj.cast<float>();
  for (std::size_t i = 0; i < m.points.size(); ++i) {
    const Eigen::Vector3f p = T * m.points[i], n = T.linear() * m.normals[i];
    if (n.dot(p) >= 0) continue;
    points->push_back(p);
    normals->push_back(n);
  }
}

}  // namespace ppf
}  // namespace testbed
