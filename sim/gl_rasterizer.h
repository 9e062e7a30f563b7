#pragma once
// An OpenGL (OSMesa, software llvmpipe) rasteriser of scenes: an implementation of
// depth / instance-id / colour rendering that shares no code with the Embree ray caster
// (renderer.h), so tests can cross-check the two, and a fast path for previews and
// overlays in reports.
//
// Output conventions are those of sim/frame.h: depth CV_32F metres of z along the optical
// axis (0 = nothing), instance ids CV_16U (k + 1 for scene.instances[k], 0 for background
// and the support plane), colour CV_8UC3 BGR, row 0 at the top of the image. Pixel (u, v)
// is sampled at its centre, image coordinates (u, v) (OpenCV convention), so the
// projection is exactly the pinhole of CameraIntrinsics. As in the ray caster, surfaces
// nearer than CameraSpec::min_depth_m or farther than max_depth still occlude and keep their
// instance id but get depth 0 (the clip planes sit at min(1 mm, min_depth / 2) and
// max(10 km, 10 max_depth)).
//
// Shading follows the ray caster: albedo x (ambient + sum_i intensity_i max(0, n . l_i)),
// albedo = material base colour x texture (bilinear, wrap) x vertex colour when present,
// shading normal interpolated and flipped to face the camera (the geometric normal for
// meshes without normals), no shadows, at most 16 lights. The support plane is drawn with
// the ray caster's texture (ProceduralTexture(kind, 512, seed 5) or an image file) sampled
// at world (x, y) / texture_scale and tinted by its colour.
//
// Depth is exact to float precision: camera-space z is interpolated perspective-correctly
// and written to a 32-bit float colour attachment; visibility uses a
// GL_DEPTH_COMPONENT32F buffer holding z / far (linear), so neither is quantised.
//
//   ModelLibrary lib = ModelLibrary::Builtin();
//   GlRasterizer gl(lib);                       // creates its own OSMesa context
//   GlFrame f = gl.Render(scene, scene.cameras[0]);
//
// Threading: each GlRasterizer owns one OSMesa context. Render() is serialised by a
// mutex inside the instance and may be called from any thread (the context is made
// current for the call and released afterwards); separate instances render
// concurrently. Model meshes and textures are uploaded on first use and cached for the
// lifetime of the instance; the library must outlive it.
#include <memory>
#include <string>

#include <opencv2/core/mat.hpp>

#include "models/model_library.h"
#include "scenes/scene.h"

namespace testbed {

struct GlFrame {
  cv::Mat depth;         // CV_32F, metres (z along the optical axis), 0 = nothing
  cv::Mat instance_ids;  // CV_16U, k + 1 = scene.instances[k], 0 = background / support
  cv::Mat color;         // CV_8UC3 BGR
};

class GlRasterizer {
 public:
  // Throws std::runtime_error when no OSMesa GL 3.3 core context can be created.
  explicit GlRasterizer(const ModelLibrary& library);
  ~GlRasterizer();
  GlRasterizer(const GlRasterizer&) = delete;
  GlRasterizer& operator=(const GlRasterizer&) = delete;

  // Renders every instance of `scene` (and its support plane) from `camera`. Throws
  // std::out_of_range on an unknown model id, std::invalid_argument on invalid
  // intrinsics or depth range, std::runtime_error on a GL failure.
  GlFrame Render(const Scene& scene, const CameraSpec& camera);

  // "4.5 (Core Profile) Mesa 22.3.6" and the like.
  std::string GlVersion() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace testbed
