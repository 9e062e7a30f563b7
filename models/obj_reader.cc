// The native OBJ / MTL reader behind LoadMesh for .obj files (model_io_internal.h), issue
// 19. assimp 5.2 took 13 s wall / 3.9 s CPU / 761 MB for a 2M-triangle OBJ; this streams the
// file line by line and validates as it goes: keywords and numbers, control characters,
// finite values, face indices (1-based or negative) inside the v / vt / vn read so far or,
// for positive forward references, by the end of the file, at least 3 and at most 65535
// corners a face, at most 200000000 elements of a kind (core/limits.h). Memory grows only
// with what the file's lines hold. Each failure is one line naming the file and line.
//
// What it returns is what LoadWithAssimp returned for the same file (aiProcess_Triangulate
// | JoinIdenticalVertices | GenSmoothNormals, ObjFileParser / ObjFileImporter semantics):
// one mesh per object ('o', 'g') and material run ('usemtl'), its face corners joined when
// equal in position, normal, texture coordinate (u, v, w) and colour, in corner order;
// objects appended last first (LoadWithAssimp walks the node graph as a stack); assimp's
// material list (DefaultMaterial, then the MTL's, then names 'usemtl' found nowhere) with
// Kd and map_Kd; numbers parsed as assimp's fast_atof parses them (so positions are the
// same floats); quads split at their concave corner (QuadSplitCorner, as assimp does);
// meshes without normals get assimp's generated ones (GeneratedNormals, with assimp's SpatialSort). Differences
// (assets/models/README.md): polygons of 5+ corners are a fan (assimp clips ears); 'l' and
// 'p' lines are ignored (assimp kept their vertices, unused by any triangle); what assimp
// dropped or coerced is refused: out-of-range vt / vn indices (assimp dropped the mesh's
// uvs / normals), non-finite numbers (assimp: 0 for vt, kept for v), faces of 1-2 corners,
// 'v' lines of 5 or 7+ numbers, v lines with and without colours in one file (assimp gave
// vertex i the i-th colour read).
#include <assimp/SpatialSort.h>
#include <assimp/vector3.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "core/limits.h"
#include "models/model_io.h"
#include "models/model_io_internal.h"

namespace testbed {
namespace models_internal {
namespace {

namespace fs = std::filesystem;
using V3 = Eigen::Vector3f;

constexpr unsigned kNoMaterial = ~0u;
constexpr std::size_t kMaxCorners = 1000000000;  // of one mesh (int indices)

// Words of a line, split at spaces and tabs.
void SplitWords(std::string_view line, std::vector<std::string_view>* out) {
  std::vector<std::string_view>& w = *out;
  w.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const std::size_t b = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > b) w.push_back(line.substr(b, i - b));
  }
}
std::vector<std::string_view> SplitWords(std::string_view line) {
  std::vector<std::string_view> w;
  SplitWords(line, &w);
  return w;
}

std::string_view TrimView(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// Reads lines, joining one that ends in '\' with the next (as assimp does); any control
// character but a tab (and the line end) fails.
class LineReader {
 public:
  LineReader(const fs::path& file, const char* kind) : in_(file, std::ios::binary), file_(file), kind_(kind) {
    if (!in_) models_internal::Fail(file, "cannot open for reading");
  }
  // The next line (valid until the next call); false at the end of the file.
  bool Next(std::string_view* out) {
    line_.clear();
    bool continued = false;
    std::string_view p;
    while (Physical(&p)) {
      ++line_no_;
      if (!p.empty() && p.back() == '\r') p.remove_suffix(1);
      if (line_no_ == 1 && p.substr(0, 3) == "\xEF\xBB\xBF") p.remove_prefix(3);
      for (unsigned char c : p) {
        if (c < 0x20 && c != '\t') {
          char hex[8];
          std::snprintf(hex, sizeof hex, "0x%02X", c);
          Fail(std::string("control character ") + hex);
        }
      }
      if (!p.empty() && p.back() == '\\') {
        line_.append(p.data(), p.size() - 1);
        line_ += ' ';
        continued = true;
        continue;
      }
      if (!continued) {
        *out = p;
        return true;
      }
      line_.append(p.data(), p.size());
      *out = line_;
      return true;
    }
    *out = line_;
    return continued;
  }
  [[noreturn]] void Fail(const std::string& what) const {
    models_internal::Fail(file_, std::string(kind_) + " line " + std::to_string(line_no_) + ": " + what);
  }
  long long line_no() const { return line_no_; }

 private:
  // The next line of the file as stored (without its '\n').
  bool Physical(std::string_view* out) {
    partial_.clear();
    bool have = false;
    while (true) {
      if (pos_ == end_) {
        in_.read(buf_.data(), static_cast<std::streamsize>(buf_.size()));
        end_ = static_cast<std::size_t>(in_.gcount());
        pos_ = 0;
        if (end_ == 0) {
          *out = partial_;
          return have;
        }
      }
      const char* b = buf_.data() + pos_;
      const char* nl = static_cast<const char*>(std::memchr(b, '\n', end_ - pos_));
      if (!nl) {
        partial_.append(b, end_ - pos_);
        pos_ = end_;
        have = true;
        continue;
      }
      std::string_view v(b, static_cast<std::size_t>(nl - b));
      pos_ += v.size() + 1;
      if (have) {
        partial_.append(v.data(), v.size());
        v = partial_;
      }
      *out = v;
      return true;
    }
  }

  std::ifstream in_;
  const fs::path& file_;
  const char* kind_;
  std::vector<char> buf_ = std::vector<char>(1 << 20);
  std::size_t pos_ = 0, end_ = 0;
  std::string line_, partial_;
  long long line_no_ = 0;
};

// A decimal number as assimp's fast_atoreal_move<float> reads it (fast_atof.h): the integer
// part as a uint64 converted to float, plus the first 15 fraction digits as a double times
// 10^-digits converted to float, times powf(10, exponent). The whole word must be a number
// ('.' or ',' before the fraction); false otherwise or when not finite.
bool AssimpAtof(std::string_view w, float* out, bool allow_non_finite = false) {
  static constexpr double kNegPow10[16] = {1.0,  0.1,   0.01,  0.001, 1e-4,  1e-5,  1e-6,  1e-7,
                                           1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13, 1e-14, 1e-15};
  std::size_t i = 0;
  const bool neg = !w.empty() && w[0] == '-';
  if (!w.empty() && (w[0] == '-' || w[0] == '+')) ++i;
  auto digit = [&](std::size_t k) { return k < w.size() && w[k] >= '0' && w[k] <= '9'; };
  auto point = [&](std::size_t k) { return k < w.size() && (w[k] == '.' || w[k] == ','); };
  auto word = [&](const char* s, std::size_t n) {
    if (w.size() - i < n) return false;
    for (std::size_t k = 0; k < n; ++k)
      if (std::tolower(static_cast<unsigned char>(w[i + k])) != s[k]) return false;
    return true;
  };
  const char c0 = i < w.size() ? static_cast<char>(w[i] | 0x20) : '\0';
  if ((c0 == 'n' || c0 == 'i') && (word("nan", 3) || word("inf", 3))) {  // assimp: NaN / infinity (and "infinity")
    const bool inf = word("inf", 3);
    i += word("infinity", 8) ? 8 : 3;
    *out = inf ? (neg ? -1.f : 1.f) * std::numeric_limits<float>::infinity() : std::numeric_limits<float>::quiet_NaN();
    return allow_non_finite && i == w.size();
  }
  if (!digit(i) && !(point(i) && digit(i + 1))) return false;
  auto integer = [&](unsigned max_digits, unsigned* count, std::uint64_t* value) {
    *value = 0;
    *count = 0;
    while (digit(i)) {
      const std::uint64_t next = *value * 10u + static_cast<std::uint64_t>(w[i] - '0');
      if (next < *value) return false;  // assimp: overflow
      *value = next;
      ++i;
      if (++*count == max_digits) {
        while (digit(i)) ++i;
        break;
      }
    }
    return true;
  };
  float f = 0.f;
  unsigned count = 0;
  std::uint64_t value = 0;
  if (!point(i)) {
    if (!integer(0, &count, &value)) return false;
    f = static_cast<float>(value);
  }
  if (point(i) && digit(i + 1)) {
    ++i;
    if (!integer(15, &count, &value)) return false;
    f += static_cast<float>(static_cast<double>(value) * kNegPow10[count]);
  } else if (i < w.size() && w[i] == '.') {
    ++i;
  }
  if (i < w.size() && (w[i] == 'e' || w[i] == 'E')) {
    ++i;
    const bool eneg = i < w.size() && w[i] == '-';
    if (i < w.size() && (w[i] == '-' || w[i] == '+')) ++i;
    if (!digit(i) || !integer(0, &count, &value)) return false;
    float e = static_cast<float>(value);
    if (eneg) e = -e;
    f *= std::pow(10.f, e);
  }
  if (neg) f = -f;
  *out = f;
  return i == w.size() && (allow_non_finite || std::isfinite(f));
}

struct ObjMaterial {
  std::string name;
  V3 diffuse = V3::Constant(0.6f);  // ObjFile::Material's default
  std::string texture;              // map_Kd
  float shininess = -1.0f;          // Ns (Phong exponent), < 0: not given
};

struct Corner {
  int v, vt, vn;  // -1: none
};

struct TupleHash {
  std::size_t operator()(const Corner& c) const {
    std::uint64_t h = 1469598103934665603ull;
    for (int x : {c.v, c.vt, c.vn}) h = (h ^ static_cast<std::uint32_t>(x)) * 1099511628211ull;
    return static_cast<std::size_t>(h ^ (h >> 29));
  }
};

// A mesh's face corners as rows: corners with the same indices share one (first use first;
// they are one vertex to assimp's join too).
struct ObjMesh {
  unsigned material = kNoMaterial;
  std::vector<int> corner_row;
  std::vector<Corner> rows;
  std::vector<int> table;  // open addressing: row of a corner tuple, -1 empty
  std::vector<std::uint32_t> face_end;  // per face: one past its last corner
  bool has_normals = false;
  bool has_uv = false;

  void AddCorner(const Corner& c) {
    if (2 * (rows.size() + 1) > table.size()) {
      std::vector<int> t(std::max<std::size_t>(8, 2 * table.size()), -1);
      for (std::size_t r = 0; r < rows.size(); ++r) {
        std::size_t slot = TupleHash()(rows[r]) & (t.size() - 1);
        while (t[slot] >= 0) slot = (slot + 1) & (t.size() - 1);
        t[slot] = static_cast<int>(r);
      }
      table.swap(t);
    }
    std::size_t slot = TupleHash()(c) & (table.size() - 1);
    while (table[slot] >= 0) {
      const Corner& o = rows[static_cast<std::size_t>(table[slot])];
      if (o.v == c.v && o.vt == c.vt && o.vn == c.vn) {
        corner_row.push_back(table[slot]);
        return;
      }
      slot = (slot + 1) & (table.size() - 1);
    }
    table[slot] = static_cast<int>(rows.size());
    corner_row.push_back(static_cast<int>(rows.size()));
    rows.push_back(c);
  }
};

ObjMaterial Named(const std::string& name) {
  ObjMaterial m;
  m.name = name;
  return m;
}

// The parsed file, organised as assimp's ObjFile::Model.
struct ObjModel {
  std::vector<float> v, colors, vt, vn;  // 3 floats each
  bool any_color = false;
  std::vector<ObjMaterial> materials{Named("DefaultMaterial")};
  std::map<std::string, unsigned> material_index;
  std::vector<std::vector<int>> objects;  // per object: its mesh ids
  std::unordered_map<std::string, int> object_index;  // the first object of a name
  std::vector<ObjMesh> meshes;
  int current_object = -1, current_mesh = -1, current_material = -1;
  std::string active_group;
};

unsigned MaterialIndex(const ObjModel& m, const std::string& name) {
  const auto it = m.material_index.find(name);
  return it == m.material_index.end() ? kNoMaterial : it->second;
}

unsigned AddMaterial(ObjModel* m, const std::string& name) {
  const unsigned i = static_cast<unsigned>(m->materials.size());
  m->materials.push_back(Named(name));
  m->material_index[name] = i;
  return i;
}

void CreateMesh(ObjModel* m) {
  m->meshes.emplace_back();
  m->current_mesh = static_cast<int>(m->meshes.size()) - 1;
  if (m->current_object >= 0) m->objects[static_cast<std::size_t>(m->current_object)].push_back(m->current_mesh);
}

void CreateObject(ObjModel* m, const std::string& name) {
  m->objects.emplace_back();
  m->object_index.emplace(name, static_cast<int>(m->objects.size()) - 1);
  m->current_object = static_cast<int>(m->objects.size()) - 1;
  CreateMesh(m);
  if (m->current_material >= 0) m->meshes.back().material = static_cast<unsigned>(m->current_material);
}

// "map_Kd [-option values ...] NAME": the name after the options.
std::string TextureName(std::string_view rest) {
  static const std::map<std::string, int> kArgs = {
      {"-blendu", 1}, {"-blendv", 1}, {"-boost", 1}, {"-cc", 1},  {"-clamp", 1}, {"-texres", 1},
      {"-imfchan", 1}, {"-type", 1},  {"-bm", 1},    {"-mm", 2},  {"-o", 3},     {"-s", 3}, {"-t", 3}};
  rest = TrimView(rest);
  while (!rest.empty() && rest[0] == '-') {
    const std::vector<std::string_view> w = SplitWords(rest);
    const auto it = kArgs.find(std::string(w[0]));
    if (it == kArgs.end()) break;
    std::size_t skip = 1;
    for (int k = 0; k < it->second && skip < w.size(); ++k) {
      float f;
      if (k > 0 && !AssimpAtof(w[skip], &f)) break;  // -o / -s / -t take 1 to 3 numbers
      ++skip;
    }
    if (skip >= w.size()) return {};
    rest = TrimView(rest.substr(static_cast<std::size_t>(w[skip].data() - rest.data())));
  }
  return std::string(rest);
}

// A material library (newmtl, Kd, map_Kd; other statements are skipped).
void ReadMtl(const fs::path& mtl, ObjModel* m) {
  LineReader lines(mtl, "MTL");
  std::string_view line;
  int current = -1;
  while (lines.Next(&line)) {
    const std::vector<std::string_view> w = SplitWords(line);
    if (w.empty() || w[0][0] == '#') continue;
    if (w[0] == "newmtl") {
      const std::string name(TrimView(line.substr(static_cast<std::size_t>(w[0].data() - line.data()) + 6)));
      const unsigned i = MaterialIndex(*m, name);
      current = static_cast<int>(i == kNoMaterial ? AddMaterial(m, name) : i);
      m->current_material = current;  // assimp leaves the last one current
    } else if (current >= 0 && w[0] == "Kd") {
      if (w.size() != 2 && w.size() != 4) lines.Fail("Kd needs 1 or 3 numbers");
      float c[3];
      for (std::size_t k = 0; k < 3; ++k)
        if (!AssimpAtof(w[std::min(k + 1, w.size() - 1)], &c[k])) lines.Fail("Kd: not a finite number");
      m->materials[static_cast<std::size_t>(current)].diffuse = V3(c[0], c[1], c[2]);
    } else if (current >= 0 && w[0] == "Ns" && w.size() >= 2) {
      float ns = 0.0f;
      if (!AssimpAtof(w[1], &ns)) lines.Fail("Ns: not a finite number");
      m->materials[static_cast<std::size_t>(current)].shininess = std::max(0.0f, ns);
    } else if (current >= 0 && w[0] == "map_Kd") {
      m->materials[static_cast<std::size_t>(current)].texture =
          TextureName(line.substr(static_cast<std::size_t>(w[0].data() - line.data()) + 6));
    }
  }
}

class ObjParser {
 public:
  explicit ObjParser(const fs::path& file) : file_(file), lines_(file, "OBJ") {}

  ObjModel Parse() {
    std::string_view line;
    while (lines_.Next(&line)) {
      SplitWords(line.substr(0, line.find('#')), &words_);
      const std::vector<std::string_view>& w = words_;
      if (w.empty()) continue;
      const std::string_view k = w[0];
      if (k == "v") Vertex(w);
      else if (k == "vt") Numbers(w, 2, 3, &m_.vt, "vt");
      else if (k == "vn") Numbers(w, 3, 3, &m_.vn, "vn", /*allow_non_finite=*/true);
      else if (k == "f") Face(w);
      else if (k == "usemtl") UseMaterial(RestOf(line, k));
      else if (k == "mtllib") MaterialLibrary(RestOf(line, k));
      else if (k == "o") Object(std::string(w.size() > 1 ? w[1] : std::string_view()));
      else if (k == "g") Group(RestOf(line, k));
      // s, l, p, vp, cstype ... : skipped, as assimp skips what it does not use
    }
    for (int kind = 0; kind < 3; ++kind) {
      const std::size_t have = (kind == 0 ? m_.v : kind == 1 ? m_.vt : m_.vn).size() / 3;
      if (max_index_[kind] >= static_cast<long long>(have))
        models_internal::Fail(file_, "OBJ line " + std::to_string(max_line_[kind]) + ": " + kKinds[kind] +
                                         " index " + std::to_string(max_index_[kind] + 1) + " above the " +
                                         std::to_string(have) + " in the file");
    }
    return std::move(m_);
  }

 private:
  static constexpr const char* kKinds[3] = {"v", "vt", "vn"};

  static std::string RestOf(std::string_view line, std::string_view keyword) {
    return std::string(TrimView(line.substr(static_cast<std::size_t>(keyword.data() - line.data()) + keyword.size())));
  }

  void Count(const std::vector<float>& a) {
    if (a.size() / 3 >= limits::kMaxMeshElements)
      lines_.Fail("more than " + std::to_string(limits::kMaxMeshElements) + " elements of a kind");
  }

  void Numbers(const std::vector<std::string_view>& w, std::size_t lo, std::size_t hi, std::vector<float>* out,
               const char* what, bool allow_non_finite = false) {
    if (w.size() - 1 < lo || w.size() - 1 > hi)
      lines_.Fail(std::string(what) + " needs " + std::to_string(lo) + (lo == hi ? "" : " or " + std::to_string(hi)) +
                  " numbers, got " + std::to_string(w.size() - 1));
    Count(*out);
    for (std::size_t k = 1; k <= 3; ++k) {
      float f = 0.f;
      if (k < w.size() && !AssimpAtof(w[k], &f, allow_non_finite))
        lines_.Fail(std::string(what) + ": '" + std::string(w[k].substr(0, 40)) + "' is not a finite number");
      out->push_back(f);
    }
  }

  // "v x y z", "v x y z w" (divided by w) or "v x y z r g b".
  void Vertex(const std::vector<std::string_view>& w) {
    const std::size_t n = w.size() - 1;
    if (n != 3 && n != 4 && n != 6) lines_.Fail("v needs 3, 4 or 6 numbers, got " + std::to_string(n));
    Count(m_.v);
    float x[6];
    for (std::size_t k = 0; k < n; ++k)
      if (!AssimpAtof(w[k + 1], &x[k]))
        lines_.Fail("v: '" + std::string(w[k + 1].substr(0, 40)) + "' is not a finite number");
    if (n == 4) {
      if (x[3] == 0.f) lines_.Fail("v: w is 0");
      for (int k = 0; k < 3; ++k) x[k] /= x[3];
      for (int k = 0; k < 3; ++k)
        if (!std::isfinite(x[k])) lines_.Fail("v: x / w is not finite");
    }
    // Colours on every v line or on none (assimp 5.2 gave vertex i the i-th colour read).
    if (!m_.v.empty() && (n == 6) != m_.any_color) lines_.Fail("v lines with and without colours");
    m_.any_color = n == 6;
    m_.v.insert(m_.v.end(), x, x + 3);
    if (n == 6) m_.colors.insert(m_.colors.end(), x + 3, x + 6);
  }

  // One index of a corner: 1-based, or negative from the end of what was read so far.
  int Index(std::string_view s, int kind) {
    long long i = 0;
    bool neg = false;
    std::size_t p = 0;
    if (!s.empty() && (s[0] == '-' || s[0] == '+')) neg = s[p++] == '-';
    if (p >= s.size()) lines_.Fail(std::string("face: '") + std::string(s.substr(0, 40)) + "' is not an index");
    for (; p < s.size(); ++p) {
      if (s[p] < '0' || s[p] > '9' || i > static_cast<long long>(limits::kMaxMeshElements))
        lines_.Fail(std::string("face: '") + std::string(s.substr(0, 40)) + "' is not an index");
      i = i * 10 + (s[p] - '0');
    }
    if (i == 0) lines_.Fail("face: index 0 (OBJ indices start at 1)");
    const long long have = static_cast<long long>((kind == 0 ? m_.v : kind == 1 ? m_.vt : m_.vn).size() / 3);
    if (neg) {
      if (i > have) lines_.Fail(std::string("face: ") + kKinds[kind] + " index -" + std::to_string(i) +
                                " before the first " + kKinds[kind]);
      return static_cast<int>(have - i);
    }
    if (i - 1 > max_index_[kind]) {
      max_index_[kind] = i - 1;
      max_line_[kind] = lines_.line_no();
    }
    return static_cast<int>(i - 1);
  }

  void Face(const std::vector<std::string_view>& w) {
    const std::size_t n = w.size() - 1;
    if (n < 3) lines_.Fail("a face of " + std::to_string(n) + " corners (at least 3)");
    if (n > limits::kMaxMeshListLength) lines_.Fail("a face of more than 65535 corners");
    if (m_.current_object < 0) CreateObject(&m_, "defaultobject");
    if (m_.current_mesh < 0) CreateMesh(&m_);
    ObjMesh& mesh = m_.meshes[static_cast<std::size_t>(m_.current_mesh)];
    if (mesh.face_end.size() >= limits::kMaxMeshElements || mesh.corner_row.size() + n > kMaxCorners)
      lines_.Fail("more than 200000000 faces or 1000000000 corners in one mesh");
    int with[3] = {0, 0, 0};
    for (std::size_t c = 1; c <= n; ++c) {
      Corner k{-1, -1, -1};
      std::string_view s = w[c];
      std::string_view part[3];
      int parts = 0;
      while (true) {
        const std::size_t slash = s.find('/');
        if (parts == 3) lines_.Fail("face: '" + std::string(w[c].substr(0, 40)) + "' has more than 3 indices");
        part[parts++] = s.substr(0, slash);
        if (slash == std::string_view::npos) break;
        s.remove_prefix(slash + 1);
      }
      if (part[0].empty()) lines_.Fail("face: '" + std::string(w[c].substr(0, 40)) + "' has no vertex index");
      k.v = Index(part[0], 0);
      // assimp reads "v/n" as a normal when the file so far has normals but no vt.
      int uv_kind = (parts == 2 && m_.vt.empty() && !m_.vn.empty()) ? 2 : 1;
      if (parts >= 2 && !part[1].empty()) (uv_kind == 1 ? k.vt : k.vn) = Index(part[1], uv_kind);
      if (parts == 3 && !part[2].empty()) k.vn = Index(part[2], 2);
      with[1] += k.vt >= 0;
      with[2] += k.vn >= 0;
      mesh.AddCorner(k);
    }
    if ((with[1] != 0 && with[1] != static_cast<int>(n)) || (with[2] != 0 && with[2] != static_cast<int>(n)))
      lines_.Fail("face: some corners have texture or normal indices and some do not");
    mesh.face_end.push_back(static_cast<std::uint32_t>(mesh.corner_row.size()));
    mesh.has_uv |= with[1] > 0;
    mesh.has_normals |= with[2] > 0;
  }

  void UseMaterial(const std::string& name) {
    if (name.empty()) return;
    if (m_.current_material >= 0 && m_.materials[static_cast<std::size_t>(m_.current_material)].name == name) return;
    unsigned i = MaterialIndex(m_, name);
    if (i == kNoMaterial) i = AddMaterial(&m_, name);  // assimp: a new material of that name
    m_.current_material = static_cast<int>(i);
    const bool need_new = m_.current_mesh < 0 ||
                          (m_.meshes[static_cast<std::size_t>(m_.current_mesh)].material != kNoMaterial &&
                           m_.meshes[static_cast<std::size_t>(m_.current_mesh)].material != i &&
                           !m_.meshes[static_cast<std::size_t>(m_.current_mesh)].face_end.empty());
    if (need_new) CreateMesh(&m_);
    m_.meshes[static_cast<std::size_t>(m_.current_mesh)].material = i;
  }

  // The whole rest of the line names one file, beside the model (or, when missing, the
  // model's name with .mtl, as assimp falls back); a missing library is no error.
  void MaterialLibrary(const std::string& name) {
    if (name.empty()) return;
    fs::path mtl = file_.parent_path() / name;
    if (!fs::is_regular_file(mtl)) mtl = fs::path(file_).replace_extension(".mtl");
    if (fs::is_regular_file(mtl)) ReadMtl(mtl, &m_);
  }

  void Object(const std::string& name) {
    if (name.empty()) return;
    const auto it = m_.object_index.find(name);
    if (it != m_.object_index.end()) m_.current_object = it->second;
    else CreateObject(&m_, name);
  }

  void Group(const std::string& name) {
    if (name.empty() || name == m_.active_group) return;
    CreateObject(&m_, name);
    m_.active_group = name;
  }

  const fs::path& file_;
  LineReader lines_;
  ObjModel m_;
  std::vector<std::string_view> words_;
  long long max_index_[3] = {-1, -1, -1};
  long long max_line_[3] = {0, 0, 0};
};

V3 Vec(const std::vector<float>& a, int i) { return V3(a[3 * static_cast<std::size_t>(i)], a[3 * static_cast<std::size_t>(i) + 1], a[3 * static_cast<std::size_t>(i) + 2]); }

// A mesh's triangles over its corners: triangles as they are, quads as assimp splits them,
// larger polygons as a fan.
std::vector<Eigen::Vector3i> Triangulate(const ObjModel& m, const ObjMesh& mesh) {
  std::vector<Eigen::Vector3i> tris;
  tris.reserve(mesh.face_end.size());
  std::uint32_t b = 0;
  for (const std::uint32_t e : mesh.face_end) {
    const int f = static_cast<int>(b);
    const std::uint32_t n = e - b;
    if (n == 4) {
      V3 q[4];
      for (int k = 0; k < 4; ++k) q[k] = Vec(m.v, mesh.rows[static_cast<std::size_t>(mesh.corner_row[b + static_cast<std::uint32_t>(k)])].v);
      const int s = QuadSplitCorner(q);
      tris.emplace_back(f + s, f + (s + 1) % 4, f + (s + 2) % 4);
      tris.emplace_back(f + s, f + (s + 2) % 4, f + (s + 3) % 4);
    } else {
      for (std::uint32_t k = 1; k + 1 < n; ++k) tris.emplace_back(f, f + static_cast<int>(k), f + static_cast<int>(k) + 1);
    }
    b = e;
  }
  return tris;
}

int CornerVertex(const ObjMesh& mesh, int c) {
  return mesh.rows[static_cast<std::size_t>(mesh.corner_row[static_cast<std::size_t>(c)])].v;
}

// assimp's generated normals (GenVertexNormalsProcess, 175 degree limit) for a mesh without
// them, computed as assimp computes them on its unjoined corners: each corner takes the unit
// normal of the last triangle using it; the corners within assimp's position epsilon of a
// corner (its SpatialSort, in that sort's order, so that the float sums are the same) get the
// normalised sum of theirs. One normal per row (all corners of a row share a position).
std::vector<V3> GeneratedNormals(const ObjModel& m, const ObjMesh& mesh, const std::vector<Eigen::Vector3i>& tris) {
  const std::size_t n = mesh.corner_row.size();
  std::vector<aiVector3D> pos(n), face(n);
  aiVector3D lo(1e10f, 1e10f, 1e10f), hi(-1e10f, -1e10f, -1e10f);  // ArrayBounds' start
  for (std::size_t c = 0; c < n; ++c) {
    const V3 p = Vec(m.v, CornerVertex(mesh, static_cast<int>(c)));
    pos[c] = aiVector3D(p.x(), p.y(), p.z());
    lo = aiVector3D(std::min(lo.x, pos[c].x), std::min(lo.y, pos[c].y), std::min(lo.z, pos[c].z));
    hi = aiVector3D(std::max(hi.x, pos[c].x), std::max(hi.y, pos[c].y), std::max(hi.z, pos[c].z));
  }
  for (const Eigen::Vector3i& t : tris) {
    const aiVector3D& p1 = pos[static_cast<std::size_t>(t[0])];
    aiVector3D nn = (pos[static_cast<std::size_t>(t[1])] - p1) ^ (pos[static_cast<std::size_t>(t[2])] - p1);
    nn.NormalizeSafe();
    for (int k = 0; k < 3; ++k) face[static_cast<std::size_t>(t[k])] = nn;
  }
  const float epsilon = (hi - lo).Length() * 1e-4f;  // ComputePositionEpsilon
  const Assimp::SpatialSort sorter(pos.data(), static_cast<unsigned>(n), sizeof(aiVector3D));
  std::vector<aiVector3D>().swap(pos);  // the sorter holds the positions (memory of big meshes)
  std::vector<char> had(n, 0);
  std::vector<unsigned> found;
  std::vector<aiVector3D> smooth(n);
  for (std::size_t c = 0; c < n; ++c) {
    if (had[c]) continue;
    const V3 p = Vec(m.v, CornerVertex(mesh, static_cast<int>(c)));
    sorter.FindPositions(aiVector3D(p.x(), p.y(), p.z()), epsilon, found);
    aiVector3D sum;
    for (const unsigned f : found)
      if (face[f].x == face[f].x) sum += face[f];  // skips NaN, as assimp does
    sum.NormalizeSafe();
    for (const unsigned f : found) {
      smooth[f] = sum;
      had[f] = 1;
    }
  }
  std::vector<V3> out(mesh.rows.size(), V3::Zero());
  std::vector<char> seen(mesh.rows.size(), 0);
  for (std::size_t c = 0; c < n; ++c) {
    const std::size_t r = static_cast<std::size_t>(mesh.corner_row[c]);
    if (!seen[r]) out[r] = V3(smooth[c].x, smooth[c].y, smooth[c].z);
    seen[r] = 1;
  }
  return out;
}

// Appends one mesh as AppendAssimpMesh appended assimp's (identity node transform).
void AppendMesh(const ObjModel& m, const ObjMesh& mesh, double scale, bool any_uv, Mesh* out, std::vector<int>* face_material, bool* multi_material) {
  std::vector<Eigen::Vector3i> tris = Triangulate(m, mesh);
  std::vector<V3> generated;
  if (!mesh.has_normals) generated = GeneratedNormals(m, mesh, tris);
  const std::vector<Corner>& rows = mesh.rows;
  const std::vector<int>& corner_row = mesh.corner_row;
  const bool uv = mesh.has_uv, color = m.any_color;
  const std::size_t stride = 6 + (uv ? 3 : 0) + (color ? 4 : 0);
  std::vector<float> attr(rows.size() * stride, 0.f);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    float* a = attr.data() + r * stride;
    const Corner& k = rows[r];
    auto put = [](float* at, const V3& x) { std::copy(x.data(), x.data() + 3, at); };
    put(a, Vec(m.v, k.v));
    if (!mesh.has_normals) put(a + 3, generated[r]);
    else if (k.vn >= 0) put(a + 3, Vec(m.vn, k.vn));
    if (uv && k.vt >= 0) put(a + 6, Vec(m.vt, k.vt));
    if (color) {
      put(a + stride - 4, Vec(m.colors, k.v));
      a[stride - 1] = 1.f;
    }
  }
  std::vector<VertexChannel> ch = {{attr.data(), 3, stride}, {attr.data() + 3, 3, stride}};
  if (uv) ch.push_back({attr.data() + 6, 3, stride});
  if (color) ch.push_back({attr.data() + stride - 4, 4, stride});
  const JoinedVertices j = JoinVertices(ch, std::vector<char>(rows.size(), 1));
  // The node transform is the identity: the same expressions as AppendAssimpMesh.
  const Eigen::Matrix4f w = Eigen::Matrix4f::Identity();
  const Eigen::Matrix3f lin = w.topLeftCorner<3, 3>();
  const Eigen::Matrix3f nrm = lin.inverse().transpose();
  const int base = static_cast<int>(out->positions.size());
  if (out->triangles.empty()) {  // the first mesh (reserving for each would be quadratic)
    out->positions.reserve(j.first.size());
    out->normals.reserve(j.first.size());
    if (any_uv) out->uvs.reserve(j.first.size());
    if (color) out->colors.reserve(j.first.size());
    out->triangles.reserve(tris.size());
    face_material->reserve(tris.size());
  }
  for (const unsigned r : j.first) {
    const float* a = attr.data() + r * stride;
    const V3 q = lin * V3(a[0], a[1], a[2]) + w.topRightCorner<3, 1>();
    out->positions.push_back(q * static_cast<float>(scale));
    V3 n = nrm * V3(a[3], a[4], a[5]);
    if (scale < 0) n = -n;
    out->normals.push_back(n);
    if (any_uv) out->uvs.push_back(uv ? Eigen::Vector2f(a[6], a[7]) : Eigen::Vector2f::Zero());
    if (color) out->colors.push_back(V3(a[stride - 4], a[stride - 3], a[stride - 2]).cwiseMax(0.f).cwiseMin(1.f));
  }
  const int mat = std::min<int>(static_cast<int>(mesh.material == kNoMaterial ? 0u : mesh.material),
                                static_cast<int>(out->materials.size()) - 1);
  if (mat != 0) *multi_material = true;
  for (const Eigen::Vector3i& t : tris) {
    out->triangles.emplace_back(base + j.remap[static_cast<std::size_t>(corner_row[static_cast<std::size_t>(t[0])])],
                                base + j.remap[static_cast<std::size_t>(corner_row[static_cast<std::size_t>(t[1])])],
                                base + j.remap[static_cast<std::size_t>(corner_row[static_cast<std::size_t>(t[2])])]);
    face_material->push_back(mat);
  }
}

// The testbed material of an MTL one, as AssimpMaterial makes it.
Material ToMaterial(const ObjMaterial& om, const fs::path& file,
                    std::map<std::string, std::shared_ptr<const Texture>>* cache) {
  Material m;
  m.name = om.name;
  m.base_color = om.diffuse.cwiseMax(0.f).cwiseMin(1.f);
  // Phong exponent to GGX: alpha = sqrt(2 / (Ns + 2)) (Walter et al. 2007), roughness =
  // sqrt(alpha) (glTF's roughness squared is alpha).
  if (om.shininess >= 0.0f) m.roughness = std::sqrt(std::sqrt(2.0f / (om.shininess + 2.0f)));
  const std::string tp = Trim(om.texture);
  if (tp.empty()) return m;
  const fs::path tex = TextureBeside(file, tp, m.name);
  const std::string key = tex.lexically_normal().string();
  auto it = cache->find(key);
  if (it == cache->end()) it = cache->emplace(key, std::make_shared<Texture>(LoadTexture(tex))).first;
  m.texture = it->second;
  if (m.base_color.minCoeff() >= 0.59f) m.base_color.setOnes();
  return m;
}

}  // namespace

Mesh LoadObj(const fs::path& file, double scale) {
  const ObjModel m = ObjParser(file).Parse();
  Mesh out;
  std::map<std::string, std::shared_ptr<const Texture>> textures;
  for (const ObjMaterial& om : m.materials) out.materials.push_back(ToMaterial(om, file, &textures));
  bool any_uv = false;
  for (const auto& obj : m.objects)
    for (const int id : obj) any_uv |= m.meshes[static_cast<std::size_t>(id)].has_uv && !m.vt.empty();
  std::vector<int> face_material;
  bool multi_material = false;
  for (std::size_t o = m.objects.size(); o-- > 0;) {  // the node stack pops the last object first
    for (const int id : m.objects[o]) {
      const ObjMesh& mesh = m.meshes[static_cast<std::size_t>(id)];
      if (!mesh.face_end.empty()) AppendMesh(m, mesh, scale, any_uv, &out, &face_material, &multi_material);
    }
  }
  if (out.triangles.empty()) Fail(file, "mesh has no triangles");
  if (multi_material) out.face_material = std::move(face_material);
  RepairNormals(&out);
  if (m.any_color) {
    for (Material& mat : out.materials)
      if (!mat.texture) mat.base_color.setOnes();
  }
  return out;
}

}  // namespace models_internal
}  // namespace testbed
