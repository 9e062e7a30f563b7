// BOP dataset writer and reader. See bop_dataset.h; the JSON text helpers (deterministic
// BOP-style formatting and the strict, path-naming accessors) are at the top.
#include "sim/bop_dataset.h"

#include <algorithm>
#include <array>
#include <cstring>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <tuple>
#include <utility>

#include <functional>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <tbb/parallel_for.h>
#include <opencv2/imgproc.hpp>

#include "models/model_io.h"

namespace testbed {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// ------------------------------------------------------------------ JSON formatting

// Compact JSON with Python's json.dumps separators (", " and ": "), keys sorted (nlohmann
// objects are ordered maps) and floats in their shortest round-trip form.
void DumpCompact(const json& j, std::string& out) {
  switch (j.type()) {
    case json::value_t::object: {
      out += '{';
      bool first = true;
      for (auto it = j.begin(); it != j.end(); ++it) {
        if (!first) out += ", ";
        first = false;
        out += json(it.key()).dump();
        out += ": ";
        DumpCompact(it.value(), out);
      }
      out += '}';
      break;
    }
    case json::value_t::array: {
      out += '[';
      bool first = true;
      for (const json& e : j) {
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

std::string Compact(const json& j) {
  std::string s;
  DumpCompact(j, s);
  return s;
}

// bop_toolkit's inout.save_json layout: one top-level entry per line.
std::string FormatTopDict(const std::vector<std::pair<std::string, json>>& entries) {
  std::string s = "{\n";
  for (std::size_t i = 0; i < entries.size(); ++i) {
    s += "  " + json(entries[i].first).dump() + ": " + Compact(entries[i].second);
    if (i + 1 < entries.size()) s += ',';
    s += '\n';
  }
  s += "}\n";
  return s;
}

std::string FormatTopList(const std::vector<json>& entries) {
  std::string s = "[\n";
  for (std::size_t i = 0; i < entries.size(); ++i) {
    s += "  " + Compact(entries[i]);
    if (i + 1 < entries.size()) s += ',';
    s += '\n';
  }
  s += "]\n";
  return s;
}

// COCO: top-level keys one per line, the elements of list values one per line.
std::string FormatCoco(const json& coco) {
  std::string s = "{\n";
  std::size_t i = 0;
  for (auto it = coco.begin(); it != coco.end(); ++it, ++i) {
    s += "  " + json(it.key()).dump() + ": ";
    const json& v = it.value();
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

// Writes to a temporary sibling, then renames over `path` (readers never see half a file).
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

json RowMajor(const Eigen::Matrix3d& m) {
  json a = json::array();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) a.push_back(m(r, c));
  return a;
}

json Vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

json Box(const std::array<int, 4>& b) { return json::array({b[0], b[1], b[2], b[3]}); }

void WriteImage(const fs::path& path, const cv::Mat& image, const std::vector<int>& params) {
  bool ok = false;
  try {
    ok = cv::imwrite(path.string(), image, params);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(path.string() + ": image write failed: " + e.what());
  }
  if (!ok) throw std::runtime_error(path.string() + ": image write failed");
}

// ------------------------------------------------------------------ strict reading

[[noreturn]] void Fail(const fs::path& file, const std::string& jpath, const std::string& what) {
  throw std::runtime_error(file.string() + ": " + jpath + ": " + what);
}

std::string TypeName(const json& j) { return j.type_name(); }

json LoadJson(const fs::path& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path.string() + ": cannot open");
  const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    // e.what() names the line and column.
    throw std::runtime_error(path.string() + ": invalid JSON: " + e.what());
  }
}

struct Node {
  const json& j;
  const fs::path& file;
  std::string path;  // e.g. scene_gt.json["3"][1].cam_t_m2c

  Node Field(const std::string& key) const {
    if (!j.is_object()) Fail(file, path, "expected an object, got " + TypeName(j));
    auto it = j.find(key);
    if (it == j.end()) Fail(file, path, "missing field '" + key + "'");
    return Node{*it, file, path + "." + key};
  }
  bool Has(const std::string& key) const { return j.is_object() && j.contains(key); }
  Node At(std::size_t i) const { return Node{j[i], file, path + "[" + std::to_string(i) + "]"}; }
  Node Key(const std::string& key) const {
    return Node{j.at(key), file, path + "[\"" + key + "\"]"};
  }
  const json& Object() const {
    if (!j.is_object()) Fail(file, path, "expected an object, got " + TypeName(j));
    return j;
  }
  std::size_t ArraySize() const {
    if (!j.is_array()) Fail(file, path, "expected an array, got " + TypeName(j));
    return j.size();
  }
  double Number() const {
    if (!j.is_number()) Fail(file, path, "expected a number, got " + TypeName(j));
    const double v = j.get<double>();
    if (!std::isfinite(v)) Fail(file, path, "expected a finite number");
    return v;
  }
  int Int() const {
    if (j.is_number_integer()) {
      const auto v = j.get<long long>();
      if (v < INT32_MIN || v > INT32_MAX) Fail(file, path, "integer out of range");
      return static_cast<int>(v);
    }
    if (j.is_number_float()) {
      const double v = j.get<double>();
      if (std::isfinite(v) && v == std::floor(v) && std::fabs(v) < 2e9) return static_cast<int>(v);
    }
    Fail(file, path, "expected an integer, got " + (j.is_number() ? j.dump() : TypeName(j)));
  }
  bool Bool() const {
    if (!j.is_boolean()) Fail(file, path, "expected true or false, got " + TypeName(j));
    return j.get<bool>();
  }
  std::vector<double> Numbers(std::size_t n) const {
    if (!j.is_array() || j.size() != n) {
      Fail(file, path, "expected an array of " + std::to_string(n) + " numbers, got " +
                           (j.is_array() ? "an array of " + std::to_string(j.size())
                                         : TypeName(j)));
    }
    std::vector<double> v(n);
    for (std::size_t i = 0; i < n; ++i) v[i] = At(i).Number();
    return v;
  }
  std::array<int, 4> Box4() const {
    if (!j.is_array() || j.size() != 4) {
      Fail(file, path, "expected [x, y, w, h] (4 integers), got " +
                           (j.is_array() ? "an array of " + std::to_string(j.size())
                                         : TypeName(j)));
    }
    return {At(0).Int(), At(1).Int(), At(2).Int(), At(3).Int()};
  }
  Eigen::Matrix3d Rotation() const {
    const std::vector<double> v = Numbers(9);
    Eigen::Matrix3d r;
    for (int i = 0; i < 9; ++i) r(i / 3, i % 3) = v[i];
    const double err = (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (err > 1e-3 || r.determinant() < 0) {
      Fail(file, path, "not a rotation matrix (max |R^T R - I| = " + std::to_string(err) +
                           ", det = " + std::to_string(r.determinant()) + ")");
    }
    return r;
  }
};

// Image ids and object ids are keys as plain non-negative integers ("0", "12"; not "007").
int ParseIdKey(const std::string& key, const fs::path& file, const std::string& jpath) {
  bool ok = !key.empty() && key.size() <= 9 &&
            std::all_of(key.begin(), key.end(), [](char c) { return c >= '0' && c <= '9'; }) &&
            (key.size() == 1 || key[0] != '0');
  if (!ok) {
    Fail(file, jpath + "[\"" + key + "\"]",
         "key must be a plain non-negative integer id (\"0\", \"1\", ...)");
  }
  return std::stoi(key);
}

bool IsDigits(const std::string& s) {
  return !s.empty() &&
         std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// Reads just the keys of models_info.json (for COCO categories), empty when absent.
std::vector<int> ModelIdsOnDisk(const fs::path& root) {
  const fs::path p = root / "models" / "models_info.json";
  std::vector<int> ids;
  if (!fs::exists(p)) return ids;
  const json j = LoadJson(p);
  Node n{j, p, "models_info.json"};
  for (auto it = n.Object().begin(); it != n.Object().end(); ++it) {
    ids.push_back(ParseIdKey(it.key(), p, "models_info.json"));
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

// COCO box of a mask ([x, y, w, h] with +1, BOP's pycoco_utils.bbox_from_binary_mask).
std::array<int, 4> CocoBox(const cv::Mat& mask) {
  cv::Mat nz;
  cv::findNonZero(mask, nz);
  if (nz.empty()) return {-1, -1, -1, -1};
  const cv::Rect r = cv::boundingRect(nz);
  return {r.x, r.y, r.width, r.height};
}

}  // namespace

// ------------------------------------------------------------------ RLE

CocoRle EncodeRle(const cv::Mat& mask) {
  CV_Assert(mask.type() == CV_8U);
  CocoRle rle;
  rle.height = mask.rows;
  rle.width = mask.cols;
  bool last = false;  // runs start with zeros
  int run = 0;
  for (int x = 0; x < mask.cols; ++x) {
    for (int y = 0; y < mask.rows; ++y) {
      const bool v = mask.at<std::uint8_t>(y, x) != 0;
      if (v != last) {
        rle.counts.push_back(run);
        run = 0;
        last = v;
      }
      ++run;
    }
  }
  if (mask.total() > 0) rle.counts.push_back(run);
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

// ------------------------------------------------------------------ options

bool BopWriterOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (png_compression < 0 || png_compression > 9) {
    return fail("png_compression = " + std::to_string(png_compression) + ": must be in [0, 9]");
  }
  if (jpg_quality < 1 || jpg_quality > 100) {
    return fail("jpg_quality = " + std::to_string(jpg_quality) + ": must be in [1, 100]");
  }
  if (!(depth_scale > 0) || !std::isfinite(depth_scale)) {
    return fail("depth_scale = " + std::to_string(depth_scale) + ": must be > 0");
  }
  return true;
}

// ------------------------------------------------------------------ SceneWriter

namespace {
// CV_32F metres -> CV_16U depth_mm / depth_scale (0 = invalid, clamped to 65535).
cv::Mat DepthToPng16(const cv::Mat& depth, double depth_scale) {
  cv::Mat d16(depth.rows, depth.cols, CV_16U);
  const double to_units = 1000.0 / depth_scale;
  for (int y = 0; y < depth.rows; ++y) {
    const float* src = depth.ptr<float>(y);
    std::uint16_t* dst = d16.ptr<std::uint16_t>(y);
    for (int x = 0; x < depth.cols; ++x) {
      const double z = src[x];
      if (!(z > 0) || !std::isfinite(z)) {
        dst[x] = 0;
        continue;
      }
      const double v = std::round(z * to_units);
      dst[x] = static_cast<std::uint16_t>(std::min(v, 65535.0));
    }
  }
  return d16;
}
}  // namespace

struct SceneWriter::Impl {
  BopWriterOptions options;
  std::string split;
  int scene_id = 0;
  fs::path partial_dir, final_dir;
  std::vector<int> category_ids;  // empty: the obj_ids seen
  std::string dataset_name;
  std::map<int, json> scene_camera, scene_gt, scene_gt_info;
  std::map<int, json> scene_depth_invalid_info;  // AddSensorFrame only
  std::vector<json> coco_images, coco_annotations;
  int next_annotation_id = 1;
  std::set<int> seen_obj_ids;
  std::map<std::pair<int, int>, int> target_counts;  // (im_id, obj_id) -> count
  bool finished = false;

  std::vector<int> PngParams() const { return {cv::IMWRITE_PNG_COMPRESSION, options.png_compression}; }

  // AddFrame / AddSensorFrame (sensor may be null): validates, encodes every image of the
  // frame in parallel (one file per task, so the bytes do not depend on the schedule),
  // then commits the annotations.
  void Add(int im_id, const Frame& frame, const Scene& scene, const SensorFrame* sensor,
           const std::string& where);
};

SceneWriter::SceneWriter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SceneWriter::SceneWriter(SceneWriter&&) noexcept = default;
SceneWriter& SceneWriter::operator=(SceneWriter&&) noexcept = default;
SceneWriter::~SceneWriter() = default;

const fs::path& SceneWriter::PartialDir() const { return impl_->partial_dir; }
const fs::path& SceneWriter::FinalDir() const { return impl_->final_dir; }

void SceneWriter::AddFrame(int im_id, const Frame& frame, const Scene& scene) {
  impl_->Add(im_id, frame, scene, nullptr, "SceneWriter::AddFrame(" + std::to_string(im_id) + "): ");
}

void SceneWriter::Impl::Add(int im_id, const Frame& frame, const Scene& scene,
                            const SensorFrame* sensor, const std::string& where) {
  Impl& s = *this;
  if (s.finished) throw std::logic_error(where + "scene already finished");
  if (im_id < 0) throw std::invalid_argument(where + "im_id must be >= 0");
  if (s.scene_camera.count(im_id)) throw std::invalid_argument(where + "duplicate im_id");
  const CameraIntrinsics& in = frame.image.intrinsics;
  std::string error;
  if (!in.IsValid(&error)) throw std::invalid_argument(where + "intrinsics: " + error);
  const int w = in.width, h = in.height;
  const auto check_size = [&](const cv::Mat& m, const std::string& name, int type) {
    if (m.empty()) return;
    if (m.cols != w || m.rows != h || m.type() != type) {
      throw std::invalid_argument(where + name + " is " + std::to_string(m.cols) + "x" +
                                  std::to_string(m.rows) + " type " + std::to_string(m.type()) +
                                  ", expected " + std::to_string(w) + "x" + std::to_string(h) +
                                  " type " + std::to_string(type));
    }
  };
  check_size(frame.image.color, "image.color", CV_8UC3);
  check_size(frame.image.depth, "image.depth", CV_32F);
  check_size(frame.gt.instance_ids, "gt.instance_ids", CV_16U);
  if (frame.gt.instances.size() != scene.instances.size()) {
    throw std::invalid_argument(where + "frame has " + std::to_string(frame.gt.instances.size()) +
                                " ground-truth instances, scene has " +
                                std::to_string(scene.instances.size()) +
                                " (render with ground_truth = true)");
  }
  for (std::size_t k = 0; k < frame.gt.instances.size(); ++k) {
    const InstanceGt& g = frame.gt.instances[k];
    if (g.obj_id != scene.instances[k].obj_id) {
      throw std::invalid_argument(where + "gt.instances[" + std::to_string(k) + "].obj_id = " +
                                  std::to_string(g.obj_id) + " but scene.instances[" +
                                  std::to_string(k) + "].obj_id = " +
                                  std::to_string(scene.instances[k].obj_id));
    }
    check_size(g.mask, "gt.instances[" + std::to_string(k) + "].mask", CV_8U);
    check_size(g.mask_visib, "gt.instances[" + std::to_string(k) + "].mask_visib", CV_8U);
  }
  // Nothing below throws on bad input; the annotations are committed only at the end, so
  // a failed AddFrame (I/O error) leaves the scene's records unchanged.
  const std::string name = Im6(im_id);
  const std::string rgb_rel = "rgb/" + name + (s.options.rgb_jpg ? ".jpg" : ".png");

  // Images: collected as independent jobs (each encodes and writes one file), run in
  // parallel below once the annotations are computed.
  std::vector<std::function<void()>> jobs;
  const std::vector<int> png = s.PngParams();
  const double depth_scale = s.options.depth_scale;
  if (!frame.image.color.empty()) {
    const fs::path p = s.partial_dir / rgb_rel;
    const cv::Mat color = frame.image.color;
    if (s.options.rgb_jpg) {
      const std::vector<int> jpg = {cv::IMWRITE_JPEG_QUALITY, s.options.jpg_quality};
      jobs.push_back([p, color, jpg] { WriteImage(p, color, jpg); });
    } else {
      jobs.push_back([p, color, png] { WriteImage(p, color, png); });
    }
  }
  if (!frame.image.depth.empty()) {
    const fs::path p = s.partial_dir / "depth" / (name + ".png");
    const cv::Mat depth = frame.image.depth;
    jobs.push_back([p, depth, depth_scale, png] { WriteImage(p, DepthToPng16(depth, depth_scale), png); });
  }

  // scene_camera.json
  const Eigen::Isometry3d cam_from_world = frame.image.world_from_cam.inverse();
  const json camera_entry = json{{"cam_K", RowMajor(in.K())},
                               {"depth_scale", s.options.depth_scale},
                               {"cam_R_w2c", RowMajor(cam_from_world.linear())},
                               {"cam_t_w2c", Vec(cam_from_world.translation() * 1000.0)}};

  // Per instance: scene_gt, scene_gt_info, masks, COCO, targets.
  json gt_list = json::array(), info_list = json::array();
  const json coco_image = json{{"id", im_id},
                               {"file_name", rgb_rel},
                               {"width", w},
                               {"height", h},
                               {"license", 1},
                               {"coco_url", ""},
                               {"flickr_url", ""}};
  std::vector<json> annotations;
  std::map<int, int> targets;  // obj_id -> count
  for (std::size_t k = 0; k < frame.gt.instances.size(); ++k) {
    const InstanceGt& g = frame.gt.instances[k];
    gt_list.push_back(json{{"obj_id", g.obj_id},
                           {"cam_R_m2c", RowMajor(g.cam_from_obj.linear())},
                           {"cam_t_m2c", Vec(g.cam_from_obj.translation() * 1000.0)}});
    info_list.push_back(json{{"bbox_obj", Box(g.bbox_obj)},
                             {"bbox_visib", Box(g.bbox_visib)},
                             {"px_count_all", g.px_count_all},
                             {"px_count_valid", g.px_count_valid},
                             {"px_count_visib", g.px_count_visib},
                             {"visib_fract", g.visib_fract}});
    // Masks: the renderer's, else derived from the instance-id image.
    cv::Mat visib = g.mask_visib;
    if (visib.empty()) {
      if (!frame.gt.instance_ids.empty()) {
        visib = (frame.gt.instance_ids == static_cast<int>(k + 1));
      } else {
        visib = cv::Mat::zeros(h, w, CV_8U);
      }
    }
    cv::Mat full = g.mask.empty() ? visib : g.mask;
    if (s.options.write_masks) {
      const std::string mname = name + "_" + Im6(static_cast<int>(k)) + ".png";
      const fs::path pm = s.partial_dir / "mask" / mname, pv = s.partial_dir / "mask_visib" / mname;
      jobs.push_back([pm, full, png] { WriteImage(pm, cv::Mat(full != 0), png); });  // 0/255
      jobs.push_back([pv, visib, png] { WriteImage(pv, cv::Mat(visib != 0), png); });
    }
    // COCO annotation, as bop_toolkit's calc_gt_coco.py (amodal box from the mask).
    const int area = cv::countNonZero(visib);
    if (area > 0 && cv::countNonZero(full) > 0) {
      const CocoRle rle = EncodeRle(visib);
      annotations.push_back(
          json{{"id", s.next_annotation_id + static_cast<int>(annotations.size())},
               {"image_id", im_id},
               {"category_id", g.obj_id},
               {"iscrowd", 0},
               {"area", area},
               {"bbox", Box(CocoBox(full))},
               {"segmentation", json{{"counts", rle.counts}, {"size", {h, w}}}},
               {"width", w},
               {"height", h},
               {"ignore", g.visib_fract < 0.1}});
    }
    if (scene.instances[k].is_target && g.visib_fract >= 0.1) {
      ++targets[g.obj_id];
    }
  }
  // Sensor layers (AddSensorFrame).
  json invalid_counts;
  if (sensor && !sensor->invalid_reason.empty()) {
    std::error_code ec;
    fs::create_directories(s.partial_dir / "depth_invalid", ec);
    const fs::path p = s.partial_dir / "depth_invalid" / (name + ".png");
    const cv::Mat reason = sensor->invalid_reason;
    jobs.push_back([p, reason, png] { WriteImage(p, reason, png); });
    std::array<long, kNumDepthInvalid> counts{};
    for (int y = 0; y < h; ++y) {
      const auto* r = reason.ptr<std::uint8_t>(y);
      for (int x = 0; x < w; ++x) {
        if (r[x] < kNumDepthInvalid) ++counts[r[x]];
      }
    }
    invalid_counts = json::object();
    for (int k = 0; k < kNumDepthInvalid; ++k) {
      invalid_counts[DepthInvalidName(static_cast<DepthInvalid>(k))] = counts[k];
    }
  }
  if (sensor && !sensor->depth_exact.empty() && !frame.image.depth.empty()) {
    const cv::Mat& measured = frame.image.depth;
    bool differs = false;
    for (int y = 0; y < h && !differs; ++y) {
      differs = std::memcmp(measured.ptr<float>(y), sensor->depth_exact.ptr<float>(y),
                            sizeof(float) * static_cast<std::size_t>(w)) != 0;
    }
    if (differs) {
      std::error_code ec;
      fs::create_directories(s.partial_dir / "depth_exact", ec);
      const fs::path p = s.partial_dir / "depth_exact" / (name + ".png");
      const cv::Mat exact = sensor->depth_exact;
      jobs.push_back([p, exact, depth_scale, png] { WriteImage(p, DepthToPng16(exact, depth_scale), png); });
    }
  }

  // Encode and write every image of the frame in parallel (TBB rethrows the first
  // failure, e.g. an I/O error, here; nothing is committed then).
  tbb::parallel_for(std::size_t{0}, jobs.size(), [&](std::size_t i) { jobs[i](); });

  // Commit.
  if (!invalid_counts.is_null()) s.scene_depth_invalid_info[im_id] = invalid_counts;
  s.scene_camera[im_id] = camera_entry;
  s.scene_gt[im_id] = gt_list;
  s.scene_gt_info[im_id] = info_list;
  s.coco_images.push_back(coco_image);
  s.next_annotation_id += static_cast<int>(annotations.size());
  for (json& a : annotations) s.coco_annotations.push_back(std::move(a));
  for (const auto& [obj_id, n] : targets) s.target_counts[{im_id, obj_id}] += n;
  for (const ObjectInstance& inst : scene.instances) s.seen_obj_ids.insert(inst.obj_id);
}

void SceneWriter::AddSensorFrame(int im_id, const SensorFrame& f, const Scene& scene) {
  const std::string where = "SceneWriter::AddSensorFrame(" + std::to_string(im_id) + "): ";
  const int w = f.frame.image.intrinsics.width, h = f.frame.image.intrinsics.height;
  const auto check = [&](const cv::Mat& m, const char* what, int type) {
    if (m.empty()) return;
    if (m.cols != w || m.rows != h || m.type() != type) {
      throw std::invalid_argument(where + what + " has the wrong size or type");
    }
  };
  check(f.invalid_reason, "invalid_reason", CV_8U);
  check(f.depth_exact, "depth_exact", CV_32F);
  impl_->Add(im_id, f.frame, scene, &f, "SceneWriter::AddFrame(" + std::to_string(im_id) + "): ");
}

std::vector<BopTarget> SceneWriter::Targets() const {
  std::vector<BopTarget> t;
  for (const auto& [key, count] : impl_->target_counts) {
    if (count > 0) t.push_back({impl_->scene_id, key.first, key.second, count});
  }
  return t;
}

std::vector<BopTarget> SceneWriter::Finish() {
  Impl& s = *impl_;
  if (s.finished) throw std::logic_error("SceneWriter::Finish: called twice");
  const auto entries = [](const std::map<int, json>& m) {
    std::vector<std::pair<std::string, json>> e;
    for (const auto& [id, v] : m) e.emplace_back(std::to_string(id), v);
    return e;
  };
  WriteText(s.partial_dir / "scene_camera.json", FormatTopDict(entries(s.scene_camera)));
  WriteText(s.partial_dir / "scene_gt.json", FormatTopDict(entries(s.scene_gt)));
  WriteText(s.partial_dir / "scene_gt_info.json", FormatTopDict(entries(s.scene_gt_info)));
  if (!s.scene_depth_invalid_info.empty()) {
    WriteText(s.partial_dir / "scene_depth_invalid_info.json",
              FormatTopDict(entries(s.scene_depth_invalid_info)));
  }
  if (s.options.write_coco) {
    std::vector<int> cats = s.category_ids;
    if (cats.empty()) cats.assign(s.seen_obj_ids.begin(), s.seen_obj_ids.end());
    json categories = json::array();
    for (int id : cats) {
      categories.push_back(
          json{{"id", id}, {"name", std::to_string(id)}, {"supercategory", s.dataset_name}});
    }
    std::sort(s.coco_images.begin(), s.coco_images.end(),
              [](const json& a, const json& b) { return a["id"] < b["id"]; });
    json coco{{"info", json{{"description", s.dataset_name + "_" + s.split},
                            {"url", "https://github.com/thodan/bop_toolkit"},
                            {"version", "0.1.0"},
                            {"contributor", ""}}},
              {"licenses", json::array()},
              {"categories", categories},
              {"images", s.coco_images},
              {"annotations", s.coco_annotations}};
    WriteText(s.partial_dir / "scene_gt_coco.json", FormatCoco(coco));
  }
  // Publish: the final name appears only with every file in place.
  std::error_code ec;
  if (fs::exists(s.final_dir)) {
    const fs::path old = s.final_dir.string() + ".old.partial";
    fs::remove_all(old, ec);
    fs::rename(s.final_dir, old, ec);
    if (ec) throw std::runtime_error(s.final_dir.string() + ": cannot move aside: " + ec.message());
    fs::rename(s.partial_dir, s.final_dir, ec);
    if (ec) throw std::runtime_error(s.partial_dir.string() + ": rename failed: " + ec.message());
    fs::remove_all(old, ec);
  } else {
    fs::rename(s.partial_dir, s.final_dir, ec);
    if (ec) throw std::runtime_error(s.partial_dir.string() + ": rename failed: " + ec.message());
  }
  s.finished = true;
  return Targets();
}

// ------------------------------------------------------------------ BopWriter

BopWriter::BopWriter(const fs::path& root, BopWriterOptions options)
    : root_(root), options_(std::move(options)) {
  std::string error;
  if (!options_.Check(&error)) throw std::invalid_argument("BopWriterOptions: " + error);
  std::error_code ec;
  fs::create_directories(root_, ec);
  if (ec || !fs::is_directory(root_)) {
    throw std::runtime_error(root_.string() + ": cannot create dataset folder: " + ec.message());
  }
}

void BopWriter::WriteCamera(const CameraIntrinsics& intrinsics, double depth_scale,
                            const std::string& camera_type) {
  std::string error;
  if (!intrinsics.IsValid(&error)) throw std::invalid_argument("WriteCamera: " + error);
  if (!(depth_scale > 0)) throw std::invalid_argument("WriteCamera: depth_scale must be > 0");
  std::vector<std::pair<std::string, json>> e = {
      {"cx", intrinsics.cx},         {"cy", intrinsics.cy},
      {"depth_scale", depth_scale},  {"fx", intrinsics.fx},
      {"fy", intrinsics.fy},         {"height", intrinsics.height},
      {"width", intrinsics.width}};
  if (camera_type.find('/') != std::string::npos || camera_type.find('.') != std::string::npos) {
    throw std::invalid_argument("WriteCamera: bad camera type '" + camera_type + "'");
  }
  WriteTextAtomic(root_ / (camera_type.empty() ? "camera.json" : "camera_" + camera_type + ".json"),
                  FormatTopDict(e));
}

void BopWriter::WriteModels(const ModelLibrary& library, const std::vector<int>& ids_in) {
  std::vector<int> ids = ids_in;
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  const fs::path dir = root_ / "models";
  fs::create_directories(dir);
  std::vector<std::pair<std::string, json>> info;
  for (int id : ids) {
    std::shared_ptr<const Model> m = library.Get(id);  // throws on unknown ids
    SavePly(m->mesh, dir / ("obj_" + Im6(id) + ".ply"), 1000.0, true);
    const ModelInfo mi = m->info.diameter > 0 ? m->info : ComputeModelInfo(m->mesh);
    json sym_d = json::array(), sym_c = json::array();
    for (const Eigen::Isometry3d& s : mi.symmetries_discrete) {
      json a = json::array();
      Eigen::Matrix4d t = s.matrix();
      t.block<3, 1>(0, 3) *= 1000.0;
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) a.push_back(t(r, c));
      sym_d.push_back(a);
    }
    for (const ContinuousSymmetry& c : mi.symmetries_continuous) {
      sym_c.push_back(json{{"axis", Vec(c.axis)}, {"offset", Vec(c.offset * 1000.0)}});
    }
    info.emplace_back(std::to_string(id),
                      json{{"diameter", mi.diameter * 1000.0},
                           {"min_x", mi.min.x() * 1000.0},
                           {"min_y", mi.min.y() * 1000.0},
                           {"min_z", mi.min.z() * 1000.0},
                           {"size_x", mi.size.x() * 1000.0},
                           {"size_y", mi.size.y() * 1000.0},
                           {"size_z", mi.size.z() * 1000.0},
                           {"symmetries_discrete", sym_d},
                           {"symmetries_continuous", sym_c}});
  }
  WriteTextAtomic(dir / "models_info.json", FormatTopDict(info));
  model_ids_ = ids;
}

SceneWriter BopWriter::BeginScene(const std::string& split, int scene_id) const {
  if (split.empty() || split.find('/') != std::string::npos || split.find(".partial") != std::string::npos ||
      split.rfind("models", 0) == 0) {
    throw std::invalid_argument("BeginScene: bad split name '" + split + "'");
  }
  if (scene_id < 0) throw std::invalid_argument("BeginScene: scene_id must be >= 0");
  auto impl = std::make_unique<SceneWriter::Impl>();
  impl->options = options_;
  impl->split = split;
  impl->scene_id = scene_id;
  impl->final_dir = root_ / split / Im6(scene_id);
  impl->partial_dir = root_ / split / (Im6(scene_id) + ".partial");
  impl->category_ids = model_ids_.empty() ? ModelIdsOnDisk(root_) : model_ids_;
  impl->dataset_name = options_.dataset_name;
  if (impl->dataset_name.empty()) {
    fs::path r = root_;
    if (r.filename().empty()) r = r.parent_path();
    impl->dataset_name = r.filename().string();
  }
  std::error_code ec;
  fs::remove_all(impl->partial_dir, ec);
  for (const char* sub : {"rgb", "depth", "mask", "mask_visib"}) {
    if (!options_.write_masks && std::string(sub).rfind("mask", 0) == 0) continue;
    fs::create_directories(impl->partial_dir / sub, ec);
    if (ec) {
      throw std::runtime_error((impl->partial_dir / sub).string() + ": cannot create: " + ec.message());
    }
  }
  return SceneWriter(std::move(impl));
}

void BopWriter::WriteTargets(std::vector<BopTarget> targets, const std::string& file_name) const {
  std::sort(targets.begin(), targets.end(), [](const BopTarget& a, const BopTarget& b) {
    return std::tie(a.scene_id, a.im_id, a.obj_id) < std::tie(b.scene_id, b.im_id, b.obj_id);
  });
  std::vector<json> list;
  for (const BopTarget& t : targets) {
    list.push_back(json{{"im_id", t.im_id},
                        {"inst_count", t.inst_count},
                        {"obj_id", t.obj_id},
                        {"scene_id", t.scene_id}});
  }
  WriteTextAtomic(root_ / file_name, FormatTopList(list));
}

// ------------------------------------------------------------------ BopReader

std::vector<int> BopScene::ImIds() const {
  std::vector<int> ids;
  for (const auto& [id, im] : images) ids.push_back(id);
  return ids;
}

BopReader::BopReader(const fs::path& root) : root_(root) {
  if (!fs::is_directory(root_)) {
    throw std::runtime_error(root_.string() + ": not a BOP dataset folder (no such directory)");
  }
}

BopCamera BopReader::Camera(const std::string& camera_type) const {
  const std::string file = camera_type.empty() ? "camera.json" : "camera_" + camera_type + ".json";
  const fs::path p = root_ / file;
  const json j = LoadJson(p);
  Node n{j, p, file};
  BopCamera c;
  c.intrinsics.fx = n.Field("fx").Number();
  c.intrinsics.fy = n.Field("fy").Number();
  c.intrinsics.cx = n.Field("cx").Number();
  c.intrinsics.cy = n.Field("cy").Number();
  c.intrinsics.width = n.Field("width").Int();
  c.intrinsics.height = n.Field("height").Int();
  c.depth_scale = n.Has("depth_scale") ? n.Field("depth_scale").Number() : 1.0;
  if (!(c.depth_scale > 0)) Fail(p, file + ".depth_scale", "must be > 0");
  std::string error;
  if (!c.intrinsics.IsValid(&error)) Fail(p, file, error);
  return c;
}

std::map<int, ModelInfo> BopReader::ModelsInfo() const {
  const fs::path p = root_ / "models" / "models_info.json";
  const json j = LoadJson(p);
  Node root{j, p, "models_info.json"};
  std::map<int, ModelInfo> out;
  for (auto it = root.Object().begin(); it != root.Object().end(); ++it) {
    const int id = ParseIdKey(it.key(), p, root.path);
    if (id <= 0) Fail(p, root.path + "[\"" + it.key() + "\"]", "obj_id must be > 0");
    Node n = root.Key(it.key());
    ModelInfo mi;
    mi.diameter = n.Field("diameter").Number() / 1000.0;
    if (!(mi.diameter > 0)) Fail(p, n.path + ".diameter", "must be > 0");
    mi.min = Eigen::Vector3d(n.Field("min_x").Number(), n.Field("min_y").Number(),
                             n.Field("min_z").Number()) / 1000.0;
    mi.size = Eigen::Vector3d(n.Field("size_x").Number(), n.Field("size_y").Number(),
                              n.Field("size_z").Number()) / 1000.0;
    if (n.Has("symmetries_discrete")) {
      Node sd = n.Field("symmetries_discrete");
      for (std::size_t i = 0; i < sd.ArraySize(); ++i) {
        Node e = sd.At(i);
        const std::vector<double> v = e.Numbers(16);
        Eigen::Matrix4d m;
        for (int k = 0; k < 16; ++k) m(k / 4, k % 4) = v[k];
        Eigen::Matrix3d r = m.block<3, 3>(0, 0);
        if ((r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-3 ||
            r.determinant() < 0) {
          Fail(p, e.path, "rotation part is not a rotation matrix");
        }
        Eigen::Isometry3d s = Eigen::Isometry3d::Identity();
        s.linear() = r;
        s.translation() = m.block<3, 1>(0, 3) / 1000.0;
        mi.symmetries_discrete.push_back(s);
      }
    }
    if (n.Has("symmetries_continuous")) {
      Node sc = n.Field("symmetries_continuous");
      for (std::size_t i = 0; i < sc.ArraySize(); ++i) {
        Node e = sc.At(i);
        const std::vector<double> a = e.Field("axis").Numbers(3);
        const std::vector<double> o = e.Field("offset").Numbers(3);
        ContinuousSymmetry c;
        c.axis = Eigen::Vector3d(a[0], a[1], a[2]);
        if (c.axis.norm() < 1e-9) Fail(p, e.path + ".axis", "must be non-zero");
        c.axis.normalize();
        c.offset = Eigen::Vector3d(o[0], o[1], o[2]) / 1000.0;
        mi.symmetries_continuous.push_back(c);
      }
    }
    out[id] = mi;
  }
  return out;
}

fs::path BopReader::ModelPath(int obj_id) const {
  return root_ / "models" / ("obj_" + Im6(obj_id) + ".ply");
}

std::vector<std::string> BopReader::Splits() const {
  std::vector<std::string> splits;
  for (const auto& e : fs::directory_iterator(root_)) {
    if (!e.is_directory()) continue;
    const std::string name = e.path().filename().string();
    if (name.empty() || name[0] == '.' || name.rfind("models", 0) == 0 ||
        name.find(".partial") != std::string::npos) {
      continue;
    }
    splits.push_back(name);
  }
  std::sort(splits.begin(), splits.end());
  return splits;
}

std::vector<int> BopReader::Scenes(const std::string& split) const {
  const fs::path dir = root_ / split;
  if (!fs::is_directory(dir)) throw std::runtime_error(dir.string() + ": no such split");
  std::vector<int> ids;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_directory()) continue;
    const std::string name = e.path().filename().string();
    // Complete scenes only: exactly the zero-padded id (a "*.partial" folder never is).
    if (!IsDigits(name) || name.size() < 6 || name.size() > 9) continue;
    ids.push_back(std::stoi(name));
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

BopScene BopReader::LoadScene(const std::string& split, int scene_id) const {
  BopScene scene;
  scene.split = split;
  scene.scene_id = scene_id;
  scene.dir = root_ / split / Im6(scene_id);
  if (!fs::is_directory(scene.dir)) throw std::runtime_error(scene.dir.string() + ": no such scene");

  {  // scene_camera.json
    const fs::path p = scene.dir / "scene_camera.json";
    const json j = LoadJson(p);
    Node root{j, p, "scene_camera.json"};
    for (auto it = root.Object().begin(); it != root.Object().end(); ++it) {
      const int im_id = ParseIdKey(it.key(), p, root.path);
      Node n = root.Key(it.key());
      BopImage im;
      im.im_id = im_id;
      const std::vector<double> k = n.Field("cam_K").Numbers(9);
      for (int i = 0; i < 9; ++i) im.K(i / 3, i % 3) = k[i];
      im.depth_scale = n.Has("depth_scale") ? n.Field("depth_scale").Number() : 1.0;
      if (!(im.depth_scale > 0)) Fail(p, n.path + ".depth_scale", "must be > 0");
      const bool has_r = n.Has("cam_R_w2c"), has_t = n.Has("cam_t_w2c");
      if (has_r != has_t) {
        Fail(p, n.path, "cam_R_w2c and cam_t_w2c must be given together");
      }
      if (has_r) {
        Eigen::Isometry3d cam_from_world = Eigen::Isometry3d::Identity();
        cam_from_world.linear() = n.Field("cam_R_w2c").Rotation();
        const std::vector<double> t = n.Field("cam_t_w2c").Numbers(3);
        cam_from_world.translation() = Eigen::Vector3d(t[0], t[1], t[2]) / 1000.0;
        im.world_from_cam = cam_from_world.inverse();
        im.has_world_from_cam = true;
      }
      scene.images[im_id] = im;
    }
  }
  {  // scene_gt.json
    const fs::path p = scene.dir / "scene_gt.json";
    const json j = LoadJson(p);
    Node root{j, p, "scene_gt.json"};
    for (auto it = root.Object().begin(); it != root.Object().end(); ++it) {
      const int im_id = ParseIdKey(it.key(), p, root.path);
      Node list = root.Key(it.key());
      auto im = scene.images.find(im_id);
      if (im == scene.images.end()) Fail(p, list.path, "image not in scene_camera.json");
      for (std::size_t g = 0; g < list.ArraySize(); ++g) {
        Node n = list.At(g);
        BopGt gt;
        gt.gt_id = static_cast<int>(g);
        gt.obj_id = n.Field("obj_id").Int();
        if (gt.obj_id <= 0) Fail(p, n.path + ".obj_id", "must be > 0");
        gt.cam_from_obj.linear() = n.Field("cam_R_m2c").Rotation();
        const std::vector<double> t = n.Field("cam_t_m2c").Numbers(3);
        gt.cam_from_obj.translation() = Eigen::Vector3d(t[0], t[1], t[2]) / 1000.0;
        im->second.gts.push_back(gt);
      }
    }
  }
  const fs::path info_path = scene.dir / "scene_gt_info.json";
  if (fs::exists(info_path)) {
    const json j = LoadJson(info_path);
    Node root{j, info_path, "scene_gt_info.json"};
    std::set<int> seen;
    for (auto it = root.Object().begin(); it != root.Object().end(); ++it) {
      const int im_id = ParseIdKey(it.key(), info_path, root.path);
      Node list = root.Key(it.key());
      auto im = scene.images.find(im_id);
      if (im == scene.images.end()) Fail(info_path, list.path, "image not in scene_camera.json");
      if (list.ArraySize() != im->second.gts.size()) {
        Fail(info_path, list.path,
             "has " + std::to_string(list.ArraySize()) + " entries, scene_gt.json has " +
                 std::to_string(im->second.gts.size()));
      }
      seen.insert(im_id);
      for (std::size_t g = 0; g < list.ArraySize(); ++g) {
        Node n = list.At(g);
        BopGt& gt = im->second.gts[g];
        gt.has_info = true;
        gt.px_count_all = n.Field("px_count_all").Int();
        gt.px_count_valid = n.Field("px_count_valid").Int();
        gt.px_count_visib = n.Field("px_count_visib").Int();
        gt.visib_fract = n.Field("visib_fract").Number();
        gt.bbox_obj = n.Field("bbox_obj").Box4();
        gt.bbox_visib = n.Field("bbox_visib").Box4();
        if (gt.px_count_all < 0 || gt.px_count_valid < 0 || gt.px_count_visib < 0) {
          Fail(info_path, n.path, "pixel counts must be >= 0");
        }
        if (gt.visib_fract < 0 || gt.visib_fract > 1) {
          Fail(info_path, n.path + ".visib_fract",
               "must be in [0, 1], got " + std::to_string(gt.visib_fract));
        }
      }
    }
    for (const auto& [im_id, im] : scene.images) {
      if (!im.gts.empty() && !seen.count(im_id)) {
        Fail(info_path, "scene_gt_info.json", "missing image " + std::to_string(im_id) +
                                                  " that scene_gt.json has");
      }
    }
  }
  return scene;
}

std::vector<BopTarget> BopReader::Targets(const std::string& file_name) const {
  const fs::path p = root_ / file_name;
  const json j = LoadJson(p);
  Node root{j, p, file_name};
  std::vector<BopTarget> out;
  for (std::size_t i = 0; i < root.ArraySize(); ++i) {
    Node n = root.At(i);
    BopTarget t;
    t.scene_id = n.Field("scene_id").Int();
    t.im_id = n.Field("im_id").Int();
    t.obj_id = n.Field("obj_id").Int();
    t.inst_count = n.Field("inst_count").Int();
    if (t.inst_count < 0) Fail(p, n.path + ".inst_count", "must be >= 0");
    out.push_back(t);
  }
  return out;
}

namespace {
cv::Mat ReadImage(const fs::path& p, int flags) {
  cv::Mat m = cv::imread(p.string(), flags);
  if (m.empty()) throw std::runtime_error(p.string() + ": cannot read image");
  return m;
}
const BopImage& ImageOf(const BopScene& scene, int im_id) {
  auto it = scene.images.find(im_id);
  if (it == scene.images.end()) {
    throw std::out_of_range((scene.dir / "scene_camera.json").string() + ": no image " +
                            std::to_string(im_id));
  }
  return it->second;
}
}  // namespace

cv::Mat BopReader::LoadRgb(const BopScene& scene, int im_id) const {
  ImageOf(scene, im_id);
  const fs::path png = scene.dir / "rgb" / (Im6(im_id) + ".png");
  const fs::path jpg = scene.dir / "rgb" / (Im6(im_id) + ".jpg");
  cv::Mat m = ReadImage(fs::exists(png) ? png : jpg, cv::IMREAD_COLOR);
  return m;
}

cv::Mat BopReader::LoadDepth(const BopScene& scene, int im_id) const {
  const BopImage& im = ImageOf(scene, im_id);
  const fs::path p = scene.dir / "depth" / (Im6(im_id) + ".png");
  cv::Mat raw = ReadImage(p, cv::IMREAD_ANYDEPTH);
  if (raw.type() != CV_16U) {
    throw std::runtime_error(p.string() + ": depth image must be 16-bit single channel");
  }
  cv::Mat depth;
  raw.convertTo(depth, CV_32F, im.depth_scale / 1000.0);
  return depth;
}

cv::Mat BopReader::LoadMask(const BopScene& scene, int im_id, int gt_id) const {
  ImageOf(scene, im_id);
  const fs::path p = scene.dir / "mask" / (Im6(im_id) + "_" + Im6(gt_id) + ".png");
  return ReadImage(p, cv::IMREAD_GRAYSCALE);
}

cv::Mat BopReader::LoadMaskVisib(const BopScene& scene, int im_id, int gt_id) const {
  ImageOf(scene, im_id);
  const fs::path p = scene.dir / "mask_visib" / (Im6(im_id) + "_" + Im6(gt_id) + ".png");
  return ReadImage(p, cv::IMREAD_GRAYSCALE);
}

}  // namespace testbed
