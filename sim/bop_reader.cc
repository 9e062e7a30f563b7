// BOP dataset reader (sim/bop_dataset.h; the files: assets/datasets/README.md). Strict on
// what it reads, through the core JSON reader: errors are JsonError
// "FILE: /json/path: constraint"; keys it does not read are ignored (BOP files of other
// tools carry more).
#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>

#include "models/image_decode.h"
#include "sim/bop_common.h"
#include "sim/bop_dataset.h"

namespace testbed {

using namespace bop_internal;

namespace {

JsonCursor RootOf(const Json& j, const fs::path& p) { return JsonCursor{&j, p.string(), ""}; }

bool Has(const JsonCursor& c, const std::string& key) { return c.IsObject() && c.value->contains(key); }

// An integer; integral floats ("3.0", as some BOP tools write them) are accepted.
int BopInt(const JsonCursor& c) {
  const Json& j = *c.value;
  if (j.is_number_float()) {
    const double v = j.get<double>();
    if (std::isfinite(v) && v == std::floor(v) && std::fabs(v) < 2e9) return static_cast<int>(v);
    c.Fail("must be an integer, got " + JsonNumberText(v));
  }
  return c.Int();
}

std::array<int, 4> Box4(const JsonCursor& c) {
  const Json& j = *c.value;
  if (!j.is_array() || j.size() != 4) {
    c.Fail("must be [x, y, w, h] (4 integers), got " +
           (j.is_array() ? "an array of " + std::to_string(j.size()) : JsonTypeName(j)));
  }
  return {BopInt(c.At(0)), BopInt(c.At(1)), BopInt(c.At(2)), BopInt(c.At(3))};
}

bool IsRotation(const Eigen::Matrix3d& r, double* err) {
  *err = (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  return !(*err > 1e-3 || r.determinant() < 0);
}

Eigen::Matrix3d Rotation(const JsonCursor& c) {
  const std::vector<double> v = c.Doubles(9);
  Eigen::Matrix3d r;
  for (int i = 0; i < 9; ++i) r(i / 3, i % 3) = v[i];
  double err = 0;
  if (!IsRotation(r, &err)) {
    c.Fail("not a rotation matrix (max |R^T R - I| = " + std::to_string(err) +
           ", det = " + std::to_string(r.determinant()) + ")");
  }
  return r;
}

// Millimetres [x, y, z] -> metres.
Eigen::Vector3d MillimetresToMetres(const JsonCursor& c) { return c.Vec3() / 1000.0; }

double OptionalDepthScale(const JsonCursor& c) {
  if (!Has(c, "depth_scale")) return 1.0;
  const JsonCursor d = c.Key("depth_scale");
  const double s = d.Double();
  if (!(s > 0)) d.Fail("must be > 0");
  return s;
}

ModelInfo ParseModelInfo(const JsonCursor& n) {
  ModelInfo mi;
  mi.diameter = n.Key("diameter").Double() / 1000.0;
  if (!(mi.diameter > 0)) n.Key("diameter").Fail("must be > 0");
  mi.min = Eigen::Vector3d(n.Key("min_x").Double(), n.Key("min_y").Double(),
                           n.Key("min_z").Double()) / 1000.0;
  mi.size = Eigen::Vector3d(n.Key("size_x").Double(), n.Key("size_y").Double(),
                            n.Key("size_z").Double()) / 1000.0;
  if (Has(n, "symmetries_discrete")) {
    const JsonCursor sd = n.Key("symmetries_discrete");
    for (std::size_t i = 0; i < sd.ArraySize(); ++i) {
      const JsonCursor e = sd.At(i);
      const std::vector<double> v = e.Doubles(16);
      Eigen::Matrix4d m;
      for (int k = 0; k < 16; ++k) m(k / 4, k % 4) = v[k];
      const Eigen::Matrix3d r = m.block<3, 3>(0, 0);
      double err = 0;
      if (!IsRotation(r, &err)) e.Fail("rotation part is not a rotation matrix");
      Eigen::Isometry3d s = Eigen::Isometry3d::Identity();
      s.linear() = r;
      s.translation() = m.block<3, 1>(0, 3) / 1000.0;
      mi.symmetries_discrete.push_back(s);
    }
  }
  if (Has(n, "symmetries_continuous")) {
    const JsonCursor sc = n.Key("symmetries_continuous");
    for (std::size_t i = 0; i < sc.ArraySize(); ++i) {
      const JsonCursor e = sc.At(i);
      ContinuousSymmetry c;
      c.axis = e.Key("axis").Vec3();
      if (c.axis.norm() < 1e-9) e.Key("axis").Fail("must be non-zero");
      c.axis.normalize();
      c.offset = MillimetresToMetres(e.Key("offset"));
      mi.symmetries_continuous.push_back(c);
    }
  }
  return mi;
}

// scene_camera.json: one BopImage per key.
void LoadSceneCamera(const fs::path& p, BopScene& scene) {
  const Json j = LoadBopJson(p);
  const JsonCursor root = RootOf(j, p);
  for (auto it = ObjectOf(root).begin(); it != j.end(); ++it) {
    const int im_id = ParseIdKey(root, it.key());
    const JsonCursor n = root.Key(it.key());
    BopImage im;
    im.im_id = im_id;
    const std::vector<double> k = n.Key("cam_K").Doubles(9);
    for (int i = 0; i < 9; ++i) im.K(i / 3, i % 3) = k[i];
    im.depth_scale = OptionalDepthScale(n);
    const bool has_r = Has(n, "cam_R_w2c"), has_t = Has(n, "cam_t_w2c");
    if (has_r != has_t) n.Fail("cam_R_w2c and cam_t_w2c must be given together");
    if (has_r) {
      Eigen::Isometry3d cam_from_world = Eigen::Isometry3d::Identity();
      cam_from_world.linear() = Rotation(n.Key("cam_R_w2c"));
      cam_from_world.translation() = MillimetresToMetres(n.Key("cam_t_w2c"));
      im.world_from_cam = cam_from_world.inverse();
      im.has_world_from_cam = true;
    }
    scene.images[im_id] = im;
  }
}

// The image of key `key` of `root`, which must be in scene_camera.json.
BopImage& ImageForKey(const JsonCursor& root, const std::string& key, BopScene& scene) {
  const int im_id = ParseIdKey(root, key);
  auto im = scene.images.find(im_id);
  if (im == scene.images.end()) root.Key(key).Fail("image not in scene_camera.json");
  return im->second;
}

// scene_gt.json: the poses of every image's instances.
void LoadSceneGt(const fs::path& p, BopScene& scene) {
  const Json j = LoadBopJson(p);
  const JsonCursor root = RootOf(j, p);
  for (auto it = ObjectOf(root).begin(); it != j.end(); ++it) {
    BopImage& im = ImageForKey(root, it.key(), scene);
    const JsonCursor list = root.Key(it.key());
    for (std::size_t g = 0; g < list.ArraySize(); ++g) {
      const JsonCursor n = list.At(g);
      BopGt gt;
      gt.gt_id = static_cast<int>(g);
      gt.obj_id = BopInt(n.Key("obj_id"));
      if (gt.obj_id <= 0) n.Key("obj_id").Fail("must be > 0");
      gt.cam_from_obj.linear() = Rotation(n.Key("cam_R_m2c"));
      gt.cam_from_obj.translation() = MillimetresToMetres(n.Key("cam_t_m2c"));
      im.gts.push_back(gt);
    }
  }
}

void ParseGtInfo(const JsonCursor& n, BopGt& gt) {
  gt.has_info = true;
  gt.px_count_all = BopInt(n.Key("px_count_all"));
  gt.px_count_valid = BopInt(n.Key("px_count_valid"));
  gt.px_count_visib = BopInt(n.Key("px_count_visib"));
  gt.visib_fract = n.Key("visib_fract").Double();
  gt.bbox_obj = Box4(n.Key("bbox_obj"));
  gt.bbox_visib = Box4(n.Key("bbox_visib"));
  if (gt.px_count_all < 0 || gt.px_count_valid < 0 || gt.px_count_visib < 0) {
    n.Fail("pixel counts must be >= 0");
  }
  if (gt.visib_fract < 0 || gt.visib_fract > 1) {
    n.Key("visib_fract").Fail("must be in [0, 1], got " + std::to_string(gt.visib_fract));
  }
}

// scene_gt_info.json (optional): one entry per scene_gt.json instance of every image.
void LoadSceneGtInfo(const fs::path& p, BopScene& scene) {
  const Json j = LoadBopJson(p);
  const JsonCursor root = RootOf(j, p);
  std::set<int> seen;
  for (auto it = ObjectOf(root).begin(); it != j.end(); ++it) {
    BopImage& im = ImageForKey(root, it.key(), scene);
    const JsonCursor list = root.Key(it.key());
    if (list.ArraySize() != im.gts.size()) {
      list.Fail("has " + std::to_string(list.ArraySize()) + " entries, scene_gt.json has " +
                std::to_string(im.gts.size()));
    }
    seen.insert(im.im_id);
    for (std::size_t g = 0; g < list.ArraySize(); ++g) ParseGtInfo(list.At(g), im.gts[g]);
  }
  for (const auto& [im_id, im] : scene.images) {
    if (!im.gts.empty() && !seen.count(im_id)) {
      root.Fail("missing image " + std::to_string(im_id) + " that scene_gt.json has");
    }
  }
}

cv::Mat ReadImage(const fs::path& p, int flags) {
  return ReadImageFile(p, flags);  // libpng's own messages stay off stderr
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
  const Json j = LoadBopJson(p);
  const JsonCursor n = RootOf(j, p);
  BopCamera c;
  c.intrinsics.fx = n.Key("fx").Double();
  c.intrinsics.fy = n.Key("fy").Double();
  c.intrinsics.cx = n.Key("cx").Double();
  c.intrinsics.cy = n.Key("cy").Double();
  c.intrinsics.width = BopInt(n.Key("width"));
  c.intrinsics.height = BopInt(n.Key("height"));
  c.depth_scale = OptionalDepthScale(n);
  std::string error;
  if (!c.intrinsics.IsValid(&error)) n.Fail(error);
  return c;
}

std::map<int, ModelInfo> BopReader::ModelsInfo() const {
  const fs::path p = root_ / "models" / "models_info.json";
  const Json j = LoadBopJson(p);
  const JsonCursor root = RootOf(j, p);
  std::map<int, ModelInfo> out;
  for (auto it = ObjectOf(root).begin(); it != j.end(); ++it) {
    const int id = ParseIdKey(root, it.key());
    if (id <= 0) root.Key(it.key()).Fail("obj_id must be > 0");
    out[id] = ParseModelInfo(root.Key(it.key()));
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
  LoadSceneCamera(scene.dir / "scene_camera.json", scene);
  LoadSceneGt(scene.dir / "scene_gt.json", scene);
  const fs::path info_path = scene.dir / "scene_gt_info.json";
  if (fs::exists(info_path)) LoadSceneGtInfo(info_path, scene);
  return scene;
}

std::vector<BopTarget> BopReader::Targets(const std::string& file_name) const {
  const fs::path p = root_ / file_name;
  const Json j = LoadBopJson(p);
  const JsonCursor root = RootOf(j, p);
  std::vector<BopTarget> out;
  for (std::size_t i = 0; i < root.ArraySize(); ++i) {
    const JsonCursor n = root.At(i);
    BopTarget t;
    t.scene_id = BopInt(n.Key("scene_id"));
    t.im_id = BopInt(n.Key("im_id"));
    t.obj_id = BopInt(n.Key("obj_id"));
    t.inst_count = BopInt(n.Key("inst_count"));
    if (t.inst_count < 0) n.Key("inst_count").Fail("must be >= 0");
    out.push_back(t);
  }
  return out;
}

cv::Mat BopReader::LoadRgb(const BopScene& scene, int im_id) const {
  ImageOf(scene, im_id);
  const fs::path png = scene.dir / "rgb" / (Im6(im_id) + ".png");
  const fs::path jpg = scene.dir / "rgb" / (Im6(im_id) + ".jpg");
  return ReadImage(fs::exists(png) ? png : jpg, cv::IMREAD_COLOR);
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
