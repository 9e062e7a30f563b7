// A structural check of PLY files before assimp reads them (see model_io_internal.h).
// assimp 5.2 reads past the end of a truncated binary body (a segfault), aborts in its
// triangulation on face indices past the vertex count, and loads a body shorter than its
// header silently as fewer vertices. This walks the header and every record once,
// streaming, and names the first problem: header line, element, record.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "models/model_io_internal.h"

namespace testbed {
namespace models_internal {
namespace {

namespace fs = std::filesystem;

// Limits checked before any work (documented in assets/models/README.md).
constexpr std::uint64_t kMaxElementCount = 200'000'000;
constexpr std::uint64_t kMaxListLength = 65535;
constexpr int kMaxHeaderLines = 100000;

enum class Format { kAscii, kBinaryLittle, kBinaryBig };

struct Property {
  std::string name;
  int size = 0;        // bytes of a value (binary)
  char kind = 'f';     // 'i' signed, 'u' unsigned, 'f' floating point
  bool list = false;
  int count_size = 0;  // list: bytes of the length
  char count_kind = 'u';
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> props;
};

struct Header {
  Format format = Format::kAscii;
  std::vector<Element> elements;
};

// Size and kind of a PLY scalar type name; false when unknown.
bool ScalarType(const std::string& t, int* size, char* kind) {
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

Property ParseProperty(std::istringstream& ls, const fs::path& file, int line_no) {
  auto fail = [&](const std::string& what) {
    Fail(file, "PLY header line " + std::to_string(line_no) + ": " + what);
  };
  Property p;
  std::string t;
  ls >> t;
  if (t == "list") {
    std::string ct, it;
    ls >> ct >> it >> p.name;
    p.list = true;
    if (!ScalarType(ct, &p.count_size, &p.count_kind) || p.count_kind == 'f')
      fail("list length type '" + ct + "' is not an integer type");
    if (!ScalarType(it, &p.size, &p.kind)) fail("unknown property type '" + it + "'");
  } else {
    ls >> p.name;
    if (!ScalarType(t, &p.size, &p.kind)) fail("unknown property type '" + t + "'");
  }
  if (p.name.empty()) fail("property without a name");
  std::string extra;
  if (ls >> extra) fail("unexpected '" + extra + "' after property '" + p.name + "'");
  return p;
}

// Reads the header; leaves `in` at the first body byte.
Header ParseHeader(std::istream& in, const fs::path& file) {
  Header h;
  std::string line;
  int line_no = 0;
  bool have_format = false;
  auto fail = [&](const std::string& what) {
    Fail(file, "PLY header line " + std::to_string(line_no) + ": " + what);
  };
  while (true) {
    if (!std::getline(in, line)) fail("the file ends before end_header");
    if (++line_no > kMaxHeaderLines) fail("more than 100000 header lines");
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (line_no == 1) {
      if (key != "ply") fail("expected 'ply', got '" + line.substr(0, 40) + "'");
      continue;
    }
    if (key == "end_header") break;
    if (key.empty() || key == "comment" || key == "obj_info") continue;
    if (key == "format") {
      std::string f;
      ls >> f;
      if (f == "ascii") h.format = Format::kAscii;
      else if (f == "binary_little_endian") h.format = Format::kBinaryLittle;
      else if (f == "binary_big_endian") h.format = Format::kBinaryBig;
      else fail("unknown format '" + f + "'");
      have_format = true;
    } else if (key == "element") {
      Element e;
      std::string count;
      ls >> e.name >> count;
      if (e.name.empty() || count.empty() || count.find_first_not_of("0123456789") != std::string::npos)
        fail("expected 'element NAME COUNT', got '" + line.substr(0, 60) + "'");
      if (count.size() > 12 || std::stoull(count) > kMaxElementCount)
        fail("element '" + e.name + "' count " + count + " above the limit of 200000000");
      e.count = std::stoull(count);
      h.elements.push_back(e);
    } else if (key == "property") {
      if (h.elements.empty()) fail("property before any element");
      Element& e = h.elements.back();
      e.props.push_back(ParseProperty(ls, file, line_no));
      for (std::size_t k = 0; k + 1 < e.props.size(); ++k)
        if (e.props[k].name == e.props.back().name)
          fail("element '" + e.name + "' has property '" + e.props.back().name + "' twice");
    } else {
      fail("unknown header keyword '" + key + "'");
    }
  }
  if (!have_format) Fail(file, "PLY header has no format line");
  return h;
}

// The body as a stream of values, binary or ASCII; fails naming the record on truncation.
class BodyReader {
 public:
  BodyReader(std::istream& in, Format format) : in_(in), format_(format) {}

  // ASCII: the record's line (every record is one line, as assimp reads it); false at
  // the end of the file. Binary: always true.
  bool BeginRecord() {
    if (format_ != Format::kAscii) return true;
    std::string line;
    do {
      if (!std::getline(in_, line)) return false;
    } while (line.find_first_not_of(" \t\r") == std::string::npos);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    // assimp splits ASCII records at spaces and tabs only: any other control character
    // (a form feed, a NUL) would shift its values against ours.
    control_ = 0;
    for (unsigned char c : line)
      if (c < 0x20 && c != '\t') control_ = c ? c : 0x100;
    line_.clear();
    line_.str(line);
    return true;
  }
  // ASCII: the control character (0x100 for NUL) on the record's line, 0 when none.
  int control() const { return control_; }
  // ASCII: true when the record's line holds no value beyond the header's properties.
  bool EndRecord() {
    if (format_ != Format::kAscii) return true;
    std::string extra;
    return !(line_ >> extra);
  }

  // Next value of a property type; false at the end of the file (ASCII: of the line).
  bool Next(int size, char kind, double* v) {
    if (format_ == Format::kAscii) {
      if (!(line_ >> token_)) return false;
      char* end = nullptr;
      *v = std::strtod(token_.c_str(), &end);
      bad_ = end == token_.c_str() || *end != '\0';
      return true;
    }
    std::array<unsigned char, 8> b{};
    if (!in_.read(reinterpret_cast<char*>(b.data()), size)) return false;
    if (format_ == Format::kBinaryBig) std::reverse(b.begin(), b.begin() + size);
    *v = Decode(b.data(), size, kind);
    return true;
  }
  bool ascii() const { return format_ == Format::kAscii; }
  // The last ASCII value was not a number (its text: token()).
  bool bad() const { return bad_; }
  const std::string& token() const { return token_; }

 private:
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
  std::istream& in_;
  Format format_;
  std::istringstream line_;
  int control_ = 0;
  std::string token_;
  bool bad_ = false;
};

void CheckElement(const Element& e, std::uint64_t vertex_count, BodyReader& body, const fs::path& file) {
  const bool is_face = e.name == "face";
  const bool is_vertex = e.name == "vertex";
  for (std::uint64_t r = 0; r < e.count; ++r) {
    auto where = [&] {
      return "PLY element '" + e.name + "' record " + std::to_string(r) + " of " + std::to_string(e.count);
    };
    const char* ends = body.ascii() ? ": the record's line ends early" : ": the file ends (truncated)";
    if (!body.BeginRecord()) Fail(file, where() + ": the file ends (truncated)");
    if (body.control()) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02X", body.control() & 0xFF);
      Fail(file, where() + ": control character " + hex + " in an ASCII record");
    }
    for (const Property& p : e.props) {
      double v = 0;
      std::uint64_t n = 1;
      if (p.list) {
        if (!body.Next(p.count_size, p.count_kind, &v)) Fail(file, where() + ends);
        if (!(v >= 0 && v <= kMaxListLength) || v != std::floor(v))
          Fail(file, where() + ": list '" + p.name + "' length " + std::to_string(v) + " outside 0..65535");
        n = static_cast<std::uint64_t>(v);
      }
      const bool indices = is_face && (p.name == "vertex_indices" || p.name == "vertex_index");
      if (indices && n < 3) Fail(file, where() + ": a face of " + std::to_string(n) + " vertices (at least 3)");
      const bool position = is_vertex && (p.name == "x" || p.name == "y" || p.name == "z");
      for (std::uint64_t k = 0; k < n; ++k) {
        if (!body.Next(p.size, p.kind, &v)) Fail(file, where() + ends);
        if (body.bad()) Fail(file, where() + ": '" + body.token() + "' is not a number");
        if (indices && !(v >= 0 && v < static_cast<double>(vertex_count)))
          Fail(file, where() + ": vertex index " + std::to_string(static_cast<long long>(v)) +
                         " outside 0.." + std::to_string(vertex_count) + " (the header's vertex count)");
        if (position && !std::isfinite(v)) Fail(file, where() + ": " + p.name + " is not finite");
      }
    }
    if (!body.EndRecord()) Fail(file, where() + ": more values on its line than the header's properties");
  }
}

}  // namespace

void CheckPlyFile(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) Fail(file, "cannot open for reading");
  const Header h = ParseHeader(in, file);
  std::uint64_t vertex_count = 0;
  bool have_vertex = false;
  for (const Element& e : h.elements) {
    if (e.name == "vertex") {
      vertex_count = e.count;
      have_vertex = true;
    }
  }
  if (!have_vertex || vertex_count == 0) Fail(file, "PLY has no vertices");
  BodyReader body(in, h.format);
  for (const Element& e : h.elements) CheckElement(e, vertex_count, body, file);
}

}  // namespace models_internal
}  // namespace testbed
