// BOP results files (eval/results_io.h).
#include "eval/results_io.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string_view>

namespace testbed {
namespace {

std::string ReadText(const std::filesystem::path& file) {
  std::ifstream f(file, std::ios::binary | std::ios::ate);
  if (!f) throw ResultsError(file.string() + ": cannot open for reading");
  const std::streamoff size = f.tellg();
  std::string text(static_cast<std::size_t>(std::max<std::streamoff>(size, 0)), '\0');
  f.seekg(0);
  if (size < 0 || !f.read(text.data(), size)) throw ResultsError(file.string() + ": cannot read");
  return text;
}

void WriteText(const std::string& text, const std::filesystem::path& file) {
  std::ofstream f(file, std::ios::binary | std::ios::trunc);
  if (!f) throw ResultsError(file.string() + ": cannot open for writing");
  f << text;
  f.close();
  if (!f) throw ResultsError(file.string() + ": write failed");
}

std::string Num(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

}  // namespace

// ------------------------------------------------------------------------- pose CSV

namespace {

std::string_view TrimView(std::string_view s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string_view::npos) return {};
  return s.substr(b, s.find_last_not_of(" \t") - b + 1);
}

bool ParseDoubleView(std::string_view tok, double* out) {
  const char* b = tok.data();
  const char* e = b + tok.size();
  if (b != e && *b == '+') ++b;
  if (b == e) return false;
  const auto r = std::from_chars(b, e, *out);
  return r.ec == std::errc() && r.ptr == e && std::isfinite(*out);
}

// One row of the pose CSV, parsed in place (no allocation unless it is an error).
class PoseRowParser {
 public:
  PoseRowParser(const std::string& source, int line_no) : source_(source), line_no_(line_no) {}

  [[noreturn]] void Fail(const std::string& what) const {
    throw ResultsError(source_ + ":" + std::to_string(line_no_) + ": " + what);
  }

  PoseEstimate Parse(std::string_view line) const {
    std::string_view f[7];
    std::size_t n = 0, start = 0;
    while (true) {
      const std::size_t c = line.find(',', start);
      if (n < 7) f[n] = TrimView(line.substr(start, c == std::string_view::npos ? std::string_view::npos : c - start));
      ++n;
      if (c == std::string_view::npos) break;
      start = c + 1;
    }
    if (n != 7) {
      Fail("expected 7 comma-separated fields (" + std::string(kPoseResultsHeader) + "), got " + std::to_string(n));
    }
    PoseEstimate e;
    const char* int_names[3] = {"scene_id", "im_id", "obj_id"};
    int* int_dst[3] = {&e.scene_id, &e.im_id, &e.obj_id};
    for (int k = 0; k < 3; ++k) {
      long long v = 0;
      if (!ParseIntView(f[k], &v) || v < 0 || v > std::numeric_limits<int>::max()) {
        Fail(std::string("field ") + int_names[k] + ": expected a non-negative integer, got '" + std::string(f[k]) +
             "'");
      }
      *int_dst[k] = static_cast<int>(v);
    }
    if (!ParseDoubleView(f[3], &e.score)) Fail("field score: expected a finite number, got '" + std::string(f[3]) + "'");
    double r[9], t[3];
    Numbers(f[4], "R", 9, r);
    Numbers(f[5], "t", 3, t);
    Eigen::Matrix3d R;
    R << r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8];
    const double ortho = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    const double det = R.determinant();
    if (!(ortho <= 1e-3) || !(det > 0)) {
      std::ostringstream os;
      os << "field R: not a rotation matrix (max |R^T R - I| = " << ortho << ", det = " << det << ")";
      Fail(os.str());
    }
    if (f[6].empty()) Fail("field time: expected a number (seconds, -1 = unknown), got ''");
    if (!ParseDoubleView(f[6], &e.time_s)) {
      Fail("field time: expected a number (seconds, -1 = unknown), got '" + std::string(f[6]) + "'");
    }
    e.cam_from_obj.linear() = R;
    e.cam_from_obj.translation() = Eigen::Vector3d(t[0], t[1], t[2]) * 0.001;
    return e;
  }

 private:
  static bool ParseIntView(std::string_view tok, long long* out) {
    const char* b = tok.data();
    const char* e = b + tok.size();
    if (b != e && *b == '+') ++b;
    if (b == e) return false;
    const auto r = std::from_chars(b, e, *out);
    return r.ec == std::errc() && r.ptr == e;
  }

  // Exactly n whitespace-separated finite numbers of `field` into out.
  void Numbers(std::string_view field, const char* name, std::size_t n, double* out) const {
    std::size_t count = 0, p = 0;
    std::string_view toks[9];
    while (true) {
      p = field.find_first_not_of(" \t\v\f\r\n", p);
      if (p == std::string_view::npos) break;
      std::size_t q = field.find_first_of(" \t\v\f\r\n", p);
      if (q == std::string_view::npos) q = field.size();
      if (count < n) toks[count] = field.substr(p, q - p);
      ++count;
      p = q;
    }
    if (count != n) {
      Fail(std::string("field ") + name + ": expected " + std::to_string(n) + " numbers, got " + std::to_string(count));
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (!ParseDoubleView(toks[i], &out[i])) {
        Fail(std::string("field ") + name + ": value " + std::to_string(i + 1) + " '" + std::string(toks[i]) +
             "' is not a finite number");
      }
    }
  }

  const std::string& source_;
  int line_no_;
};

}  // namespace

std::vector<PoseEstimate> ParsePoseResults(const std::string& text, const std::string& source) {
  std::vector<PoseEstimate> out;
  out.reserve(static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')));
  const std::string_view all(text);
  int line_no = 0;
  bool header_seen = false;
  std::size_t pos = 0;
  while (pos < all.size()) {
    std::size_t nl = all.find('\n', pos);
    if (nl == std::string_view::npos) nl = all.size();
    std::string_view line = all.substr(pos, nl - pos);
    pos = nl + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line_no == 1) {
      std::string_view l = line;
      if (l.size() >= 3 && l.compare(0, 3, "\xEF\xBB\xBF") == 0) l.remove_prefix(3);  // UTF-8 BOM
      if (TrimView(l) != kPoseResultsHeader) {
        PoseRowParser(source, line_no)
            .Fail(std::string("missing header: expected '") + kPoseResultsHeader + "', got '" + std::string(l) + "'");
      }
      header_seen = true;
      continue;
    }
    if (TrimView(line).empty()) continue;
    out.push_back(PoseRowParser(source, line_no).Parse(line));
  }
  if (!header_seen) {
    PoseRowParser(source, 1).Fail(std::string("missing header: expected '") + kPoseResultsHeader + "', the file is empty");
  }
  return out;
}

std::vector<PoseEstimate> ReadPoseResults(const std::filesystem::path& file) {
  return ParsePoseResults(ReadText(file), file.string());
}

std::string FormatPoseResults(const std::vector<PoseEstimate>& estimates) {
  std::string s = std::string(kPoseResultsHeader) + "\n";
  for (const PoseEstimate& e : estimates) {
    s += std::to_string(e.scene_id) + "," + std::to_string(e.im_id) + "," +
         std::to_string(e.obj_id) + "," + Num(e.score) + ",";
    const Eigen::Matrix3d R = e.cam_from_obj.linear();
    for (int i = 0; i < 9; ++i) s += (i ? " " : "") + Num(R(i / 3, i % 3));
    s += ",";
    const Eigen::Vector3d t = e.cam_from_obj.translation() * 1000.0;
    for (int i = 0; i < 3; ++i) s += (i ? " " : "") + Num(t[i]);
    s += "," + Num(e.time_s < 0 ? -1.0 : e.time_s) + "\n";
  }
  return s;
}

void WritePoseResults(const std::vector<PoseEstimate>& estimates, const std::filesystem::path& file) {
  WriteText(FormatPoseResults(estimates), file);
}

// ----------------------------------------------------------------- 2D detections

std::vector<int> DecodeCocoRleString(const std::string& s) {
  std::vector<long long> cnts;
  std::size_t p = 0;
  while (p < s.size()) {
    long long x = 0;
    int k = 0;
    bool more = true;
    while (more) {
      if (p >= s.size()) throw std::invalid_argument("truncated compressed RLE string");
      const int c = static_cast<int>(static_cast<unsigned char>(s[p])) - 48;
      if (c < 0 || c > 63) throw std::invalid_argument("invalid character in compressed RLE string");
      x |= static_cast<long long>(c & 0x1f) << (5 * k);
      more = (c & 0x20) != 0;
      ++p;
      ++k;
      if (!more && (c & 0x10)) x |= -(1LL << (5 * k));
      if (k > 12) throw std::invalid_argument("run too long in compressed RLE string");
    }
    if (cnts.size() > 2) x += cnts[cnts.size() - 2];
    cnts.push_back(x);
  }
  std::vector<int> out;
  out.reserve(cnts.size());
  for (long long c : cnts) {
    if (c < 0 || c > std::numeric_limits<int>::max()) {
      throw std::invalid_argument("negative run in compressed RLE string");
    }
    out.push_back(static_cast<int>(c));
  }
  return out;
}

std::vector<Detection2d> ParseDetections2d(const std::string& text, const std::string& source) {
  using nlohmann::json;
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    throw ResultsError(source + ": invalid JSON: " + e.what());
  }
  if (!j.is_array()) throw ResultsError(source + ": expected a JSON list of detections");
  std::vector<Detection2d> out;
  for (std::size_t i = 0; i < j.size(); ++i) {
    const json& o = j[i];
    const std::string at = source + ": [" + std::to_string(i) + "]";
    if (!o.is_object()) throw ResultsError(at + ": expected an object");
    auto field = [&](const char* name) -> const json& {
      if (!o.contains(name)) throw ResultsError(at + "." + name + ": missing");
      return o[name];
    };
    auto integer = [&](const char* name) {
      const json& v = field(name);
      if (!v.is_number_integer() || v.get<long long>() < 0 ||
          v.get<long long>() > std::numeric_limits<int>::max()) {
        throw ResultsError(at + "." + name + ": expected a non-negative integer, got " + v.dump());
      }
      return static_cast<int>(v.get<long long>());
    };
    auto number = [&](const json& v, const std::string& name) {
      if (!v.is_number() || !std::isfinite(v.get<double>())) {
        throw ResultsError(at + "." + name + ": expected a finite number, got " + v.dump());
      }
      return v.get<double>();
    };
    Detection2d d;
    d.scene_id = integer("scene_id");
    d.image_id = integer("image_id");
    d.category_id = integer("category_id");
    d.score = number(field("score"), "score");
    const json& bb = field("bbox");
    if (!bb.is_array() || bb.size() != 4) {
      throw ResultsError(at + ".bbox: expected 4 numbers [x, y, w, h], got " + bb.dump());
    }
    for (int k = 0; k < 4; ++k) d.bbox[k] = number(bb[k], "bbox[" + std::to_string(k) + "]");
    if (d.bbox[2] < 0 || d.bbox[3] < 0) throw ResultsError(at + ".bbox: width and height must be >= 0");
    if (o.contains("time")) d.time_s = number(o["time"], "time");
    if (o.contains("segmentation") && !o["segmentation"].is_null()) {
      const json& sg = o["segmentation"];
      if (!sg.is_object() || !sg.contains("counts") || !sg.contains("size")) {
        throw ResultsError(at + ".segmentation: expected an RLE object {counts, size}");
      }
      const json& size = sg["size"];
      if (!size.is_array() || size.size() != 2 || !size[0].is_number_integer() ||
          !size[1].is_number_integer() || size[0].get<long long>() < 0 || size[1].get<long long>() < 0) {
        throw ResultsError(at + ".segmentation.size: expected [height, width], got " + size.dump());
      }
      d.segmentation.height = size[0].get<int>();
      d.segmentation.width = size[1].get<int>();
      const json& counts = sg["counts"];
      if (counts.is_string()) {
        try {
          d.segmentation.counts = DecodeCocoRleString(counts.get<std::string>());
        } catch (const std::invalid_argument& e) {
          throw ResultsError(at + ".segmentation.counts: " + e.what());
        }
      } else if (counts.is_array()) {
        for (std::size_t k = 0; k < counts.size(); ++k) {
          if (!counts[k].is_number_integer() || counts[k].get<long long>() < 0) {
            throw ResultsError(at + ".segmentation.counts[" + std::to_string(k) +
                               "]: expected a non-negative integer, got " + counts[k].dump());
          }
          d.segmentation.counts.push_back(counts[k].get<int>());
        }
      } else {
        throw ResultsError(at + ".segmentation.counts: expected a list or a compressed string");
      }
      long long total = 0;
      for (int c : d.segmentation.counts) total += c;
      if (total != static_cast<long long>(d.segmentation.height) * d.segmentation.width) {
        throw ResultsError(at + ".segmentation: runs sum to " + std::to_string(total) +
                           ", expected height x width = " +
                           std::to_string(static_cast<long long>(d.segmentation.height) *
                                          d.segmentation.width));
      }
      d.has_segmentation = true;
    }
    out.push_back(std::move(d));
  }
  return out;
}

std::vector<Detection2d> ReadDetections2d(const std::filesystem::path& file) {
  return ParseDetections2d(ReadText(file), file.string());
}

std::string FormatDetections2d(const std::vector<Detection2d>& detections) {
  // Written by hand (one detection per line, fixed key order) so numbers use the
  // shortest round-trip form and the output is byte-stable.
  std::string s = "[";
  for (std::size_t i = 0; i < detections.size(); ++i) {
    const Detection2d& d = detections[i];
    s += i ? ",\n " : "\n ";
    s += "{\"scene_id\": " + std::to_string(d.scene_id) + ", \"image_id\": " +
         std::to_string(d.image_id) + ", \"category_id\": " + std::to_string(d.category_id) +
         ", \"score\": " + Num(d.score) + ", \"bbox\": [";
    for (int k = 0; k < 4; ++k) s += (k ? ", " : "") + Num(d.bbox[k]);
    s += "]";
    if (d.has_segmentation) {
      s += ", \"segmentation\": {\"counts\": [";
      for (std::size_t k = 0; k < d.segmentation.counts.size(); ++k) {
        s += (k ? ", " : "") + std::to_string(d.segmentation.counts[k]);
      }
      s += "], \"size\": [" + std::to_string(d.segmentation.height) + ", " +
           std::to_string(d.segmentation.width) + "]}";
    }
    s += ", \"time\": " + Num(d.time_s < 0 ? -1.0 : d.time_s) + "}";
  }
  s += detections.empty() ? "]\n" : "\n]\n";
  return s;
}

void WriteDetections2d(const std::vector<Detection2d>& detections, const std::filesystem::path& file) {
  WriteText(FormatDetections2d(detections), file);
}

}  // namespace testbed
