#include "models/model_library.h"

#include "core/asset_paths.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>

#include "models/model_io.h"
#include "models/procedural.h"

namespace testbed {
namespace {

// ---------------------------------------------------------------------------------------
// Exact diameter: dual-tree branch and bound over a kd-tree of the vertices. A pair of
// nodes is pruned only when the largest possible distance between their boxes is not
// larger than the best distance found so far, so the result is the exact maximum.
struct KdNode {
  Eigen::Vector3d lo, hi;
  int begin = 0, end = 0;  // range in the permuted point array
  int left = -1, right = -1;
};

class DiameterSolver {
 public:
  explicit DiameterSolver(std::vector<Eigen::Vector3d> pts) : p_(std::move(pts)) {
    nodes_.reserve(2 * p_.size() / kLeaf + 8);
    Build(0, static_cast<int>(p_.size()));
  }

  double Solve() {
    if (p_.size() < 2) return 0.0;
    // Lower bound from extreme points along many directions.
    std::vector<int> ext;
    const int kDirs = 64;
    for (int k = 0; k < kDirs; ++k) {
      // Fibonacci sphere directions (half sphere suffices for min and max).
      const double z = 1.0 - (k + 0.5) / kDirs;
      const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
      const double phi = k * 2.399963229728653;
      const Eigen::Vector3d d(r * std::cos(phi), r * std::sin(phi), z);
      int imin = 0, imax = 0;
      double vmin = p_[0].dot(d), vmax = vmin;
      for (int i = 1; i < static_cast<int>(p_.size()); ++i) {
        const double v = p_[i].dot(d);
        if (v < vmin) { vmin = v; imin = i; }
        if (v > vmax) { vmax = v; imax = i; }
      }
      ext.push_back(imin);
      ext.push_back(imax);
    }
    best2_ = 0.0;
    for (int a : ext) {
      for (int b : ext) best2_ = std::max(best2_, (p_[a] - p_[b]).squaredNorm());
    }
    Recurse(0, 0);
    return std::sqrt(best2_);
  }

 private:
  static constexpr int kLeaf = 12;

  int Build(int begin, int end) {
    const int id = static_cast<int>(nodes_.size());
    nodes_.emplace_back();
    KdNode node;
    node.begin = begin;
    node.end = end;
    node.lo = node.hi = p_[begin];
    for (int i = begin + 1; i < end; ++i) {
      node.lo = node.lo.cwiseMin(p_[i]);
      node.hi = node.hi.cwiseMax(p_[i]);
    }
    if (end - begin > kLeaf) {
      int axis;
      (node.hi - node.lo).maxCoeff(&axis);
      const int mid = (begin + end) / 2;
      std::nth_element(p_.begin() + begin, p_.begin() + mid, p_.begin() + end,
                       [axis](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
                         return a[axis] < b[axis];
                       });
      node.left = Build(begin, mid);
      node.right = Build(mid, end);
    }
    nodes_[id] = node;
    return id;
  }

  double MaxDist2(const KdNode& a, const KdNode& b) const {
    double s = 0;
    for (int k = 0; k < 3; ++k) {
      const double d = std::max(a.hi[k] - b.lo[k], b.hi[k] - a.lo[k]);
      s += d * d;
    }
    return s;
  }

  void Recurse(int ia, int ib) {
    const KdNode& a = nodes_[ia];
    const KdNode& b = nodes_[ib];
    if (MaxDist2(a, b) <= best2_) return;
    if (a.left < 0 && b.left < 0) {
      for (int i = a.begin; i < a.end; ++i) {
        for (int j = (ia == ib ? i + 1 : b.begin); j < b.end; ++j) {
          const double d2 = (p_[i] - p_[j]).squaredNorm();
          if (d2 > best2_) best2_ = d2;
        }
      }
      return;
    }
    if (ia == ib) {
      Recurse(a.left, a.right);
      Recurse(a.left, a.left);
      Recurse(a.right, a.right);
      return;
    }
    // Split the larger node (or the inner one); visit the more promising pair first.
    const bool split_a = b.left < 0 || (a.left >= 0 && (a.end - a.begin) >= (b.end - b.begin));
    if (split_a) {
      const int c0 = a.left, c1 = a.right;
      if (MaxDist2(nodes_[c0], b) >= MaxDist2(nodes_[c1], b)) {
        Recurse(c0, ib);
        Recurse(c1, ib);
      } else {
        Recurse(c1, ib);
        Recurse(c0, ib);
      }
    } else {
      const int c0 = b.left, c1 = b.right;
      if (MaxDist2(a, nodes_[c0]) >= MaxDist2(a, nodes_[c1])) {
        Recurse(ia, c0);
        Recurse(ia, c1);
      } else {
        Recurse(ia, c1);
        Recurse(ia, c0);
      }
    }
  }

  std::vector<Eigen::Vector3d> p_;
  std::vector<KdNode> nodes_;
  double best2_ = 0.0;
};

// ---------------------------------------------------------------------------------------
// Manifest parsing.
using nlohmann::json;

[[noreturn]] void ManifestError(const std::filesystem::path& manifest, const std::string& field,
                                const std::string& what) {
  throw std::runtime_error(manifest.string() + ": field '" + field + "': " + what);
}

std::string Dump(const json& j) {
  std::string s = j.dump();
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

struct Manifest {
  ModelEntry entry;
  std::filesystem::path file;
  double scale = 1.0;
  std::vector<Eigen::Isometry3d> symmetries_discrete;
  std::vector<ContinuousSymmetry> symmetries_continuous;
};

Eigen::Vector3d ParseVec3(const std::filesystem::path& m, const std::string& field,
                          const json& j) {
  if (!j.is_array() || j.size() != 3) ManifestError(m, field, "expected 3 numbers, got " + Dump(j));
  Eigen::Vector3d v;
  for (int k = 0; k < 3; ++k) {
    if (!j[k].is_number()) ManifestError(m, field, "expected 3 numbers, got " + Dump(j));
    v[k] = j[k].get<double>();
    if (!std::isfinite(v[k])) ManifestError(m, field, "expected finite numbers");
  }
  return v;
}

Manifest ParseManifest(const std::filesystem::path& manifest) {
  std::ifstream in(manifest);
  if (!in) throw std::runtime_error(manifest.string() + ": cannot open manifest");
  json j;
  try {
    j = json::parse(in);
  } catch (const json::parse_error& e) {
    throw std::runtime_error(manifest.string() + ": invalid JSON: " + e.what());
  }
  if (!j.is_object()) throw std::runtime_error(manifest.string() + ": expected a JSON object");
  static const std::set<std::string> kKnown = {
      "id",       "name",        "file",    "units",  "scale",
      "category", "symmetries_discrete", "symmetries_continuous", "textured",
      "licence",  "attribution", "notes",   "mass_kg", "source"};
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!kKnown.count(it.key())) {
      std::string list;
      for (const auto& k : kKnown) list += (list.empty() ? "" : ", ") + k;
      ManifestError(manifest, it.key(), "unknown field (known: " + list + ")");
    }
  }
  Manifest out;
  // id
  if (!j.contains("id")) ManifestError(manifest, "id", "missing (a positive integer)");
  if (!j["id"].is_number_integer()) {
    ManifestError(manifest, "id", "expected a positive integer, got " + Dump(j["id"]));
  }
  const long long id = j["id"].get<long long>();
  if (id <= 0 || id > std::numeric_limits<int>::max()) {
    ManifestError(manifest, "id", "expected a positive integer, got " + std::to_string(id));
  }
  out.entry.id = static_cast<int>(id);
  // name
  if (!j.contains("name") || !j["name"].is_string()) {
    ManifestError(manifest, "name", "expected a snake_case string, got " +
                                        (j.contains("name") ? Dump(j["name"]) : "nothing"));
  }
  out.entry.name = j["name"].get<std::string>();
  if (!IsSnakeCase(out.entry.name)) {
    ManifestError(manifest, "name",
                  "expected a snake_case string ([a-z0-9_]+), got '" + out.entry.name + "'");
  }
  // file
  if (!j.contains("file") || !j["file"].is_string() || j["file"].get<std::string>().empty()) {
    ManifestError(manifest, "file", "expected a non-empty path string, got " +
                                        (j.contains("file") ? Dump(j["file"]) : "nothing"));
  }
  std::filesystem::path file = j["file"].get<std::string>();
  if (file.is_relative()) file = manifest.parent_path() / file;
  out.file = file.lexically_normal();
  out.entry.source = out.file.string();
  // units / scale
  const bool has_units = j.contains("units");
  const bool has_scale = j.contains("scale");
  if (has_units && has_scale) {
    ManifestError(manifest, "scale", "give either 'units' or 'scale', not both");
  }
  if (!has_units && !has_scale) {
    ManifestError(manifest, "units", "missing (one of m, cm, mm; or give 'scale')");
  }
  if (has_units) {
    const json& u = j["units"];
    const std::string s = u.is_string() ? u.get<std::string>() : Dump(u);
    if (s == "m") out.scale = 1.0;
    else if (s == "cm") out.scale = 0.01;
    else if (s == "mm") out.scale = 0.001;
    else ManifestError(manifest, "units", "expected one of m, cm, mm, got '" + s + "'");
  } else {
    const json& s = j["scale"];
    if (!s.is_number() || !(s.get<double>() > 0) || !std::isfinite(s.get<double>())) {
      ManifestError(manifest, "scale", "expected a positive number, got " + Dump(s));
    }
    out.scale = s.get<double>();
  }
  // category
  if (j.contains("category")) {
    if (!j["category"].is_string() || j["category"].get<std::string>().empty()) {
      ManifestError(manifest, "category",
                    "expected a non-empty string, got " + Dump(j["category"]));
    }
    out.entry.category = j["category"].get<std::string>();
  } else {
    out.entry.category = "object";
  }
  // textured
  if (j.contains("textured")) {
    if (!j["textured"].is_boolean()) {
      ManifestError(manifest, "textured", "expected true or false, got " + Dump(j["textured"]));
    }
    out.entry.textured = j["textured"].get<bool>();
  }
  for (const char* f : {"licence", "attribution", "notes", "source"}) {
    if (j.contains(f) && !j[f].is_string()) {
      ManifestError(manifest, f, "expected a string, got " + Dump(j[f]));
    }
  }
  if (j.contains("mass_kg") && (!j["mass_kg"].is_number() || !(j["mass_kg"].get<double>() > 0))) {
    ManifestError(manifest, "mass_kg", "expected a positive number, got " + Dump(j["mass_kg"]));
  }
  // symmetries
  if (j.contains("symmetries_discrete")) {
    const json& arr = j["symmetries_discrete"];
    if (!arr.is_array()) {
      ManifestError(manifest, "symmetries_discrete",
                    "expected an array of 16-number arrays, got " + Dump(arr));
    }
    for (std::size_t i = 0; i < arr.size(); ++i) {
      const std::string field = "symmetries_discrete[" + std::to_string(i) + "]";
      const json& s = arr[i];
      if (!s.is_array() || s.size() != 16) {
        ManifestError(manifest, field, "expected 16 numbers (row-major 4x4), got " + Dump(s));
      }
      Eigen::Matrix4d m;
      for (int k = 0; k < 16; ++k) {
        if (!s[k].is_number()) ManifestError(manifest, field, "expected numbers, got " + Dump(s));
        m(k / 4, k % 4) = s[k].get<double>();
      }
      if (!m.allFinite()) ManifestError(manifest, field, "expected finite numbers");
      const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
      if ((r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-4 ||
          r.determinant() < 0) {
        ManifestError(manifest, field, "rotation part is not a proper rotation (R R^T = I, det 1)");
      }
      if ((m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9) {
        ManifestError(manifest, field, "last row must be 0 0 0 1");
      }
      Eigen::Isometry3d iso = Eigen::Isometry3d::Identity();
      iso.linear() = r;
      iso.translation() = m.topRightCorner<3, 1>();
      out.symmetries_discrete.push_back(iso);
    }
  }
  if (j.contains("symmetries_continuous")) {
    const json& arr = j["symmetries_continuous"];
    if (!arr.is_array()) {
      ManifestError(manifest, "symmetries_continuous",
                    "expected an array of {axis, offset} objects, got " + Dump(arr));
    }
    for (std::size_t i = 0; i < arr.size(); ++i) {
      const std::string field = "symmetries_continuous[" + std::to_string(i) + "]";
      const json& s = arr[i];
      if (!s.is_object() || !s.contains("axis")) {
        ManifestError(manifest, field, "expected an object with 'axis' (and 'offset'), got " + Dump(s));
      }
      for (auto it = s.begin(); it != s.end(); ++it) {
        if (it.key() != "axis" && it.key() != "offset") {
          ManifestError(manifest, field + "." + it.key(), "unknown field (known: axis, offset)");
        }
      }
      ContinuousSymmetry c;
      c.axis = ParseVec3(manifest, field + ".axis", s["axis"]);
      if (c.axis.norm() < 1e-9) ManifestError(manifest, field + ".axis", "must not be zero");
      c.axis.normalize();
      if (s.contains("offset")) c.offset = ParseVec3(manifest, field + ".offset", s["offset"]);
      out.symmetries_continuous.push_back(c);
    }
  }
  return out;
}

const std::vector<Model>& CachedBuiltins() {
  static const std::vector<Model> models = BuiltinModels();
  return models;
}

}  // namespace

ModelInfo ComputeModelInfo(const Mesh& mesh) {
  ModelInfo info;
  if (mesh.positions.empty()) return info;
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(mesh.positions.size());
  Eigen::Vector3d lo = mesh.positions[0].cast<double>(), hi = lo;
  for (const Eigen::Vector3f& p : mesh.positions) {
    const Eigen::Vector3d q = p.cast<double>();
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
    pts.push_back(q);
  }
  info.min = lo;
  info.size = hi - lo;
  // Deduplicate so that the tree does not hold many identical seam copies.
  std::sort(pts.begin(), pts.end(), [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
  });
  pts.erase(std::unique(pts.begin(), pts.end()), pts.end());
  info.diameter = DiameterSolver(std::move(pts)).Solve();
  return info;
}

ModelLibrary::ModelLibrary(ModelLibrary&&) noexcept = default;
ModelLibrary& ModelLibrary::operator=(ModelLibrary&&) noexcept = default;

ModelLibrary ModelLibrary::Builtin() {
  ModelLibrary lib;
  for (const Model& m : CachedBuiltins()) lib.Add(m);
  return lib;
}

ModelLibrary ModelLibrary::Default() {
  ModelLibrary lib = Builtin();
  const std::filesystem::path folder = AssetsDir() / "models";
  if (std::filesystem::is_directory(folder)) lib.AddFolder(folder);
  return lib;
}

void ModelLibrary::Add(Model model) {
  if (model.id <= 0) {
    throw std::invalid_argument("ModelLibrary::Add: model id must be > 0, got " +
                                std::to_string(model.id));
  }
  if (model.name.empty()) throw std::invalid_argument("ModelLibrary::Add: empty model name");
  std::string err;
  if (!model.mesh.IsValid(&err)) {
    throw std::invalid_argument("ModelLibrary::Add: model " + std::to_string(model.id) + " '" +
                                model.name + "' has an invalid mesh: " + err);
  }
  if (model.info.diameter <= 0 && !model.mesh.positions.empty()) {
    ModelInfo info = ComputeModelInfo(model.mesh);
    info.symmetries_discrete = std::move(model.info.symmetries_discrete);
    info.symmetries_continuous = std::move(model.info.symmetries_continuous);
    model.info = std::move(info);
  }
  std::lock_guard<std::mutex> lock(*mutex_);
  if (slots_.count(model.id)) {
    throw std::invalid_argument("ModelLibrary::Add: duplicate model id " +
                                std::to_string(model.id) + " ('" + model.name + "', already '" +
                                slots_.at(model.id).entry.name + "')");
  }
  for (const auto& [id, slot] : slots_) {
    if (slot.entry.name == model.name) {
      throw std::invalid_argument("ModelLibrary::Add: duplicate model name '" + model.name +
                                  "' (ids " + std::to_string(id) + " and " +
                                  std::to_string(model.id) + ")");
    }
  }
  Slot slot;
  slot.entry.id = model.id;
  slot.entry.name = model.name;
  slot.entry.category = model.category;
  slot.entry.source = model.source;
  slot.entry.textured = model.textured;
  slot.model = std::make_shared<const Model>(std::move(model));
  const int id = slot.entry.id;
  slots_.emplace(id, std::move(slot));
}

void ModelLibrary::AddFolder(const std::filesystem::path& folder) {
  if (!std::filesystem::is_directory(folder)) {
    throw std::runtime_error(folder.string() + ": model folder does not exist");
  }
  std::vector<std::filesystem::path> manifests;
  for (const auto& e : std::filesystem::recursive_directory_iterator(
           folder, std::filesystem::directory_options::follow_directory_symlink)) {
    if (e.is_regular_file() && e.path().extension() == ".json") manifests.push_back(e.path());
  }
  std::sort(manifests.begin(), manifests.end());
  for (const auto& m : manifests) {
    AddManifest(m);
  }
}

void ModelLibrary::AddManifest(const std::filesystem::path& manifest) {
  const Manifest parsed = ParseManifest(manifest);
  if (!std::filesystem::is_regular_file(parsed.file)) {
    ManifestError(manifest, "file", "no such file '" + parsed.file.string() + "'");
  }
  std::lock_guard<std::mutex> lock(*mutex_);
  if (slots_.count(parsed.entry.id)) {
    ManifestError(manifest, "id", "duplicate model id " + std::to_string(parsed.entry.id) +
                                      " (already '" + slots_.at(parsed.entry.id).entry.name +
                                      "')");
  }
  for (const auto& [id, slot] : slots_) {
    if (slot.entry.name == parsed.entry.name) {
      ManifestError(manifest, "name", "duplicate model name '" + parsed.entry.name +
                                          "' (already id " + std::to_string(id) + ")");
    }
  }
  Slot slot;
  slot.entry = parsed.entry;
  slot.manifest = manifest;
  slots_.emplace(parsed.entry.id, std::move(slot));
}

bool ModelLibrary::Contains(int id) const {
  std::lock_guard<std::mutex> lock(*mutex_);
  return slots_.count(id) > 0;
}

std::shared_ptr<const Model> ModelLibrary::Get(int id) const {
  std::lock_guard<std::mutex> lock(*mutex_);
  auto it = slots_.find(id);
  if (it == slots_.end()) throw std::out_of_range("unknown model id " + std::to_string(id));
  const Slot& slot = it->second;
  if (slot.model) return slot.model;
  const Manifest parsed = ParseManifest(slot.manifest);
  auto model = std::make_shared<Model>();
  model->id = slot.entry.id;
  model->name = slot.entry.name;
  model->category = slot.entry.category;
  model->source = parsed.file.string();
  try {
    model->mesh = LoadMesh(parsed.file, parsed.scale);
  } catch (const std::exception& e) {
    throw std::runtime_error(slot.manifest.string() + ": field 'file': " + e.what());
  }
  bool has_texture = false;
  for (const Material& m : model->mesh.materials) has_texture |= (m.texture && !m.texture->empty());
  model->textured = slot.entry.textured || has_texture;
  model->info = ComputeModelInfo(model->mesh);
  model->info.symmetries_discrete = parsed.symmetries_discrete;
  model->info.symmetries_continuous = parsed.symmetries_continuous;
  slot.model = model;
  return slot.model;
}

std::vector<int> ModelLibrary::Ids() const {
  std::lock_guard<std::mutex> lock(*mutex_);
  std::vector<int> ids;
  for (const auto& [id, slot] : slots_) ids.push_back(id);
  return ids;
}

std::vector<ModelEntry> ModelLibrary::Entries() const {
  std::lock_guard<std::mutex> lock(*mutex_);
  std::vector<ModelEntry> out;
  for (const auto& [id, slot] : slots_) out.push_back(slot.entry);
  return out;
}

int ModelLibrary::IdOf(const std::string& name) const {
  std::lock_guard<std::mutex> lock(*mutex_);
  for (const auto& [id, slot] : slots_) {
    if (slot.entry.name == name) return id;
  }
  throw std::out_of_range("unknown model name '" + name + "'");
}

}  // namespace testbed
