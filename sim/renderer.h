#pragma once
// The Embree ray caster: renders colour, depth, instance ids, normals, object
// coordinates and exact per-instance ground truth for any camera of a scene.
//
// One Embree BVH is built per model (on first use) and shared by every instance of
// it; a scene is a top-level BVH of instances, so moving objects only rebuilds that
// small top level. Embree and TBB stay behind the pimpl.
//
//   ModelLibrary lib = ModelLibrary::Default();
//   Renderer renderer(lib);
//   renderer.SetScene(scene);                       // throws on an unknown model id
//   Frame f = renderer.Render(scene.cameras[0], RenderOptions{});
//
// Output is a pure function of (scene, camera, options): identical for any thread count.
#include <memory>

#include "models/model_library.h"
#include "scenes/scene.h"
#include "sim/frame.h"

namespace testbed {

struct RenderOptions {
  bool color = true;
  bool depth = true;
  bool ground_truth = true;    // instance ids, per-instance masks and counts
  bool normals = false;        // FrameGroundTruth::normals
  bool object_coords = false;  // FrameGroundTruth::object_coords
  bool shadows = false;        // shadow rays (also on when Scene::shadows is set)
  int threads = 0;             // 0 = all cores
};

struct BuildStats {
  double build_ms = 0;     // last SetScene: model BVHs built + top-level commit
  std::size_t triangles = 0;     // unique triangles held in model BVHs
  std::size_t instances = 0;
  std::size_t bvh_bytes = 0;     // memory Embree reports for BVHs and buffers
};

class Renderer {
 public:
  explicit Renderer(const ModelLibrary& library);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Makes `scene` current; reuses model BVHs already built. Throws on unknown ids.
  void SetScene(const Scene& scene);
  Frame Render(const CameraSpec& camera, const RenderOptions& options) const;

  // Depth only through rtcIntersect16 packets, hit distance only: the baseline that
  // benchmarks compare Render against. Returns ray distance (not z) per pixel, 0 on miss.
  cv::Mat RawDepth(const CameraSpec& camera, int threads = 0) const;

  BuildStats Stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace testbed
