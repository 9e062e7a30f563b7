#pragma once
// The stages of paper 002's pipeline shared by the detector (local_shape_detector.h) and
// the feature-matching benchmark (matching_benchmark.h): what is learned of a model and
// what is computed of a depth view. Internal to detectors/local_shape and its tests.
//
//   PipelineOptions o;                     // the paper's defaults
//   ModelData m = LearnModel(*library.Get(9), o);
//   SceneData s = DescribeScene(image, o, SceneSeedVoxel(o, {m.seed_voxel_m}));
#include <Eigen/Geometry>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "detectors/local_shape/descriptors.h"
#include "detectors/local_shape/recognition.h"
#include "detectors/local_shape/surface.h"
#include "detectors/training_renderer.h"
#include "models/model_library.h"
#include "sim/frame.h"

namespace testbed {
namespace local_shape {

struct PipelineOptions {
  Descriptor descriptor = Descriptor::kROPS;
  double resolution_m = 0.002;        // mesh resolution the radius multipliers scale
  double model_resolution_m = 0.003;  // model mesh edge bound: mean edge ~ the scene mesh's
  int model_views = 42;               // view-sphere renders for the model's visible surface
  int model_seeds = 1000;             // paper: about 1000 voxel seeds per object
  double scene_seed_factor = 0.5;     // scene voxel = factor x median model voxel (paper: doubled resolution)
  SceneSurfaceOptions scene;          // stride 1 (2: the paper's 0.25 decimation), long edges, table
  int flann_trees = 4, flann_checks = 512;
  RecognitionOptions recognition;
  bool remove_detected = false;       // paper's second experiment
  int threads = 0;
  double RadiusM() const { return RadiusMultiplier(descriptor) * resolution_m; }
};

struct ModelData {
  int obj_id = 0;
  Mesh surface;                          // dense, object frame
  std::vector<int> seeds;                // into surface.positions
  std::vector<Eigen::Vector3f> seed_points;
  cv::Mat descriptors;                   // one row per seed
  double seed_voxel_m = 0;
  double time_s = 0;
};

struct SceneData {
  Mesh surface;                          // camera frame
  std::vector<int> seeds;
  std::vector<Eigen::Vector3f> seed_points;
  cv::Mat descriptors;
  double resolution_m = 0;               // measured mean edge of the scene mesh
  double time_cloud_s = 0, time_mesh_s = 0, time_seeds_s = 0, time_describe_s = 0;
};

// The model as a 360-degree scan sees it: the dense mesh (DenseModelSurface) without the
// vertices no view of `renderer` (a full view sphere of `views`) sees, i.e. without the
// faces hidden inside the procedural parts' overlaps. `renderer` null or views 0: all.
ModelData LearnModel(const Model& model, const PipelineOptions& o, const TrainingRenderer* renderer = nullptr);
// What LearnModel's result depends on, as 40 hex digits: the model's geometry (id, name,
// positions, triangles, diameter), the options that shape the model surface, seeds and
// descriptors (descriptor, resolution_m, model_resolution_m, model_views, model_seeds)
// and, with views, the renderer's intrinsics; plus kModelCacheVersion (bump it when the
// descriptors' or the model surface's code changes).
std::string ModelCacheKey(const Model& model, const PipelineOptions& o, const TrainingRenderer* renderer);
// ModelData without `surface` (Detect and the matching benchmark read seeds, points,
// descriptors and the voxel only). Save writes through a temporary file and renames it;
// Load returns false on a missing or malformed file.
void SaveModelData(const ModelData& m, const std::filesystem::path& file);
bool LoadModelData(const std::filesystem::path& file, ModelData* m);
// Keeps the triangles whose three vertices are seen (facing the camera, depth within
// 2 mm in a 3 x 3 pixel neighbourhood) in at least one of `views` (object frame poses).
Mesh VisibleSurface(const Mesh& dense, const std::vector<TrainingView>& views);
// The scene voxel edge from the models' voxels (factor x median).
double SceneSeedVoxel(const PipelineOptions& o, std::vector<double> model_voxels_m);
// Mesh of the depth image (camera frame) without descriptors or seeds.
Mesh SceneMesh(const SensorImage& image, const PipelineOptions& o, double* time_cloud_s = nullptr);
// Mesh, voxel seeds of edge `seed_voxel_m` and their descriptors.
SceneData DescribeScene(const SensorImage& image, const PipelineOptions& o, double seed_voxel_m);

}  // namespace local_shape
}  // namespace testbed
