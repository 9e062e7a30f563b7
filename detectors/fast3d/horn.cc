#include "detectors/fast3d/horn.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <random>
#include <stdexcept>

namespace testbed::fast3d {

bool HornAbsoluteOrientation(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                             Eigen::Isometry3d* dst_from_src) {
  if (src.size() != dst.size()) throw std::invalid_argument("HornAbsoluteOrientation: src and dst sizes differ");
  const std::size_t n = src.size();
  if (n < 3) return false;
  Eigen::Vector3d cs = Eigen::Vector3d::Zero(), cd = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    cs += src[i];
    cd += dst[i];
  }
  cs /= static_cast<double>(n);
  cd /= static_cast<double>(n);
  // S(a, b) = sum of src'_a dst'_b (Horn's M); the spread of src decides degeneracy.
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero(), spread = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d a = src[i] - cs, b = dst[i] - cd;
    S += a * b.transpose();
    spread += a * a.transpose();
  }
  const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3d>(spread).singularValues();
  if (!(sv(0) > 0) || sv(1) <= 1e-12 * sv(0)) return false;  // all points on a line
  const double sxx = S(0, 0), sxy = S(0, 1), sxz = S(0, 2), syx = S(1, 0), syy = S(1, 1), syz = S(1, 2),
               szx = S(2, 0), szy = S(2, 1), szz = S(2, 2);
  Eigen::Matrix4d N;
  N << sxx + syy + szz, syz - szy, szx - sxz, sxy - syx,
       syz - szy, sxx - syy - szz, sxy + syx, szx + sxz,
       szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy,
       sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(N);
  const Eigen::Vector4d q = es.eigenvectors().col(3);  // largest eigenvalue (ascending order)
  const Eigen::Quaterniond rot(q(0), q(1), q(2), q(3));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = rot.normalized().toRotationMatrix();
  T.translation() = cd - T.linear() * cs;
  *dst_from_src = T;
  return true;
}

namespace {

std::vector<int> Inliers(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                         const Eigen::Isometry3d& T, double inlier_m) {
  std::vector<int> in;
  const double t2 = inlier_m * inlier_m;
  for (std::size_t i = 0; i < src.size(); ++i)
    if ((dst[i] - T * src[i]).squaredNorm() <= t2) in.push_back(static_cast<int>(i));
  return in;
}

std::vector<Eigen::Vector3d> Pick(const std::vector<Eigen::Vector3d>& p, const std::vector<int>& idx) {
  std::vector<Eigen::Vector3d> out;
  out.reserve(idx.size());
  for (int i : idx) out.push_back(p[static_cast<std::size_t>(i)]);
  return out;
}

}  // namespace

RigidRansacResult RansacRigid(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                              const RigidRansacOptions& o) {
  if (src.size() != dst.size()) throw std::invalid_argument("RansacRigid: src and dst sizes differ");
  RigidRansacResult best;
  const int n = static_cast<int>(src.size());
  if (n < 3 || n < o.min_inliers) return best;
  std::mt19937_64 rng(o.seed);
  std::uniform_int_distribution<int> pick(0, n - 1);
  for (int it = 0; it < o.iterations; ++it) {
    ++best.iterations;
    const int a = pick(rng), b = pick(rng), c = pick(rng);
    if (a == b || b == c || a == c) continue;
    // A rigid motion keeps distances: cheap rejection of inconsistent samples.
    const int s[3] = {a, b, c};
    bool consistent = true;
    for (int i = 0; i < 3 && consistent; ++i) {
      const int u = s[i], v = s[(i + 1) % 3];
      consistent = std::abs((src[u] - src[v]).norm() - (dst[u] - dst[v]).norm()) <= 2 * o.inlier_m;
    }
    if (!consistent) continue;
    Eigen::Isometry3d T;
    if (!HornAbsoluteOrientation({src[a], src[b], src[c]}, {dst[a], dst[b], dst[c]}, &T)) continue;
    std::vector<int> in = Inliers(src, dst, T, o.inlier_m);
    if (in.size() > best.inliers.size()) {
      best.inliers = std::move(in);
      best.dst_from_src = T;
    }
  }
  if (static_cast<int>(best.inliers.size()) < std::max(3, o.min_inliers)) {
    best.inliers.clear();
    return best;
  }
  // Refit on the inliers (twice: the refit may gather a few more).
  for (int k = 0; k < 2; ++k) {
    Eigen::Isometry3d T;
    if (!HornAbsoluteOrientation(Pick(src, best.inliers), Pick(dst, best.inliers), &T)) break;
    std::vector<int> in = Inliers(src, dst, T, o.inlier_m);
    if (in.size() < best.inliers.size()) break;
    best.dst_from_src = T;
    best.inliers = std::move(in);
  }
  best.found = static_cast<int>(best.inliers.size()) >= o.min_inliers;
  return best;
}

}  // namespace testbed::fast3d
