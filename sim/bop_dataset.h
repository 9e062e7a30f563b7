#pragma once
// BOP dataset writer and reader (EVAL.md section 1; thodan/bop_toolkit's format): the
// files, their layout, the atomic `.partial` publishing and the determinism rules are in
// assets/datasets/README.md. Writer: sim/bop_writer.cc; reader: sim/bop_reader.cc.
//
//   BopWriter writer(out_dir);
//   writer.WriteCamera(camera.intrinsics, 0.1);
//   writer.WriteModels(library, {1, 2, 3});
//   SceneWriter sw = writer.BeginScene("test", 0);
//   sw.AddFrame(0, frame, scene);                       // as many as you like
//   std::vector<BopTarget> targets = sw.Finish();       // atomically publishes the scene
//   writer.WriteTargets(targets);
//
//   BopReader reader(out_dir);                          // strict: throws on bad files
//   BopScene s = reader.LoadScene("test", 0);
//   cv::Mat depth_m = reader.LoadDepth(s, 0);
//
// Thread safety: SceneWriters of different scenes may run in parallel; one SceneWriter
// is not thread-safe. BopReader methods are const and thread-safe.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "models/model_library.h"
#include "scenes/scene.h"
#include "sim/frame.h"
#include "sim/sensor.h"

namespace testbed {

struct BopWriterOptions {
  // Deflate level of every PNG (rgb, depth, masks; sim/png_encode.h), 0 (stored) .. 9
  // (smallest), the scale of cv::IMWRITE_PNG_COMPRESSION. tests/sim/bop_dataset_test.cc
  // PngCompressionLevelsTradeSizeForTime prints size and time per level; 1 is the knee.
  int png_compression = 1;
  bool rgb_jpg = false;  // rgb/*.jpg instead of rgb/*.png
  int jpg_quality = 95;  // 1 .. 100
  // Depth PNG resolution: depth_mm = png value * depth_scale (0.1: 0.1 mm steps, up to
  // 6.5535 m; farther depth is clamped to 65535).
  double depth_scale = 0.1;
  bool write_masks = true;  // mask/ and mask_visib/
  bool write_coco = true;   // scene_gt_coco.json
  // COCO categories' supercategory and info.description prefix; empty: the root folder name.
  std::string dataset_name;
  // Returns false and names the field, its value and the constraint.
  bool IsValid(std::string* error) const;
};

// A target instance counts in test_targets_bop19.json (and is not "ignore" in the COCO
// annotations) when at least this fraction of it is visible (BOP19's rule).
inline constexpr double kBopTargetMinVisibFract = 0.1;

// One entry of test_targets_bop19.json.
struct BopTarget {
  int scene_id = 0;
  int im_id = 0;
  int obj_id = 0;
  int inst_count = 0;  // instances of obj_id in the image with visib_fract >= kBopTargetMinVisibFract
  bool operator==(const BopTarget& o) const {
    return scene_id == o.scene_id && im_id == o.im_id && obj_id == o.obj_id &&
           inst_count == o.inst_count;
  }
};

// COCO uncompressed RLE (BOP's pycoco_utils.binary_mask_to_rle): column-major runs,
// starting with a run of zeros (0 when the first pixel is set). size = [h, w].
struct CocoRle {
  std::vector<int> counts;
  int height = 0;
  int width = 0;
};
CocoRle EncodeRle(const cv::Mat& mask);  // CV_8U, non-zero = set
cv::Mat DecodeRle(const CocoRle& rle);   // CV_8U 0/255

class SceneWriter {
 public:
  SceneWriter(SceneWriter&&) noexcept;
  SceneWriter& operator=(SceneWriter&&) noexcept;
  // Without Finish() the `.partial` folder stays behind (as after a crash).
  ~SceneWriter();

  // Writes the images and masks of one frame and records its annotations. `scene` is the
  // scene the frame was rendered from (same instance order as frame.gt.instances).
  // Throws std::invalid_argument on inconsistent input (duplicate im_id, sizes, missing
  // ground truth) and std::runtime_error on I/O failure.
  void AddFrame(int im_id, const Frame& frame, const Scene& scene);
  // AddFrame(im_id, f.frame, scene) plus the sensor layers: depth_invalid/{im_id:06d}.png
  // (CV_8U DepthInvalid codes), the per-image counts of each reason in
  // scene_depth_invalid_info.json ({"im_id": {"valid": n, "no_surface": n, ...}}), and
  // depth_exact/{im_id:06d}.png (same encoding as depth/) when the measured depth differs
  // from the exact one (noisy sensors).
  void AddSensorFrame(int im_id, const SensorFrame& f, const Scene& scene);
  // Targets of the frames added so far (sorted by im_id, obj_id; inst_count > 0 only).
  std::vector<BopTarget> Targets() const;
  // Writes the JSON files and renames the folder to its final name. Returns Targets().
  std::vector<BopTarget> Finish();
  const std::filesystem::path& PartialDir() const;
  const std::filesystem::path& FinalDir() const;

 private:
  friend class BopWriter;
  struct Impl;
  explicit SceneWriter(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

class BopWriter {
 public:
  // Creates `root` if needed. Throws std::invalid_argument on bad options.
  explicit BopWriter(const std::filesystem::path& root, BopWriterOptions options = {});

  const std::filesystem::path& Root() const { return root_; }
  const BopWriterOptions& Options() const { return options_; }

  // camera.json: {cx, cy, depth_scale, fx, fy, height, width}. With a camera_type
  // (several sensors, BOP's T-LESS / HB convention: split {split}_{type}) the file is
  // camera_{type}.json instead.
  void WriteCamera(const CameraIntrinsics& intrinsics, double depth_scale,
                   const std::string& camera_type = "");
  // models/obj_{id:06d}.ply (mm, binary, with normals) and models/models_info.json.
  void WriteModels(const ModelLibrary& library, const std::vector<int>& ids);
  // Starts `{split}/{scene_id:06d}.partial/` (an old partial folder is removed).
  SceneWriter BeginScene(const std::string& split, int scene_id) const;
  // test_targets_bop19.json (sorted by scene_id, im_id, obj_id).
  void WriteTargets(std::vector<BopTarget> targets,
                    const std::string& file_name = "test_targets_bop19.json") const;

 private:
  std::filesystem::path root_;
  BopWriterOptions options_;
  std::vector<int> model_ids_;  // from WriteModels, for COCO categories
};

// ---------------------------------------------------------------------------- reading

struct BopCamera {
  CameraIntrinsics intrinsics;
  double depth_scale = 1.0;
};

// One ground-truth instance of one image: scene_gt.json and scene_gt_info.json.
struct BopGt {
  int gt_id = 0;
  int obj_id = 0;
  Eigen::Isometry3d cam_from_obj = Eigen::Isometry3d::Identity();  // metres
  bool has_info = false;  // scene_gt_info.json present
  int px_count_all = 0;
  int px_count_valid = 0;
  int px_count_visib = 0;
  double visib_fract = 0;
  std::array<int, 4> bbox_obj{-1, -1, -1, -1};
  std::array<int, 4> bbox_visib{-1, -1, -1, -1};
};

struct BopImage {
  int im_id = 0;
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  double depth_scale = 1.0;
  bool has_world_from_cam = false;  // cam_R_w2c / cam_t_w2c present
  Eigen::Isometry3d world_from_cam = Eigen::Isometry3d::Identity();  // metres
  std::vector<BopGt> gts;  // gt_id order
};

struct BopScene {
  std::string split;
  int scene_id = 0;
  std::filesystem::path dir;
  std::map<int, BopImage> images;  // by im_id
  std::vector<int> ImIds() const;
};

class BopReader {
 public:
  // Throws std::runtime_error if `root` is not a directory.
  explicit BopReader(const std::filesystem::path& root);
  const std::filesystem::path& Root() const { return root_; }

  // Every method below is strict: a missing or malformed file throws std::runtime_error
  // (JsonError "FILE: /json/pointer: constraint", e.g. ".../scene_gt.json: /3/1/cam_t_m2c:
  // must be an array of 3 numbers, got an array of 2").
  BopCamera Camera(const std::string& camera_type = "") const;  // camera[_{type}].json
  std::map<int, ModelInfo> ModelsInfo() const;  // models/models_info.json, metres
  std::filesystem::path ModelPath(int obj_id) const;
  std::vector<std::string> Splits() const;      // sorted; folders other than models/
  std::vector<int> Scenes(const std::string& split) const;  // complete scenes only, sorted
  BopScene LoadScene(const std::string& split, int scene_id) const;
  std::vector<BopTarget> Targets(const std::string& file_name = "test_targets_bop19.json") const;

  cv::Mat LoadRgb(const BopScene& scene, int im_id) const;    // CV_8UC3 BGR
  cv::Mat LoadDepth(const BopScene& scene, int im_id) const;  // CV_32F metres, 0 invalid
  cv::Mat LoadMask(const BopScene& scene, int im_id, int gt_id) const;        // CV_8U 0/255
  cv::Mat LoadMaskVisib(const BopScene& scene, int im_id, int gt_id) const;  // CV_8U 0/255

 private:
  std::filesystem::path root_;
};

}  // namespace testbed
