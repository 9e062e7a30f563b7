#pragma once
// The model library: every object the testbed can place in a scene, by stable id.
//
// It holds the built-in procedural objects (procedural.h, ids 1..99) and any folder of
// user or real models described by JSON manifests (one per model, e.g.
// {"id": 101, "name": "ycb_cracker_box", "file": "ycb/003_cracker_box/textured.obj",
// "units": "m"}; the manifest format is documented in assets/models/README.md). A
// relative `file` is resolved against the manifest's folder. Manifests are read strictly
// through the core JSON reader: a bad one throws JsonError "MANIFEST: /json/path:
// constraint". Meshes of manifest models load on first use (Get), so listing a library
// is cheap. All methods are thread-safe after construction.
//
//   ModelLibrary lib = ModelLibrary::Builtin();
//   lib.AddFolder(AssetsDir() / "models");           // throws on a bad manifest
//   std::shared_ptr<const Model> m = lib.Get(3);     // throws on an unknown id
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "models/mesh.h"

namespace testbed {

struct ContinuousSymmetry {
  Eigen::Vector3d axis{0, 0, 1};    // unit, object frame
  Eigen::Vector3d offset{0, 0, 0};  // a point on the axis, metres
};

struct ModelInfo {
  double diameter = 0;           // largest vertex-to-vertex distance, metres
  Eigen::Vector3d min{0, 0, 0};  // bounding box corner, metres
  Eigen::Vector3d size{0, 0, 0};  // bounding box extent, metres
  std::vector<Eigen::Isometry3d> symmetries_discrete;  // obj_from_obj, excluding identity
  std::vector<ContinuousSymmetry> symmetries_continuous;
};

// Computes diameter (exact over the convex hull candidates) and bounding box.
ModelInfo ComputeModelInfo(const Mesh& mesh);

struct Model {
  int id = 0;            // stable, > 0; BOP obj_id
  std::string name;      // unique, snake_case
  std::string category;  // "box", "can", "tool", "part", "scan", ...
  std::string source;    // "builtin" or the mesh file path
  bool textured = false;
  Mesh mesh;
  ModelInfo info;
};

// What is known about a model before its mesh is loaded.
struct ModelEntry {
  int id = 0;
  std::string name;
  std::string category;
  std::string source;
  bool textured = false;
};

class ModelLibrary {
 public:
  ModelLibrary() = default;
  ModelLibrary(const ModelLibrary&) = delete;
  ModelLibrary& operator=(const ModelLibrary&) = delete;
  ModelLibrary(ModelLibrary&&) noexcept;
  ModelLibrary& operator=(ModelLibrary&&) noexcept;

  // The built-in procedural objects only.
  static ModelLibrary Builtin();
  // Built-in objects plus the manifests under assets/models (real models among them).
  static ModelLibrary Default();

  // Adds a fully built model; throws std::invalid_argument on a duplicate id or name.
  void Add(Model model);
  // Adds every *.json manifest found (recursively) under `folder`; throws JsonError
  // (a std::runtime_error) "MANIFEST: /key: constraint" on bad input, also for a missing
  // mesh file or a duplicate id / name, and std::runtime_error for a missing folder.
  void AddFolder(const std::filesystem::path& folder);
  void AddManifest(const std::filesystem::path& manifest);

  bool Contains(int id) const;
  // Loads on first use; throws std::out_of_range("unknown model id N") or, when the
  // mesh cannot be loaded, JsonError "MANIFEST: /file: MESH: problem".
  std::shared_ptr<const Model> Get(int id) const;
  std::vector<int> Ids() const;  // ascending
  std::vector<ModelEntry> Entries() const;  // ascending id
  int IdOf(const std::string& name) const;  // throws std::out_of_range

 private:
  struct Slot {
    ModelEntry entry;
    std::filesystem::path manifest;  // empty for models added directly
    mutable std::shared_ptr<const Model> model;
  };
  std::map<int, Slot> slots_;
  mutable std::unique_ptr<std::mutex> mutex_ = std::make_unique<std::mutex>();
};

}  // namespace testbed
