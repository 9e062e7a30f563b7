#pragma once
// Surfaces for paper 002's local shape descriptors: the triangulated scene mesh of a
// depth view, the dense model mesh, mesh resolution and voxel-grid seed points.
//
// Scene (paper 3.2): the organised cloud of a depth image (sim/depth_cloud.h), decimated
// by a pixel stride (the paper's 0.25 mesh decimation = stride 2), optionally without
// the support plane (world z <= table_margin_m), triangulated by a 2D Delaunay
// triangulation (cv::Subdiv2D) of the z-normalised points (x/z, y/z), long edges
// removed; vertex normals recomputed as the area-weighted mean of the triangle normals
// (paper 4.1), turned towards the camera.
// Model: the library mesh welded and subdivided so no edge is longer than the
// resolution, with area-weighted vertex normals (outwards).
//
//   Mesh scene = SceneSurface(DepthToCloud(image), image.world_from_cam, {});
//   std::vector<int> seeds = VoxelSeeds(scene.positions, 0.005);
#include <Eigen/Geometry>
#include <vector>

#include "models/mesh.h"
#include "sim/depth_cloud.h"

namespace testbed {
namespace local_shape {

struct SceneSurfaceOptions {
  int stride_px = 1;              // keep every stride-th pixel in u and v (decimation 1/stride^2)
  double max_edge_factor = 4.0;   // drop triangles with an edge > factor x median edge
  double table_margin_m = 0.004;  // > 0: drop points with world z below this (support plane at z = 0)
};

// The camera-frame scene mesh of `cloud` (camera frame); `world_from_cam` only for the
// table margin. Vertices without a triangle are dropped. Normals unit, towards the camera.
Mesh SceneSurface(const OrganizedCloud& cloud, const Eigen::Isometry3d& world_from_cam,
                  const SceneSurfaceOptions& options);

// `mesh` welded (positions within 1e-5 m merge), its triangles bisected at their longest
// edge until no edge is longer than `resolution_m`; area-weighted vertex normals.
Mesh DenseModelSurface(const Mesh& mesh, double resolution_m);

// Mean edge length of the triangles (metres); 0 for no triangles.
double MeshResolution(const Mesh& mesh);
// Total triangle area (m^2).
double MeshArea(const Mesh& mesh);

// Voxel-grid seeds: per occupied voxel of edge `voxel_m`, the index of the point nearest
// the voxel's centroid; ascending indices (deterministic).
std::vector<int> VoxelSeeds(const std::vector<Eigen::Vector3f>& points, double voxel_m);

// The voxel edge (metres) whose VoxelSeeds count is closest to `seeds` (bisection on a
// log scale between 0.1 mm and 0.5 m; the paper tunes it to ~1000 seeds per object).
double VoxelForSeedCount(const std::vector<Eigen::Vector3f>& points, int seeds);

}  // namespace local_shape
}  // namespace testbed
