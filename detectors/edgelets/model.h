#pragma once
// What the edgelets pipeline learns (paper 000, III-C and IV): per training view (views
// coarsely sampled around the viewing hemisphere by the TrainingRenderer) its edgelets,
// outline and what 6D placement needs; the fixed paths (the best `paths` of
// `random_paths` random ones, ranked by how many constellations they find over all
// training views); one PathLibrary per chosen path over every view of every object.
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "detectors/edgelets/library.h"
#include "detectors/edgelets/search.h"
#include "detectors/training_renderer.h"

namespace testbed::edgelets {

// What places a 2D detection of a view in 3D (depth background subtraction to 6D).
struct ViewPose {
  Eigen::Isometry3d cam_from_obj = Eigen::Isometry3d::Identity();
  Eigen::Vector3d centre_in_obj = Eigen::Vector3d::Zero();  // bounding-box centre
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();      // its projection in the view
  std::vector<Eigen::Vector2d> sample_px;                   // pixels of the object...
  std::vector<float> sample_depth_m;                        // ...and their depth in the view
  std::vector<Eigen::Vector3f> points_obj;                  // the samples in the object frame
};

struct TrainOptions {
  EdgeletOptions edgelets;
  int views = 40;
  double view_radius_m = 1.0;
  int n = 5;
  int paths = 6;
  int random_paths = 100;
  double eps_rad = 0.02 * 2 * kPi;
  double min_turn_rad = 30 * kPi / 180;
  std::uint64_t path_seed = 1;
  int max_per_start = 16;           // constellations stored per start edgelet and branch
  DescriptorTolerance tolerance;
  double min_link_px = 4, max_link_px = 250;
  int threads = 0;
};

struct PathRank {
  Path path;
  long long constellations = 0;  // over all training views
};

struct EdgeletModel {
  std::vector<ViewModel> views;
  std::vector<ViewPose> poses;        // parallel to views
  std::vector<PathRank> ranking;      // every random path, best first
  std::vector<PathLibrary> libraries; // the chosen paths
  double seconds_render = 0, seconds_edgelets = 0, seconds_paths = 0, seconds_libraries = 0;
};

// A view from a rendered training view (edgelets in the mask, outline, pose samples).
void AddTrainingView(const TrainingView& v, const EdgeletOptions& options, EdgeletModel* model);
// Renders views of every object of `obj_ids`, ranks random paths, builds libraries.
// `cache_file` non-empty: the views (edgelets, outlines, poses) are loaded from it when it
// exists, else written to it (`*loaded` tells which).
EdgeletModel TrainEdgeletModel(const TrainingRenderer& renderer, const std::vector<int>& obj_ids,
                               const TrainOptions& options, const std::string& cache_file = "",
                               bool* loaded = nullptr);
// The views of a model as a binary file, and back (false: missing or unreadable).
void SaveViews(const EdgeletModel& model, const std::string& file);
bool LoadViews(const std::string& file, EdgeletModel* model);
// Ranks paths and builds the libraries of an already filled model.views.
void BuildLibraries(const TrainOptions& options, EdgeletModel* model);

}  // namespace testbed::edgelets
