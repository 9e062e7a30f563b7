#pragma once
// BOP results files (EVAL.md section 2): pose results CSV and 2D detection JSON.
//
// Pose CSV (bop_toolkit inout.load_bop_results / save_bop_results, version "bop19"):
//   scene_id,im_id,obj_id,score,R,t,time
//   1,0,5,0.93,r11 r12 r13 r21 r22 r23 r31 r32 r33,tx ty tz,0.25
// R row-major (9 space-separated numbers), t in millimetres, time in seconds for the
// whole image (-1 = unknown). In memory cam_from_obj is in metres.
//
// Readers are strict: the first line must be exactly the header; every other non-empty
// line must parse completely; errors throw ResultsError "FILE:LINE: field NAME: what"
// (e.g. "r.csv:17: field R: expected 9 numbers, got 8"). Blank lines are skipped. A file
// with only the header gives an empty list. R must be a rotation within 1e-3
// (|R^T R - I|_max and det R > 0); it is kept as written.
//
// Writers are deterministic: numbers in their shortest round-trip form (std::to_chars),
// so reading back gives the same doubles (t up to the mm <-> m conversion).
//
// 2D detections (BOP 2022, COCO-style): a JSON list of
//   {"scene_id", "image_id", "category_id", "score", "bbox": [x, y, w, h],
//    "segmentation": {"counts": [...] or "compressed", "size": [h, w]} (optional),
//    "time"}
// Errors: "FILE: [INDEX].FIELD: what".
//
//   std::vector<PoseEstimate> ests = ReadPoseResults("res/ppf_tabletop-test.csv");
//   WritePoseResults(ests, "out.csv");
#include <Eigen/Geometry>
#include <array>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "sim/bop_dataset.h"  // CocoRle

namespace testbed {

class ResultsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct PoseEstimate {
  int scene_id = 0;
  int im_id = 0;
  int obj_id = 0;
  double score = 0;
  Eigen::Isometry3d cam_from_obj = Eigen::Isometry3d::Identity();  // metres
  double time_s = -1;  // seconds for the whole image; < 0 = unknown
};

inline constexpr const char* kPoseResultsHeader = "scene_id,im_id,obj_id,score,R,t,time";

// `source_name` names the input in error messages (usually the file name).
std::vector<PoseEstimate> ParsePoseResults(const std::string& text, const std::string& source_name);
std::vector<PoseEstimate> ReadPoseResults(const std::filesystem::path& file);
std::string FormatPoseResults(const std::vector<PoseEstimate>& estimates);
void WritePoseResults(const std::vector<PoseEstimate>& estimates, const std::filesystem::path& file);

struct Detection2d {
  int scene_id = 0;
  int image_id = 0;
  int category_id = 0;  // obj_id
  double score = 0;
  std::array<double, 4> bbox{0, 0, 0, 0};  // [x, y, w, h] pixels
  bool has_segmentation = false;
  CocoRle segmentation;  // uncompressed counts (compressed input is decoded)
  double time_s = -1;
};

std::vector<Detection2d> ParseDetections2d(const std::string& text, const std::string& source_name);
std::vector<Detection2d> ReadDetections2d(const std::filesystem::path& file);
std::string FormatDetections2d(const std::vector<Detection2d>& detections);
void WriteDetections2d(const std::vector<Detection2d>& detections, const std::filesystem::path& file);

// Decodes pycocotools' compressed RLE string (rleFrString) into run lengths; throws
// std::invalid_argument on a malformed string.
std::vector<int> DecodeCocoRleString(const std::string& counts);

}  // namespace testbed
