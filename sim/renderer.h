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
#include <cstdint>
#include <memory>

#include "models/model_library.h"
#include "scenes/scene.h"
#include "sim/frame.h"
#include "sim/lens.h"

namespace testbed {

// The photoreal colour mode's knobs (sim/path_tracer.h; "color_mode": "photoreal" in a
// sensor preset, assets/sensors/README.md).
struct PhotorealOptions {
  enum class Environment { kSky, kStudio, kUniform };
  int spp = 4;            // samples per pixel (stratified)
  int max_bounces = 4;    // surface interactions after the first hit
  bool denoise = true;    // edge-avoiding a-trous filter (sim/denoise.h)
  std::uint64_t seed = 0;           // sample streams: (seed, pixel, sample)
  std::uint64_t material_seed = 0;  // per-scene material draw (with the scene name)
  Environment environment = Environment::kSky;
  double environment_scale = 1.0;   // environment radiance = this x Scene::ambient
  // Point lights become squares of this side facing the table centre (soft shadows);
  // 0: ideal points.
  double light_size_m = 0.25;
};

struct RenderOptions {
  bool color = true;
  bool depth = true;
  bool ground_truth = true;    // instance ids, per-instance masks and counts
  bool normals = false;        // FrameGroundTruth::normals
  bool object_coords = false;  // FrameGroundTruth::object_coords
  bool ir_reflectance = false; // FrameGroundTruth::ir_reflectance (active sensors)
  bool shadows = false;        // shadow rays (also on when Scene::shadows is set)
  // Trilinear mip-mapped texture filtering, the level from the pixel footprint (depth /
  // focal length / |cos|); false: bilinear on the full-resolution texture (aliases at
  // grazing angles and in the distance; kept for comparisons).
  bool mipmaps = true;
  // kFast: Lambert + ambient at the pixel centre. kPhotoreal: the path tracer on the same
  // scene (sim/path_tracer.h); depth, ids, normals, masks and all ground truth still come
  // from the pixel-centre pass and are byte-identical to kFast.
  enum class ColorMode { kFast, kPhotoreal };
  ColorMode color_mode = ColorMode::kFast;
  PhotorealOptions photoreal;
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
  // Same layers and ground truth, for a camera whose per-pixel rays come from `rays`
  // (sim/lens.h, e.g. a distorted lens); rays.width/height must match the intrinsics.
  // Depth is z along each ray (the table's rays have z = 1).
  Frame Render(const CameraSpec& camera, const RenderOptions& options,
               const RayTable& rays) const;

  // Depth only through rtcIntersect16 packets, hit distance only: the baseline that
  // benchmarks compare Render against. Returns ray distance (not z) per pixel, 0 on miss.
  cv::Mat RawDepth(const CameraSpec& camera, int threads = 0) const;

  // Shadow test towards an emitter (structured-light projector, stereo right camera):
  // for each pixel with points_in_cam z > 0 (CV_32FC3, camera frame, metres), whether
  // the segment from that surface point to `emitter_in_cam` (camera frame) is blocked by
  // the current scene. Returns CV_8U, 1 = blocked, 0 = free or no point. Incoherent
  // rtcOccluded16 packets; identical for any thread count.
  cv::Mat Occluded(const CameraSpec& camera, const cv::Mat& points_in_cam,
                   const Eigen::Vector3d& emitter_in_cam, int threads = 0) const;

  BuildStats Stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace testbed
