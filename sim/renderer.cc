// The Embree ray caster (sim/renderer.h).
//
// Structure:
//   - one RTCDevice per Renderer; a memory monitor callback tracks what Embree holds;
//   - one RTCScene per model (a triangle geometry over our own shared vertex / index
//     buffers), built on first use and kept for the Renderer's life;
//   - per SetScene: a top-level RTCScene with instance k as geometry ID k and the support
//     plane (its own 2-triangle geometry) as geometry ID N, plus one "solo" scene per
//     instance (that instance alone, same transform) used for the amodal masks, so the
//     amodal rays see exactly the object-space rays the primary rays saw;
//   - Render: 4x4 pixel packets (rtcIntersect16) in 16x16 pixel tiles inside
//     tbb::parallel_for within a task_arena of options.threads threads. Shading, normals
//     and object coordinates come from the hit primID / barycentrics after the cast.
//     Every output pixel depends only on its own rays, so the result is byte-identical
//     for any thread count; the only reductions (pixel counts, boxes) are integer ones.
//   - Ray generation is pluggable: CameraRays::table (sim/lens.h RayTable) replaces the
//     pinhole formula inside FillPacket (one branch per packet); the amodal canvas
//     outside the image uses RayTable::CanvasDir (the distortion model extended past its
//     invertible radius), and the amodal rectangle of a distorted camera is the
//     distorted image of the projected box's boundary.
//
// Ground truth choices (BOP's scene_gt_info semantics, computed exactly):
//   - px_count_visib / mask_visib: pixels whose first hit is the instance, whether or
//     not the depth there is valid (inside [min_depth, max_depth]): BOP19's visibility
//     (bop_toolkit visib_mode "bop19" counts pixels with missing depth as visible), so
//     an object nearer than a sensor's minimum range is still visible in the colour
//     image and in the ground truth (px_count_valid says how much of it has depth);
//   - mask / px_count_all: the amodal silhouette = rays cast against that instance alone
//     (any forward hit, no depth range) over the projected box of its model, on the
//     3W x 3H canvas [-W, 2W) x [-H, 2H) centred on the image; px_count_all counts the
//     whole canvas, mask is its part inside the image;
//   - px_count_valid: amodal pixels inside the image where the frame depth is valid;
//   - visib_fract = px_count_visib / px_count_all; boxes [x, y, w, h], w = xmax - xmin,
//     bbox_obj on the enlarged canvas (may be negative / exceed the image).
#include "sim/renderer.h"
#include "sim/renderer_materials.h"

#include <embree3/rtcore.h>
#include <sys/mman.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <limits>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "models/model_io.h"
#include "models/procedural.h"
#include "models/textures.h"
#include "core/random.h"
#include "sim/denoise.h"
#include "sim/path_tracer.h"

namespace testbed {
namespace {

constexpr unsigned kInvalidId = RTC_INVALID_GEOMETRY_ID;
constexpr int kPacket = 4;   // packets are 4 x 4 pixels
constexpr int kTile = 16;    // parallel work items are 16 x 16 pixels
constexpr int kSupportTextureSize = 512;
constexpr std::uint64_t kSupportTextureSeed = 0x5u;

// Camera rays: origin and rotation in the world frame; the direction of pixel (u, v) is
// R * ((u - cx) / fx, (v - cy) / fy, 1), so the hit parameter t equals the depth z.
struct CameraRays {
  Eigen::Matrix3f world_R_cam;
  Eigen::Vector3f origin;
  float fx, fy, cx, cy;
  // Distorted / arbitrary cameras (sim/lens.h): per-pixel camera-frame rays with z = 1
  // replace the pinhole formula; pixels outside the table (amodal canvas) use
  // RayTable::CanvasDir. nullptr = pinhole.
  const RayTable* table = nullptr;

  explicit CameraRays(const CameraSpec& c) {
    world_R_cam = c.world_from_cam.rotation().cast<float>();
    origin = c.world_from_cam.translation().cast<float>();
    fx = static_cast<float>(c.intrinsics.fx);
    fy = static_cast<float>(c.intrinsics.fy);
    cx = static_cast<float>(c.intrinsics.cx);
    cy = static_cast<float>(c.intrinsics.cy);
  }
  Eigen::Vector3f CamDir(int u, int v) const {
    return {(static_cast<float>(u) - cx) / fx, (static_cast<float>(v) - cy) / fy, 1.0f};
  }
};

// Fills a 16-ray packet for the 4 x 4 block at (x0, y0); lanes outside [xbeg, xend) x
// [ybeg, yend) are invalid. Returns whether any lane is valid.
bool FillPacketTable(const CameraRays& cam, int x0, int y0, int xbeg, int ybeg, int xend,
                     int yend, RTCRay16& ray, int* valid);

inline bool FillPacket(const CameraRays& cam, int x0, int y0, int xbeg, int ybeg, int xend,
                       int yend, RTCRay16& ray, int* valid) {
  if (cam.table) return FillPacketTable(cam, x0, y0, xbeg, ybeg, xend, yend, ray, valid);
  bool any = false;
  const Eigen::Matrix3f& R = cam.world_R_cam;
  for (int j = 0; j < 4; ++j) {
    const int y = y0 + j;
    const float b = (static_cast<float>(y) - cam.cy) / cam.fy;
    const float rx = R(0, 1) * b + R(0, 2), ry = R(1, 1) * b + R(1, 2),
                rz = R(2, 1) * b + R(2, 2);
    const bool y_ok = y >= ybeg && y < yend;
    for (int c = 0; c < 4; ++c) {
      const int i = 4 * j + c, x = x0 + c;
      const bool ok = y_ok && x >= xbeg && x < xend;
      valid[i] = ok ? -1 : 0;
      any |= ok;
      const float a = (static_cast<float>(x) - cam.cx) / cam.fx;
      ray.org_x[i] = cam.origin.x();
      ray.org_y[i] = cam.origin.y();
      ray.org_z[i] = cam.origin.z();
      ray.tnear[i] = 0.0f;
      ray.dir_x[i] = R(0, 0) * a + rx;
      ray.dir_y[i] = R(1, 0) * a + ry;
      ray.dir_z[i] = R(2, 0) * a + rz;
      ray.time[i] = 0.0f;
      ray.tfar[i] = std::numeric_limits<float>::infinity();
      ray.mask[i] = 0xFFFFFFFFu;
      ray.id[i] = static_cast<unsigned>(i);
      ray.flags[i] = 0;
    }
  }
  return any;
}

// FillPacket for a camera with a ray table: the same arithmetic as the pinhole path
// (R * (a, b, 1) summed in the same order), so a zero-distortion table gives the same
// rays bit for bit.
bool FillPacketTable(const CameraRays& cam, int x0, int y0, int xbeg, int ybeg, int xend,
                     int yend, RTCRay16& ray, int* valid) {
  bool any = false;
  const Eigen::Matrix3f& R = cam.world_R_cam;
  const RayTable& t = *cam.table;
  for (int j = 0; j < 4; ++j) {
    const int y = y0 + j;
    const bool y_ok = y >= ybeg && y < yend;
    for (int c = 0; c < 4; ++c) {
      const int i = 4 * j + c, x = x0 + c;
      const bool ok = y_ok && x >= xbeg && x < xend;
      valid[i] = ok ? -1 : 0;
      any |= ok;
      Eigen::Vector3f d(0.0f, 0.0f, 1.0f);
      if (ok) d = (x >= 0 && x < t.width && y >= 0 && y < t.height) ? t.Dir(x, y) : t.CanvasDir(x, y);
      const float a = d.x(), b = d.y();
      ray.org_x[i] = cam.origin.x();
      ray.org_y[i] = cam.origin.y();
      ray.org_z[i] = cam.origin.z();
      ray.tnear[i] = 0.0f;
      ray.dir_x[i] = R(0, 0) * a + (R(0, 1) * b + R(0, 2));
      ray.dir_y[i] = R(1, 0) * a + (R(1, 1) * b + R(1, 2));
      ray.dir_z[i] = R(2, 0) * a + (R(2, 1) * b + R(2, 2));
      ray.time[i] = 0.0f;
      ray.tfar[i] = std::numeric_limits<float>::infinity();
      ray.mask[i] = 0xFFFFFFFFu;
      ray.id[i] = static_cast<unsigned>(i);
      ray.flags[i] = 0;
    }
  }
  return any;
}

inline bool UsableTexture(const Texture* t) {
  return t && !t->empty() &&
         t->rgb.size() >= static_cast<std::size_t>(t->width) * t->height * 3;
}

inline void ResetHits(RTCHit16& hit) {
  for (int i = 0; i < 16; ++i) {
    hit.geomID[i] = kInvalidId;
    hit.instID[0][i] = kInvalidId;
  }
}

RTCIntersectContext CoherentContext() {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  return ctx;
}

inline std::uint8_t ToByte(float x) {
  x = std::min(1.0f, std::max(0.0f, x));
  return static_cast<std::uint8_t>(x * 255.0f + 0.5f);
}

// Zero-filled image buffers straight from anonymous mmap: the kernel hands out zero
// pages lazily, so a mask whose object covers a few percent of the image costs a few
// page faults instead of a memset of the whole image (masks are ~20 images per frame).
class ZeroPageAllocator final : public cv::MatAllocator {
 public:
  cv::UMatData* allocate(int dims, const int* sizes, int type, void* data0, size_t* step,
                         cv::AccessFlag, cv::UMatUsageFlags) const override {
    std::size_t total = CV_ELEM_SIZE(type);
    for (int i = dims - 1; i >= 0; --i) {
      if (step) {
        if (data0 && step[i] != cv::Mat::AUTO_STEP) {
          total = step[i];
        } else {
          step[i] = total;
        }
      }
      total *= static_cast<std::size_t>(sizes[i]);
    }
    void* p = data0;
    if (!p) {
      p = mmap(nullptr, std::max<std::size_t>(total, 1), PROT_READ | PROT_WRITE,
               MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
      if (p == MAP_FAILED) throw std::bad_alloc();
    }
    auto* u = new cv::UMatData(this);
    u->data = u->origdata = static_cast<uchar*>(p);
    u->size = total;
    if (data0) u->flags |= cv::UMatData::USER_ALLOCATED;
    return u;
  }
  bool allocate(cv::UMatData* u, cv::AccessFlag, cv::UMatUsageFlags) const override {
    return u != nullptr;
  }
  void deallocate(cv::UMatData* u) const override {
    if (!u) return;
    if (!(u->flags & cv::UMatData::USER_ALLOCATED) && u->origdata) {
      munmap(u->origdata, std::max<std::size_t>(u->size, 1));
      u->origdata = nullptr;
    }
    delete u;
  }
};

// Never destroyed: Mats handed out may outlive any Renderer.
const ZeroPageAllocator* ZeroPages() {
  static const ZeroPageAllocator* a = new ZeroPageAllocator();
  return a;
}

cv::Mat ZeroMask(int rows, int cols) {
  cv::Mat m;
  m.allocator = const_cast<ZeroPageAllocator*>(ZeroPages());
  m.create(rows, cols, CV_8U);
  return m;
}

struct ModelData {
  std::shared_ptr<const Model> model;
  RTCScene scene = nullptr;
  std::vector<float> vertices;         // 3 n + 1 floats: Embree may read 16 bytes per vertex
  std::vector<std::uint32_t> indices;  // 3 m
  Eigen::AlignedBox3f box;
  bool has_normals = false, has_uvs = false, has_colors = false;
  double build_ms = 0;
  // Texture filtering: per material its mip pyramid (null: untextured), per triangle
  // sqrt(uv area / object area) (uv units per metre; empty without UVs).
  std::vector<const MipPyramid*> material_mips;
  std::vector<float> material_texels;  // sqrt(width x height) of its level 0, or 0
  std::vector<float> uv_per_m;

  std::size_t BufferBytes() const {
    return vertices.capacity() * sizeof(float) + indices.capacity() * sizeof(std::uint32_t);
  }
};

struct InstanceData {
  const ModelData* model = nullptr;
  Eigen::Isometry3d world_from_obj = Eigen::Isometry3d::Identity();
  Eigen::Matrix3f world_R_obj = Eigen::Matrix3f::Identity();
  RTCScene solo = nullptr;  // this instance alone (amodal masks)
};

// What the shading of one hit needs, computed from primID / barycentrics.
struct SurfacePoint {
  Eigen::Vector3f n_world;   // shading normal, unit, facing the camera
  Eigen::Vector3f ng_world;  // geometric normal, unit, facing the camera
  Eigen::Vector3f p_world;
  Eigen::Vector3f albedo;    // sRGB [0, 1]
  float ir = -1.0f;          // Material::ir_reflectance (< 0: from the albedo)
  int inst = -1;             // instance index, -1 = the support plane
  int material = 0;          // index into the instance's mesh materials
};

// One hit of a ray o + t d (d need not be unit): what Surface needs.
struct HitRecord {
  Eigen::Vector3f org, dir;
  float t;
  unsigned inst, prim;
  float u, v;
};

}  // namespace

struct Renderer::Impl {
  const ModelLibrary& library;
  RTCDevice device = nullptr;
  std::atomic<long long> embree_bytes{0};

  std::map<int, std::unique_ptr<ModelData>> models;  // built model BVHs, by obj_id
  std::map<std::string, std::shared_ptr<const Texture>> texture_cache;
  std::map<const Texture*, std::unique_ptr<MipPyramid>> mip_cache;  // by texture

  // Current scene.
  bool has_scene = false;
  Scene scene;  // copy of the description (lights, support, background, instances)
  RTCScene top = nullptr;
  std::vector<InstanceData> instances;
  unsigned support_geom_id = kInvalidId;
  std::shared_ptr<const Texture> support_texture;
  const MipPyramid* support_mips = nullptr;
  BuildStats stats;

  mutable std::mutex arena_mutex;
  mutable std::map<int, std::unique_ptr<tbb::task_arena>> arenas;

  explicit Impl(const ModelLibrary& lib) : library(lib) {
    device = rtcNewDevice(nullptr);
    if (!device) {
      throw std::runtime_error("Renderer: rtcNewDevice failed (error " +
                               std::to_string(static_cast<int>(rtcGetDeviceError(nullptr))) +
                               ")");
    }
    rtcSetDeviceErrorFunction(
        device,
        [](void*, RTCError code, const char* str) {
          std::cerr << "embree error " << static_cast<int>(code) << ": " << (str ? str : "")
                    << "\n";
        },
        nullptr);
    rtcSetDeviceMemoryMonitorFunction(
        device,
        [](void* ptr, ssize_t bytes, bool /*post*/) {
          static_cast<Impl*>(ptr)->embree_bytes.fetch_add(static_cast<long long>(bytes));
          return true;
        },
        this);
  }

  ~Impl() {
    ReleaseSceneObjects();
    for (auto& [id, m] : models) {
      if (m->scene) rtcReleaseScene(m->scene);
    }
    models.clear();
    if (device) rtcReleaseDevice(device);
  }

  void CheckDevice(const char* what) const {
    const RTCError e = rtcGetDeviceError(device);
    if (e != RTC_ERROR_NONE) {
      throw std::runtime_error(std::string("Renderer: Embree error ") +
                               std::to_string(static_cast<int>(e)) + " in " + what);
    }
  }

  void ReleaseSceneObjects() {
    for (auto& inst : instances) {
      if (inst.solo) rtcReleaseScene(inst.solo);
    }
    instances.clear();
    if (top) rtcReleaseScene(top);
    top = nullptr;
    support_geom_id = kInvalidId;
  }

  tbb::task_arena& Arena(int threads) const {
    const int n = threads > 0 ? threads : tbb::task_arena::automatic;
    std::lock_guard<std::mutex> lock(arena_mutex);
    auto& a = arenas[n];
    if (!a) a = std::make_unique<tbb::task_arena>(n);
    return *a;
  }

  ModelData& BuildModel(int obj_id) {
    auto it = models.find(obj_id);
    if (it != models.end()) return *it->second;
    const auto t0 = std::chrono::steady_clock::now();
    auto md = std::make_unique<ModelData>();
    md->model = library.Get(obj_id);
    const Mesh& mesh = md->model->mesh;
    const std::size_t nv = mesh.positions.size(), nt = mesh.triangles.size();
    md->has_normals = mesh.normals.size() == nv && nv > 0;
    md->has_uvs = mesh.uvs.size() == nv && nv > 0;
    md->has_colors = mesh.colors.size() == nv && nv > 0;
    if (mesh.materials.empty()) {
      throw std::invalid_argument("Renderer: model id " + std::to_string(obj_id) +
                                  " has no material");
    }
    md->vertices.resize(3 * nv + 1, 0.0f);
    md->box.setEmpty();
    for (std::size_t i = 0; i < nv; ++i) {
      md->vertices[3 * i + 0] = mesh.positions[i].x();
      md->vertices[3 * i + 1] = mesh.positions[i].y();
      md->vertices[3 * i + 2] = mesh.positions[i].z();
      md->box.extend(mesh.positions[i]);
    }
    md->indices.resize(3 * nt);
    for (std::size_t f = 0; f < nt; ++f) {
      for (int c = 0; c < 3; ++c) {
        const int idx = mesh.triangles[f][c];
        if (idx < 0 || static_cast<std::size_t>(idx) >= nv) {
          throw std::invalid_argument("Renderer: model id " + std::to_string(obj_id) +
                                      ": triangle " + std::to_string(f) +
                                      " indexes vertex " + std::to_string(idx) + " of " +
                                      std::to_string(nv));
        }
        md->indices[3 * f + c] = static_cast<std::uint32_t>(idx);
      }
      const int mat = mesh.MaterialOf(f);
      if (mat < 0 || static_cast<std::size_t>(mat) >= mesh.materials.size()) {
        throw std::invalid_argument("Renderer: model id " + std::to_string(obj_id) +
                                    ": face " + std::to_string(f) + " has material " +
                                    std::to_string(mat));
      }
    }
    for (const Material& m : mesh.materials) {
      const MipPyramid* mp = Mips(m.texture);
      md->material_mips.push_back(mp);
      md->material_texels.push_back(
          mp ? std::sqrt(static_cast<float>(mp->base->width) * mp->base->height) : 0.0f);
    }
    if (md->has_uvs) UvDensities(mesh, &md->uv_per_m);
    md->scene = rtcNewScene(device);
    rtcSetSceneBuildQuality(md->scene, RTC_BUILD_QUALITY_HIGH);
    if (nt > 0) {
      RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
      rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                 md->vertices.data(), 0, 3 * sizeof(float), nv);
      rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                 md->indices.data(), 0, 3 * sizeof(std::uint32_t), nt);
      rtcSetGeometryBuildQuality(g, RTC_BUILD_QUALITY_HIGH);
      rtcCommitGeometry(g);
      rtcAttachGeometryByID(md->scene, g, 0);
      rtcReleaseGeometry(g);
    }
    rtcCommitScene(md->scene);
    CheckDevice("model BVH build");
    md->build_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
            .count();
    auto& ref = *md;
    models.emplace(obj_id, std::move(md));
    return ref;
  }

  // The mip pyramid of `t` (built once per texture); null for a null / unusable texture.
  const MipPyramid* Mips(const std::shared_ptr<const Texture>& t) {
    if (!UsableTexture(t.get())) return nullptr;
    auto it = mip_cache.find(t.get());
    if (it == mip_cache.end()) {
      it = mip_cache.emplace(t.get(), std::make_unique<MipPyramid>(BuildMipPyramid(t))).first;
    }
    return it->second.get();
  }

  // Per triangle sqrt(uv area / object-space area): uv units per metre.
  static void UvDensities(const Mesh& mesh, std::vector<float>* out) {
    out->resize(mesh.triangles.size());
    for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
      const Eigen::Vector3i& tri = mesh.triangles[f];
      const Eigen::Vector3f e1 = mesh.positions[tri[1]] - mesh.positions[tri[0]];
      const Eigen::Vector3f e2 = mesh.positions[tri[2]] - mesh.positions[tri[0]];
      const Eigen::Vector2f d1 = mesh.uvs[tri[1]] - mesh.uvs[tri[0]];
      const Eigen::Vector2f d2 = mesh.uvs[tri[2]] - mesh.uvs[tri[0]];
      const float area = e1.cross(e2).norm();
      const float uv_area = std::abs(d1.x() * d2.y() - d1.y() * d2.x());
      (*out)[f] = area > 0 && std::isfinite(uv_area) ? std::sqrt(uv_area / area) : 0.0f;
    }
  }

  std::shared_ptr<const Texture> SupportTexture(const std::string& name) {
    auto it = texture_cache.find(name);
    if (it != texture_cache.end()) return it->second;
    auto p = SupportPlaneTexture(name);
    texture_cache.emplace(name, p);
    return p;
  }

  // Attaches instance geometry `k` of `inst` to `target` with ID `id`.
  void AttachInstance(RTCScene target, const InstanceData& inst, unsigned id) {
    RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_INSTANCE);
    rtcSetGeometryInstancedScene(g, inst.model->scene);
    float xfm[12];  // 3 x 4 column major
    const Eigen::Matrix4d m = inst.world_from_obj.matrix();
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 3; ++r) xfm[3 * c + r] = static_cast<float>(m(r, c));
    }
    rtcSetGeometryTransform(g, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, xfm);
    rtcCommitGeometry(g);
    rtcAttachGeometryByID(target, g, id);
    rtcReleaseGeometry(g);
  }

  // Render with pinhole rays (table == nullptr) or a ray table (Renderer::Render): the
  // primary pass (PrimaryTracer: depth, ids, normals, object coordinates, shading), then
  // the ground truth (AmodalGt: amodal silhouettes, masks, counts, boxes).
  Frame RenderRays(const CameraSpec& camera, const RenderOptions& options,
                   const RayTable* table) const;
  struct PrimaryTracer;
  struct AmodalGt;
  struct PtAdapter;
  // The photoreal colour of `camera` (CV_8UC3 BGR): path tracing, optional denoising.
  cv::Mat PhotorealColor(const CameraSpec& camera, const CameraRays& cam,
                         const RenderOptions& options) const;

  // Shading inputs of the hit in lane i of `rh` (which must be a hit); footprint_per_t:
  // the pixel spacing per unit of the ray parameter t (0: no mip-mapping).
  SurfacePoint Surface(const RTCRayHit16& rh, int i, bool need_ng, Eigen::Vector3f* p_obj,
                       float footprint_per_t) const {
    const HitRecord h{Eigen::Vector3f(rh.ray.org_x[i], rh.ray.org_y[i], rh.ray.org_z[i]),
                      Eigen::Vector3f(rh.ray.dir_x[i], rh.ray.dir_y[i], rh.ray.dir_z[i]),
                      rh.ray.tfar[i], rh.hit.instID[0][i], rh.hit.primID[i], rh.hit.u[i],
                      rh.hit.v[i]};
    return Surface(h, need_ng, p_obj, footprint_per_t * h.t);
  }

  // Shading inputs of hit `h`; footprint_m: the pixel's footprint at the hit measured
  // across the ray (metres; 0: level 0 only). The texture level comes from it divided
  // by |cos| of the geometric normal and the ray, in texels.
  SurfacePoint Surface(const HitRecord& h, bool need_ng, Eigen::Vector3f* p_obj,
                       float footprint_m) const {
    SurfacePoint s;
    const Eigen::Vector3f& dir = h.dir;
    s.p_world = h.org + h.t * dir;
    const auto grazing = [&](const Eigen::Vector3f& ng) {
      const float c = std::abs(ng.dot(dir)) / std::max(1e-20f, dir.norm());
      // The pixel's footprint is an ellipse with axes f and f / cos: its area-equivalent
      // width f / sqrt(cos) (the long axis alone, f / cos, blurs oblique textures such as
      // a poster down a corridor far more than a camera does).
      return footprint_m / std::sqrt(std::max(c, 1e-3f));
    };
    if (h.inst == kInvalidId) {  // the support plane
      s.n_world = Eigen::Vector3f::UnitZ();
      s.ng_world = s.n_world;
      const SupportPlane& sp = scene.support;
      s.albedo = sp.color;
      if (support_mips) {
        const float scale = static_cast<float>(sp.texture_scale > 0 ? sp.texture_scale : 1.0);
        const Texture& t0 = *support_mips->base;
        const float texels = footprint_m > 0 ? grazing(s.ng_world) / scale *
                                                   std::sqrt(float(t0.width) * t0.height)
                                             : 0.0f;
        s.albedo = s.albedo.cwiseProduct(SampleTrilinear(
            *support_mips, s.p_world.x() / scale, s.p_world.y() / scale, texels));
      }
      if (p_obj) p_obj->setZero();
    } else {
      SurfaceOfInstance(h, need_ng, p_obj, footprint_m, &s);
    }
    if (s.ng_world.dot(dir) > 0) s.ng_world = -s.ng_world;
    if (s.n_world.dot(dir) > 0) s.n_world = -s.n_world;
    return s;
  }

  void SurfaceOfInstance(const HitRecord& h, bool need_ng, Eigen::Vector3f* p_obj,
                         float footprint_m, SurfacePoint* out) const {
    SurfacePoint& s = *out;
    const InstanceData& inst = instances[h.inst];
    const ModelData& md = *inst.model;
    const Mesh& mesh = md.model->mesh;
    const unsigned prim = h.prim;
    const Eigen::Vector3i& tri = mesh.triangles[prim];
    const float bu = h.u, bv = h.v, bw = 1.0f - bu - bv;
    const Eigen::Vector3f& p0 = mesh.positions[tri[0]];
    const Eigen::Vector3f& p1 = mesh.positions[tri[1]];
    const Eigen::Vector3f& p2 = mesh.positions[tri[2]];
    const int mat_index = mesh.MaterialOf(prim);
    const MipPyramid* mips = md.has_uvs ? md.material_mips[mat_index] : nullptr;
    Eigen::Vector3f ng = Eigen::Vector3f::UnitZ();
    if (need_ng || !md.has_normals) {
      ng = (p1 - p0).cross(p2 - p0);
      const float ngn = ng.norm();
      ng = ngn > 0 ? Eigen::Vector3f(ng / ngn) : Eigen::Vector3f::UnitZ();
    }
    Eigen::Vector3f n = ng;
    if (md.has_normals) {
      n = bw * mesh.normals[tri[0]] + bu * mesh.normals[tri[1]] + bv * mesh.normals[tri[2]];
      const float nn = n.norm();
      if (nn > 1e-12f) {
        n /= nn;
      } else {
        ng = (p1 - p0).cross(p2 - p0).normalized();
        n = ng;
      }
    }
    s.n_world = inst.world_R_obj * n;
    s.ng_world = need_ng ? Eigen::Vector3f(inst.world_R_obj * ng) : s.n_world;
    const Material& mat = mesh.materials[mat_index];
    s.albedo = mat.base_color;
    s.ir = mat.ir_reflectance;
    s.inst = static_cast<int>(h.inst);
    s.material = mat_index;
    if (mips) {
      const Eigen::Vector2f uv =
          bw * mesh.uvs[tri[0]] + bu * mesh.uvs[tri[1]] + bv * mesh.uvs[tri[2]];
      float texels = 0.0f;
      if (footprint_m > 0) {  // |cos| from the shading normal (the geometric one costs more)
        const float c = std::abs(s.n_world.dot(h.dir)) / std::max(1e-20f, h.dir.norm());
        texels = footprint_m / std::sqrt(std::max(c, 1e-3f)) * md.uv_per_m[prim] *
                 md.material_texels[mat_index];
      }
      s.albedo = s.albedo.cwiseProduct(SampleTrilinear(*mips, uv.x(), uv.y(), texels));
    }
    if (md.has_colors) {
      const Eigen::Vector3f c =
          bw * mesh.colors[tri[0]] + bu * mesh.colors[tri[1]] + bv * mesh.colors[tri[2]];
      s.albedo = s.albedo.cwiseProduct(c);
    }
    if (p_obj) *p_obj = bw * p0 + bu * p1 + bv * p2;
  }
};

Renderer::Renderer(const ModelLibrary& library) : impl_(std::make_unique<Impl>(library)) {}
Renderer::~Renderer() = default;

void Renderer::SetScene(const Scene& scene) {
  Impl& im = *impl_;
  // Validate every id first so a bad scene leaves the renderer unchanged.
  for (std::size_t k = 0; k < scene.instances.size(); ++k) {
    const int id = scene.instances[k].obj_id;
    if (!im.library.Contains(id)) {
      throw std::out_of_range("Renderer::SetScene: instance " + std::to_string(k) +
                              ": unknown model id " + std::to_string(id));
    }
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::shared_ptr<const Texture> support_texture;
  if (scene.support.enabled) support_texture = im.SupportTexture(scene.support.texture);

  std::vector<ModelData*> inst_models(scene.instances.size());
  for (std::size_t k = 0; k < scene.instances.size(); ++k) {
    inst_models[k] = &im.BuildModel(scene.instances[k].obj_id);
  }

  im.ReleaseSceneObjects();
  im.scene = scene;
  im.support_texture = support_texture;
  im.support_mips = im.Mips(support_texture);
  im.top = rtcNewScene(im.device);
  rtcSetSceneBuildQuality(im.top, RTC_BUILD_QUALITY_MEDIUM);
  im.instances.resize(scene.instances.size());
  for (std::size_t k = 0; k < scene.instances.size(); ++k) {
    InstanceData& inst = im.instances[k];
    inst.model = inst_models[k];
    inst.world_from_obj = scene.instances[k].world_from_obj;
    inst.world_R_obj = inst.world_from_obj.rotation().cast<float>();
    im.AttachInstance(im.top, inst, static_cast<unsigned>(k));
    inst.solo = rtcNewScene(im.device);
    im.AttachInstance(inst.solo, inst, 0);
    rtcCommitScene(inst.solo);
  }
  if (scene.support.enabled && scene.support.size_x > 0 && scene.support.size_y > 0) {
    RTCGeometry g = rtcNewGeometry(im.device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
        g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), 4));
    auto* idx = static_cast<std::uint32_t*>(rtcSetNewGeometryBuffer(
        g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(std::uint32_t), 2));
    const float hx = static_cast<float>(scene.support.size_x / 2);
    const float hy = static_cast<float>(scene.support.size_y / 2);
    const float corners[4][3] = {{-hx, -hy, 0}, {hx, -hy, 0}, {hx, hy, 0}, {-hx, hy, 0}};
    for (int i = 0; i < 4; ++i) {
      for (int c = 0; c < 3; ++c) v[3 * i + c] = corners[i][c];
    }
    const std::uint32_t tris[6] = {0, 1, 2, 0, 2, 3};
    std::memcpy(idx, tris, sizeof(tris));
    rtcCommitGeometry(g);
    im.support_geom_id = static_cast<unsigned>(scene.instances.size());
    rtcAttachGeometryByID(im.top, g, im.support_geom_id);
    rtcReleaseGeometry(g);
  }
  rtcCommitScene(im.top);
  im.CheckDevice("top-level commit");
  im.has_scene = true;

  std::set<int> unique;
  for (const auto& inst : scene.instances) unique.insert(inst.obj_id);
  im.stats = BuildStats{};
  im.stats.build_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  for (int id : unique) im.stats.triangles += im.models.at(id)->model->mesh.NumTriangles();
  im.stats.instances = scene.instances.size();
}

BuildStats Renderer::Stats() const {
  BuildStats s = impl_->stats;
  // Everything Embree holds on the device (BVHs of all cached models, top level, solo
  // scenes, the support plane) plus our shared vertex / index buffers.
  long long bytes = std::max(0LL, impl_->embree_bytes.load());
  for (const auto& [id, m] : impl_->models) bytes += static_cast<long long>(m->BufferBytes());
  s.bvh_bytes = static_cast<std::size_t>(bytes);
  return s;
}

namespace {

void CheckCamera(const CameraSpec& camera) {
  const CameraIntrinsics& in = camera.intrinsics;
  if (in.width <= 0 || in.height <= 0 || !(in.fx > 0) || !(in.fy > 0) ||
      !std::isfinite(in.cx) || !std::isfinite(in.cy)) {
    std::ostringstream os;
    os << "Renderer: camera '" << camera.name << "': invalid intrinsics (width "
       << in.width << ", height " << in.height << ", fx " << in.fx << ", fy " << in.fy
       << "): need width, height, fx, fy > 0";
    throw std::invalid_argument(os.str());
  }
}

// Runs body(x0, y0, x1, y1) over kTile x kTile tiles of a W x H image in parallel.
template <typename Body>
void ForEachTile(int width, int height, const Body& body) {
  const int tx = (width + kTile - 1) / kTile, ty = (height + kTile - 1) / kTile;
  tbb::parallel_for(tbb::blocked_range<int>(0, tx * ty), [&](const tbb::blocked_range<int>& r) {
    for (int t = r.begin(); t != r.end(); ++t) {
      const int x0 = (t % tx) * kTile, y0 = (t / tx) * kTile;
      body(x0, y0, std::min(width, x0 + kTile), std::min(height, y0 + kTile));
    }
  });
}

}  // namespace

cv::Mat Renderer::RawDepth(const CameraSpec& camera, int threads) const {
  const Impl& im = *impl_;
  if (!im.has_scene) throw std::logic_error("Renderer::RawDepth called before SetScene");
  CheckCamera(camera);
  const int W = camera.intrinsics.width, H = camera.intrinsics.height;
  cv::Mat out(H, W, CV_32F);
  const CameraRays cam(camera);
  im.Arena(threads).execute([&] {
    ForEachTile(W, H, [&](int x0, int y0, int x1, int y1) {
      RTCIntersectContext ctx = CoherentContext();
      RTCRayHit16 rh;
      alignas(64) int valid[16];
      for (int py = y0; py < y1; py += kPacket) {
        for (int px = x0; px < x1; px += kPacket) {
          FillPacket(cam, px, py, 0, 0, x1, y1, rh.ray, valid);
          ResetHits(rh.hit);
          rtcIntersect16(valid, im.top, &ctx, &rh);
          for (int i = 0; i < 16; ++i) {
            if (!valid[i]) continue;
            const int x = px + (i & 3), y = py + (i >> 2);
            float d = 0.0f;
            if (rh.hit.geomID[i] != kInvalidId) {
              const float dx = rh.ray.dir_x[i], dy = rh.ray.dir_y[i], dz = rh.ray.dir_z[i];
              d = rh.ray.tfar[i] * std::sqrt(dx * dx + dy * dy + dz * dz);
            }
            out.at<float>(y, x) = d;
          }
        }
      }
    });
  });
  return out;
}

cv::Mat Renderer::Occluded(const CameraSpec& camera, const cv::Mat& points_in_cam,
                           const Eigen::Vector3d& emitter_in_cam, int threads) const {
  const Impl& im = *impl_;
  if (!im.has_scene) throw std::logic_error("Renderer::Occluded called before SetScene");
  if (points_in_cam.type() != CV_32FC3) {
    throw std::invalid_argument("Renderer::Occluded: points_in_cam must be CV_32FC3");
  }
  const int W = points_in_cam.cols, H = points_in_cam.rows;
  cv::Mat out(H, W, CV_8U, cv::Scalar(0));
  const Eigen::Matrix3f R = camera.world_from_cam.rotation().cast<float>();
  const Eigen::Vector3f t = camera.world_from_cam.translation().cast<float>();
  const Eigen::Vector3f e_world = (camera.world_from_cam * emitter_in_cam).cast<float>();
  im.Arena(threads).execute([&] {
    ForEachTile(W, H, [&](int x0, int y0, int x1, int y1) {
      // Incoherent: see the note on coherent rtcOccluded16 in the amodal pass below.
      RTCIntersectContext ctx;
      rtcInitIntersectContext(&ctx);
      RTCRay16 ray;
      alignas(64) int valid[16];
      for (int py = y0; py < y1; py += kPacket) {
        for (int px = x0; px < x1; px += kPacket) {
          bool any = false;
          for (int i = 0; i < 16; ++i) {
            const int x = px + (i & 3), y = py + (i >> 2);
            valid[i] = 0;
            ray.tnear[i] = 0.0f;
            ray.tfar[i] = 0.0f;
            ray.org_x[i] = ray.org_y[i] = ray.org_z[i] = 0.0f;
            ray.dir_x[i] = ray.dir_y[i] = 0.0f;
            ray.dir_z[i] = 1.0f;
            ray.time[i] = 0.0f;
            ray.mask[i] = 0xFFFFFFFFu;
            ray.id[i] = static_cast<unsigned>(i);
            ray.flags[i] = 0;
            if (x >= x1 || y >= y1) continue;
            const cv::Vec3f& pc = points_in_cam.at<cv::Vec3f>(y, x);
            if (!(pc[2] > 0.0f)) continue;
            const Eigen::Vector3f p = R * Eigen::Vector3f(pc[0], pc[1], pc[2]) + t;
            Eigen::Vector3f d = e_world - p;
            const float dist = d.norm();
            if (!(dist > 2e-3f)) continue;
            d /= dist;
            ray.org_x[i] = p.x();
            ray.org_y[i] = p.y();
            ray.org_z[i] = p.z();
            ray.dir_x[i] = d.x();
            ray.dir_y[i] = d.y();
            ray.dir_z[i] = d.z();
            ray.tnear[i] = 1e-3f;  // 1 mm: clears the surface the point lies on
            ray.tfar[i] = dist - 1e-4f;
            valid[i] = -1;
            any = true;
          }
          if (!any) continue;
          rtcOccluded16(valid, im.top, &ctx, &ray);
          for (int i = 0; i < 16; ++i) {
            if (!valid[i] || ray.tfar[i] >= 0.0f) continue;  // tfar = -inf when blocked
            out.at<std::uint8_t>(py + (i >> 2), px + (i & 3)) = 1;
          }
        }
      }
    });
  });
  return out;
}

Frame Renderer::Render(const CameraSpec& camera, const RenderOptions& options) const {
  return impl_->RenderRays(camera, options, nullptr);
}

Frame Renderer::Render(const CameraSpec& camera, const RenderOptions& options,
                       const RayTable& rays) const {
  if (rays.width != camera.intrinsics.width || rays.height != camera.intrinsics.height ||
      rays.dirs.size() != static_cast<std::size_t>(rays.width) * rays.height) {
    throw std::invalid_argument("Renderer: camera '" + camera.name + "': ray table is " +
                                std::to_string(rays.width) + "x" + std::to_string(rays.height) +
                                " but the image is " + std::to_string(camera.intrinsics.width) +
                                "x" + std::to_string(camera.intrinsics.height));
  }
  return impl_->RenderRays(camera, options, &rays);
}

namespace {

// The layers of one render (depth always: GT needs its validity).
struct RenderLayers {
  cv::Mat depth, color, ids, normals, ocoords, ir;
};

// Near-IR reflectance of a hit: the material's, else the albedo's linear luminance
// (gamma 2.2, Rec. 709 weights).
float IrReflectance(const SurfacePoint& s) {
  if (s.ir >= 0.0f) return std::min(1.0f, s.ir);
  const auto lin = [](float c) { return std::pow(std::clamp(c, 0.0f, 1.0f), 2.2f); };
  return 0.2126f * lin(s.albedo.x()) + 0.7152f * lin(s.albedo.y()) + 0.0722f * lin(s.albedo.z());
}

// A light in float, in the world frame.
struct LightF {
  bool directional;
  Eigen::Vector3f to_light;  // directional: unit vector towards the light
  Eigen::Vector3f position;
  float intensity;
};

std::vector<LightF> LightsOf(const Scene& scene) {
  std::vector<LightF> lights;
  for (const Light& l : scene.lights) {
    LightF lf;
    lf.directional = l.type == Light::Type::kDirectional;
    const Eigen::Vector3d d = l.direction.norm() > 0 ? Eigen::Vector3d(-l.direction.normalized())
                                                     : Eigen::Vector3d::UnitZ();
    lf.to_light = d.cast<float>();
    lf.position = l.position.cast<float>();
    lf.intensity = static_cast<float>(l.intensity);
    lights.push_back(lf);
  }
  return lights;
}

// The per-tile state of one 4 x 4 packet of primary rays.
struct PacketLanes {
  RTCIntersectContext ctx = CoherentContext();
  RTCRayHit16 rh;
  RTCRay16 shadow;
  alignas(64) int valid[16];
  alignas(64) int svalid[16];
  SurfacePoint sp[16];
  float shade[16];
  bool hit[16];
};

// A pixel box, BOP's [x, y, w, h] with w = xmax - xmin.
struct PixelBox {
  int xmin = std::numeric_limits<int>::max(), ymin = std::numeric_limits<int>::max();
  int xmax = std::numeric_limits<int>::min(), ymax = std::numeric_limits<int>::min();
  void Add(int x, int y) {
    xmin = std::min(xmin, x);
    ymin = std::min(ymin, y);
    xmax = std::max(xmax, x);
    ymax = std::max(ymax, y);
  }
  std::array<int, 4> Bop() const {
    if (xmax < xmin) return {-1, -1, -1, -1};
    return {xmin, ymin, xmax - xmin, ymax - ymin};
  }
};

// [x0, x1) x [y0, y1), canvas coordinates (image pixels).
struct CanvasRect {
  int x0, y0, x1, y1;
  int Width() const { return std::max(0, x1 - x0); }
  int Height() const { return std::max(0, y1 - y0); }
};

}  // namespace

struct Renderer::Impl::PrimaryTracer {
  const Impl& im;
  const CameraRays& cam;
  const RenderOptions& options;
  RenderLayers& out;
  bool shadows, need_surface;
  float min_depth_m, max_depth_m;
  Eigen::Matrix3f cam_R_world;
  std::uint8_t bg[3];
  std::vector<LightF> lights;
  float ambient;
  float footprint_per_t = 0.0f;  // pixel spacing per unit depth (1 / f), 0: no mips

  void Tile(int x0, int y0, int x1, int y1) const {
    PacketLanes p;
    for (int py = y0; py < y1; py += kPacket) {
      for (int px = x0; px < x1; px += kPacket) {
        FillPacket(cam, px, py, 0, 0, x1, y1, p.rh.ray, p.valid);
        ResetHits(p.rh.hit);
        rtcIntersect16(p.valid, im.top, &p.ctx, &p.rh);
        DepthAndIds(px, py, p);
        if (!need_surface) continue;
        Surfaces(px, py, p);
        if (!options.color) continue;
        for (const LightF& L : lights) Shade(L, p);
        WriteColor(px, py, p);
      }
    }
  }

  void DepthAndIds(int px, int py, PacketLanes& p) const {
    for (int i = 0; i < 16; ++i) {
      p.hit[i] = p.valid[i] && p.rh.hit.geomID[i] != kInvalidId;
      if (!p.valid[i]) continue;
      const int x = px + (i & 3), y = py + (i >> 2);
      float z = 0.0f;
      if (p.hit[i]) {
        z = p.rh.ray.tfar[i];
        if (!(z >= min_depth_m && z <= max_depth_m)) z = 0.0f;
      }
      out.depth.at<float>(y, x) = z;
      if (options.ground_truth) {
        const unsigned inst = p.rh.hit.instID[0][i];
        out.ids.at<std::uint16_t>(y, x) =
            p.hit[i] && inst != kInvalidId ? static_cast<std::uint16_t>(inst + 1) : 0;
      }
    }
  }

  void Surfaces(int px, int py, PacketLanes& p) const {
    const bool want_normals = options.normals, want_oc = options.object_coords;
    const bool want_ir = options.ir_reflectance;
    for (int i = 0; i < 16; ++i) {
      if (!p.hit[i]) continue;
      const int x = px + (i & 3), y = py + (i >> 2);
      Eigen::Vector3f p_obj;
      p.sp[i] = im.Surface(p.rh, i, shadows, want_oc ? &p_obj : nullptr, footprint_per_t);
      if (want_normals) {
        const Eigen::Vector3f n = cam_R_world * p.sp[i].n_world;
        out.normals.at<cv::Vec3f>(y, x) = cv::Vec3f(n.x(), n.y(), n.z());
      }
      if (want_oc) out.ocoords.at<cv::Vec3f>(y, x) = cv::Vec3f(p_obj.x(), p_obj.y(), p_obj.z());
      if (want_ir) out.ir.at<float>(y, x) = IrReflectance(p.sp[i]);
      p.shade[i] = ambient;
    }
    if (want_normals || want_oc || want_ir) {
      for (int i = 0; i < 16; ++i) {
        if (!p.valid[i] || p.hit[i]) continue;
        const int x = px + (i & 3), y = py + (i >> 2);
        if (want_ir) out.ir.at<float>(y, x) = 0.0f;
        if (want_normals) out.normals.at<cv::Vec3f>(y, x) = cv::Vec3f(0, 0, 0);
        if (want_oc) out.ocoords.at<cv::Vec3f>(y, x) = cv::Vec3f(0, 0, 0);
      }
    }
  }

  // Adds light L's diffuse term to the lanes' shade (shadow rays when shadows are on).
  void Shade(const LightF& L, PacketLanes& p) const {
    float ndotl[16];
    bool any = false;
    RTCRay16& shadow = p.shadow;
    for (int i = 0; i < 16; ++i) {
      ndotl[i] = 0.0f;
      p.svalid[i] = 0;
      // Inactive lanes too get a well-formed ray: on AVX2 machines Embree 3.13 splits a
      // 16-wide packet into 8-wide halves and its (asserting) ray checks see them.
      shadow.org_x[i] = shadow.org_y[i] = shadow.org_z[i] = 0.0f;
      shadow.dir_x[i] = shadow.dir_y[i] = 0.0f;
      shadow.dir_z[i] = 1.0f;
      shadow.tnear[i] = 0.0f;
      shadow.tfar[i] = 0.0f;
      shadow.time[i] = 0.0f;
      shadow.mask[i] = 0xFFFFFFFFu;
      shadow.id[i] = static_cast<unsigned>(i);
      shadow.flags[i] = 0;
      if (!p.hit[i]) continue;
      const SurfacePoint& sp = p.sp[i];
      Eigen::Vector3f l = L.to_light;
      float dist = std::numeric_limits<float>::infinity();
      if (!L.directional) {
        l = L.position - sp.p_world;
        dist = l.norm();
        l = dist > 0 ? Eigen::Vector3f(l / dist) : Eigen::Vector3f::UnitZ();
      }
      ndotl[i] = std::max(0.0f, sp.n_world.dot(l));
      if (shadows && ndotl[i] > 0) {
        // Offset along the camera-facing geometric normal (or away from it when
        // the light is on the other side of the surface).
        const float side = sp.ng_world.dot(l) >= 0 ? 1.0f : -1.0f;
        const Eigen::Vector3f o = sp.p_world + side * 1e-4f * sp.ng_world;
        shadow.org_x[i] = o.x();
        shadow.org_y[i] = o.y();
        shadow.org_z[i] = o.z();
        shadow.dir_x[i] = l.x();
        shadow.dir_y[i] = l.y();
        shadow.dir_z[i] = l.z();
        shadow.tnear[i] = 0.0f;
        shadow.tfar[i] = L.directional ? std::numeric_limits<float>::infinity()
                                       : std::max(0.0f, dist - 1e-4f);
        shadow.time[i] = 0.0f;
        shadow.mask[i] = 0xFFFFFFFFu;
        shadow.id[i] = static_cast<unsigned>(i);
        shadow.flags[i] = 0;
        p.svalid[i] = -1;
        any = true;
      }
    }
    if (shadows && any) {
      RTCIntersectContext sctx;
      rtcInitIntersectContext(&sctx);
      rtcOccluded16(p.svalid, im.top, &sctx, &shadow);
    }
    for (int i = 0; i < 16; ++i) {
      if (!p.hit[i]) continue;
      const bool lit = !shadows || !p.svalid[i] || shadow.tfar[i] >= 0.0f;
      if (lit) p.shade[i] += L.intensity * ndotl[i];
    }
  }

  void WriteColor(int px, int py, const PacketLanes& p) const {
    for (int i = 0; i < 16; ++i) {
      if (!p.valid[i]) continue;
      const int x = px + (i & 3), y = py + (i >> 2);
      auto* c = out.color.ptr<std::uint8_t>(y) + 3 * x;
      if (p.hit[i]) {
        const Eigen::Vector3f rgb = p.sp[i].albedo * p.shade[i];
        c[0] = ToByte(rgb.z());
        c[1] = ToByte(rgb.y());
        c[2] = ToByte(rgb.x());
      } else {
        c[0] = bg[0];
        c[1] = bg[1];
        c[2] = bg[2];
      }
    }
  }
};

// Ground truth of every instance: amodal silhouettes on the enlarged 3W x 3H canvas (rays
// against each instance alone), masks, pixel counts, boxes, visible fraction.
struct Renderer::Impl::AmodalGt {
  const Impl& im;
  const CameraSpec& camera;
  const CameraRays& cam;
  const RayTable* table;
  const RenderLayers& layers;
  Frame& frame;
  int W, H;
  std::vector<CanvasRect> rects;
  std::vector<std::vector<std::uint8_t>> canvas;

  void InitInstances() {
    const Eigen::Isometry3d cam_from_world = camera.world_from_cam.inverse();
    const int n_inst = static_cast<int>(im.instances.size());
    frame.gt.instances.resize(n_inst);
    for (int k = 0; k < n_inst; ++k) {
      InstanceGt& g = frame.gt.instances[k];
      g.gt_id = k;
      g.obj_id = im.scene.instances[k].obj_id;
      g.is_target = im.scene.instances[k].is_target;
      g.cam_from_obj = cam_from_world * im.scene.instances[k].world_from_obj;
      g.mask = ZeroMask(H, W);
      g.mask_visib = ZeroMask(H, W);
    }
  }

  // Distorted camera: the box's undistorted projection is inside the rectangle
  // [xnmin, xnmax] x [ynmin, ynmax]; the extended distortion is a monotone map, so the
  // distorted image of that rectangle is bounded by the image of its boundary (sampled
  // densely; a margin of 2 px absorbs the sampling).
  void DistortedBounds(double xnmin, double xnmax, double ynmin, double ynmax, double* umin,
                       double* umax, double* vmin, double* vmax) const {
    const Distortion& dist = table->distortion;
    *umin = *vmin = 1e300;
    *umax = *vmax = -1e300;
    constexpr int kSamples = 64;
    for (int e = 0; e < 4; ++e) {
      for (int s = 0; s <= kSamples; ++s) {
        const double f = static_cast<double>(s) / kSamples;
        Eigen::Vector2d q;
        if (e == 0) q = {xnmin + f * (xnmax - xnmin), ynmin};
        if (e == 1) q = {xnmin + f * (xnmax - xnmin), ynmax};
        if (e == 2) q = {xnmin, ynmin + f * (ynmax - ynmin)};
        if (e == 3) q = {xnmax, ynmin + f * (ynmax - ynmin)};
        const Eigen::Vector2d pd = DistortPointExtended(q, dist, table->radial_limit);
        const double u = camera.intrinsics.fx * pd.x() + camera.intrinsics.cx;
        const double v = camera.intrinsics.fy * pd.y() + camera.intrinsics.cy;
        *umin = std::min(*umin, u);
        *umax = std::max(*umax, u);
        *vmin = std::min(*vmin, v);
        *vmax = std::max(*vmax, v);
      }
    }
    *umin -= 2;
    *vmin -= 2;
    *umax += 2;
    *vmax += 2;
  }

  // The canvas rectangle that holds instance k's projected model box (the whole canvas
  // when a corner is behind the camera; empty for an empty model).
  CanvasRect RectOf(int k) const {
    const int cx0 = -W, cy0 = -H, cx1 = 2 * W, cy1 = 2 * H;
    const Eigen::AlignedBox3f& box = im.instances[k].model->box;
    CanvasRect r{cx0, cy0, cx1, cy1};
    if (box.isEmpty()) return CanvasRect{0, 0, 0, 0};
    const Eigen::Isometry3d& cam_from_obj = frame.gt.instances[k].cam_from_obj;
    double umin = 1e300, umax = -1e300, vmin = 1e300, vmax = -1e300;
    double xnmin = 1e300, xnmax = -1e300, ynmin = 1e300, ynmax = -1e300;  // z = 1 plane
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d corner =
          box.corner(static_cast<Eigen::AlignedBox3f::CornerType>(c)).cast<double>();
      const Eigen::Vector3d pc = cam_from_obj * corner;
      if (!(pc.z() > 1e-6)) return r;  // behind the camera
      const double u = camera.intrinsics.fx * pc.x() / pc.z() + camera.intrinsics.cx;
      const double v = camera.intrinsics.fy * pc.y() / pc.z() + camera.intrinsics.cy;
      xnmin = std::min(xnmin, pc.x() / pc.z());
      xnmax = std::max(xnmax, pc.x() / pc.z());
      ynmin = std::min(ynmin, pc.y() / pc.z());
      ynmax = std::max(ynmax, pc.y() / pc.z());
      umin = std::min(umin, u);
      umax = std::max(umax, u);
      vmin = std::min(vmin, v);
      vmax = std::max(vmax, v);
    }
    if (table && !table->distortion.IsZero()) {
      DistortedBounds(xnmin, xnmax, ynmin, ynmax, &umin, &umax, &vmin, &vmax);
    }
    // Pixel centres inside the projected box, one pixel of margin; clipped.
    const auto clampd = [](double a, int lo, int hi) {
      return static_cast<int>(std::max<double>(lo, std::min<double>(hi, a)));
    };
    r.x0 = clampd(std::floor(umin) - 1, cx0, cx1);
    r.x1 = clampd(std::ceil(umax) + 2, cx0, cx1);
    r.y0 = clampd(std::floor(vmin) - 1, cy0, cy1);
    r.y1 = clampd(std::ceil(vmax) + 2, cy0, cy1);
    return r;
  }

  // One band of kPacket canvas rows of instance k's rectangle, from row py.
  void TraceBand(int k, int py, RTCIntersectContext& ctx) {
    RTCRay16 ray;
    alignas(64) int valid[16];
    const CanvasRect& r = rects[k];
    std::uint8_t* cv_data = canvas[k].data();
    const int rw = r.Width();
    const std::uint16_t id = static_cast<std::uint16_t>(k + 1);
    for (int px = r.x0; px < r.x1; px += kPacket) {
      if (!FillPacket(cam, px, py, r.x0, r.y0, r.x1, r.y1, ray, valid)) continue;
      bool any = false;
      for (int i = 0; i < 16; ++i) {
        if (!valid[i]) continue;
        const int x = px + (i & 3), y = py + (i >> 2);
        // The primary ray already hit this instance first: no need to cast again.
        if (x >= 0 && x < W && y >= 0 && y < H && layers.ids.at<std::uint16_t>(y, x) == id) {
          cv_data[static_cast<std::size_t>(y - r.y0) * rw + (x - r.x0)] = 1;
          valid[i] = 0;
        } else {
          any = true;
        }
      }
      if (!any) continue;
      rtcOccluded16(valid, im.instances[k].solo, &ctx, &ray);
      for (int i = 0; i < 16; ++i) {
        if (!valid[i] || ray.tfar[i] >= 0.0f) continue;  // tfar = -inf on a hit
        const int x = px + (i & 3), y = py + (i >> 2);
        cv_data[static_cast<std::size_t>(y - r.y0) * rw + (x - r.x0)] = 1;
      }
    }
  }

  // Masks, counts, boxes and visible fraction of instance k from its canvas.
  void Finish(int k) {
    InstanceGt& g = frame.gt.instances[k];
    const CanvasRect& r = rects[k];
    const int rw = r.Width();
    PixelBox box;
    for (int y = r.y0; y < r.y1; ++y) {
      const std::uint8_t* row = canvas[k].data() + static_cast<std::size_t>(y - r.y0) * rw;
      const bool in_y = y >= 0 && y < H;
      std::uint8_t* mrow = in_y ? g.mask.ptr<std::uint8_t>(y) : nullptr;
      const float* drow = in_y ? layers.depth.ptr<float>(y) : nullptr;
      for (int x = r.x0; x < r.x1; ++x) {
        if (!row[x - r.x0]) continue;
        ++g.px_count_all;
        box.Add(x, y);
        if (in_y && x >= 0 && x < W) {
          mrow[x] = 255;
          if (drow[x] > 0.0f) ++g.px_count_valid;
        }
      }
    }
    g.bbox_obj = box.Bop();
    // Visible pixels (first hit, BOP19: with or without valid depth) lie inside the
    // amodal rectangle.
    PixelBox vbox;
    const int vx0 = std::max(0, r.x0), vx1 = std::min(W, r.x1);
    const int vy0 = std::max(0, r.y0), vy1 = std::min(H, r.y1);
    const std::uint16_t id = static_cast<std::uint16_t>(k + 1);
    for (int y = vy0; y < vy1; ++y) {
      const auto* id_row = layers.ids.ptr<std::uint16_t>(y);
      std::uint8_t* vrow = g.mask_visib.ptr<std::uint8_t>(y);
      for (int x = vx0; x < vx1; ++x) {
        if (id_row[x] != id) continue;
        vrow[x] = 255;
        ++g.px_count_visib;
        vbox.Add(x, y);
      }
    }
    g.bbox_visib = vbox.Bop();
    g.visib_fract = g.px_count_all > 0
                        ? static_cast<double>(g.px_count_visib) / g.px_count_all
                        : 0.0;
  }

  void Run(int threads) {
    InitInstances();
    const int n_inst = static_cast<int>(im.instances.size());
    rects.resize(n_inst);
    canvas.resize(n_inst);
    struct Band {
      int k, y0;
    };
    std::vector<Band> bands;
    for (int k = 0; k < n_inst; ++k) {
      const CanvasRect r = RectOf(k);
      rects[k] = r;
      canvas[k].assign(static_cast<std::size_t>(r.Width()) * r.Height(), 0);
      for (int y = r.y0; y < r.y1; y += kPacket) bands.push_back({k, y});
    }
    im.Arena(threads).execute([&] {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, bands.size()),
                        [&](const tbb::blocked_range<std::size_t>& range) {
        // Incoherent on purpose: Embree 3.13.5's coherent rtcOccluded16 was seen to loop
        // forever on these single-instance scenes (after RawDepth had run); the
        // incoherent path is unaffected and costs little for these small BVHs.
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        for (std::size_t b = range.begin(); b != range.end(); ++b) {
          TraceBand(bands[b].k, bands[b].y0, ctx);
        }
      });
      tbb::parallel_for(0, n_inst, [&](int k) { Finish(k); });
    });
  }
};

Frame Renderer::Impl::RenderRays(const CameraSpec& camera, const RenderOptions& options,
                                 const RayTable* table) const {
  if (!has_scene) throw std::logic_error("Renderer::Render called before SetScene");
  CheckCamera(camera);
  const int W = camera.intrinsics.width, H = camera.intrinsics.height;
  CameraRays cam(camera);
  cam.table = table;

  Frame frame;
  frame.image.camera = camera.name;
  frame.image.intrinsics = camera.intrinsics;
  frame.image.world_from_cam = camera.world_from_cam;
  RenderLayers layers;
  layers.depth.create(H, W, CV_32F);
  if (options.color) layers.color.create(H, W, CV_8UC3);
  if (options.ground_truth) layers.ids.create(H, W, CV_16U);
  if (options.normals) layers.normals.create(H, W, CV_32FC3);
  if (options.object_coords) layers.ocoords.create(H, W, CV_32FC3);
  if (options.ir_reflectance) layers.ir.create(H, W, CV_32F);

  // Photoreal: the pixel-centre pass computes everything but the colour.
  const bool photoreal =
      options.color && options.color_mode == RenderOptions::ColorMode::kPhotoreal;
  RenderOptions primary = options;
  if (photoreal) primary.color = false;
  PrimaryTracer tracer{*this, cam, primary, layers};
  tracer.shadows = primary.color && (options.shadows || scene.shadows) && !scene.lights.empty();
  tracer.need_surface =
      primary.color || options.normals || options.object_coords || options.ir_reflectance;
  tracer.min_depth_m = static_cast<float>(camera.min_depth_m);
  tracer.max_depth_m = static_cast<float>(camera.max_depth_m);
  tracer.cam_R_world = cam.world_R_cam.transpose();
  tracer.bg[0] = ToByte(scene.background.z());
  tracer.bg[1] = ToByte(scene.background.y());
  tracer.bg[2] = ToByte(scene.background.x());
  tracer.lights = LightsOf(scene);
  tracer.ambient = static_cast<float>(scene.ambient);
  if (options.mipmaps) {
    tracer.footprint_per_t = static_cast<float>(
        1.0 / std::sqrt(camera.intrinsics.fx * camera.intrinsics.fy));
  }
  Arena(options.threads).execute([&] {
    ForEachTile(W, H, [&](int x0, int y0, int x1, int y1) { tracer.Tile(x0, y0, x1, y1); });
  });

  if (photoreal) layers.color = PhotorealColor(camera, cam, options);
  if (options.depth) frame.image.depth = layers.depth;
  if (options.color) frame.image.color = layers.color;
  frame.gt.normals = layers.normals;
  frame.gt.object_coords = layers.ocoords;
  frame.gt.ir_reflectance = layers.ir;
  if (!options.ground_truth) return frame;
  frame.gt.instance_ids = layers.ids;
  AmodalGt gt{*this, camera, cam, table, layers, frame, W, H, {}, {}};
  gt.Run(options.threads);
  return frame;
}

// ---- Photoreal colour (sim/path_tracer.h): the Embree scene as the path tracer sees it.

namespace {

std::uint64_t NameKey(const std::string& name) {  // FNV-1a: stable across platforms
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : name) h = (h ^ c) * 1099511628211ull;
  return h;
}

// Metallic / roughness of a material: its own values, else drawn from its kind's range
// with `key` (per scene, model and material).
std::pair<float, float> DrawMaterial(const Material& m, const std::string& category,
                                     std::uint64_t key) {
  const MaterialKindRange r = MaterialKindOf(m.kind.empty() ? MaterialKindOfCategory(category)
                                                            : m.kind);
  const float u1 = static_cast<float>(UniformFromKey(HashKey({key, 1})));
  const float u2 = static_cast<float>(UniformFromKey(HashKey({key, 2})));
  const float metallic =
      m.metallic >= 0 ? m.metallic : r.metallic_min + u1 * (r.metallic_max - r.metallic_min);
  const float roughness = m.roughness >= 0
                              ? m.roughness
                              : r.roughness_min + u2 * (r.roughness_max - r.roughness_min);
  return {metallic, roughness};
}

}  // namespace

std::shared_ptr<const Texture> SupportPlaneTexture(const std::string& name) {
  return std::make_shared<const Texture>(
      NamedTexture(name, kSupportTextureSize, kSupportTextureSeed));
}

std::pair<float, float> PhotorealMaterialParams(const Scene& scene, const Model& model,
                                                int material, std::uint64_t material_seed) {
  const std::uint64_t scene_key = HashKey({material_seed, NameKey(scene.name)});
  return DrawMaterial(model.mesh.materials.at(static_cast<std::size_t>(material)), model.category,
                      HashKey({scene_key, static_cast<std::uint64_t>(model.id),
                               static_cast<std::uint64_t>(material)}));
}

std::pair<float, float> PhotorealSupportParams(const Scene& scene, std::uint64_t material_seed) {
  const std::uint64_t scene_key = HashKey({material_seed, NameKey(scene.name)});
  Material plane;
  plane.kind = scene.support.texture == "wood" ? "wood" : "rubber";
  return DrawMaterial(plane, "", HashKey({scene_key, 0x5A99ull}));
}

namespace {

// A square light of side `size_m` at `position` facing `target`.
pt::Light SquareLight(const Eigen::Vector3f& position, const Eigen::Vector3f& target,
                      float size_m) {
  pt::Light l;
  l.kind = pt::Light::Kind::kRect;
  l.position = position;
  const Eigen::Vector3f n = (target - position).normalized();  // emitting side
  const Eigen::Vector3f a =
      std::abs(n.z()) < 0.9f ? Eigen::Vector3f::UnitZ() : Eigen::Vector3f::UnitX();
  Eigen::Vector3f u = a.cross(n).normalized();
  Eigen::Vector3f v = n.cross(u);
  // edge_u x edge_v must point along n.
  if (u.cross(v).dot(n) < 0) std::swap(u, v);
  l.edge_u = 0.5f * size_m * u;
  l.edge_v = 0.5f * size_m * v;
  return l;
}

}  // namespace

struct Renderer::Impl::PtAdapter final : pt::Scene {
  const Impl& im;
  const CameraRays& cam;
  std::vector<std::vector<std::pair<float, float>>> params;  // [instance][material]
  std::pair<float, float> support_params{0.0f, 0.7f};

  PtAdapter(const Impl& impl, const CameraRays& c, std::uint64_t material_seed)
      : im(impl), cam(c) {
    params.resize(im.instances.size());
    for (std::size_t k = 0; k < im.instances.size(); ++k) {
      const Model& model = *im.instances[k].model->model;
      for (std::size_t m = 0; m < model.mesh.materials.size(); ++m) {
        params[k].push_back(
            PhotorealMaterialParams(im.scene, model, static_cast<int>(m), material_seed));
      }
    }
    support_params = PhotorealSupportParams(im.scene, material_seed);
  }

  bool Intersect(const Eigen::Vector3f& o, const Eigen::Vector3f& d, float footprint_per_m,
                 pt::Hit* hit) const override {
    RTCRayHit rh;
    rh.ray.org_x = o.x();
    rh.ray.org_y = o.y();
    rh.ray.org_z = o.z();
    rh.ray.dir_x = d.x();
    rh.ray.dir_y = d.y();
    rh.ray.dir_z = d.z();
    rh.ray.tnear = 0.0f;
    rh.ray.tfar = std::numeric_limits<float>::infinity();
    rh.ray.time = 0.0f;
    rh.ray.mask = 0xFFFFFFFFu;
    rh.ray.id = 0;
    rh.ray.flags = 0;
    rh.hit.geomID = kInvalidId;
    rh.hit.instID[0] = kInvalidId;
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    rtcIntersect1(im.top, &ctx, &rh);
    if (rh.hit.geomID == kInvalidId) return false;
    const HitRecord h{o, d, rh.ray.tfar, rh.hit.instID[0], rh.hit.primID, rh.hit.u, rh.hit.v};
    const SurfacePoint sp = im.Surface(h, true, nullptr, footprint_per_m * h.t);
    hit->p = sp.p_world;
    hit->n = sp.n_world;
    hit->ng = sp.ng_world;
    hit->t = h.t;
    for (int c = 0; c < 3; ++c) hit->bsdf.base_color[c] = pt::SrgbToLinear(sp.albedo[c]);
    const auto& mr = sp.inst < 0 ? support_params : params[sp.inst][sp.material];
    hit->bsdf.metallic = mr.first;
    hit->bsdf.roughness = mr.second;
    return true;
  }

  bool Occluded(const Eigen::Vector3f& o, const Eigen::Vector3f& d,
                float t_max) const override {
    RTCRay r;
    r.org_x = o.x();
    r.org_y = o.y();
    r.org_z = o.z();
    r.dir_x = d.x();
    r.dir_y = d.y();
    r.dir_z = d.z();
    r.tnear = 0.0f;
    r.tfar = t_max;
    r.time = 0.0f;
    r.mask = 0xFFFFFFFFu;
    r.id = 0;
    r.flags = 0;
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    rtcOccluded1(im.top, &ctx, &r);
    return r.tfar < 0.0f;  // -inf when blocked
  }

  Eigen::Vector3f CameraRay(float x, float y, Eigen::Vector3f* origin) const override {
    *origin = cam.origin;
    Eigen::Vector3f d((x - cam.cx) / cam.fx, (y - cam.cy) / cam.fy, 1.0f);
    if (cam.table) {  // the pixel's table ray, offset by the sub-pixel jitter
      const RayTable& t = *cam.table;
      const int xi = std::clamp(static_cast<int>(std::lround(x)), 0, t.width - 1);
      const int yi = std::clamp(static_cast<int>(std::lround(y)), 0, t.height - 1);
      d = t.Dir(xi, yi) + Eigen::Vector3f((x - xi) / cam.fx, (y - yi) / cam.fy, 0.0f);
    }
    return (cam.world_R_cam * d).normalized();
  }
};

namespace {

}  // namespace

// The path tracer's lights: the scene's (a directional light of intensity I gives
// irradiance pi I, so a white Lambert surface facing it has radiance I as in fast mode;
// a point light matches that at the table centre, or becomes a square light), or random
// ones when the scene has none.
std::vector<pt::Light> PhotorealLights(const Scene& scene, const PhotorealOptions& o) {
  std::vector<pt::Light> out;
  const float size = static_cast<float>(o.light_size_m);
  for (const Light& l : scene.lights) {
    const float i = static_cast<float>(l.intensity) * pt::kPi;
    if (l.type == Light::Type::kDirectional) {
      pt::Light p;
      p.kind = pt::Light::Kind::kDirectional;
      const Eigen::Vector3d d = l.direction.norm() > 0 ? Eigen::Vector3d(-l.direction.normalized())
                                                       : Eigen::Vector3d::UnitZ();
      p.to_light = d.cast<float>();
      p.radiance = Eigen::Vector3f::Constant(i);
      out.push_back(p);
      continue;
    }
    const Eigen::Vector3f pos = l.position.cast<float>();
    const float r2 = std::max(1e-6f, pos.squaredNorm());
    pt::Light p;
    if (size > 0) {
      p = SquareLight(pos, Eigen::Vector3f::Zero(), size);
      p.radiance = Eigen::Vector3f::Constant(i * r2 / (size * size));
    } else {
      p.kind = pt::Light::Kind::kPoint;
      p.position = pos;
      p.radiance = Eigen::Vector3f::Constant(i * r2);
    }
    out.push_back(p);
  }
  if (!scene.lights.empty()) return out;
  // None: 1-3 square lights above the table, random colour temperature and intensity.
  RandomStream rng(HashKey({o.material_seed, NameKey(scene.name), 0x11647ull}));
  const int n = rng.UniformInt(1, 3);
  for (int k = 0; k < n; ++k) {
    const double az = rng.Uniform(0, 2 * M_PI), el = rng.Uniform(35, 75) * M_PI / 180;
    const double dist = rng.Uniform(1.2, 2.0);
    const Eigen::Vector3f pos(static_cast<float>(dist * std::cos(el) * std::cos(az)),
                              static_cast<float>(dist * std::cos(el) * std::sin(az)),
                              static_cast<float>(dist * std::sin(el)));
    const float side = static_cast<float>(rng.Uniform(0.2, 0.5));
    pt::Light p = SquareLight(pos, Eigen::Vector3f::Zero(), side);
    const float e = static_cast<float>(rng.Uniform(0.5, 1.0)) * pt::kPi / n;  // irradiance
    p.radiance = pt::ColorTemperature(static_cast<float>(rng.Uniform(2700, 6500))) *
                 (e * pos.squaredNorm() / (side * side));
    out.push_back(p);
  }
  return out;
}

pt::Environment PhotorealEnvironment(const Scene& scene, const PhotorealOptions& po) {
  pt::Environment env;
  env.kind = po.environment == PhotorealOptions::Environment::kStudio ? pt::Environment::Kind::kStudio
             : po.environment == PhotorealOptions::Environment::kUniform
                 ? pt::Environment::Kind::kUniform
                 : pt::Environment::Kind::kSky;
  env.scale = Eigen::Vector3f::Constant(static_cast<float>(scene.ambient * po.environment_scale));
  return env;
}

cv::Mat Renderer::Impl::PhotorealColor(const CameraSpec& camera, const CameraRays& cam,
                                       const RenderOptions& options) const {
  const PhotorealOptions& po = options.photoreal;
  const int W = camera.intrinsics.width, H = camera.intrinsics.height;
  const PtAdapter adapter(*this, cam, po.material_seed);
  const std::vector<pt::Light> lights = PhotorealLights(scene, po);
  const pt::Environment env = PhotorealEnvironment(scene, po);
  pt::Settings st;
  st.spp = po.spp;
  st.max_bounces = po.max_bounces;
  st.seed = po.seed;
  // Texture footprint of one sample: the pixel divided by the stratification grid (the
  // samples average over the pixel, as a supersampling renderer's box filter does), so
  // textures converge to their pixel average instead of a blur of about two pixels.
  const double grid = std::ceil(std::sqrt(static_cast<double>(std::max(1, po.spp))));
  st.footprint_per_m = static_cast<float>(1.0 / std::sqrt(camera.intrinsics.fx * camera.intrinsics.fy) / grid);
  for (int c = 0; c < 3; ++c) st.background[c] = pt::SrgbToLinear(scene.background[c]);
  pt::Buffers buf;
  buf.Resize(W, H);
  Arena(options.threads).execute([&] {
    ForEachTile(W, H, [&](int x0, int y0, int x1, int y1) {
      pt::TraceTile(adapter, lights, env, st, x0, y0, x1, y1, &buf);
    });
  });
  const std::vector<float> rgb =
      po.denoise ? DenoiseATrous(buf, DenoiseParams{}, options.threads) : buf.color;
  cv::Mat out(H, W, CV_8UC3);
  for (int y = 0; y < H; ++y) {
    auto* row = out.ptr<std::uint8_t>(y);
    for (int x = 0; x < W; ++x) {
      const float* c = &rgb[3 * (static_cast<std::size_t>(y) * W + x)];
      for (int k = 0; k < 3; ++k) row[3 * x + 2 - k] = ToByte(pt::LinearToSrgb(c[k]));
    }
  }
  return out;
}

}  // namespace testbed
