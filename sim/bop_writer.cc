// BOP dataset writer (sim/bop_dataset.h; the files: assets/datasets/README.md). A frame is
// checked, its images are encoded in parallel by sim/png_encode.h (one file per task, so
// the bytes do not depend on the schedule), then its annotations are committed; Finish
// writes the scene's JSON files and publishes the folder.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <functional>
#include <set>
#include <stdexcept>
#include <system_error>
#include <tuple>
#include <utility>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/parallel.h"
#include "models/model_io.h"
#include "sim/bop_common.h"
#include "sim/bop_dataset.h"
#include "sim/png_encode.h"

namespace testbed {

using namespace bop_internal;
using json = BopJson;

namespace {

constexpr char kBopToolkitUrl[] = "https://github.com/thodan/bop_toolkit";  // COCO info.url

void WriteImage(const fs::path& path, const cv::Mat& image, const std::vector<int>& params) {
  bool ok = false;
  try {
    ok = cv::imwrite(path.string(), image, params);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(path.string() + ": image write failed: " + e.what());
  }
  if (!ok) throw std::runtime_error(path.string() + ": image write failed");
}

// The PNG settings of each kind of image: one filter per kind (rgb: Sub, depth: Up, both
// smaller than cv::imwrite's files at level 1 on rendered frames), masks and label images
// unfiltered with zlib's run-length strategy (they are runs of equal bytes).
PngEncodeOptions RgbPng(int level) { return {level, PngFilter::kSub, false}; }
PngEncodeOptions DepthPng(int level) { return {level, PngFilter::kUp, false}; }
PngEncodeOptions LabelPng(int level) { return {level, PngFilter::kNone, true}; }

// COCO box of a mask ([x, y, w, h] with +1, BOP's pycoco_utils.bbox_from_binary_mask).
std::array<int, 4> CocoBox(const cv::Mat& mask) {
  const cv::Rect r = cv::boundingRect(mask);  // of the non-zero pixels of a CV_8U image
  if (r.area() == 0) return {-1, -1, -1, -1};
  return {r.x, r.y, r.width, r.height};
}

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

// "WHERE" + name + " is WxH type T, expected ..." unless `m` is empty or matches.
void CheckImage(const std::string& where, const cv::Mat& m, const std::string& name, int w,
                int h, int type) {
  if (m.empty()) return;
  if (m.cols != w || m.rows != h || m.type() != type) {
    throw std::invalid_argument(where + name + " is " + std::to_string(m.cols) + "x" +
                                std::to_string(m.rows) + " type " + std::to_string(m.type()) +
                                ", expected " + std::to_string(w) + "x" + std::to_string(h) +
                                " type " + std::to_string(type));
  }
}

// The records of one frame, computed before anything is committed.
struct FrameRecords {
  json camera_entry, gt_list = json::array(), info_list = json::array(), coco_image;
  std::vector<json> annotations;
  std::map<int, int> targets;  // obj_id -> count
  json invalid_counts;         // null: no sensor layer
};

// Counts of each DepthInvalid code in `reason` (CV_8U), by name.
json InvalidCounts(const cv::Mat& reason) {
  std::array<long, kNumDepthInvalid> counts{};
  for (int y = 0; y < reason.rows; ++y) {
    const auto* r = reason.ptr<std::uint8_t>(y);
    for (int x = 0; x < reason.cols; ++x) {
      if (r[x] < kNumDepthInvalid) ++counts[r[x]];
    }
  }
  json out = json::object();
  for (int k = 0; k < kNumDepthInvalid; ++k) {
    out[DepthInvalidName(static_cast<DepthInvalid>(k))] = counts[k];
  }
  return out;
}

bool ImagesDiffer(const cv::Mat& a, const cv::Mat& b) {
  for (int y = 0; y < a.rows; ++y) {
    if (std::memcmp(a.ptr<float>(y), b.ptr<float>(y), sizeof(float) * static_cast<std::size_t>(a.cols)) != 0) {
      return true;
    }
  }
  return false;
}

}  // namespace

// ------------------------------------------------------------------ options

bool BopWriterOptions::IsValid(std::string* error) const {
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

struct SceneWriter::Impl {
  using Jobs = std::vector<std::function<void()>>;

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


  // AddFrame / AddSensorFrame (sensor may be null): CheckFrame, the records and image
  // jobs of the frame, the jobs run in parallel, then Commit.
  void Add(int im_id, const Frame& frame, const Scene& scene, const SensorFrame* sensor,
           const std::string& where);
  void CheckFrame(int im_id, const Frame& frame, const Scene& scene, const std::string& where) const;
  void AddImageJobs(const std::string& name, const std::string& rgb_rel, const Frame& frame,
                    Jobs& jobs) const;
  void AddInstance(std::size_t k, int im_id, const std::string& name, const Frame& frame,
                   const Scene& scene, FrameRecords& rec, Jobs& jobs) const;
  void AddSensorLayers(const std::string& name, const Frame& frame, const SensorFrame& sensor,
                       FrameRecords& rec, Jobs& jobs) const;
  void Commit(int im_id, FrameRecords& rec, const Scene& scene);

  void WriteSceneJsons() const;
  std::string CocoText();
  void Publish() const;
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

void SceneWriter::Impl::CheckFrame(int im_id, const Frame& frame, const Scene& scene,
                                   const std::string& where) const {
  if (finished) throw std::logic_error(where + "scene already finished");
  if (im_id < 0) throw std::invalid_argument(where + "im_id must be >= 0");
  if (scene_camera.count(im_id)) throw std::invalid_argument(where + "duplicate im_id");
  const CameraIntrinsics& in = frame.image.intrinsics;
  std::string error;
  if (!in.IsValid(&error)) throw std::invalid_argument(where + "intrinsics: " + error);
  const int w = in.width, h = in.height;
  CheckImage(where, frame.image.color, "image.color", w, h, CV_8UC3);
  CheckImage(where, frame.image.depth, "image.depth", w, h, CV_32F);
  CheckImage(where, frame.gt.instance_ids, "gt.instance_ids", w, h, CV_16U);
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
    CheckImage(where, g.mask, "gt.instances[" + std::to_string(k) + "].mask", w, h, CV_8U);
    CheckImage(where, g.mask_visib, "gt.instances[" + std::to_string(k) + "].mask_visib", w, h,
               CV_8U);
  }
}

void SceneWriter::Impl::AddImageJobs(const std::string& name, const std::string& rgb_rel,
                                     const Frame& frame, Jobs& jobs) const {
  const int level = options.png_compression;
  if (!frame.image.color.empty()) {
    const fs::path p = partial_dir / rgb_rel;
    const cv::Mat color = frame.image.color;
    if (options.rgb_jpg) {
      const std::vector<int> jpg = {cv::IMWRITE_JPEG_QUALITY, options.jpg_quality};
      jobs.push_back([p, color, jpg] { WriteImage(p, color, jpg); });
    } else {
      jobs.push_back([p, color, level] { WritePngFile(p, color, RgbPng(level)); });
    }
  }
  if (!frame.image.depth.empty()) {
    const fs::path p = partial_dir / "depth" / (name + ".png");
    const cv::Mat depth = frame.image.depth;
    const double depth_scale = options.depth_scale;
    jobs.push_back([p, depth, depth_scale, level] { WritePngFile(p, DepthToPng16(depth, depth_scale), DepthPng(level)); });
  }
}

// Instance k: its scene_gt and scene_gt_info entries, mask jobs, COCO annotation, target.
void SceneWriter::Impl::AddInstance(std::size_t k, int im_id, const std::string& name,
                                    const Frame& frame, const Scene& scene, FrameRecords& rec,
                                    Jobs& jobs) const {
  const int w = frame.image.intrinsics.width, h = frame.image.intrinsics.height;
  const InstanceGt& g = frame.gt.instances[k];
  rec.gt_list.push_back(json{{"obj_id", g.obj_id},
                             {"cam_R_m2c", RowMajor(g.cam_from_obj.linear())},
                             {"cam_t_m2c", Vec(g.cam_from_obj.translation() * 1000.0)}});
  rec.info_list.push_back(json{{"bbox_obj", Box(g.bbox_obj)},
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
  if (options.write_masks) {
    const int level = options.png_compression;
    const std::string mname = name + "_" + Im6(static_cast<int>(k)) + ".png";
    const fs::path pm = partial_dir / "mask" / mname, pv = partial_dir / "mask_visib" / mname;
    jobs.push_back([pm, full, level] { WritePngFile(pm, cv::Mat(full != 0), LabelPng(level)); });  // 0/255
    jobs.push_back([pv, visib, level] { WritePngFile(pv, cv::Mat(visib != 0), LabelPng(level)); });
  }
  // COCO annotation, as bop_toolkit's calc_gt_coco.py (amodal box from the mask).
  const int area = cv::countNonZero(visib);
  if (area > 0 && cv::countNonZero(full) > 0) {
    const CocoRle rle = EncodeRle(visib);
    rec.annotations.push_back(
        json{{"id", next_annotation_id + static_cast<int>(rec.annotations.size())},
             {"image_id", im_id},
             {"category_id", g.obj_id},
             {"iscrowd", 0},
             {"area", area},
             {"bbox", Box(CocoBox(full))},
             {"segmentation", json{{"counts", rle.counts}, {"size", {h, w}}}},
             {"width", w},
             {"height", h},
             {"ignore", g.visib_fract < kBopTargetMinVisibFract}});
  }
  if (scene.instances[k].is_target && g.visib_fract >= kBopTargetMinVisibFract) ++rec.targets[g.obj_id];
}

// depth_invalid/ and its counts; depth_exact/ when the measured depth differs.
void SceneWriter::Impl::AddSensorLayers(const std::string& name, const Frame& frame,
                                        const SensorFrame& sensor, FrameRecords& rec,
                                        Jobs& jobs) const {
  const int level = options.png_compression;
  if (!sensor.invalid_reason.empty()) {
    std::error_code ec;
    fs::create_directories(partial_dir / "depth_invalid", ec);
    const fs::path p = partial_dir / "depth_invalid" / (name + ".png");
    const cv::Mat reason = sensor.invalid_reason;
    jobs.push_back([p, reason, level] { WritePngFile(p, reason, LabelPng(level)); });
    rec.invalid_counts = InvalidCounts(reason);
  }
  if (!sensor.depth_exact.empty() && !frame.image.depth.empty() &&
      ImagesDiffer(frame.image.depth, sensor.depth_exact)) {
    std::error_code ec;
    fs::create_directories(partial_dir / "depth_exact", ec);
    const fs::path p = partial_dir / "depth_exact" / (name + ".png");
    const cv::Mat exact = sensor.depth_exact;
    const double depth_scale = options.depth_scale;
    jobs.push_back([p, exact, depth_scale, level] { WritePngFile(p, DepthToPng16(exact, depth_scale), DepthPng(level)); });
  }
}

void SceneWriter::Impl::Commit(int im_id, FrameRecords& rec, const Scene& scene) {
  if (!rec.invalid_counts.is_null()) scene_depth_invalid_info[im_id] = rec.invalid_counts;
  scene_camera[im_id] = rec.camera_entry;
  scene_gt[im_id] = rec.gt_list;
  scene_gt_info[im_id] = rec.info_list;
  coco_images.push_back(rec.coco_image);
  next_annotation_id += static_cast<int>(rec.annotations.size());
  for (json& a : rec.annotations) coco_annotations.push_back(std::move(a));
  for (const auto& [obj_id, n] : rec.targets) target_counts[{im_id, obj_id}] += n;
  for (const ObjectInstance& inst : scene.instances) seen_obj_ids.insert(inst.obj_id);
}

void SceneWriter::Impl::Add(int im_id, const Frame& frame, const Scene& scene,
                            const SensorFrame* sensor, const std::string& where) {
  CheckFrame(im_id, frame, scene, where);
  // Nothing below throws on bad input; the annotations are committed only at the end, so
  // a failed AddFrame (I/O error) leaves the scene's records unchanged.
  const CameraIntrinsics& in = frame.image.intrinsics;
  const std::string name = Im6(im_id);
  const std::string rgb_rel = "rgb/" + name + (options.rgb_jpg ? ".jpg" : ".png");
  Jobs jobs;  // each encodes and writes one file
  AddImageJobs(name, rgb_rel, frame, jobs);
  FrameRecords rec;
  const Eigen::Isometry3d cam_from_world = frame.image.world_from_cam.inverse();
  rec.camera_entry = json{{"cam_K", RowMajor(in.K())},
                          {"depth_scale", options.depth_scale},
                          {"cam_R_w2c", RowMajor(cam_from_world.linear())},
                          {"cam_t_w2c", Vec(cam_from_world.translation() * 1000.0)}};
  rec.coco_image = json{{"id", im_id},          {"file_name", rgb_rel}, {"width", in.width},
                        {"height", in.height},  {"license", 1},         {"coco_url", ""},
                        {"flickr_url", ""}};
  for (std::size_t k = 0; k < frame.gt.instances.size(); ++k) {
    AddInstance(k, im_id, name, frame, scene, rec, jobs);
  }
  if (sensor) AddSensorLayers(name, frame, *sensor, rec, jobs);
  // Encode and write every image of the frame in parallel (the first failure, e.g. an I/O
  // error, is rethrown here; nothing is committed then).
  ParallelFor(jobs.size(), 0, [&](std::size_t i) { jobs[i](); });
  Commit(im_id, rec, scene);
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

void SceneWriter::Impl::WriteSceneJsons() const {
  const auto entries = [](const std::map<int, json>& m) {
    std::vector<std::pair<std::string, json>> e;
    for (const auto& [id, v] : m) e.emplace_back(std::to_string(id), v);
    return e;
  };
  WriteText(partial_dir / "scene_camera.json", FormatTopDict(entries(scene_camera)));
  WriteText(partial_dir / "scene_gt.json", FormatTopDict(entries(scene_gt)));
  WriteText(partial_dir / "scene_gt_info.json", FormatTopDict(entries(scene_gt_info)));
  if (!scene_depth_invalid_info.empty()) {
    WriteText(partial_dir / "scene_depth_invalid_info.json",
              FormatTopDict(entries(scene_depth_invalid_info)));
  }
}

// scene_gt_coco.json (sorts coco_images by id).
std::string SceneWriter::Impl::CocoText() {
  std::vector<int> cats = category_ids;
  if (cats.empty()) cats.assign(seen_obj_ids.begin(), seen_obj_ids.end());
  json categories = json::array();
  for (int id : cats) {
    categories.push_back(
        json{{"id", id}, {"name", std::to_string(id)}, {"supercategory", dataset_name}});
  }
  std::sort(coco_images.begin(), coco_images.end(),
            [](const json& a, const json& b) { return a["id"] < b["id"]; });
  json coco{{"info", json{{"description", dataset_name + "_" + split},
                          {"url", kBopToolkitUrl},
                          {"version", "0.1.0"},
                          {"contributor", ""}}},
            {"licenses", json::array()},
            {"categories", categories},
            {"images", coco_images},
            {"annotations", coco_annotations}};
  return FormatCoco(coco);
}

// The final name appears only with every file in place.
void SceneWriter::Impl::Publish() const {
  std::error_code ec;
  if (fs::exists(final_dir)) {
    const fs::path old = final_dir.string() + ".old.partial";
    fs::remove_all(old, ec);
    fs::rename(final_dir, old, ec);
    if (ec) throw std::runtime_error(final_dir.string() + ": cannot move aside: " + ec.message());
    fs::rename(partial_dir, final_dir, ec);
    if (ec) throw std::runtime_error(partial_dir.string() + ": rename failed: " + ec.message());
    fs::remove_all(old, ec);
  } else {
    fs::rename(partial_dir, final_dir, ec);
    if (ec) throw std::runtime_error(partial_dir.string() + ": rename failed: " + ec.message());
  }
}

std::vector<BopTarget> SceneWriter::Finish() {
  Impl& s = *impl_;
  if (s.finished) throw std::logic_error("SceneWriter::Finish: called twice");
  s.WriteSceneJsons();
  if (s.options.write_coco) WriteText(s.partial_dir / "scene_gt_coco.json", s.CocoText());
  s.Publish();
  s.finished = true;
  return Targets();
}

// ------------------------------------------------------------------ BopWriter

BopWriter::BopWriter(const fs::path& root, BopWriterOptions options)
    : root_(root), options_(std::move(options)) {
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument("BopWriterOptions: " + error);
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

}  // namespace testbed
