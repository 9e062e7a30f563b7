// The native PLY reader behind LoadMesh for .ply files (model_io_internal.h), issue 19.
// assimp 5.2 read PLY files in 14 s / 885 MB for 2M triangles and crashed on malformed ones
// (a truncated binary body, face indices past the vertex count, control characters in the
// header); this reads the file once from memory and validates as it goes: the header
// (known keywords and types, words separated by spaces and tabs only), element counts and
// list lengths within core/limits.h, a body as long as the header says, face indices below
// the vertex count, finite positions, texture coordinates and colours. Each failure is one
// line naming the file and the header line or the element and record.
//
// What it returns is what LoadWithAssimp returned for the same file (aiProcess_Triangulate
// | JoinIdenticalVertices | GenSmoothNormals): the file's vertices that faces use, in file
// order, with vertices equal in every attribute joined into the first; quads split at their
// concave corner as assimp does; colours normalised per type as assimp does; files without
// normals get assimp's generated ones (each vertex the unit normal of the last triangle that
// uses it, averaged over vertices at the same position). Differences, documented in
// assets/models/README.md: polygons of 5+ vertices are split as a fan from their first
// vertex (assimp clips ears), ASCII numbers are rounded correctly (assimp's fast_atof can be
// one float step off), vertices are joined only at exactly the same position (assimp:
// within a few float steps; other attributes within its 1e-5), and face "texcoord" lists and "tristrips" elements are refused.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/limits.h"
#include "models/model_io.h"
#include "models/model_io_internal.h"

namespace testbed {
namespace models_internal {
namespace {

namespace fs = std::filesystem;

enum class Format { kAscii, kBinaryLittle, kBinaryBig };

// Vertex property roles (index into the per-vertex attribute row), or a face's index list.
enum Role : int {
  kNone = -1, kX = 0, kY, kZ, kNx, kNy, kNz, kRed, kGreen, kBlue, kAlpha, kU, kV, kRoleCount,
  kIndices = 100, kFaceTexcoord
};

struct Property {
  std::string name;
  int size = 0;     // bytes of a value (binary)
  char kind = 'f';  // 'i' signed, 'u' unsigned, 'f' floating point
  bool list = false;
  int count_size = 0;
  char count_kind = 'u';
  int role = kNone;
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> props;
};

struct Header {
  Format format = Format::kAscii;
  std::vector<Element> elements;
  std::string texture_file;  // "comment TextureFile NAME"
  std::size_t body_offset = 0;
};

bool ScalarType(std::string_view t, int* size, char* kind) {
  struct T {
    const char* a;
    const char* b;
    int size;
    char kind;
  };
  static constexpr T kTypes[] = {{"char", "int8", 1, 'i'},    {"uchar", "uint8", 1, 'u'},
                                 {"short", "int16", 2, 'i'},  {"ushort", "uint16", 2, 'u'},
                                 {"int", "int32", 4, 'i'},    {"uint", "uint32", 4, 'u'},
                                 {"float", "float32", 4, 'f'}, {"double", "float64", 8, 'f'}};
  for (const T& x : kTypes) {
    if (t == x.a || t == x.b) {
      *size = x.size;
      *kind = x.kind;
      return true;
    }
  }
  return false;
}

// The property names assimp gives a meaning (PlyParser.cpp ParseSemantic).
int VertexRole(const std::string& n) {
  if (n == "x") return kX;
  if (n == "y") return kY;
  if (n == "z") return kZ;
  if (n == "nx") return kNx;
  if (n == "ny") return kNy;
  if (n == "nz") return kNz;
  if (n == "red" || n == "r") return kRed;
  if (n == "green" || n == "g") return kGreen;
  if (n == "blue" || n == "b") return kBlue;
  if (n == "alpha") return kAlpha;
  if (n == "u" || n == "s" || n == "tx" || n == "texture_u") return kU;
  if (n == "v" || n == "t" || n == "ty" || n == "texture_v") return kV;
  return kNone;
}

// Words of a header line, split at spaces and tabs.
std::vector<std::string_view> Words(std::string_view line) {
  std::vector<std::string_view> w;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const std::size_t b = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > b) w.push_back(line.substr(b, i - b));
  }
  return w;
}

class HeaderParser {
 public:
  HeaderParser(std::string_view data, const fs::path& file) : data_(data), file_(file) {}

  Header Parse() {
    bool have_format = false;
    while (true) {
      const std::string_view line = NextLine();
      const std::vector<std::string_view> w = Words(line);
      if (line_no_ == 1) {
        if (w.size() != 1 || w[0] != "ply") Fail("expected 'ply', got '" + std::string(line.substr(0, 40)) + "'");
        continue;
      }
      if (w.empty()) continue;
      if (w[0] == "end_header") {
        if (w.size() != 1) Fail("unexpected words after end_header");
        break;
      }
      if (w[0] == "comment") {
        if (w.size() >= 3 && w[1] == "TextureFile" && h_.texture_file.empty())
          h_.texture_file = Trim(std::string(line.substr(line.find("TextureFile") + 11)));
      } else if (w[0] == "obj_info") {
      } else if (w[0] == "format") {
        ParseFormat(w);
        have_format = true;
      } else if (w[0] == "element") {
        ParseElement(w, line);
      } else if (w[0] == "property") {
        ParseProperty(w);
      } else {
        Fail("unknown header keyword '" + std::string(w[0]) + "'");
      }
    }
    if (!have_format) models_internal::Fail(file_, "PLY header has no format line");
    h_.body_offset = pos_;
    return h_;
  }

 private:
  [[noreturn]] void Fail(const std::string& what) const {
    models_internal::Fail(file_, "PLY header line " + std::to_string(line_no_) + ": " + what);
  }

  // The next line without its '\n' / "\r\n"; any other control character fails (assimp
  // splits header words at spaces and tabs only, and crashed on a form feed).
  std::string_view NextLine() {
    if (pos_ >= data_.size()) Fail("the file ends before end_header");
    if (++line_no_ > kMaxHeaderLines) Fail("more than 100000 header lines");
    const std::size_t nl = data_.find('\n', pos_);
    if (nl == std::string_view::npos) Fail("the file ends before end_header");
    std::string_view line = data_.substr(pos_, nl - pos_);
    pos_ = nl + 1;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    for (unsigned char c : line) {
      if (c < 0x20 && c != '\t') {
        char hex[8];
        std::snprintf(hex, sizeof hex, "0x%02X", c);
        Fail(std::string("control character ") + hex);
      }
    }
    return line;
  }

  void ParseFormat(const std::vector<std::string_view>& w) {
    if (w.size() != 3 || w[2] != "1.0") Fail("expected 'format TYPE 1.0'");
    if (w[1] == "ascii") h_.format = Format::kAscii;
    else if (w[1] == "binary_little_endian") h_.format = Format::kBinaryLittle;
    else if (w[1] == "binary_big_endian") h_.format = Format::kBinaryBig;
    else Fail("unknown format '" + std::string(w[1]) + "'");
  }

  void ParseElement(const std::vector<std::string_view>& w, std::string_view line) {
    if (w.size() != 3 || w[2].find_first_not_of("0123456789") != std::string_view::npos)
      Fail("expected 'element NAME COUNT', got '" + std::string(line.substr(0, 60)) + "'");
    Element e;
    e.name = std::string(w[1]);
    if (w[2].size() > 12 || std::stoull(std::string(w[2])) > limits::kMaxMeshElements)
      Fail("element '" + e.name + "' count " + std::string(w[2]) + " above the limit of " +
           std::to_string(limits::kMaxMeshElements));
    e.count = std::stoull(std::string(w[2]));
    for (const Element& o : h_.elements)
      if (o.name == e.name) Fail("element '" + e.name + "' twice");
    if (e.name == "tristrips" && e.count > 0) Fail("'tristrips' elements are not supported (write faces)");
    h_.elements.push_back(e);
  }

  void ParseProperty(const std::vector<std::string_view>& w) {
    if (h_.elements.empty()) Fail("property before any element");
    Element& e = h_.elements.back();
    Property p;
    const bool list = w.size() >= 2 && w[1] == "list";
    if (w.size() != (list ? 5u : 3u)) Fail("expected 'property TYPE NAME' or 'property list TYPE TYPE NAME'");
    p.name = std::string(w.back());
    if (list) {
      p.list = true;
      if (!ScalarType(w[2], &p.count_size, &p.count_kind) || p.count_kind == 'f')
        Fail("list length type '" + std::string(w[2]) + "' is not an integer type");
      if (!ScalarType(w[3], &p.size, &p.kind)) Fail("unknown property type '" + std::string(w[3]) + "'");
    } else if (!ScalarType(w[1], &p.size, &p.kind)) {
      Fail("unknown property type '" + std::string(w[1]) + "'");
    }
    for (const Property& o : e.props)
      if (o.name == p.name) Fail("element '" + e.name + "' has property '" + p.name + "' twice");
    if (e.name == "vertex" && !p.list) p.role = VertexRole(p.name);
    if (e.name == "face" && p.list && (p.name == "vertex_indices" || p.name == "vertex_index")) {
      if (p.kind == 'f') Fail("face indices of a floating-point type");
      p.role = kIndices;
    }
    if (e.name == "face" && p.name == "texcoord") Fail("face 'texcoord' lists are not supported (write "
                                                       "per-vertex texture_u, texture_v)");
    e.props.push_back(p);
  }

  static constexpr int kMaxHeaderLines = 100000;
  std::string_view data_;
  const fs::path& file_;
  Header h_;
  std::size_t pos_ = 0;
  int line_no_ = 0;
};

// The body as values, binary or ASCII (one record per line, as assimp reads it); fails
// naming the element and record.
class Body {
 public:
  Body(std::string_view data, std::size_t offset, Format format, const fs::path& file)
      : p_(data.data() + offset), end_(data.data() + data.size()), format_(format), file_(file) {}

  void SetRecord(const Element& e, std::uint64_t r) {
    element_ = &e;
    record_ = r;
    in_record_ = true;
    if (format_ != Format::kAscii) return;
    while (true) {  // the record's line: the next one that is not blank
      if (p_ >= end_) Fail("the file ends (truncated)");
      const char* nl = static_cast<const char*>(std::memchr(p_, '\n', static_cast<std::size_t>(end_ - p_)));
      const char* le = nl ? nl : end_;
      line_ = p_;
      line_end_ = le;
      p_ = nl ? nl + 1 : end_;
      if (line_end_ > line_ && line_end_[-1] == '\r') --line_end_;
      bool blank = true;
      for (const char* c = line_; c < line_end_; ++c) {
        const unsigned char u = static_cast<unsigned char>(*c);
        if (u < 0x20 && u != '\t') ControlFail(u);
        if (u != ' ' && u != '\t') blank = false;
      }
      if (!blank) return;
    }
  }
  void EndRecord() {
    if (format_ != Format::kAscii) return;
    SkipBlanks();
    if (line_ < line_end_) Fail("more values on its line than the header's properties");
  }

  // The next value of a type (binary: decoded; ASCII: parsed, integers exactly).
  double Value(int size, char kind) {
    if (format_ == Format::kAscii) return AsciiValue(size, kind);
    if (end_ - p_ < size) Fail("the file ends (truncated)");
    unsigned char b[8];
    std::memcpy(b, p_, static_cast<std::size_t>(size));
    p_ += size;
    if (format_ == Format::kBinaryBig) std::reverse(b, b + size);
    return Decode(b, size, kind);
  }

  // Fails naming the element (and its record, once one is read).
  [[noreturn]] void Fail(const std::string& what) const {
    if (!element_) models_internal::Fail(file_, "PLY body: " + what);
    if (!in_record_) models_internal::Fail(file_, "PLY element '" + element_->name + "': " + what);
    models_internal::Fail(file_, "PLY element '" + element_->name + "' record " + std::to_string(record_) +
                                     " of " + std::to_string(element_->count) + ": " + what);
  }
  // The element whose records follow (for messages before its first record). Fails when
  // the rest of the body cannot hold its records (before anything is allocated for them):
  // binary records take their scalars' bytes (a list its length and, for face indices,
  // three values), ASCII ones a character and a separator per property.
  void SetElement(const Element& e) {
    element_ = &e;
    in_record_ = false;
    std::uint64_t min_bytes = 0;
    for (const Property& p : e.props) {
      if (format_ == Format::kAscii) min_bytes += 2;
      else min_bytes += p.list ? p.count_size + (p.role == kIndices ? 3 * p.size : 0) : p.size;
    }
    const std::uint64_t left = static_cast<std::uint64_t>(end_ - p_);
    if (min_bytes > 0 && e.count > left / min_bytes)
      Fail("the file ends (truncated): " + std::to_string(e.count) + " records need at least " +
           std::to_string(e.count * min_bytes) + " bytes, " + std::to_string(left) + " are left");
  }

 private:
  [[noreturn]] void ControlFail(unsigned char c) const {
    char hex[8];
    std::snprintf(hex, sizeof hex, "0x%02X", c);
    Fail(std::string("control character ") + hex + " in an ASCII record");
  }
  void SkipBlanks() {
    while (line_ < line_end_ && (*line_ == ' ' || *line_ == '\t')) ++line_;
  }
  double AsciiValue(int size, char kind) {
    SkipBlanks();
    if (line_ >= line_end_) Fail("the record's line ends early");
    const char* b = line_;
    while (line_ < line_end_ && *line_ != ' ' && *line_ != '\t') ++line_;
    const std::string_view tok(b, static_cast<std::size_t>(line_ - b));
    const char* first = tok.data() + (tok.size() > 1 && tok[0] == '+' ? 1 : 0);
    if (kind == 'f') {
      double d = 0;
      if (size == 4) {
        float f = 0;
        const auto r = std::from_chars(first, line_, f);
        if (r.ec == std::errc::result_out_of_range) return std::numeric_limits<double>::infinity();
        if (r.ec != std::errc() || r.ptr != line_) Fail("'" + std::string(tok) + "' is not a number");
        return f;
      }
      const auto r = std::from_chars(first, line_, d);
      if (r.ec == std::errc::result_out_of_range) return std::numeric_limits<double>::infinity();
      if (r.ec != std::errc() || r.ptr != line_) Fail("'" + std::string(tok) + "' is not a number");
      return d;
    }
    long long i = 0;
    const auto r = std::from_chars(first, line_, i);
    if (r.ec != std::errc() || r.ptr != line_) Fail("'" + std::string(tok) + "' is not an integer");
    const int bits = 8 * size;
    const long long lo = kind == 'i' ? -(1LL << (bits - 1)) : 0;
    const long long hi = kind == 'i' ? (1LL << (bits - 1)) - 1 : (1LL << bits) - 1;
    if (i < lo || i > hi) Fail("'" + std::string(tok) + "' is outside its type's range");
    return static_cast<double>(i);
  }
  static double Decode(const unsigned char* b, int size, char kind) {
    switch (size) {
      case 1: return kind == 'i' ? static_cast<double>(static_cast<std::int8_t>(b[0])) : b[0];
      case 2: {
        std::uint16_t u;
        std::memcpy(&u, b, 2);
        return kind == 'i' ? static_cast<double>(static_cast<std::int16_t>(u)) : u;
      }
      case 4: {
        std::uint32_t u;
        std::memcpy(&u, b, 4);
        if (kind == 'f') {
          float f;
          std::memcpy(&f, b, 4);
          return f;
        }
        return kind == 'i' ? static_cast<double>(static_cast<std::int32_t>(u)) : u;
      }
      default: {
        double d;
        std::memcpy(&d, b, 8);
        return d;
      }
    }
  }

  const char* p_;
  const char* end_;
  Format format_;
  const fs::path& file_;
  const Element* element_ = nullptr;
  std::uint64_t record_ = 0;
  bool in_record_ = false;
  const char* line_ = nullptr;
  const char* line_end_ = nullptr;
};

// A colour channel in [0, 1] as assimp normalises it (PlyLoader.cpp NormalizeColorValue).
float ColorValue(double v, int size, char kind) {
  if (kind == 'f') return static_cast<float>(v);
  const long long i = static_cast<long long>(v);
  if (kind == 'u') {
    if (size == 1) return static_cast<float>(i) / 255.f;
    if (size == 2) return static_cast<float>(i) / 65535.f;
    return static_cast<float>(static_cast<std::uint32_t>(i)) / static_cast<float>(0xFFFFFFFFu);
  }
  if (size == 1) return static_cast<float>(i + 127) / 255.f;
  if (size == 2) return static_cast<float>(i + 32767) / 65535.f;
  return static_cast<float>(i) / 255.f + 0.5f;
}

// What the file's vertices carry, and their attributes as rows of `stride` floats:
// position, normal, then uv (2) and colour (4, with alpha) when present.
struct Vertices {
  bool normal = false, uv = false, color = false;
  int uv_at = 6, color_at = 6, stride = 6;
  std::vector<float> attr;
  float* Row(std::size_t i) { return attr.data() + i * static_cast<std::size_t>(stride); }
  const float* Row(std::size_t i) const { return attr.data() + i * static_cast<std::size_t>(stride); }
};

Vertices ReadVertices(const Element& e, Body& body) {
  Vertices v;
  body.SetElement(e);
  bool has[kRoleCount] = {};
  for (const Property& p : e.props)
    if (p.role >= 0) has[p.role] = true;
  if (!has[kX] || !has[kY] || !has[kZ]) body.Fail("vertices need properties x, y and z");
  v.normal = has[kNx] || has[kNy] || has[kNz];
  v.uv = has[kU] || has[kV];
  v.color = has[kRed] || has[kGreen] || has[kBlue] || has[kAlpha];
  v.uv_at = 6;
  v.color_at = 6 + (v.uv ? 2 : 0);
  v.stride = v.color_at + (v.color ? 4 : 0);
  int column[kRoleCount];
  for (int r = 0; r < kRoleCount; ++r) column[r] = r <= kNz ? r : -1;
  if (v.uv) column[kU] = v.uv_at, column[kV] = v.uv_at + 1;
  if (v.color) {
    for (int c = 0; c < 4; ++c) column[kRed + c] = v.color_at + c;
  }
  v.attr.assign(static_cast<std::size_t>(e.count) * v.stride, 0.f);
  for (std::uint64_t r = 0; r < e.count; ++r) {
    body.SetRecord(e, r);
    float* row = v.Row(r);
    if (v.color && !has[kAlpha]) row[v.color_at + 3] = 1.f;
    for (const Property& p : e.props) {
      const double len = p.list ? body.Value(p.count_size, p.count_kind) : 1;
      if (len < 0 || len > limits::kMaxMeshListLength) body.Fail("list '" + p.name + "' length outside 0..65535");
      const std::size_t n = static_cast<std::size_t>(len);
      for (std::size_t k = 0; k < n; ++k) {
        const double x = body.Value(p.size, p.kind);
        if (p.role < 0 || p.list) continue;
        const bool colour = p.role >= kRed && p.role <= kAlpha;
        const float f = colour ? ColorValue(x, p.size, p.kind) : static_cast<float>(x);
        if (!std::isfinite(f) && (p.role <= kZ || p.role >= kRed))
          body.Fail(p.name + " is not finite");
        if (column[p.role] >= 0) row[column[p.role]] = f;
      }
    }
    body.EndRecord();
  }
  return v;
}

using V3 = Eigen::Vector3f;
V3 Position(const Vertices& v, int i) { return Eigen::Map<const V3>(v.Row(static_cast<std::size_t>(i))); }

// assimp's split of a quad (TriangulateProcess.cpp): a fan from its concave corner, if any.
void AppendQuad(const Vertices& v, const int q[4], std::vector<Eigen::Vector3i>* tris) {
  V3 c[4];
  for (int i = 0; i < 4; ++i) c[i] = Position(v, q[i]);
  const int start = QuadSplitCorner(c);
  tris->emplace_back(q[start], q[(start + 1) % 4], q[(start + 2) % 4]);
  tris->emplace_back(q[start], q[(start + 2) % 4], q[(start + 3) % 4]);
}

std::vector<Eigen::Vector3i> ReadFaces(const Element& e, const Vertices& v, Body& body) {
  const std::uint64_t nv = v.attr.size() / static_cast<std::size_t>(v.stride);
  body.SetElement(e);
  bool have_indices = false;
  for (const Property& p : e.props) have_indices |= p.role == kIndices;
  if (!have_indices && e.count > 0) body.Fail("faces need a 'vertex_indices' list");
  std::vector<Eigen::Vector3i> tris;
  tris.reserve(static_cast<std::size_t>(e.count));
  std::vector<int> poly;
  for (std::uint64_t r = 0; r < e.count; ++r) {
    body.SetRecord(e, r);
    for (const Property& p : e.props) {
      const double len = p.list ? body.Value(p.count_size, p.count_kind) : 1;
      if (len < 0 || len > limits::kMaxMeshListLength) body.Fail("list '" + p.name + "' length outside 0..65535");
      const std::size_t n = static_cast<std::size_t>(len);
      if (p.role == kIndices && n < 3) body.Fail("a face of " + std::to_string(n) + " vertices (at least 3)");
      if (p.role == kIndices) poly.clear();
      for (std::size_t k = 0; k < n; ++k) {
        const double x = body.Value(p.size, p.kind);
        if (p.role != kIndices) continue;
        if (!(x >= 0 && x < static_cast<double>(nv)))
          body.Fail("vertex index " + std::to_string(static_cast<long long>(x)) + " outside 0.." +
                    std::to_string(nv) + " (the header's vertex count)");
        poly.push_back(static_cast<int>(x));
      }
      if (p.role != kIndices) continue;
      if (n == 4) {
        AppendQuad(v, poly.data(), &tris);
      } else {
        for (std::size_t k = 1; k + 1 < n; ++k) tris.emplace_back(poly[0], poly[k], poly[k + 1]);
      }
    }
    body.EndRecord();
  }
  return tris;
}

// assimp's generated normals for a file without them (GenVertexNormalsProcess.cpp, default
// 175 degree limit): each vertex gets the unit normal of the last triangle using it, then
// vertices at one position get the normalised sum of theirs.
void GenerateNormals(const std::vector<Eigen::Vector3i>& tris, Vertices* v) {
  const std::size_t n = v->attr.size() / static_cast<std::size_t>(v->stride);
  auto normalize_safe = [](V3 a) {
    const float len = std::sqrt(a.x() * a.x() + a.y() * a.y() + a.z() * a.z());
    if (len > 0.f) a *= 1.f / len;
    return a;
  };
  std::vector<V3> face_normal(n, V3::Zero());
  for (const Eigen::Vector3i& t : tris) {
    const V3 p0 = Position(*v, t[0]);
    const V3 a = Position(*v, t[1]) - p0, b = Position(*v, t[2]) - p0;
    const V3 c(a.y() * b.z() - a.z() * b.y(), a.z() * b.x() - a.x() * b.z(), a.x() * b.y() - a.y() * b.x());
    const V3 nn = normalize_safe(c);
    for (int k = 0; k < 3; ++k) face_normal[static_cast<std::size_t>(t[k])] = nn;
  }
  // Vertices at one position: sort indices by position, sum each run in index order.
  std::vector<int> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = static_cast<int>(i);
  auto less = [&](int a, int b) {
    const float* pa = v->Row(static_cast<std::size_t>(a));
    const float* pb = v->Row(static_cast<std::size_t>(b));
    for (int k = 0; k < 3; ++k)
      if (pa[k] != pb[k]) return pa[k] < pb[k];
    return a < b;
  };
  std::sort(order.begin(), order.end(), less);
  for (std::size_t b = 0; b < n;) {
    std::size_t e = b + 1;
    while (e < n && Position(*v, order[e]) == Position(*v, order[b])) ++e;
    V3 sum = V3::Zero();
    for (std::size_t k = b; k < e; ++k) sum += face_normal[static_cast<std::size_t>(order[k])];
    const V3 nn = normalize_safe(sum);
    for (std::size_t k = b; k < e; ++k) Eigen::Map<V3>(v->Row(static_cast<std::size_t>(order[k])) + 3) = nn;
    b = e;
  }
}

// The mesh of the vertices the triangles use, in file order, joined as assimp's
// JoinIdenticalVertices joins them (JoinVertices), positions times `scale`.
Mesh JoinedMesh(const Vertices& v, std::vector<Eigen::Vector3i> tris, double scale) {
  const std::size_t n = v.attr.size() / static_cast<std::size_t>(v.stride);
  const std::size_t stride = static_cast<std::size_t>(v.stride);
  std::vector<char> used(n, 0);
  for (const auto& t : tris)
    for (int k = 0; k < 3; ++k) used[static_cast<std::size_t>(t[k])] = 1;
  std::vector<VertexChannel> ch = {{v.attr.data(), 3, stride}, {v.attr.data() + 3, 3, stride}};
  if (v.uv) ch.push_back({v.attr.data() + v.uv_at, 2, stride});
  if (v.color) ch.push_back({v.attr.data() + v.color_at, 4, stride});
  const JoinedVertices j = JoinVertices(ch, used);
  Mesh m;
  const std::size_t count = j.first.size();
  m.positions.reserve(count);
  m.normals.reserve(count);
  if (v.uv) m.uvs.reserve(count);
  if (v.color) m.colors.reserve(count);
  const float s = static_cast<float>(scale);
  for (const unsigned i : j.first) {
    const float* row = v.Row(i);
    m.positions.push_back(V3(row[0], row[1], row[2]) * s);
    const V3 nn(row[3], row[4], row[5]);
    m.normals.push_back(scale < 0 ? V3(-nn) : nn);
    if (v.uv) m.uvs.emplace_back(row[v.uv_at], row[v.uv_at + 1]);
    if (v.color) {
      m.colors.push_back(V3(row[v.color_at], row[v.color_at + 1], row[v.color_at + 2]).cwiseMax(0.f).cwiseMin(1.f));
    }
  }
  for (auto& t : tris)
    for (int k = 0; k < 3; ++k) t[k] = j.remap[static_cast<std::size_t>(t[k])];
  m.triangles = std::move(tris);
  return m;
}

std::string ReadWholeFile(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) Fail(file, "cannot open for reading");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size <= 0) Fail(file, "PLY file is empty");
  std::string data(static_cast<std::size_t>(size), '\0');
  in.seekg(0);
  if (!in.read(data.data(), size)) Fail(file, "cannot read the file");
  return data;
}

}  // namespace

int QuadSplitCorner(const Eigen::Vector3f q[4]) {
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3f c = q[i];
    Eigen::Vector3f left = q[(i + 3) % 4] - c;
    Eigen::Vector3f diag = q[(i + 2) % 4] - c;
    Eigen::Vector3f right = q[(i + 1) % 4] - c;
    left /= std::sqrt(left.x() * left.x() + left.y() * left.y() + left.z() * left.z());
    diag /= std::sqrt(diag.x() * diag.x() + diag.y() * diag.y() + diag.z() * diag.z());
    right /= std::sqrt(right.x() * right.x() + right.y() * right.y() + right.z() * right.z());
    const float angle = std::acos(left.x() * diag.x() + left.y() * diag.y() + left.z() * diag.z()) +
                        std::acos(right.x() * diag.x() + right.y() * diag.y() + right.z() * diag.z());
    if (angle > static_cast<float>(M_PI)) return i;
  }
  return 0;
}

Mesh LoadPly(const fs::path& file, double scale) {
  const std::string data = ReadWholeFile(file);
  const Header h = HeaderParser(data, file).Parse();
  Body body(data, h.body_offset, h.format, file);
  Vertices v;
  std::vector<Eigen::Vector3i> tris;
  bool have_vertex = false;
  for (const Element& e : h.elements) {
    if (e.name == "vertex") {
      if (e.count == 0) Fail(file, "PLY has no vertices");
      v = ReadVertices(e, body);
      have_vertex = true;
    } else if (e.name == "face") {
      if (!have_vertex && e.count > 0) Fail(file, "PLY faces come before the vertices");
      std::vector<Eigen::Vector3i> t = ReadFaces(e, v, body);
      tris.insert(tris.end(), t.begin(), t.end());
    } else if (!e.props.empty()) {
      body.SetElement(e);
      for (std::uint64_t r = 0; r < e.count; ++r) {  // other elements: checked and skipped
        body.SetRecord(e, r);
        for (const Property& p : e.props) {
          const double len = p.list ? body.Value(p.count_size, p.count_kind) : 1;
          if (len < 0 || len > limits::kMaxMeshListLength) body.Fail("list '" + p.name + "' length outside 0..65535");
          for (std::size_t k = 0; k < static_cast<std::size_t>(len); ++k) body.Value(p.size, p.kind);
        }
        body.EndRecord();
      }
    }
  }
  if (!have_vertex) Fail(file, "PLY has no vertices");
  if (tris.empty()) Fail(file, "mesh has no triangles");
  if (!v.normal) GenerateNormals(tris, &v);
  Mesh m = JoinedMesh(v, std::move(tris), scale);
  Material mat;
  mat.base_color.setOnes();  // assimp's PLY material: diffuse white
  if (!h.texture_file.empty()) mat.texture = std::make_shared<Texture>(LoadTexture(TextureBeside(file, h.texture_file, "")));
  m.materials.push_back(mat);
  RepairNormals(&m);
  return m;
}

}  // namespace models_internal
}  // namespace testbed
