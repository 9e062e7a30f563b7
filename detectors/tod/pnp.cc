#include "detectors/tod/pnp.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <optional>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <opencv2/calib3d.hpp>

#include "core/random.h"

namespace testbed::tod {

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

// |Project(x) - q|^2 in pixels^2 (x in the camera frame, x.z() > 0).
double SquaredReprojectionError(const CameraIntrinsics& K, const Eigen::Vector3d& x, const Eigen::Vector2d& q) {
  const Eigen::Vector2d px = K.Project(x);
  const double du = px.x() - q.x(), dv = px.y() - q.y();
  return du * du + dv * dv;
}

bool InRange(const PoseHyp& h, const PoseOptions& o) {
  const double d = h.t.norm();
  return h.t.z() > 0 && d >= o.min_distance_m && d <= o.max_distance_m && std::isfinite(d);
}

// The 3D-2D problem of one EstimateGuesses call: per correspondence of the subset its
// image point q (pixels), object point p (metres, object frame) and unit bearing.
struct PnpProblem {
  const CameraIntrinsics* K = nullptr;
  cv::Matx33d Kcv;
  std::vector<Eigen::Vector2d> q;
  std::vector<Eigen::Vector3d> p;
  std::vector<Eigen::Vector3d> bearing;
  double thr2 = 0;  // squared max projection error, pixels^2

  int Size() const { return static_cast<int>(q.size()); }
  // The members of `pool` that `h` projects within the threshold (in front of the
  // camera); appended to `inl` if set.
  int Count(const PoseHyp& h, const std::vector<int>& pool, std::vector<int>* inl) const {
    int cnt = 0;
    for (int i : pool) {
      const Eigen::Vector3d x = h.R * p[static_cast<size_t>(i)] + h.t;
      if (x.z() <= 1e-6) continue;
      if (SquaredReprojectionError(*K, x, q[static_cast<size_t>(i)]) <= thr2) {
        ++cnt;
        if (inl) inl->push_back(i);
      }
    }
    return cnt;
  }
};

PnpProblem MakeProblem(const std::vector<Correspondence>& corr, const std::vector<int>& subset,
                       const std::vector<cv::KeyPoint>& keypoints, const Modelbase& mb, const CameraIntrinsics& K,
                       const PoseOptions& o) {
  PnpProblem pr;
  const int n = static_cast<int>(subset.size());
  pr.K = &K;
  pr.q.resize(static_cast<size_t>(n));
  pr.p.resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const Correspondence& c = corr[static_cast<size_t>(subset[static_cast<size_t>(i)])];
    const cv::Point2f& kp = keypoints[static_cast<size_t>(c.query)].pt;
    pr.q[static_cast<size_t>(i)] = Eigen::Vector2d(kp.x, kp.y);
    const cv::Point3f& pt = mb.objects[static_cast<size_t>(c.object)].points[static_cast<size_t>(c.model)];
    pr.p[static_cast<size_t>(i)] = Eigen::Vector3d(pt.x, pt.y, pt.z);
  }
  pr.Kcv = cv::Matx33d(K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1);
  pr.bearing.resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) pr.bearing[static_cast<size_t>(i)] = K.Ray(pr.q[static_cast<size_t>(i)]).normalized();
  pr.thr2 = o.max_projection_error_px * o.max_projection_error_px;
  return pr;
}

// The best hypothesis found so far on the current pool.
struct Consensus {
  PoseHyp best;
  int count = 0;
};

// The poses being refined, scored on the pool before any sample is drawn.
void ScoreInitial(const PnpProblem& pr, const std::vector<Eigen::Isometry3d>& initial, const std::vector<int>& pool,
                  const PoseOptions& o, Consensus* c) {
  for (const Eigen::Isometry3d& x : initial) {
    PoseHyp h;
    h.R = x.linear();
    h.t = x.translation();
    if (!InRange(h, o)) continue;
    const int n = pr.Count(h, pool, nullptr);
    if (n > c->count) {
      c->count = n;
      c->best = h;
    }
  }
}

// A P4P sample (as posest): three points for P3P (a non-degenerate triangle in the image
// and in the model), a fourth for the pre-test; up to 10 draws, false if none fits.
bool DrawSample(const PnpProblem& pr, const std::vector<int>& pool, RandomStream& rng, int s[4]) {
  const int m = static_cast<int>(pool.size());
  const std::vector<Eigen::Vector2d>& q = pr.q;
  const std::vector<Eigen::Vector3d>& p = pr.p;
  bool ok = false;
  for (int attempt = 0; attempt < 10 && !ok; ++attempt) {
    for (int k = 0; k < 4; ++k) s[k] = pool[static_cast<size_t>(rng.UniformInt(0, m - 1))];
    const Eigen::Vector2d a = q[s[1]] - q[s[0]], b = q[s[2]] - q[s[0]];
    const double area2 = std::abs(a.x() * b.y() - a.y() * b.x());
    const Eigen::Vector3d A = p[s[1]] - p[s[0]], B = p[s[2]] - p[s[0]];
    ok = s[0] != s[1] && s[1] != s[2] && s[0] != s[2] && s[3] != s[0] && s[3] != s[1] && s[3] != s[2] &&
         area2 > 4.0 && A.cross(B).norm() > 1e-6 && (q[s[3]] - q[s[0]]).squaredNorm() > 1.0;
  }
  return ok;
}

// RANSAC over P4P samples on the pool, improving `c`; the iteration bound shrinks
// adaptively at options.confidence. Returns the samples drawn.
long long Ransac(const PnpProblem& pr, const std::vector<int>& pool, const PoseOptions& o, RandomStream& rng,
                 Consensus* c) {
  const int m = static_cast<int>(pool.size());
  long long iters = o.ransac_iterations;
  const double log_fail = std::log(std::clamp(1.0 - o.confidence, 1e-12, 1.0 - 1e-12));
  long long it = 0;
  for (; it < iters; ++it) {
    // Three points solve P3P, the fourth must agree before a hypothesis is scored on the
    // whole pool (a T(1,1) pre-test).
    int s[4];
    if (!DrawSample(pr, pool, rng, s)) continue;
    const Eigen::Vector3d jb[3] = {pr.bearing[static_cast<size_t>(s[0])], pr.bearing[static_cast<size_t>(s[1])],
                                   pr.bearing[static_cast<size_t>(s[2])]};
    const Eigen::Vector3d pb[3] = {pr.p[static_cast<size_t>(s[0])], pr.p[static_cast<size_t>(s[1])],
                                   pr.p[static_cast<size_t>(s[2])]};
    Eigen::Matrix3d Rs[4];
    Eigen::Vector3d ts[4];
    const int ns = GrunertP3P(jb, pb, Rs, ts);
    for (int k = 0; k < ns; ++k) {
      PoseHyp h;
      h.R = Rs[k];
      h.t = ts[k];
      if (!h.R.allFinite() || !h.t.allFinite() || !InRange(h, o)) continue;
      const Eigen::Vector3d x = h.R * pr.p[static_cast<size_t>(s[3])] + h.t;
      if (x.z() <= 1e-6) continue;
      if (SquaredReprojectionError(*pr.K, x, pr.q[static_cast<size_t>(s[3])]) > pr.thr2) continue;
      const int n = pr.Count(h, pool, nullptr);
      if (n > c->count) {
        c->count = n;
        c->best = h;
        const double w = static_cast<double>(n) / m;
        const double denom = std::log(std::max(1e-12, 1.0 - w * w * w * w));
        if (denom < 0) {
          const double need_it = std::ceil(log_fail / denom);
          iters = std::min<long long>(iters, static_cast<long long>(std::max(need_it, 1.0)) + it + 1);
        }
      }
    }
  }
  return it;
}

// The members `idx` of the problem as OpenCV point lists.
void PointLists(const PnpProblem& pr, const std::vector<int>& idx, std::vector<cv::Point3d>* op,
                std::vector<cv::Point2d>* ip) {
  for (int i : idx) {
    op->emplace_back(pr.p[static_cast<size_t>(i)].x(), pr.p[static_cast<size_t>(i)].y(), pr.p[static_cast<size_t>(i)].z());
    ip->emplace_back(pr.q[static_cast<size_t>(i)].x(), pr.q[static_cast<size_t>(i)].y());
  }
}

// Iterative PnP on the consensus set (thesis: cv::solvePnP on the largest set), up to
// two rounds while the inlier set does not shrink. Returns the inliers of `best`.
std::vector<int> RefineOnConsensus(const PnpProblem& pr, const std::vector<int>& pool, const PoseOptions& o,
                                   PoseHyp* best) {
  std::vector<int> inl;
  pr.Count(*best, pool, &inl);
  for (int round = 0; round < 2 && static_cast<int>(inl.size()) >= 4; ++round) {
    std::vector<cv::Point3d> op;
    std::vector<cv::Point2d> ip;
    PointLists(pr, inl, &op, &ip);
    const std::optional<PoseHyp> solved = IterativePnP(op, ip, pr.Kcv, *best);
    if (!solved) break;
    const PoseHyp& h = *solved;
    if (!h.R.allFinite() || !h.t.allFinite() || !InRange(h, o)) break;
    std::vector<int> inl2;
    pr.Count(h, pool, &inl2);
    if (inl2.size() < inl.size()) break;
    *best = h;
    inl = std::move(inl2);
  }
  return inl;
}

// Polish: one more iterative PnP on the inliers within half the threshold (a wide
// RANSAC threshold admits near-miss false matches that bias the least squares); the
// guess keeps the inlier set at the full threshold, and the polished pose only if it
// keeps min_inliers and 90 % of the inliers.
void PolishOnTightInliers(const PnpProblem& pr, const std::vector<int>& pool, const PoseOptions& o, PoseHyp* best,
                          std::vector<int>* inl) {
  std::vector<int> tight;
  for (int i : *inl) {
    const Eigen::Vector3d x = best->R * pr.p[static_cast<size_t>(i)] + best->t;
    if (SquaredReprojectionError(*pr.K, x, pr.q[static_cast<size_t>(i)]) > pr.thr2 / 4) continue;
    tight.push_back(i);
  }
  if (tight.size() < 6) return;
  std::vector<cv::Point3d> op;
  std::vector<cv::Point2d> ip;
  PointLists(pr, tight, &op, &ip);
  const std::optional<PoseHyp> solved = IterativePnP(op, ip, pr.Kcv, *best);
  if (!solved || !solved->R.allFinite() || !solved->t.allFinite() || !InRange(*solved, o)) return;
  std::vector<int> inl2;
  pr.Count(*solved, pool, &inl2);
  if (static_cast<int>(inl2.size()) >= o.min_inliers && inl2.size() * 10 >= inl->size() * 9) {
    *best = *solved;
    *inl = std::move(inl2);
  }
}

Guess MakeGuess(const std::vector<Correspondence>& corr, const std::vector<int>& subset, const Modelbase& mb,
                const PoseHyp& best, const std::vector<int>& inl) {
  Guess g;
  g.object = corr[static_cast<size_t>(subset[static_cast<size_t>(inl[0])])].object;
  g.obj_id = mb.objects[static_cast<size_t>(g.object)].obj_id;
  g.cam_from_obj.linear() = best.R;
  g.cam_from_obj.translation() = best.t;
  for (int i : inl) g.inliers.push_back(subset[static_cast<size_t>(i)]);
  std::sort(g.inliers.begin(), g.inliers.end());
  return g;
}

// The pool without `used` (problem indices), order kept.
std::vector<int> WithoutUsed(const std::vector<int>& pool, const std::vector<int>& used, int n) {
  std::vector<char> is_used(static_cast<size_t>(n), 0);
  for (int i : used) is_used[static_cast<size_t>(i)] = 1;
  std::vector<int> rest;
  for (int i : pool)
    if (!is_used[static_cast<size_t>(i)]) rest.push_back(i);
  return rest;
}

}  // namespace

std::vector<Guess> EstimateGuesses(const std::vector<Correspondence>& corr, const std::vector<int>& subset,
                                   const std::vector<cv::KeyPoint>& keypoints, const Modelbase& mb,
                                   const CameraIntrinsics& K, const PoseOptions& o, std::uint64_t seed,
                                   const std::vector<Eigen::Isometry3d>* initial, long long* samples) {
  std::vector<Guess> guesses;
  const int n = static_cast<int>(subset.size());
  if (n < 4) return guesses;
  const PnpProblem pr = MakeProblem(corr, subset, keypoints, mb, K, o);
  RandomStream rng(seed);
  std::vector<int> pool(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) pool[static_cast<size_t>(i)] = i;
  const int need = std::max(4, o.min_inliers);
  while (static_cast<int>(guesses.size()) < o.max_guesses_per_object && static_cast<int>(pool.size()) >= need) {
    Consensus c;
    if (initial) ScoreInitial(pr, *initial, pool, o, &c);  // scored first in every call
    const long long drawn = Ransac(pr, pool, o, rng, &c);
    if (samples) *samples += drawn;
    if (c.count < o.min_inliers) break;
    std::vector<int> inl = RefineOnConsensus(pr, pool, o, &c.best);
    if (static_cast<int>(inl.size()) < o.min_inliers) break;
    PolishOnTightInliers(pr, pool, o, &c.best, &inl);
    guesses.push_back(MakeGuess(corr, subset, mb, c.best, inl));
    // The next RANSAC call runs on the correspondences not yet used.
    pool = WithoutUsed(pool, inl, n);
  }
  return guesses;
}

}  // namespace testbed::tod
