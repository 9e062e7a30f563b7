#include "scenes/json_reader_internal.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <set>
#include <sstream>

namespace testbed {
namespace scenes_internal {
namespace {

std::string Num(double v) {
  std::ostringstream os;
  os.precision(std::numeric_limits<double>::max_digits10);
  os << v;
  return os.str();
}

std::string TypeName(const Json& j) {
  if (j.is_number_integer() || j.is_number_unsigned()) return "an integer";
  if (j.is_number_float()) return "a number";
  return std::string(j.is_object() ? "an object" : j.is_array() ? "an array" : "a ") +
         (j.is_object() || j.is_array() ? "" : j.type_name());
}

// Line and column (1-based) of 0-based byte offset `pos` in `text`.
void LineColumn(const std::string& text, std::size_t pos, int* line, int* column) {
  pos = std::min(pos, text.size());
  int l = 1;
  std::size_t line_start = 0;
  for (std::size_t i = 0; i < pos; ++i) {
    if (text[i] == '\n') {
      ++l;
      line_start = i + 1;
    }
  }
  *line = l;
  *column = static_cast<int>(pos - line_start) + 1;
}

// Removes nlohmann's "[json.exception.parse_error.101] parse error at line 1, column 5: "
std::string StripNlohmannPrefix(const std::string& what) {
  std::size_t p = what.find("column ");
  if (p != std::string::npos) p = what.find(": ", p);
  if (p == std::string::npos) {
    p = what.find("] ");
    return p == std::string::npos ? what : what.substr(p + 2);
  }
  return what.substr(p + 2);
}

struct Frame {
  bool is_array = false;
  std::size_t next_index = 0;
  std::string last_key;
  std::string path;
  std::set<std::string> keys;
};

std::string ChildToken(std::vector<Frame>& stack) {
  Frame& parent = stack.back();
  if (parent.is_array) return std::to_string(parent.next_index++);
  return EscapePointerToken(parent.last_key);
}

}  // namespace

std::string EscapePointerToken(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out += c;
    }
  }
  return out;
}

namespace {
void PrettyDumpTo(const Json& j, int indent, int level, std::string* out) {
  const std::string pad(static_cast<std::size_t>(indent) * (level + 1), ' ');
  const std::string close_pad(static_cast<std::size_t>(indent) * level, ' ');
  if (j.is_object() && !j.empty()) {
    *out += "{\n";
    bool first = true;
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (!first) *out += ",\n";
      first = false;
      *out += pad + Json(it.key()).dump() + ": ";
      PrettyDumpTo(it.value(), indent, level + 1, out);
    }
    *out += "\n" + close_pad + "}";
  } else if (j.is_array() && !j.empty()) {
    const bool scalars = std::none_of(j.begin(), j.end(), [](const Json& e) {
      return e.is_structured();
    });
    if (scalars) {
      *out += "[";
      for (std::size_t i = 0; i < j.size(); ++i) *out += (i ? ", " : "") + j[i].dump();
      *out += "]";
      return;
    }
    *out += "[\n";
    for (std::size_t i = 0; i < j.size(); ++i) {
      if (i) *out += ",\n";
      *out += pad;
      PrettyDumpTo(j[i], indent, level + 1, out);
    }
    *out += "\n" + close_pad + "]";
  } else {
    *out += j.dump();
  }
}
}  // namespace

std::string PrettyDump(const Json& j, int indent) {
  std::string out;
  PrettyDumpTo(j, indent, 0, &out);
  return out;
}

double ReadableFloat(float f) {
  if (!std::isfinite(f)) return f;
  char buf[64];
  for (int digits = 1; digits <= 9; ++digits) {
    std::snprintf(buf, sizeof(buf), "%.*g", digits, static_cast<double>(f));
    const double d = std::strtod(buf, nullptr);
    if (static_cast<float>(d) == f) return d;
  }
  return f;
}

Json ParseJsonText(const std::string& text, const std::string& source) {
  std::vector<Frame> stack;
  Json::parser_callback_t cb = [&](int /*depth*/, Json::parse_event_t event,
                                   Json& parsed) -> bool {
    using E = Json::parse_event_t;
    switch (event) {
      case E::object_start:
      case E::array_start: {
        Frame f;
        f.is_array = event == E::array_start;
        f.path = stack.empty() ? std::string() : stack.back().path + "/" + ChildToken(stack);
        stack.push_back(std::move(f));
        break;
      }
      case E::object_end:
      case E::array_end:
        if (!stack.empty()) stack.pop_back();
        break;
      case E::key: {
        Frame& f = stack.back();
        f.last_key = parsed.get<std::string>();
        if (!f.keys.insert(f.last_key).second) {
          throw SceneError(source, f.path + "/" + EscapePointerToken(f.last_key),
                           "duplicate key");
        }
        break;
      }
      case E::value:
        if (!stack.empty() && stack.back().is_array) ++stack.back().next_index;
        break;
    }
    return true;
  };
  try {
    return Json::parse(text, cb, /*allow_exceptions=*/true, /*ignore_comments=*/false);
  } catch (const Json::parse_error& e) {
    int line = 0, column = 0;
    LineColumn(text, e.byte > 0 ? e.byte - 1 : 0, &line, &column);
    throw SceneError(source, line, column, StripNlohmannPrefix(e.what()));
  }
}

// ---------------------------------------------------------------------------- cursor

void JsonCursor::Fail(const std::string& constraint) const {
  throw SceneError(source, path.empty() ? "/" : path, constraint);
}

JsonCursor JsonCursor::At(std::size_t index) const {
  if (!value->is_array()) Fail("must be an array, got " + TypeName(*value));
  if (index >= value->size()) Fail("index " + std::to_string(index) + " out of range");
  return JsonCursor{&(*value)[index], source, path + "/" + std::to_string(index)};
}

JsonCursor JsonCursor::Key(const std::string& key) const {
  if (!value->is_object()) Fail("must be an object, got " + TypeName(*value));
  auto it = value->find(key);
  const std::string child = path + "/" + EscapePointerToken(key);
  if (it == value->end()) throw SceneError(source, child, "required key missing");
  return JsonCursor{&*it, source, child};
}

double JsonCursor::Double() const {
  if (!value->is_number()) Fail("must be a number, got " + TypeName(*value));
  const double v = value->get<double>();
  if (!std::isfinite(v)) Fail("must be finite");
  return v;
}

double JsonCursor::PositiveDouble() const {
  const double v = Double();
  if (!(v > 0)) Fail("must be > 0, got " + Num(v));
  return v;
}

double JsonCursor::NonNegativeDouble() const {
  const double v = Double();
  if (v < 0) Fail("must be >= 0, got " + Num(v));
  return v;
}

int JsonCursor::Int() const {
  if (value->is_number_unsigned()) {
    const auto u = value->get<std::uint64_t>();
    if (u > static_cast<std::uint64_t>(std::numeric_limits<int>::max())) {
      Fail("integer out of range, got " + std::to_string(u));
    }
    return static_cast<int>(u);
  }
  if (value->is_number_integer()) {
    const auto i = value->get<std::int64_t>();
    if (i > std::numeric_limits<int>::max() || i < std::numeric_limits<int>::min()) {
      Fail("integer out of range, got " + std::to_string(i));
    }
    return static_cast<int>(i);
  }
  if (value->is_number_float()) Fail("must be an integer, got " + Num(value->get<double>()));
  Fail("must be an integer, got " + TypeName(*value));
}

bool JsonCursor::Bool() const {
  if (!value->is_boolean()) Fail("must be true or false, got " + TypeName(*value));
  return value->get<bool>();
}

std::string JsonCursor::String() const {
  if (!value->is_string()) Fail("must be a string, got " + TypeName(*value));
  return value->get<std::string>();
}

std::size_t JsonCursor::ArraySize() const {
  if (!value->is_array()) Fail("must be an array, got " + TypeName(*value));
  return value->size();
}

std::vector<double> JsonCursor::Doubles(std::size_t n) const {
  if (!value->is_array() || value->size() != n) {
    Fail("must be an array of " + std::to_string(n) + " numbers, got " +
         (value->is_array() ? "an array of " + std::to_string(value->size())
                            : TypeName(*value)));
  }
  std::vector<double> out(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = At(i).Double();
  return out;
}

Eigen::Vector3d JsonCursor::Vec3() const {
  const std::vector<double> v = Doubles(3);
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

Eigen::Vector3f JsonCursor::Color() const {
  const std::vector<double> v = Doubles(3);
  for (int i = 0; i < 3; ++i) {
    if (v[i] < 0 || v[i] > 1) At(i).Fail("colour channel must be in [0, 1], got " + Num(v[i]));
  }
  return Eigen::Vector3f(static_cast<float>(v[0]), static_cast<float>(v[1]),
                         static_cast<float>(v[2]));
}

JsonObject::JsonObject(const JsonCursor& cursor, std::initializer_list<const char*> allowed)
    : cursor_(cursor) {
  if (!cursor.value->is_object()) {
    cursor.Fail("must be an object, got " + TypeName(*cursor.value));
  }
  for (auto it = cursor.value->begin(); it != cursor.value->end(); ++it) {
    bool ok = false;
    for (const char* a : allowed) ok = ok || it.key() == a;
    if (!ok) {
      std::string list;
      for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
      throw SceneError(cursor.source, cursor.path + "/" + EscapePointerToken(it.key()),
                       "unknown key (allowed: " + list + ")");
    }
  }
}

bool JsonObject::Has(const std::string& key) const { return cursor_.value->contains(key); }

JsonCursor JsonObject::Required(const std::string& key) const { return cursor_.Key(key); }

std::optional<JsonCursor> JsonObject::Optional(const std::string& key) const {
  if (!Has(key)) return std::nullopt;
  return cursor_.Key(key);
}

// ------------------------------------------------------------------------------ poses

namespace {

constexpr double kKeepTolerance = 1e-6;     // orthonormal as written
constexpr double kRepairTolerance = 1e-4;   // re-orthonormalised

Eigen::Matrix3d CheckRotation(const JsonCursor& c, const Eigen::Matrix3d& R) {
  const double err = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (err > kRepairTolerance) {
    c.Fail("rotation is not orthonormal: max |R^T R - I| = " + Num(err) + " > 1e-4");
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
    return pose;
  }
  if (!c.value->is_object()) {
    c.Fail("must be a pose object or an array of 16 numbers, got " + TypeName(*c.value));
  }
  if (allow_look_at && c.value->contains("look_at")) {
    JsonObject o(c, {"look_at"});
    const JsonCursor la = o.Required("look_at");
    JsonObject l(la, {"eye", "target", "up"});
    const Eigen::Vector3d eye = l.Required("eye").Vec3();
    const Eigen::Vector3d target = l.Required("target").Vec3();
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
      q->Fail("quaternion must have unit norm (within 1e-4), got norm " + Num(quat.norm()));
    }
    pose.linear() = quat.normalized().toRotationMatrix();
  }
  if (auto t = o.Optional("t")) pose.translation() = t->Vec3();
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
  const JsonCursor w = o.Required("width");
  k.width = w.Int();
  if (k.width <= 0) w.Fail("must be > 0, got " + std::to_string(k.width));
  const JsonCursor h = o.Required("height");
  k.height = h.Int();
  if (k.height <= 0) h.Fail("must be > 0, got " + std::to_string(k.height));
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
