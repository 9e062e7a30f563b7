#pragma once
// TOD modelbase (paper 003, section 3.2.1): per template object a set of model features
// (p, d), p the 3D point in object coordinates (metres), d the ORB descriptor (32 bytes)
// of a keypoint found inside a training view's region of interest. Built from
// LearnedView values (detectors/tod/learning.h); cached on disk under a SHA-1 of the
// feature parameters, the learning options and the models' geometry and textures.
//
// Private to detectors/tod (includes OpenCV).
//
//   OrbOptions orb;                                  // thesis table 4.1
//   ObjectModel m = BuildObjectModel(1, views, orb, 0.5);
//   Modelbase mb; mb.objects.push_back(std::move(m));
//   SaveModelbase(mb, dir / "modelbase.bin");
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include "detectors/tod/learning.h"
#include "detectors/training_renderer.h"

namespace testbed::tod {

// Feature extraction. ORB (thesis table 4.1: n_features 5000, octaves 3, scale 1.2;
// binary CV_8U x 32 descriptors) or SIFT (the thesis' comparison; cv::SIFT, float CV_32F x
// 128 descriptors; n_features applies, octaves / scale_factor / edge / fast thresholds are
// ORB-only).
struct OrbOptions {
  std::string extractor = "orb";  // "orb" | "sift"
  int n_features = 5000;
  int octaves = 3;
  double scale_factor = 1.2;
  int edge_threshold = 31;  // OpenCV default; also the patch size
  int fast_threshold = 20;  // OpenCV default
};

using FeatureOptions = OrbOptions;

struct Features {
  std::vector<cv::KeyPoint> keypoints;  // pixel coordinates of the (full-size) image
  cv::Mat descriptors;                  // ORB: CV_8U, n x 32; SIFT: CV_32F, n x 128
};

// Descriptor matrix type / width of an extractor (an empty matrix of the right shape).
cv::Mat EmptyDescriptors(const OrbOptions& options);

// ORB (or SIFT) on the greyscale of `image` (CV_8UC3 BGR or CV_8U); keypoints only where `mask`
// (CV_8U, same size, or empty) is non-zero. Deterministic.
Features ExtractFeatures(const cv::Mat& image, const OrbOptions& options, const cv::Mat& mask = {});

// The model of one object.
struct ObjectModel {
  int obj_id = 0;
  cv::Mat descriptors;              // n rows: CV_8U x 32 (ORB) or CV_32F x 128 (SIFT)
  std::vector<cv::Point3f> points;  // n, object frame, metres
  std::vector<int> view_of;         // n, index of the training view the feature came from
  std::vector<int> features_per_view;  // keypoints with a valid 3D point, per view
  // Learning statistics (of the views this model was built from).
  int views_rendered = 0, views_posed = 0, views_fallback = 0, views_failed = 0;
  double median_translation_error_m = 0, median_rotation_error_deg = 0, learn_seconds = 0;
  int NumFeatures() const { return static_cast<int>(points.size()); }
};

struct Modelbase {
  std::vector<ObjectModel> objects;  // ascending obj_id
  int NumFeatures() const {
    int n = 0;
    for (const ObjectModel& o : objects) n += o.NumFeatures();
    return n;
  }
};

// Model features of one object from its training views. Each view's colour (and mask,
// depth, intrinsics) is first resized by `image_scale` (1 = as rendered; < 1 to bring
// training views to the query camera's scale). A keypoint becomes a model feature when
// it lies inside the mask and the median of the valid depths in its 3x3 neighbourhood
// (>= 5 valid) exists: p = obj_from_cam * backproject(u, v, z).
ObjectModel BuildObjectModel(int obj_id, const std::vector<LearnedView>& views,
                             const OrbOptions& options, double image_scale = 1.0);

// A LearnedView from a TrainingRenderer view (exact pose, the renderer's mask): fast
// views for tests and for the "renderer" pose source.
LearnedView LearnedViewFromTraining(const TrainingView& view, int view_index);
std::vector<LearnedView> LearnedViewsFromTraining(const std::vector<TrainingView>& views);

// Bytes describing a model for cache keys: id, vertices, uvs, triangles, material
// colours and texture pixels.
std::string ModelFingerprint(const ModelLibrary& library, int obj_id);

// Binary cache file (either descriptor type; files of the ORB-only v1 format still load). Save writes atomically (temp file + rename). Load returns false on a
// missing, truncated or foreign file (the caller then rebuilds).
void SaveModelbase(const Modelbase& modelbase, const std::filesystem::path& file);
bool LoadModelbase(const std::filesystem::path& file, Modelbase* modelbase);

}  // namespace testbed::tod
