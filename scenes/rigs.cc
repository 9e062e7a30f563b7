#include "scenes/rigs.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "scenes/generators.h"
#include "scenes/scene.h"

namespace testbed {
namespace {

std::string Num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

bool Fail(std::string* error, const std::string& what) {
  if (error) *error = what;
  return false;
}

// Centripetal Catmull-Rom between p1 and p2 (t in [0, 1]).
Eigen::Vector3d CatmullRom(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                           const Eigen::Vector3d& p2, const Eigen::Vector3d& p3, double t) {
  auto knot = [](double ti, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return ti + std::max(std::sqrt((b - a).norm()), 1e-9);
  };
  const double t0 = 0, t1 = knot(t0, p0, p1), t2 = knot(t1, p1, p2), t3 = knot(t2, p2, p3);
  const double u = t1 + (t2 - t1) * t;
  const Eigen::Vector3d a1 = (t1 - u) / (t1 - t0) * p0 + (u - t0) / (t1 - t0) * p1;
  const Eigen::Vector3d a2 = (t2 - u) / (t2 - t1) * p1 + (u - t1) / (t2 - t1) * p2;
  const Eigen::Vector3d a3 = (t3 - u) / (t3 - t2) * p2 + (u - t2) / (t3 - t2) * p3;
  const Eigen::Vector3d b1 = (t2 - u) / (t2 - t0) * a1 + (u - t0) / (t2 - t0) * a2;
  const Eigen::Vector3d b2 = (t3 - u) / (t3 - t1) * a2 + (u - t1) / (t3 - t1) * a3;
  return (t2 - u) / (t2 - t1) * b1 + (u - t1) / (t2 - t1) * b2;
}

}  // namespace

bool QuarterSphereOptions::IsValid(std::string* error) const {
  if (!(distance_m > 0)) return Fail(error, "quarter_sphere.distance = " + Num(distance_m) + ": must be > 0");
  if (!(azimuth_min_deg <= azimuth_max_deg)) return Fail(error, "quarter_sphere.azimuth: min must be <= max");
  if (!(elevation_min_deg <= elevation_max_deg)) return Fail(error, "quarter_sphere.elevation: min must be <= max");
  if (!(elevation_min_deg >= -90 && elevation_max_deg < 90))
    return Fail(error, "quarter_sphere.elevation: must be in [-90, 90)");
  if (views_per_row.empty()) return Fail(error, "quarter_sphere.views_per_row: must not be empty");
  for (int n : views_per_row)
    if (n < 1) return Fail(error, "quarter_sphere.views_per_row: every row needs >= 1 view, got " + std::to_string(n));
  return true;
}

std::vector<Eigen::Vector2d> QuarterSphereAngles(const QuarterSphereOptions& o) {
  std::vector<Eigen::Vector2d> angles;
  const int rows = static_cast<int>(o.views_per_row.size());
  const double span = o.azimuth_max_deg - o.azimuth_min_deg;
  for (int r = 0; r < rows; ++r) {
    const double el = rows == 1 ? o.elevation_min_deg
                                : o.elevation_min_deg + (o.elevation_max_deg - o.elevation_min_deg) * r / (rows - 1);
    const int n = o.views_per_row[r];
    for (int k = 0; k < n; ++k) {
      double h;
      if (n == 1) h = o.azimuth_min_deg + 0.5 * span;
      else if (r % 2 == 0) h = o.azimuth_min_deg + span * k / (n - 1);  // end points included
      else h = o.azimuth_min_deg + span * (k + 0.5) / n;                 // in the gaps
      angles.emplace_back(h, el);
    }
  }
  return angles;
}

std::vector<Eigen::Isometry3d> QuarterSphereRig(const QuarterSphereOptions& o) {
  std::vector<Eigen::Isometry3d> poses;
  for (const Eigen::Vector2d& a : QuarterSphereAngles(o)) {
    const Eigen::Vector3d eye = EyeFromSpherical(o.target, o.distance_m, a.y(), o.front_azimuth_deg + a.x());
    // Horizontal views (elevation 0) look along the plane: LookAt with up = z is fine.
    poses.push_back(LookAt(eye, o.target));
  }
  return poses;
}

bool TurntableOptions::IsValid(std::string* error) const {
  if (views < 1) return Fail(error, "turntable.views = " + std::to_string(views) + ": must be >= 1");
  if (!(distance_m > 0)) return Fail(error, "turntable.distance = " + Num(distance_m) + ": must be > 0");
  if (!(elevation_deg > -90 && elevation_deg < 90))
    return Fail(error, "turntable.elevation_deg = " + Num(elevation_deg) + ": must be in (-90, 90)");
  return true;
}

std::vector<Eigen::Isometry3d> TurntableRig(const TurntableOptions& o) {
  std::vector<Eigen::Isometry3d> poses;
  for (int k = 0; k < o.views; ++k) {
    const double az = o.start_azimuth_deg + 360.0 * k / o.views;
    poses.push_back(LookAt(EyeFromSpherical(o.target, o.distance_m, o.elevation_deg, az), o.target));
  }
  return poses;
}

bool TrajectoryOptions::IsValid(std::string* error) const {
  if (frames < 2) return Fail(error, "trajectory.frames = " + std::to_string(frames) + ": must be >= 2");
  if (keyframes < 2) return Fail(error, "trajectory.keyframes = " + std::to_string(keyframes) + ": must be >= 2");
  if (!(distance_min > 0 && distance_min <= distance_max))
    return Fail(error, "trajectory.distance: need 0 < min <= max");
  if (!(elevation_min_deg > 0 && elevation_min_deg <= elevation_max_deg && elevation_max_deg < 90))
    return Fail(error, "trajectory.elevation_deg: need 0 < min <= max < 90");
  if (!(target_jitter >= 0)) return Fail(error, "trajectory.target_jitter: must be >= 0");
  return true;
}

std::vector<Eigen::Isometry3d> SmoothTrajectory(RandomStream& rng, const TrajectoryOptions& o) {
  std::string error;
  if (!o.IsValid(&error)) throw std::invalid_argument(error);
  const int n = o.keyframes;
  std::vector<Eigen::Vector3d> eyes, targets;
  // Azimuth steps: equal shares of the sweep, each jittered by +-25 %.
  std::vector<double> az(n);
  az[0] = o.azimuth_start_deg;
  const double step = n > 1 ? o.azimuth_sweep_deg / (n - 1) : 0;
  for (int k = 0; k < n; ++k) {
    const double d = o.distance_min == o.distance_max ? o.distance_min : rng.Uniform(o.distance_min, o.distance_max);
    const double el = o.elevation_min_deg == o.elevation_max_deg
                          ? o.elevation_min_deg
                          : rng.Uniform(o.elevation_min_deg, o.elevation_max_deg);
    if (k > 0) az[k] = az[k - 1] + step * rng.Uniform(0.75, 1.25);
    Eigen::Vector3d target = Eigen::Vector3d::Zero();
    if (o.target_jitter > 0) {
      target.x() = rng.Uniform(-o.target_jitter, o.target_jitter);
      target.y() = rng.Uniform(-o.target_jitter, o.target_jitter);
    }
    targets.push_back(target);
    eyes.push_back(EyeFromSpherical(target, d, el, az[k]));
  }
  // Open path through the keys: end keys are mirrored for the end tangents.
  auto key = [&](const std::vector<Eigen::Vector3d>& v, int i) {
    if (i < 0) return Eigen::Vector3d(2 * v[0] - v[1]);
    if (i >= n) return Eigen::Vector3d(2 * v[n - 1] - v[n - 2]);
    return v[i];
  };
  std::vector<Eigen::Isometry3d> poses;
  for (int f = 0; f < o.frames; ++f) {
    const double s = static_cast<double>(f) / (o.frames - 1) * (n - 1);
    const int seg = std::min(static_cast<int>(s), n - 2);
    const double t = s - seg;
    const Eigen::Vector3d eye = CatmullRom(key(eyes, seg - 1), key(eyes, seg), key(eyes, seg + 1), key(eyes, seg + 2), t);
    const Eigen::Vector3d target =
        CatmullRom(key(targets, seg - 1), key(targets, seg), key(targets, seg + 1), key(targets, seg + 2), t);
    poses.push_back(LookAt(eye, target));
  }
  return poses;
}

bool ShopFloorOptions::IsValid(std::string* error) const {
  if (cameras < 1) return Fail(error, "shopfloor.cameras: must be >= 1");
  if (!(size_x > 0 && size_y > 0)) return Fail(error, "shopfloor.size: must be > 0");
  if (!(mount_height > 0)) return Fail(error, "shopfloor.mount_height: must be > 0");
  if (!(table_height >= 0)) return Fail(error, "shopfloor.table_height: must be >= 0");
  return true;
}

std::vector<Eigen::Isometry3d> ShopFloorRig(const ShopFloorOptions& o) {
  // Corners first (counter-clockwise from +x +y), then further cameras spread on the
  // rectangle's border at equal angles.
  std::vector<Eigen::Isometry3d> poses;
  const double hx = 0.5 * o.size_x, hy = 0.5 * o.size_y;
  for (int k = 0; k < o.cameras; ++k) {
    Eigen::Vector3d eye;
    if (o.cameras == 4 || k < 4) {
      const double sx[4] = {1, -1, -1, 1}, sy[4] = {1, 1, -1, -1};
      eye = Eigen::Vector3d(sx[k % 4] * hx, sy[k % 4] * hy, o.mount_height);
    } else {
      const double a = 2 * M_PI * (k + 0.5) / o.cameras;
      const double scale = 1.0 / std::max(std::abs(std::cos(a)) / hx, std::abs(std::sin(a)) / hy);
      eye = Eigen::Vector3d(scale * std::cos(a), scale * std::sin(a), o.mount_height);
    }
    poses.push_back(LookAt(eye, Eigen::Vector3d::Zero()));
  }
  return poses;
}

ViewAngles AnglesOf(const Eigen::Isometry3d& world_from_cam, const Eigen::Vector3d& target) {
  const Eigen::Vector3d d = world_from_cam.translation() - target;
  ViewAngles a;
  a.distance = d.norm();
  a.azimuth_deg = std::atan2(d.y(), d.x()) * 180.0 / M_PI;
  a.elevation_deg = std::atan2(d.z(), d.head<2>().norm()) * 180.0 / M_PI;
  return a;
}

}  // namespace testbed
