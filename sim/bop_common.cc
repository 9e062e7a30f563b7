// Shared by the BOP writer and reader (sim/bop_common.h) and the COCO RLE (sim/bop_dataset.h).
#include "sim/bop_common.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <system_error>

#include <opencv2/core.hpp>

#include "sim/bop_dataset.h"

namespace testbed {
namespace bop_internal {

namespace {
void DumpCompact(const BopJson& j, std::string& out) {
  switch (j.type()) {
    case BopJson::value_t::object: {
      out += '{';
      bool first = true;
      for (auto it = j.begin(); it != j.end(); ++it) {
        if (!first) out += ", ";
        first = false;
        out += BopJson(it.key()).dump();
        out += ": ";
        DumpCompact(it.value(), out);
      }
      out += '}';
      break;
    }
    case BopJson::value_t::array: {
      out += '[';
      bool first = true;
      for (const BopJson& e : j) {
        if (!first) out += ", ";
        first = false;
        DumpCompact(e, out);
      }
      out += ']';
      break;
    }
    default:
      out += j.dump();
  }
}

}  // namespace

std::string Compact(const BopJson& j) {
  std::string s;
  DumpCompact(j, s);
  return s;
}

std::string FormatTopDict(const std::vector<std::pair<std::string, BopJson>>& entries) {
  std::string s = "{\n";
  for (std::size_t i = 0; i < entries.size(); ++i) {
    s += "  " + BopJson(entries[i].first).dump() + ": " + Compact(entries[i].second);
    if (i + 1 < entries.size()) s += ',';
    s += '\n';
  }
  s += "}\n";
  return s;
}

std::string FormatTopList(const std::vector<BopJson>& entries) {
  std::string s = "[\n";
  for (std::size_t i = 0; i < entries.size(); ++i) {
    s += "  " + Compact(entries[i]);
    if (i + 1 < entries.size()) s += ',';
    s += '\n';
  }
  s += "]\n";
  return s;
}

std::string FormatCoco(const BopJson& coco) {
  std::string s = "{\n";
  std::size_t i = 0;
  for (auto it = coco.begin(); it != coco.end(); ++it, ++i) {
    s += "  " + BopJson(it.key()).dump() + ": ";
    const BopJson& v = it.value();
    if (v.is_array() && !v.empty()) {
      s += "[\n";
      for (std::size_t k = 0; k < v.size(); ++k) {
        s += "    " + Compact(v[k]);
        if (k + 1 < v.size()) s += ',';
        s += '\n';
      }
      s += "  ]";
    } else {
      s += Compact(v);
    }
    if (i + 1 < coco.size()) s += ',';
    s += '\n';
  }
  s += "}\n";
  return s;
}

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw std::runtime_error(path.string() + ": cannot open for writing");
  f.write(text.data(), static_cast<std::streamsize>(text.size()));
  f.close();
  if (!f) throw std::runtime_error(path.string() + ": write failed");
}

void WriteTextAtomic(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp";
  WriteText(tmp, text);
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw std::runtime_error(path.string() + ": rename failed: " + ec.message());
}

std::string Im6(int id) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%06d", id);
  return buf;
}

BopJson RowMajor(const Eigen::Matrix3d& m) {
  BopJson a = BopJson::array();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) a.push_back(m(r, c));
  return a;
}

BopJson Vec(const Eigen::Vector3d& v) { return BopJson::array({v.x(), v.y(), v.z()}); }

BopJson Box(const std::array<int, 4>& b) { return BopJson::array({b[0], b[1], b[2], b[3]}); }

Json LoadBopJson(const fs::path& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path.string() + ": cannot open");
  const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  return ParseJsonText(text, path.string());
}

const Json& ObjectOf(const JsonCursor& c) {
  if (!c.IsObject()) c.Fail("must be an object, got " + JsonTypeName(*c.value));
  return *c.value;
}

bool IsDigits(const std::string& s) {
  return !s.empty() &&
         std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

int ParseIdKey(const JsonCursor& parent, const std::string& key) {
  const bool ok = IsDigits(key) && key.size() <= 9 && (key.size() == 1 || key[0] != '0');
  if (!ok) {
    throw JsonError(parent.source, parent.path + "/" + EscapePointerToken(key),
                    "key must be a plain non-negative integer id (\"0\", \"1\", ...)");
  }
  return std::stoi(key);
}

std::vector<int> ModelIdsOnDisk(const fs::path& root) {
  const fs::path p = root / "models" / "models_info.json";
  std::vector<int> ids;
  if (!fs::exists(p)) return ids;
  const Json j = LoadBopJson(p);
  const JsonCursor c{&j, p.string(), ""};
  for (auto it = ObjectOf(c).begin(); it != j.end(); ++it) ids.push_back(ParseIdKey(c, it.key()));
  std::sort(ids.begin(), ids.end());
  return ids;
}

}  // namespace bop_internal

// ------------------------------------------------------------------ RLE

namespace {

// First index in [i, n) whose byte is non-zero (n if none), 8 bytes at a time.
std::size_t FindNonZeroByte(const std::uint8_t* p, std::size_t i, std::size_t n) {
  for (; i + 8 <= n; i += 8) {
    std::uint64_t v;
    std::memcpy(&v, p + i, 8);
    if (v != 0) break;
  }
  while (i < n && p[i] == 0) ++i;
  return i;
}

// First index in [i, n) whose byte is zero (n if none), 8 bytes at a time.
std::size_t FindZeroByte(const std::uint8_t* p, std::size_t i, std::size_t n) {
  constexpr std::uint64_t kOnes = 0x0101010101010101ull, kHighs = 0x8080808080808080ull;
  for (; i + 8 <= n; i += 8) {
    std::uint64_t v;
    std::memcpy(&v, p + i, 8);
    if (((v - kOnes) & ~v & kHighs) != 0) break;  // some byte of v is zero
  }
  while (i < n && p[i] != 0) ++i;
  return i;
}

}  // namespace

CocoRle EncodeRle(const cv::Mat& mask) {
  CV_Assert(mask.type() == CV_8U);
  CocoRle rle;
  rle.height = mask.rows;
  rle.width = mask.cols;
  if (mask.empty()) return rle;
  // Column-major runs: the columns of `mask` are the rows of its transpose.
  cv::Mat columns;
  cv::transpose(mask, columns);
  const std::uint8_t* p = columns.ptr<std::uint8_t>(0);  // continuous
  const std::size_t n = columns.total();
  bool set = false;  // runs start with zeros
  std::size_t start = 0;
  while (start < n) {
    const std::size_t end = set ? FindZeroByte(p, start, n) : FindNonZeroByte(p, start, n);
    rle.counts.push_back(static_cast<int>(end - start));
    start = end;
    set = !set;
  }
  return rle;
}

cv::Mat DecodeRle(const CocoRle& rle) {
  cv::Mat mask = cv::Mat::zeros(rle.height, rle.width, CV_8U);
  const long long total = static_cast<long long>(rle.height) * rle.width;
  long long pos = 0;
  bool value = false;
  for (int c : rle.counts) {
    if (c < 0 || pos + c > total) throw std::invalid_argument("DecodeRle: runs exceed the mask size");
    if (value) {
      for (long long i = pos; i < pos + c; ++i) {
        mask.at<std::uint8_t>(static_cast<int>(i % rle.height), static_cast<int>(i / rle.height)) = 255;
      }
    }
    pos += c;
    value = !value;
  }
  if (pos != total) throw std::invalid_argument("DecodeRle: runs do not cover the mask");
  return mask;
}

}  // namespace testbed
