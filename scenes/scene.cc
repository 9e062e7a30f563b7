#include "scenes/scene.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

namespace testbed {
namespace {

bool Finite(double v) { return std::isfinite(v); }

bool Fail(std::string* error, const std::string& message) {
  if (error) *error = message;
  return false;
}

// Rotation block orthonormal with det +1 within `tol`, translation finite.
bool IsRigid(const Eigen::Isometry3d& T, double tol, std::string* what) {
  const Eigen::Matrix4d& M = T.matrix();
  if (!M.allFinite()) {
    *what = "has non-finite entries";
    return false;
  }
  if (M.row(3) != Eigen::RowVector4d(0, 0, 0, 1)) {
    *what = "last row is not [0 0 0 1]";
    return false;
  }
  const Eigen::Matrix3d R = T.linear();
  const double ortho = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (ortho > tol) {
    std::ostringstream os;
    os << "rotation is not orthonormal (max |R^T R - I| = " << ortho << ")";
    *what = os.str();
    return false;
  }
  if (R.determinant() < 0) {
    *what = "rotation is a reflection (det < 0)";
    return false;
  }
  return true;
}

constexpr double kRotationTolerance = 1e-6;

// Scene::IsValid's passes: each returns false with the first broken field in *error.
bool InstancesValid(const std::vector<ObjectInstance>& instances, std::string* error) {
  std::string what;
  for (std::size_t i = 0; i < instances.size(); ++i) {
    const ObjectInstance& inst = instances[i];
    std::ostringstream os;
    os << "instances[" << i << "]: ";
    if (inst.obj_id <= 0) {
      os << "obj_id: must be > 0, got " << inst.obj_id;
      return Fail(error, os.str());
    }
    if (!IsRigid(inst.world_from_obj, kRotationTolerance, &what)) {
      os << "world_from_obj: " << what;
      return Fail(error, os.str());
    }
    for (std::size_t f = 0; f < inst.track.size(); ++f) {
      if (inst.track[f].obj_id <= 0) {
        os << "track[" << f << "].obj_id: must be > 0, got " << inst.track[f].obj_id;
        return Fail(error, os.str());
      }
      if (!IsRigid(inst.track[f].world_from_obj, kRotationTolerance, &what)) {
        os << "track[" << f << "].world_from_obj: " << what;
        return Fail(error, os.str());
      }
    }
  }
  return true;
}

bool LookValid(const Scene& s, std::string* error) {
  std::ostringstream os;
  if (!Finite(s.support.size_x) || s.support.size_x <= 0) {
    os << "support.size_x: must be > 0, got " << s.support.size_x;
  } else if (!Finite(s.support.size_y) || s.support.size_y <= 0) {
    os << "support.size_y: must be > 0, got " << s.support.size_y;
  } else if (!Finite(s.support.texture_scale) || s.support.texture_scale <= 0) {
    os << "support.texture_scale: must be > 0, got " << s.support.texture_scale;
  } else if (!s.support.color.allFinite()) {
    os << "support.color: must be finite";
  } else if (!s.background.allFinite()) {
    os << "background: must be finite";
  } else if (!Finite(s.ambient) || s.ambient < 0) {
    os << "ambient: must be >= 0, got " << s.ambient;
  }
  if (!os.str().empty()) return Fail(error, os.str());
  return true;
}

bool LightsValid(const std::vector<Light>& lights, std::string* error) {
  for (std::size_t i = 0; i < lights.size(); ++i) {
    const Light& l = lights[i];
    std::ostringstream os;
    os << "lights[" << i << "]: ";
    if (!Finite(l.intensity) || l.intensity < 0) {
      os << "intensity: must be >= 0, got " << l.intensity;
      return Fail(error, os.str());
    }
    if (l.type == Light::Type::kDirectional &&
        (!l.direction.allFinite() || l.direction.norm() < 1e-12)) {
      os << "direction: must be a finite non-zero vector";
      return Fail(error, os.str());
    }
    if (l.type == Light::Type::kPoint && !l.position.allFinite()) {
      os << "position: must be finite";
      return Fail(error, os.str());
    }
  }
  return true;
}

// The first broken field of camera `c` ("" if none).
std::string CameraProblem(const CameraSpec& c, std::set<std::string>* names) {
  std::string what;
  std::ostringstream os;
  if (c.name.empty()) {
    os << "name: must not be empty";
  } else if (!names->insert(c.name).second) {
    os << "name: duplicate camera name \"" << c.name << "\"";
  } else if (c.sensor.empty()) {
    os << "sensor: must not be empty";
  } else if (!c.intrinsics.IsValid(&what)) {
    os << "intrinsics." << what;
  } else if (!IsRigid(c.world_from_cam, kRotationTolerance, &what)) {
    os << "world_from_cam: " << what;
  } else if (!Finite(c.min_depth_m) || c.min_depth_m < 0) {
    os << "min_depth: must be >= 0, got " << c.min_depth_m;
  } else if (!Finite(c.max_depth_m) || c.max_depth_m <= c.min_depth_m) {
    os << "max_depth: must be > min_depth (" << c.min_depth_m << "), got " << c.max_depth_m;
  } else if (c.frame < 0) {
    os << "frame: must be >= 0, got " << c.frame;
  }
  return os.str();
}

bool CamerasValid(const std::vector<CameraSpec>& cameras, std::string* error) {
  std::set<std::string> names;
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    const std::string problem = CameraProblem(cameras[i], &names);
    if (!problem.empty()) return Fail(error, "cameras[" + std::to_string(i) + "]: " + problem);
  }
  return true;
}

}  // namespace

bool Scene::IsValid(std::string* error) const {
  return InstancesValid(instances, error) && LookValid(*this, error) &&
         LightsValid(lights, error) && CamerasValid(cameras, error);
}

Scene SceneAtFrame(const Scene& scene, int frame) {
  Scene s = scene;
  for (ObjectInstance& inst : s.instances) {
    if (inst.track.empty()) continue;
    const InstanceKey& key =
        inst.track[std::min<std::size_t>(static_cast<std::size_t>(std::max(0, frame)), inst.track.size() - 1)];
    inst.obj_id = key.obj_id;
    inst.world_from_obj = key.world_from_obj;
    inst.track.clear();
  }
  return s;
}

bool HasMotion(const Scene& scene) {
  for (const ObjectInstance& inst : scene.instances) {
    if (!inst.track.empty()) return true;
  }
  return false;
}

Eigen::Isometry3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                         const Eigen::Vector3d& up) {
  Eigen::Vector3d z = target - eye;
  const double dist = z.norm();
  z = dist > 0 ? Eigen::Vector3d(z / dist) : Eigen::Vector3d::UnitZ();
  // x (image right) = z x up; if the view is (nearly) parallel to `up`, fall back to
  // another world axis so the result stays a rotation.
  Eigen::Vector3d x = z.cross(up);
  if (x.norm() < 1e-9 * std::max(1.0, up.norm())) {
    x = z.cross(Eigen::Vector3d::UnitY());
    if (x.norm() < 1e-9) x = z.cross(Eigen::Vector3d::UnitX());
  }
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);  // image down: opposite to `up`
  Eigen::Isometry3d world_from_cam = Eigen::Isometry3d::Identity();
  world_from_cam.linear().col(0) = x;
  world_from_cam.linear().col(1) = y;
  world_from_cam.linear().col(2) = z;
  world_from_cam.translation() = eye;
  return world_from_cam;
}

bool operator==(const CameraSpec& a, const CameraSpec& b) {
  return a.name == b.name && a.sensor == b.sensor && a.intrinsics == b.intrinsics &&
         a.world_from_cam.matrix() == b.world_from_cam.matrix() &&
         a.min_depth_m == b.min_depth_m && a.max_depth_m == b.max_depth_m && a.frame == b.frame;
}

bool operator==(const InstanceKey& a, const InstanceKey& b) {
  return a.obj_id == b.obj_id && a.world_from_obj.matrix() == b.world_from_obj.matrix();
}

bool operator==(const ObjectInstance& a, const ObjectInstance& b) {
  return a.obj_id == b.obj_id && a.world_from_obj.matrix() == b.world_from_obj.matrix() &&
         a.is_target == b.is_target && a.track == b.track;
}

bool operator==(const SupportPlane& a, const SupportPlane& b) {
  return a.enabled == b.enabled && a.size_x == b.size_x && a.size_y == b.size_y &&
         a.texture == b.texture && a.color == b.color && a.texture_scale == b.texture_scale;
}

bool operator==(const Light& a, const Light& b) {
  return a.type == b.type && a.direction == b.direction && a.position == b.position &&
         a.intensity == b.intensity;
}

bool operator==(const Scene& a, const Scene& b) {
  return a.name == b.name && a.instances == b.instances && a.support == b.support &&
         a.background == b.background && a.lights == b.lights && a.ambient == b.ambient &&
         a.shadows == b.shadows && a.cameras == b.cameras;
}

}  // namespace testbed
