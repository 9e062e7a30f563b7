#include "scenes/scene_json.h"

#include <Eigen/SVD>
#include <cmath>
#include <sstream>
#include <string>

#include "core/limits.h"
#include "models/textures.h"

namespace testbed {
namespace scenes_internal {

std::string PreciseNumberText(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

// ------------------------------------------------------------------------------ poses

namespace {

// Positions are metres within +-10 km of the world origin: beyond that a pose is a typo
// (1e308 m would write null millimetres into BOP files).
constexpr double kMaxPositionM = 10000;

Eigen::Vector3d Position(const JsonCursor& c) {
  const Eigen::Vector3d p = c.Vec3();
  if (!(p.cwiseAbs().maxCoeff() <= kMaxPositionM)) {
    c.Fail("must be within +-10000 m of the origin, got [" + JsonNumberText(p.x()) + ", " +
           JsonNumberText(p.y()) + ", " + JsonNumberText(p.z()) + "]");
  }
  return p;
}

constexpr double kKeepTolerance = 1e-6;     // orthonormal as written
constexpr double kRepairTolerance = 1e-4;   // re-orthonormalised

Eigen::Matrix3d CheckRotation(const JsonCursor& c, const Eigen::Matrix3d& R) {
  const double err = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (err > kRepairTolerance) {
    c.Fail("rotation is not orthonormal: max |R^T R - I| = " + JsonNumberText(err) + " > 1e-4");
  }
  if (R.determinant() <= 0) c.Fail("rotation has det <= 0 (a reflection)");
  if (err <= kKeepTolerance) return R;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return svd.matrixU() * svd.matrixV().transpose();
}

}  // namespace

Eigen::Isometry3d ParsePose(const JsonCursor& c, bool allow_look_at) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  if (c.value->is_array()) {
    const std::vector<double> m = c.Doubles(16);
    Eigen::Matrix4d M;
    for (int r = 0; r < 4; ++r) {
      for (int col = 0; col < 4; ++col) M(r, col) = m[4 * r + col];
    }
    if ((M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9) {
      c.Fail("last row of a 4x4 pose must be [0, 0, 0, 1]");
    }
    pose.linear() = CheckRotation(c, M.topLeftCorner<3, 3>());
    pose.translation() = M.topRightCorner<3, 1>();
    if (!(pose.translation().cwiseAbs().maxCoeff() <= kMaxPositionM))
      c.Fail("translation must be within +-10000 m of the origin");
    return pose;
  }
  if (!c.value->is_object()) {
    c.Fail("must be a pose object or an array of 16 numbers, got " + JsonTypeName(*c.value));
  }
  if (allow_look_at && c.value->contains("look_at")) {
    JsonObject o(c, {"look_at"});
    const JsonCursor la = o.Required("look_at");
    JsonObject l(la, {"eye", "target", "up"});
    const Eigen::Vector3d eye = Position(l.Required("eye"));
    const Eigen::Vector3d target = Position(l.Required("target"));
    Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
    if (auto u = l.Optional("up")) {
      up = u->Vec3();
      if (up.norm() < 1e-12) u->Fail("must be a non-zero vector");
    }
    if ((target - eye).norm() < 1e-9) la.Fail("eye and target must differ");
    return LookAt(eye, target, up);
  }
  JsonObject o(c, {"R", "rpy_deg", "quat_wxyz", "t"});
  const int forms = o.Has("R") + o.Has("rpy_deg") + o.Has("quat_wxyz");
  if (forms != 1) {
    c.Fail(std::string("needs exactly one of \"R\", \"rpy_deg\", \"quat_wxyz\"") +
           (allow_look_at ? " (or \"look_at\")" : "") + ", got " + std::to_string(forms));
  }
  if (auto r = o.Optional("R")) {
    const std::vector<double> v = r->Doubles(9);
    Eigen::Matrix3d R;
    R << v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8];
    pose.linear() = CheckRotation(*r, R);
  } else if (auto a = o.Optional("rpy_deg")) {
    const Eigen::Vector3d rpy = a->Vec3() * (M_PI / 180.0);
    pose.linear() = (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
                     Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                     Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                        .toRotationMatrix();
  } else if (auto q = o.Optional("quat_wxyz")) {
    const std::vector<double> v = q->Doubles(4);
    Eigen::Quaterniond quat(v[0], v[1], v[2], v[3]);
    if (std::abs(quat.norm() - 1.0) > 1e-4) {
      q->Fail("quaternion must have unit norm (within 1e-4), got norm " + JsonNumberText(quat.norm()));
    }
    pose.linear() = quat.normalized().toRotationMatrix();
  }
  if (auto t = o.Optional("t")) pose.translation() = Position(*t);
  return pose;
}

Json PoseToJson(const Eigen::Isometry3d& pose) {
  Json R = Json::array();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R.push_back(pose.linear()(r, c));
  }
  const Eigen::Vector3d t = pose.translation();
  return Json{{"R", R}, {"t", {t.x(), t.y(), t.z()}}};
}

// ------------------------------------------------------------------ shared sub-objects

SupportPlane ParseSupport(const JsonCursor& c) {
  SupportPlane s;
  JsonObject o(c, {"enabled", "size_x", "size_y", "texture", "color", "texture_scale"});
  if (auto v = o.Optional("enabled")) s.enabled = v->Bool();
  if (auto v = o.Optional("size_x")) s.size_x = v->PositiveDouble();
  if (auto v = o.Optional("size_y")) s.size_y = v->PositiveDouble();
  if (auto v = o.Optional("texture")) {
    s.texture = v->String();
    if (s.texture.empty()) v->Fail("must not be empty");
    const std::string bad = TextureNameError(s.texture);
    if (!bad.empty()) v->Fail(bad);
  }
  if (auto v = o.Optional("color")) s.color = v->Color();
  if (auto v = o.Optional("texture_scale")) s.texture_scale = v->PositiveDouble();
  return s;
}

static Json ColorToJson(const Eigen::Vector3f& c) {
  return Json::array({ReadableFloat(c.x()), ReadableFloat(c.y()), ReadableFloat(c.z())});
}

static Json Vec3ToJson(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

Json SupportToJson(const SupportPlane& s) {
  return Json{{"enabled", s.enabled},         {"size_x", s.size_x},
              {"size_y", s.size_y},           {"texture", s.texture},
              {"color", ColorToJson(s.color)}, {"texture_scale", s.texture_scale}};
}

Light ParseLight(const JsonCursor& c) {
  Light l;
  JsonObject o(c, {"type", "direction", "position", "intensity"});
  const JsonCursor type = o.Required("type");
  const std::string t = type.String();
  if (t == "directional") {
    l.type = Light::Type::kDirectional;
    if (!o.Has("direction")) o.Required("direction");  // throws "required key missing"
  } else if (t == "point") {
    l.type = Light::Type::kPoint;
    if (!o.Has("position")) o.Required("position");
  } else {
    type.Fail("must be \"directional\" or \"point\", got \"" + t + "\"");
  }
  if (auto v = o.Optional("direction")) {
    l.direction = v->Vec3();
    if (l.direction.norm() < 1e-12) v->Fail("must be a non-zero vector");
  }
  if (auto v = o.Optional("position")) l.position = v->Vec3();
  if (auto v = o.Optional("intensity")) l.intensity = v->NonNegativeDouble();
  return l;
}

Json LightToJson(const Light& l) {
  const Light def;
  Json j;
  if (l.type == Light::Type::kDirectional) {
    j["type"] = "directional";
    j["direction"] = Vec3ToJson(l.direction);
    if (l.position != def.position) j["position"] = Vec3ToJson(l.position);
  } else {
    j["type"] = "point";
    j["position"] = Vec3ToJson(l.position);
    if (l.direction != def.direction) j["direction"] = Vec3ToJson(l.direction);
  }
  j["intensity"] = l.intensity;
  return j;
}

CameraIntrinsics ParseIntrinsics(const JsonCursor& c) {
  CameraIntrinsics k;
  JsonObject o(c, {"width", "height", "fx", "fy", "cx", "cy"});
  auto side = [](const JsonCursor& c) {
    const int v = c.Int();
    if (v <= 0) c.Fail("must be > 0, got " + std::to_string(v));
    if (v > limits::kMaxImageSide) {
      c.Fail("must be <= " + std::to_string(limits::kMaxImageSide) +
             " pixels (the image size limit), got " + std::to_string(v));
    }
    return v;
  };
  k.width = side(o.Required("width"));
  const JsonCursor h = o.Required("height");
  k.height = side(h);
  if (static_cast<long long>(k.width) * k.height > limits::kMaxImagePixels) {
    h.Fail("width x height must be <= " + std::to_string(limits::kMaxImagePixels) +
           " pixels (the image size limit), got " + std::to_string(k.width) + " x " +
           std::to_string(k.height));
  }
  k.fx = o.Required("fx").PositiveDouble();
  k.fy = o.Required("fy").PositiveDouble();
  k.cx = o.Required("cx").Double();
  k.cy = o.Required("cy").Double();
  return k;
}

Json IntrinsicsToJson(const CameraIntrinsics& k) {
  return Json{{"width", k.width}, {"height", k.height}, {"fx", k.fx},
              {"fy", k.fy},       {"cx", k.cx},         {"cy", k.cy}};
}

}  // namespace scenes_internal
}  // namespace testbed
