// PCL-heavy translation unit: every descriptor estimator is one of PCL's precompiled
// instantiations (PointXYZ, Normal, the standard signature types).
#include "detectors/local_shape/descriptors.h"

#include <atomic>
#include <cmath>
#include <memory>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <unordered_map>

#include <pcl/console/print.h>
#include <pcl/features/3dsc.h>
#include <pcl/features/fpfh.h>
#include <pcl/features/rops_estimation.h>
#include <pcl/features/shot.h>
#include <pcl/features/spin_image.h>
#include <pcl/features/usc.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include <pcl/features/fpfh_omp.h>

#include "core/parallel.h"
#include "detectors/local_shape/surface.h"

namespace testbed {
namespace local_shape {
namespace {

constexpr int kChunk = 64;  // seeds per estimator call (fixed: results independent of threads)

// 3DSC's and USC's point density radius (PCL's example value: a fifth of the support).
double DensityRadius(double radius_m) { return radius_m / 5; }

std::atomic<bool> density_cache_on{true};

// PCL's k-d tree returning only the neighbours strictly inside the radius (by a relative
// 1e-4). 3DSC and USC bin a neighbour's distance against radii whose last edge PCL
// computes as exp(log(r_min) + log(r / r_min)), which in float can fall just below r: a
// neighbour at the radius then lands in a bin one past the end, reads past the volume
// table and aborts on `assert(w >= 0)` / `desc >= 0` (PCL 1.13, the stapler model).
class InsideRadiusTree : public pcl::search::KdTree<pcl::PointXYZ> {
 public:
  InsideRadiusTree() : pcl::search::KdTree<pcl::PointXYZ>(false) {}
  using pcl::search::KdTree<pcl::PointXYZ>::radiusSearch;
  int radiusSearch(const pcl::PointXYZ& p, double radius, pcl::Indices& k_indices, std::vector<float>& k_sqr_distances,
                   unsigned int max_nn = 0) const override {
    pcl::search::KdTree<pcl::PointXYZ>::radiusSearch(p, radius, k_indices, k_sqr_distances, max_nn);
    const float limit = static_cast<float>(radius * radius * (1 - 2e-4));
    size_t kept = 0;
    for (size_t i = 0; i < k_indices.size(); ++i) {
      if (k_sqr_distances[i] >= limit) continue;
      k_indices[kept] = k_indices[i];
      k_sqr_distances[kept++] = k_sqr_distances[i];
    }
    k_indices.resize(kept);
    k_sqr_distances.resize(kept);
    return static_cast<int>(kept);
  }
  // With `antipode_normals` (3DSC): also drops the neighbours within ~0.3 deg of the query's
  // -normal direction. PCL bins their elevation acos(-1) -> 180.00001 deg against edges
  // summed in float (179.99998): one bin past the end, a write past the descriptor (the
  // stapler's thin parts have vertices exactly below each other; heap corruption).
  int radiusSearch(const pcl::PointCloud<pcl::PointXYZ>& cloud, pcl::index_t index, double radius,
                   pcl::Indices& k_indices, std::vector<float>& k_sqr_distances, unsigned int max_nn = 0) const override {
    const bool density_query = density_radius > 0 && radius == density_radius && &cloud == input_.get() && max_nn == 0 &&
                               index >= 0 && static_cast<size_t>(index) < density_size;
    if (density_query) {
      const int known = density[static_cast<size_t>(index)].load(std::memory_order_relaxed);
      if (known >= 0) {
        k_indices.clear();
        k_sqr_distances.clear();
        return known;
      }
    }
    const int n = Filtered(cloud, index, radius, k_indices, k_sqr_distances, max_nn);
    if (density_query) density[static_cast<size_t>(index)].store(n, std::memory_order_relaxed);
    return n;
  }
  // Radius searches of exactly `radius_m` around a point of the input cloud are the point
  // density queries 3DSC and USC make for every neighbour of every seed (a function of the
  // neighbour alone): their count is computed once per point and then returned with empty
  // index / distance lists, which PCL 1.13 never reads there (3dsc.hpp, usc.hpp: only the
  // count weighs the bin). The counts are the uncached ones, so the descriptors do not change.
  void CacheDensityCounts(double radius_m) {
    density_radius = radius_m;
    density_size = input_ ? input_->size() : 0;
    density.reset(new std::atomic<int>[density_size]);
    for (size_t i = 0; i < density_size; ++i) density[i].store(-1, std::memory_order_relaxed);
  }
  pcl::PointCloud<pcl::Normal>::ConstPtr antipode_normals;

 private:
  int Filtered(const pcl::PointCloud<pcl::PointXYZ>& cloud, pcl::index_t index, double radius, pcl::Indices& k_indices,
               std::vector<float>& k_sqr_distances, unsigned int max_nn) const {
    const Eigen::Vector3f p = cloud[static_cast<size_t>(index)].getVector3fMap();
    radiusSearch(cloud[static_cast<size_t>(index)], radius, k_indices, k_sqr_distances, max_nn);
    if (!antipode_normals || static_cast<size_t>(index) >= antipode_normals->size()) return static_cast<int>(k_indices.size());
    const Eigen::Vector3f n = (*antipode_normals)[static_cast<size_t>(index)].getNormalVector3fMap();
    size_t kept = 0;
    for (size_t i = 0; i < k_indices.size(); ++i) {
      const Eigen::Vector3f d = (*input_)[static_cast<size_t>(k_indices[i])].getVector3fMap() - p;
      if (d.squaredNorm() > 0 && d.dot(n) < -(1 - 1e-5f) * d.norm() * n.norm()) continue;
      k_indices[kept] = k_indices[i];
      k_sqr_distances[kept++] = k_sqr_distances[i];
    }
    k_indices.resize(kept);
    k_sqr_distances.resize(kept);
    return static_cast<int>(kept);
  }
  double density_radius = 0;
  size_t density_size = 0;
  std::unique_ptr<std::atomic<int>[]> density;
};

struct PclSurface {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud{new pcl::PointCloud<pcl::PointXYZ>};
  pcl::PointCloud<pcl::Normal>::Ptr normals{new pcl::PointCloud<pcl::Normal>};
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree;
  std::vector<pcl::Vertices> triangles;
};

// `density_radius_m` > 0 (3DSC, USC): the tree caches the point density counts of that radius.
PclSurface ToPcl(const Mesh& mesh, bool with_triangles, bool inside_radius, bool antipode_filter,
                 double density_radius_m = 0) {
  PclSurface s;
  InsideRadiusTree* inside = inside_radius ? new InsideRadiusTree : nullptr;
  s.tree.reset(inside ? inside : new pcl::search::KdTree<pcl::PointXYZ>(false));
  s.cloud->resize(mesh.positions.size());
  s.normals->resize(mesh.positions.size());
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    (*s.cloud)[i].getVector3fMap() = mesh.positions[i];
    (*s.normals)[i].getNormalVector3fMap() = mesh.normals[i];
    (*s.normals)[i].curvature = 0;
  }
  s.tree->setInputCloud(s.cloud);
  if (inside && antipode_filter) inside->antipode_normals = s.normals;
  if (inside && density_radius_m > 0 && density_cache_on.load()) inside->CacheDensityCounts(density_radius_m);
  if (with_triangles) {
    s.triangles.resize(mesh.triangles.size());
    for (size_t t = 0; t < mesh.triangles.size(); ++t)
      s.triangles[t].vertices = {mesh.triangles[t][0], mesh.triangles[t][1], mesh.triangles[t][2]};
  }
  return s;
}

template <typename Estimator>
void SetCommon(Estimator& e, const PclSurface& s, const pcl::IndicesPtr& idx, double radius_m) {
  e.setInputCloud(s.cloud);
  e.setIndices(idx);
  e.setSearchMethod(s.tree);
  e.setRadiusSearch(radius_m);
}

// Copies `n` floats of each output signature into rows [first, first + size) of `out`.
template <typename Cloud, typename Get>
void CopyRows(const Cloud& features, int first, int n, cv::Mat* out, Get get) {
  for (size_t i = 0; i < features.size(); ++i) {
    float* row = out->ptr<float>(first + static_cast<int>(i));
    const float* src = get(features[i]);
    for (int k = 0; k < n; ++k) row[k] = src[k];
  }
}

// FPFH's first feature is an angle theta = atan2(w.n2, u.n2) in [-pi, pi] that PCL bins
// linearly into 11 bins: a pair with antiparallel normals (the two faces of a thin plate,
// theta = +-pi) falls into bin 0 or bin 10 by the sign of a rounding error, so a rigid
// transform moves up to a third of the histogram between them. The angle is circular:
// bin 0 is added into bin 10 (the 11 theta bins become 10 circular ones).
void WrapFpfhTheta(int first, int rows, cv::Mat* out) {
  for (int r = first; r < first + rows; ++r) {
    float* row = out->ptr<float>(r);
    row[10] += row[0];
    row[0] = 0;
  }
}

void DescribeChunk(const PclSurface& s, const pcl::IndicesPtr& idx, Descriptor d, double r, int first,
                   cv::Mat* out, int threads = 1) {
  const int n = DescriptorLength(d);
  switch (d) {
    case Descriptor::kSI: {
      pcl::SpinImageEstimation<pcl::PointXYZ, pcl::Normal, pcl::Histogram<153>> e(8, 0.5, 0);
      SetCommon(e, s, idx, r);
      e.setInputNormals(s.normals);
      pcl::PointCloud<pcl::Histogram<153>> f;
      e.compute(f);
      CopyRows(f, first, n, out, [](const pcl::Histogram<153>& h) { return h.histogram; });
      break;
    }
    case Descriptor::k3DSC: {
      pcl::ShapeContext3DEstimation<pcl::PointXYZ, pcl::Normal, pcl::ShapeContext1980> e(false);
      SetCommon(e, s, idx, r);
      e.setInputNormals(s.normals);
      e.setMinimalRadius(r / 10);
      e.setPointDensityRadius(DensityRadius(r));
      pcl::PointCloud<pcl::ShapeContext1980> f;
      e.compute(f);
      CopyRows(f, first, n, out, [](const pcl::ShapeContext1980& h) { return h.descriptor; });
      break;
    }
    case Descriptor::kFPFH: {
      pcl::FPFHEstimationOMP<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> e(static_cast<unsigned>(std::max(1, threads)));
      SetCommon(e, s, idx, r);
      e.setInputNormals(s.normals);
      pcl::PointCloud<pcl::FPFHSignature33> f;
      e.compute(f);
      CopyRows(f, first, n, out, [](const pcl::FPFHSignature33& h) { return h.histogram; });
      WrapFpfhTheta(first, static_cast<int>(f.size()), out);
      break;
    }
    case Descriptor::kUSC: {
      pcl::UniqueShapeContext<pcl::PointXYZ, pcl::UniqueShapeContext1960, pcl::ReferenceFrame> e;
      SetCommon(e, s, idx, r);
      e.setMinimalRadius(r / 10);
      e.setPointDensityRadius(DensityRadius(r));
      e.setLocalRadius(r);
      pcl::PointCloud<pcl::UniqueShapeContext1960> f;
      e.compute(f);
      CopyRows(f, first, n, out, [](const pcl::UniqueShapeContext1960& h) { return h.descriptor; });
      break;
    }
    case Descriptor::kSHOT: {
      pcl::SHOTEstimation<pcl::PointXYZ, pcl::Normal, pcl::SHOT352, pcl::ReferenceFrame> e;
      SetCommon(e, s, idx, r);
      e.setInputNormals(s.normals);
      pcl::PointCloud<pcl::SHOT352> f;
      e.compute(f);
      CopyRows(f, first, n, out, [](const pcl::SHOT352& h) { return h.descriptor; });
      break;
    }
    case Descriptor::kROPS: {
      pcl::ROPSEstimation<pcl::PointXYZ, pcl::Histogram<135>> e;
      SetCommon(e, s, idx, r);
      e.setNumberOfPartitionBins(5);
      e.setNumberOfRotations(3);
      e.setSupportRadius(static_cast<float>(r));
      e.setTriangles(s.triangles);
      pcl::PointCloud<pcl::Histogram<135>> f;
      e.compute(f);
      CopyRows(f, first, n, out, [](const pcl::Histogram<135>& h) { return h.histogram; });
      break;
    }
  }
}

}  // namespace

Descriptor ParseDescriptor(const std::string& name) {
  for (Descriptor d : AllDescriptors())
    if (DescriptorName(d) == name) return d;
  throw std::invalid_argument("unknown descriptor '" + name + "' (si, 3dsc, fpfh, usc, shot, rops)");
}

std::string DescriptorName(Descriptor d) {
  switch (d) {
    case Descriptor::kSI: return "si";
    case Descriptor::k3DSC: return "3dsc";
    case Descriptor::kFPFH: return "fpfh";
    case Descriptor::kUSC: return "usc";
    case Descriptor::kSHOT: return "shot";
    case Descriptor::kROPS: return "rops";
  }
  return "";
}

std::string DescriptorLabel(Descriptor d) {
  switch (d) {
    case Descriptor::kSI: return "SI";
    case Descriptor::k3DSC: return "3DSC";
    case Descriptor::kFPFH: return "FPFH";
    case Descriptor::kUSC: return "USC";
    case Descriptor::kSHOT: return "SHOT";
    case Descriptor::kROPS: return "ROPS";
  }
  return "";
}

const std::vector<Descriptor>& AllDescriptors() {
  static const std::vector<Descriptor> all = {Descriptor::kSI,  Descriptor::k3DSC, Descriptor::kFPFH,
                                              Descriptor::kUSC, Descriptor::kSHOT, Descriptor::kROPS};
  return all;
}

double RadiusMultiplier(Descriptor d) {
  switch (d) {
    case Descriptor::kSI: return 20;
    case Descriptor::k3DSC: return 22.5;
    case Descriptor::kFPFH: return 17.5;
    case Descriptor::kUSC: return 25;
    case Descriptor::kSHOT: return 17.5;
    case Descriptor::kROPS: return 20;
  }
  return 0;
}

int DescriptorLength(Descriptor d) {
  switch (d) {
    case Descriptor::kSI: return 153;
    case Descriptor::k3DSC: return 1980;
    case Descriptor::kFPFH: return 33;
    case Descriptor::kUSC: return 1960;
    case Descriptor::kSHOT: return 352;
    case Descriptor::kROPS: return 135;
  }
  return 0;
}

namespace {

// Greedy thinning in index order: a point is kept when no kept point lies within
// `min_distance_m` (a hash grid of that edge only speeds up the test). It reads distances
// only, so a rigid transform of the points keeps the same subset (an axis-aligned voxel
// grid would not: it broke USC's invariance).
std::vector<int> ThinByDistance(const std::vector<Eigen::Vector3f>& points, double min_distance_m) {
  std::unordered_map<std::int64_t, std::vector<int>> grid;
  auto cell = [&](const Eigen::Vector3f& p) {
    return Eigen::Vector3i(static_cast<int>(std::floor(p.x() / min_distance_m)),
                           static_cast<int>(std::floor(p.y() / min_distance_m)),
                           static_cast<int>(std::floor(p.z() / min_distance_m)));
  };
  auto key = [](const Eigen::Vector3i& c) {
    return (static_cast<std::int64_t>(c.x() & 0x1FFFFF) << 42) | (static_cast<std::int64_t>(c.y() & 0x1FFFFF) << 21) |
           static_cast<std::int64_t>(c.z() & 0x1FFFFF);
  };
  const float d2 = static_cast<float>(min_distance_m * min_distance_m);
  std::vector<int> kept;
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3i c = cell(points[i]);
    bool near = false;
    for (int dx = -1; dx <= 1 && !near; ++dx)
      for (int dy = -1; dy <= 1 && !near; ++dy)
        for (int dz = -1; dz <= 1 && !near; ++dz) {
          const auto it = grid.find(key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == grid.end()) continue;
          for (int j : it->second)
            if ((points[static_cast<size_t>(j)] - points[i]).squaredNorm() < d2) { near = true; break; }
        }
    if (near) continue;
    grid[key(c)].push_back(static_cast<int>(i));
    kept.push_back(static_cast<int>(i));
  }
  return kept;
}

// 3DSC and USC weight every neighbour by its local density (a radius search per
// neighbour): they read a search surface thinned to points at least `thin_m` apart
// (ThinByDistance), with the seeds themselves first (PCL indexes their normals by input
// index).
Mesh ThinnedWithSeedsFirst(const Mesh& mesh, const std::vector<int>& seeds, double thin_m,
                           std::vector<int>* new_seeds) {
  Mesh out;
  new_seeds->clear();
  for (int i : seeds) {
    new_seeds->push_back(static_cast<int>(out.positions.size()));
    out.positions.push_back(mesh.positions[static_cast<size_t>(i)]);
    out.normals.push_back(mesh.normals[static_cast<size_t>(i)]);
  }
  for (int i : ThinByDistance(mesh.positions, thin_m)) {
    out.positions.push_back(mesh.positions[static_cast<size_t>(i)]);
    out.normals.push_back(mesh.normals[static_cast<size_t>(i)]);
  }
  return out;
}

}  // namespace

cv::Mat ComputeDescriptors(const Mesh& mesh_in, const std::vector<int>& seeds_in, Descriptor d, double radius_m,
                           int threads, double thin_voxel_m) {
  static std::once_flag quiet;
  std::call_once(quiet, [] { pcl::console::setVerbosityLevel(pcl::console::L_ERROR); });
  cv::Mat out(static_cast<int>(seeds_in.size()), DescriptorLength(d), CV_32F,
              cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  if (seeds_in.empty() || mesh_in.positions.size() < 3) return out;
  const bool thin = (d == Descriptor::k3DSC || d == Descriptor::kUSC) && thin_voxel_m > 0;
  std::vector<int> seeds = seeds_in;
  Mesh thinned;
  // The thinning distance is moved off round values: bisected model meshes have many
  // pairs exactly at multiples of their edge, where a rounding error decides.
  constexpr double kOffRound = 1.01234;
  if (thin) thinned = ThinnedWithSeedsFirst(mesh_in, seeds_in, kOffRound * thin_voxel_m, &seeds);
  const Mesh& mesh = thin ? thinned : mesh_in;
  const bool shape_context = d == Descriptor::k3DSC || d == Descriptor::kUSC;
  const PclSurface s = ToPcl(mesh, d == Descriptor::kROPS, shape_context, d == Descriptor::k3DSC,
                             shape_context ? DensityRadius(radius_m) : 0);
  if (d == Descriptor::kFPFH) {
    // One call: FPFH first computes the simplified histograms of every neighbour of every
    // seed, shared between seeds (OpenMP inside PCL; per-point results, thread-independent).
    pcl::IndicesPtr idx(new pcl::Indices(seeds.begin(), seeds.end()));
    try {
      DescribeChunk(s, idx, d, radius_m, 0, &out, threads <= 0 ? 2 : threads);
    } catch (const std::exception&) {
    }
    return out;
  }
  const size_t chunks = (seeds.size() + kChunk - 1) / kChunk;
  ParallelFor(chunks, threads, [&](std::size_t c) {
    const size_t begin = c * kChunk, end = std::min(seeds.size(), begin + kChunk);
    pcl::IndicesPtr idx(new pcl::Indices(seeds.begin() + static_cast<long>(begin), seeds.begin() + static_cast<long>(end)));
    try {
      DescribeChunk(s, idx, d, radius_m, static_cast<int>(begin), &out);
    } catch (const std::exception&) {
      // PCL throws on degenerate supports (e.g. spin images with too few points): the
      // chunk's rows stay NaN and are skipped.
    }
  });
  return out;
}

void SetShapeContextDensityCache(bool on) { density_cache_on.store(on); }

bool RowIsValid(const cv::Mat& descriptors, int row) {
  const float* p = descriptors.ptr<float>(row);
  double sum = 0;
  for (int k = 0; k < descriptors.cols; ++k) {
    if (!std::isfinite(p[k])) return false;
    sum += std::abs(p[k]);
  }
  return sum > 0;
}

}  // namespace local_shape
}  // namespace testbed
