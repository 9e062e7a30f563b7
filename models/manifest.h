#pragma once
// PRIVATE to models/*.cc: strict reading of one model manifest (file format:
// assets/models/README.md) through the core JSON reader. Every problem throws JsonError
// "MANIFEST: /json/path: constraint".
#include <filesystem>
#include <vector>

#include "models/model_library.h"

namespace testbed {
namespace models_internal {

struct Manifest {
  ModelEntry entry;
  std::filesystem::path file;  // the mesh, resolved against the manifest's folder
  double scale = 1.0;          // metres per file unit
  std::vector<Eigen::Isometry3d> symmetries_discrete;
  std::vector<ContinuousSymmetry> symmetries_continuous;
};

Manifest ParseManifest(const std::filesystem::path& manifest);

}  // namespace models_internal
}  // namespace testbed
