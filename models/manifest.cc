// Model manifests, read strictly by named passes (one per group of keys) in a fixed order.
#include "models/manifest.h"

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "core/json_reader.h"

namespace testbed {
namespace models_internal {
namespace {

// The value as JSON text, cut to 60 characters (for "got ..." in messages).
std::string Dump(const JsonCursor& c) {
  std::string s = c.value->dump();
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return s;
}

bool IsSnakeCase(const std::string& s) {
  if (s.empty()) return false;
  for (char c : s) {
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_')) return false;
  }
  return true;
}

// o.Required(key), but a missing key says what it should hold.
JsonCursor RequiredKey(const JsonObject& o, const std::string& key, const std::string& what) {
  if (!o.Has(key)) {
    throw JsonError(o.cursor().source, "/" + EscapePointerToken(key),
                    "required key missing (" + what + ")");
  }
  return o.Required(key);
}

// A non-empty string ("must be a non-empty WHAT, got ...").
std::string NonEmptyString(const JsonCursor& c, const std::string& what) {
  if (!c.IsString() || c.value->get<std::string>().empty()) {
    c.Fail("must be a non-empty " + what + ", got " + Dump(c));
  }
  return c.String();
}

// A finite number > 0 ("must be a positive number, got ...").
double PositiveNumber(const JsonCursor& c) {
  if (!c.IsNumber() || !(c.value->get<double>() > 0) || !std::isfinite(c.value->get<double>())) {
    c.Fail("must be a positive number, got " + Dump(c));
  }
  return c.value->get<double>();
}

// "id", "name".
void ParseIdentity(const JsonObject& o, Manifest* out) {
  const JsonCursor id = RequiredKey(o, "id", "a positive integer");
  if (!id.value->is_number_integer()) id.Fail("must be a positive integer, got " + Dump(id));
  const long long v = id.value->get<long long>();
  if (v <= 0 || v > std::numeric_limits<int>::max()) {
    id.Fail("must be a positive integer, got " + std::to_string(v));
  }
  out->entry.id = static_cast<int>(v);
  const JsonCursor name = RequiredKey(o, "name", "a snake_case string");
  if (!name.IsString()) name.Fail("must be a snake_case string, got " + Dump(name));
  out->entry.name = name.String();
  if (!IsSnakeCase(out->entry.name)) {
    name.Fail("must be a snake_case string ([a-z0-9_]+), got '" + out->entry.name + "'");
  }
}

// "file" (relative to the manifest's folder) and its units: "units" or "scale".
void ParseMeshFile(const JsonObject& o, const std::filesystem::path& manifest, Manifest* out) {
  std::filesystem::path file =
      NonEmptyString(RequiredKey(o, "file", "a path to the mesh file"), "path string");
  if (file.is_relative()) file = manifest.parent_path() / file;
  out->file = file.lexically_normal();
  out->entry.source = out->file.string();
  const bool has_units = o.Has("units"), has_scale = o.Has("scale");
  if (has_units && has_scale) o.Required("scale").Fail("give either 'units' or 'scale', not both");
  if (!has_units && !has_scale) RequiredKey(o, "units", "one of m, cm, mm; or give 'scale'");
  if (has_units) {
    const JsonCursor u = o.Required("units");
    const std::string s = u.IsString() ? u.String() : Dump(u);
    if (s == "m") out->scale = 1.0;
    else if (s == "cm") out->scale = 0.01;
    else if (s == "mm") out->scale = 0.001;
    else u.Fail("must be one of m, cm, mm, got '" + s + "'");
  } else {
    out->scale = PositiveNumber(o.Required("scale"));
  }
}

// "category", "textured" and the free-text / physical keys.
void ParseDescription(const JsonObject& o, Manifest* out) {
  out->entry.category = "object";
  if (auto v = o.Optional("category")) out->entry.category = NonEmptyString(*v, "string");
  if (auto v = o.Optional("textured")) out->entry.textured = v->Bool();
  for (const char* f : {"licence", "attribution", "notes", "source"}) {
    if (auto v = o.Optional(f)) v->String();
  }
  if (auto v = o.Optional("mass_kg")) PositiveNumber(*v);
}

// One obj_from_obj symmetry: 16 numbers, row-major 4x4, a proper rotation.
Eigen::Isometry3d ParseDiscreteSymmetry(const JsonCursor& s) {
  if (!s.IsArray() || s.value->size() != 16) {
    s.Fail("must be 16 numbers (row-major 4x4), got " + Dump(s));
  }
  Eigen::Matrix4d m;
  for (int k = 0; k < 16; ++k) {
    const JsonCursor e = s.At(k);
    if (!e.IsNumber()) s.Fail("must be numbers, got " + Dump(s));
    m(k / 4, k % 4) = e.value->get<double>();
  }
  if (!m.allFinite()) s.Fail("must be finite numbers");
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  if ((r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-4 ||
      r.determinant() < 0) {
    s.Fail("rotation part is not a proper rotation (R R^T = I, det 1)");
  }
  if ((m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9) {
    s.Fail("last row must be 0 0 0 1");
  }
  Eigen::Isometry3d iso = Eigen::Isometry3d::Identity();
  iso.linear() = r;
  iso.translation() = m.topRightCorner<3, 1>();
  return iso;
}

// One continuous symmetry: {"axis": [3] non-zero (normalised), "offset": [3]}.
ContinuousSymmetry ParseContinuousSymmetry(const JsonCursor& s) {
  if (!s.IsObject() || !s.value->contains("axis")) {
    s.Fail("must be an object with 'axis' (and 'offset'), got " + Dump(s));
  }
  JsonObject o(s, {"axis", "offset"});
  ContinuousSymmetry c;
  const JsonCursor axis = o.Required("axis");
  c.axis = axis.Vec3();
  if (c.axis.norm() < 1e-9) axis.Fail("must not be zero");
  c.axis.normalize();
  if (auto v = o.Optional("offset")) c.offset = v->Vec3();
  return c;
}

// "symmetries_discrete", "symmetries_continuous".
void ParseSymmetries(const JsonObject& o, Manifest* out) {
  if (auto v = o.Optional("symmetries_discrete")) {
    if (!v->IsArray()) v->Fail("must be an array of 16-number arrays, got " + Dump(*v));
    for (std::size_t i = 0; i < v->ArraySize(); ++i) {
      out->symmetries_discrete.push_back(ParseDiscreteSymmetry(v->At(i)));
    }
  }
  if (auto v = o.Optional("symmetries_continuous")) {
    if (!v->IsArray()) v->Fail("must be an array of {axis, offset} objects, got " + Dump(*v));
    for (std::size_t i = 0; i < v->ArraySize(); ++i) {
      out->symmetries_continuous.push_back(ParseContinuousSymmetry(v->At(i)));
    }
  }
}

}  // namespace

Manifest ParseManifest(const std::filesystem::path& manifest) {
  const std::string source = manifest.string();
  std::ifstream in(manifest, std::ios::binary);
  if (!in) throw JsonError(source, "", "cannot open manifest");
  std::ostringstream text;
  text << in.rdbuf();
  const Json j = ParseJsonText(text.str(), source);
  const JsonObject o(JsonCursor{&j, source, ""},
                     {"id", "name", "file", "units", "scale", "category", "symmetries_discrete",
                      "symmetries_continuous", "textured", "licence", "attribution", "notes",
                      "mass_kg", "source"});
  Manifest out;
  ParseIdentity(o, &out);
  ParseMeshFile(o, manifest, &out);
  ParseDescription(o, &out);
  ParseSymmetries(o, &out);
  return out;
}

}  // namespace models_internal
}  // namespace testbed
