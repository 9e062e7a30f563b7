#pragma once
// Paper 002's local shape descriptors, computed by PCL at seed vertices of a surface
// mesh (surface.h): SI (spin image, 153), 3DSC (3D shape context, 1980), FPFH (33),
// USC (unique shape context, 1960), SHOT (352) and ROPS (rotational projection
// statistics, 135; the only one that reads the triangles). The support radius is the
// paper's multiplier times the mesh resolution (SI 20, 3DSC 22.5, FPFH 17.5, USC 25,
// SHOT 17.5, ROPS 20).
//
//   const Descriptor d = ParseDescriptor("shot");
//   cv::Mat rows = ComputeDescriptors(mesh, seeds, d, RadiusMultiplier(d) * resolution_m);
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "models/mesh.h"

namespace testbed {
namespace local_shape {

enum class Descriptor { kSI, k3DSC, kFPFH, kUSC, kSHOT, kROPS };

// "si", "3dsc", "fpfh", "usc", "shot", "rops"; throws std::invalid_argument otherwise.
Descriptor ParseDescriptor(const std::string& name);
std::string DescriptorName(Descriptor d);  // the lower-case key above
std::string DescriptorLabel(Descriptor d); // the paper's spelling: SI, 3DSC, FPFH, ...
const std::vector<Descriptor>& AllDescriptors();
double RadiusMultiplier(Descriptor d);     // the paper's multiplier of the mesh resolution
int DescriptorLength(Descriptor d);

// One row (CV_32F, DescriptorLength columns) per seed (indices into mesh.positions),
// support radius `radius_m`. A seed PCL cannot describe (too few neighbours, NaN) gets
// a row of NaN; callers skip such rows (RowIsValid). Deterministic.
// Seeds are described in fixed chunks on up to `threads` threads (0 = all cores): the
// rows do not depend on the thread count. 3DSC and USC (a density search per neighbour)
// read the surface thinned to points about `thin_voxel_m` apart (0: the full surface;
// greedy by distance, so a rigid transform keeps the subset).
cv::Mat ComputeDescriptors(const Mesh& mesh, const std::vector<int>& seeds, Descriptor d, double radius_m,
                           int threads = 1, double thin_voxel_m = 0);

bool RowIsValid(const cv::Mat& descriptors, int row);

// 3DSC and USC count each support neighbour's neighbours within the density radius; the
// count is a function of the neighbour alone and is computed once per surface point per
// ComputeDescriptors call (default on). Off: every count searched again (the reference the
// tests compare against). Process-wide.
void SetShapeContextDensityCache(bool on);

}  // namespace local_shape
}  // namespace testbed
