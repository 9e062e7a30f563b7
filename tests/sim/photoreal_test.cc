// The photoreal colour mode (sim/path_tracer.h, sim/denoise.h) and texture filtering
// (models/textures.h MipPyramid): BSDF energy conservation and reciprocity, the GGX
// sampling density, a white furnace, thread-count determinism, ground truth unchanged
// by the colour mode, the denoiser's gain, and mip-mapping against moire.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/random.h"
#include "models/model_library.h"
#include "models/primitives.h"
#include "models/procedural.h"
#include "models/textures.h"
#include "scenes/scene.h"
#include "sim/denoise.h"
#include "sim/path_tracer.h"
#include "sim/renderer.h"
#include "sim/renderer_materials.h"
#include "sim/scene_gltf.h"
#include "sim/sensor.h"
#include "models/model_io.h"
#include "scenes/generators.h"
#include "scenes/preset.h"
#include "tests/test_paths.h"

#include <tiny_gltf.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>

namespace testbed {
namespace {

using Eigen::Vector3f;

Vector3f Dir(float theta_deg, float phi_deg) {
  const float t = theta_deg * pt::kPi / 180, p = phi_deg * pt::kPi / 180;
  return {std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t)};
}

// Uniform direction on the sphere from two stratified numbers.
Vector3f Sphere(double u1, double u2) {
  const double z = 1 - 2 * u1, r = std::sqrt(std::max(0.0, 1 - z * z)), phi = 2 * M_PI * u2;
  return Vector3f(static_cast<float>(r * std::cos(phi)), static_cast<float>(r * std::sin(phi)),
                  static_cast<float>(z));
}

pt::Bsdf Material(float metallic, float roughness) {
  pt::Bsdf b;
  b.base_color = Vector3f::Ones();
  b.metallic = metallic;
  b.roughness = roughness;
  return b;
}

TEST(PhotorealBsdf, EnergyConservedAndSamplingMatchesEval) {
  RandomStream rng(11);
  for (float metallic : {0.0f, 1.0f}) {
    for (float roughness : {0.1f, 0.35f, 0.7f, 1.0f}) {
      for (float theta : {0.0f, 40.0f, 70.0f, 87.0f}) {
        const pt::Bsdf b = Material(metallic, roughness);
        const Vector3f wo = Dir(theta, 20);
        // Albedo by importance sampling (BsdfSample) ...
        const int n = 20000;
        double albedo_is = 0;
        for (int i = 0; i < n; ++i) {
          Vector3f wi, w;
          float pdf;
          if (pt::BsdfSample(b, wo, float(rng.Uniform(0, 1)), float(rng.Uniform(0, 1)),
                             float(rng.Uniform(0, 1)), &wi, &w, &pdf)) {
            albedo_is += w.x();
          }
        }
        albedo_is /= n;
        if (metallic > 0 && roughness == 1.0f && theta == 0.0f) {
          EXPECT_NEAR(albedo_is, 1.0 - std::log(2.0), 0.01);  // the closed form above
        }
        EXPECT_LE(albedo_is, 1.01) << "metallic " << metallic << " roughness " << roughness
                                   << " theta " << theta;
        // Not black. Single-scattering GGX loses energy when rough: white metal at
        // roughness 1, normal view has albedo 2 (1 - ln 2) / 2 = 0.307 analytically; the
        // dielectric's diffuse part fades at grazing angles with the Fresnel transmission.
        const double lo = metallic > 0 && roughness == 1.0f && theta == 0.0f ? 0.30 : 0.2;
        EXPECT_GT(albedo_is, lo)
            << "metallic " << metallic << " roughness " << roughness << " theta " << theta;
        if (roughness < 0.3f) continue;  // uniform sampling cannot resolve sharp lobes
        // ... agrees with a stratified uniform-hemisphere estimate of int f cos.
        const int g = 256;
        double albedo_u = 0;
        for (int a = 0; a < g; ++a) {
          for (int c = 0; c < g; ++c) {
            Vector3f wi = Sphere((a + 0.5) / g * 0.5, (c + 0.5) / g);  // upper half
            albedo_u += pt::BsdfEval(b, wo, wi).x() * wi.z();
          }
        }
        albedo_u *= 2 * M_PI / (g * g);
        EXPECT_NEAR(albedo_is, albedo_u, 0.03 * albedo_u + 0.01)
            << "metallic " << metallic << " roughness " << roughness << " theta " << theta;
      }
    }
  }
}

TEST(PhotorealBsdf, Reciprocal) {
  RandomStream rng(12);
  for (int i = 0; i < 2000; ++i) {
    const pt::Bsdf b = Material(float(rng.Uniform(0, 1)), float(rng.Uniform(0.05, 1)));
    const Vector3f a = Dir(float(rng.Uniform(0, 89)), float(rng.Uniform(0, 360)));
    const Vector3f c = Dir(float(rng.Uniform(0, 89)), float(rng.Uniform(0, 360)));
    const Vector3f f1 = pt::BsdfEval(b, a, c), f2 = pt::BsdfEval(b, c, a);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(f1[k], f2[k], 1e-4f * std::max(1.0f, f1[k]));
  }
}

TEST(PhotorealBsdf, GgxSamplingPdfIntegratesToOne) {
  for (float roughness : {0.4f, 0.7f, 1.0f}) {
    for (float theta : {0.0f, 45.0f, 80.0f}) {
      const float alpha = roughness * roughness;
      const Vector3f wo = Dir(theta, 0);
      const int g = 700;
      double sphere = 0, hemi_bsdf = 0;
      for (int a = 0; a < g; ++a) {
        for (int c = 0; c < g; ++c) {
          const Vector3f wi = Sphere((a + 0.5) / g, (c + 0.5) / g);
          sphere += pt::GgxReflectPdf(alpha, wo, wi);
          hemi_bsdf += pt::BsdfPdf(Material(0, roughness), wo, wi);
        }
      }
      sphere *= 4 * M_PI / (double(g) * g);
      hemi_bsdf *= 4 * M_PI / (double(g) * g);
      EXPECT_NEAR(sphere, 1.0, 0.02) << "roughness " << roughness << " theta " << theta;
      EXPECT_LE(hemi_bsdf, 1.02);
      EXPECT_GT(hemi_bsdf, 0.8);
    }
  }
}

// A unit sphere at the origin seen by a pinhole camera on -z: the white furnace.
class SphereScene final : public pt::Scene {
 public:
  explicit SphereScene(const pt::Bsdf& b, int size = 32) : bsdf_(b), size_(size) {}
  bool Intersect(const Vector3f& o, const Vector3f& d, float, pt::Hit* hit) const override {
    const float b = o.dot(d), c = o.squaredNorm() - 1.0f, disc = b * b - c;
    if (disc < 0) return false;
    float t = -b - std::sqrt(disc);
    if (t <= 1e-4f) t = -b + std::sqrt(disc);
    if (t <= 1e-4f) return false;
    hit->t = t;
    hit->p = o + t * d;
    hit->ng = hit->p.normalized();
    if (hit->ng.dot(d) > 0) hit->ng = -hit->ng;
    hit->n = hit->ng;
    hit->bsdf = bsdf_;
    return true;
  }
  bool Occluded(const Vector3f& o, const Vector3f& d, float t_max) const override {
    pt::Hit h;
    return Intersect(o, d, 0, &h) && h.t < t_max;
  }
  Vector3f CameraRay(float x, float y, Vector3f* origin) const override {
    *origin = Vector3f(0, 0, -3);
    const float c = 0.5f * static_cast<float>(size_ - 1), f = 1.25f * static_cast<float>(size_);
    return Vector3f((x - c) / f, (y - c) / f, 1.0f).normalized();
  }

 private:
  pt::Bsdf bsdf_;
  int size_;
};

TEST(PhotorealPathTracer, WhiteFurnace) {
  for (float albedo : {1.0f, 0.5f}) {
    pt::Bsdf b;
    b.base_color = Vector3f::Constant(albedo);
    b.metallic = 0;
    b.specular = 0;  // pure Lambert
    const SphereScene scene(b);
    pt::Environment env;
    env.kind = pt::Environment::Kind::kUniform;
    env.scale = Vector3f::Constant(0.6f);
    pt::Settings st;
    st.spp = 16;
    st.max_bounces = 16;
    st.seed = 3;
    pt::Buffers buf;
    buf.Resize(32, 32);
    pt::TraceTile(scene, {}, env, st, 0, 0, 32, 32, &buf);
    double sum = 0;
    int n = 0;
    for (int i = 0; i < 32 * 32; ++i) {  // pixels well inside the silhouette (r 14 px)
      const float dx = float(i % 32) - 15.5f, dy = float(i / 32) - 15.5f;
      if (dx * dx + dy * dy > 12.0f * 12.0f) continue;
      EXPECT_GT(buf.depth[i], 0.0f);
      sum += buf.color[3 * i + 1];
      ++n;
    }
    ASSERT_GT(n, 300);
    EXPECT_NEAR(sum / n, 0.6 * albedo, 0.01 * 0.6 * albedo) << "albedo " << albedo;
  }
}

// A small tabletop of textured primitives for the renderer-level tests.
struct Tabletop {
  ModelLibrary library;
  Scene scene;
  Tabletop() {
    for (int k = 0; k < 3; ++k) {
      Model m = BuiltinModel(k + 1, "pt_" + std::to_string(k), k == 0 ? "box" : k == 1 ? "can" : "sharework",
                             k == 1 ? MakeCylinder(0.03f, 0.1f, 32) : MakeBox(Eigen::Vector3f(0.08f, 0.06f, 0.05f)));
      SetSingleColor(&m.mesh, k == 0 ? Vector3f(0.7f, 0.55f, 0.35f)
                              : k == 1 ? Vector3f(0.8f, 0.1f, 0.1f) : Vector3f(0.6f, 0.6f, 0.65f));
      library.Add(std::move(m));
    }
    scene.name = "photoreal_tabletop";
    scene.support.texture = "wood";
    scene.shadows = true;
    for (int k = 0; k < 3; ++k) {
      ObjectInstance inst;
      inst.obj_id = k + 1;
      inst.world_from_obj = Eigen::Translation3d(-0.1 + 0.1 * k, 0.02 * k, k == 1 ? 0.0 : 0.025) *
                            Eigen::AngleAxisd(0.4 * k, Eigen::Vector3d::UnitZ());
      scene.instances.push_back(inst);
    }
    CameraSpec cam;
    cam.intrinsics = CameraIntrinsics{64, 48, 60.0, 60.0, 31.5, 23.5};
    cam.world_from_cam = LookAt({0.0, -0.45, 0.35}, {0.0, 0.0, 0.03});
    scene.cameras.push_back(cam);
  }
};

RenderOptions Photoreal(int spp, bool denoise, int threads) {
  RenderOptions o;
  o.color_mode = RenderOptions::ColorMode::kPhotoreal;
  o.photoreal.spp = spp;
  o.photoreal.denoise = denoise;
  o.photoreal.seed = 17;
  o.normals = true;
  o.object_coords = true;
  o.threads = threads;
  return o;
}

bool SameBytes(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() &&
         (a.empty() || cv::norm(a.reshape(1), b.reshape(1), cv::NORM_INF) == 0);
}

TEST(PhotorealRender, SameSeedSameBytesForOneAndTwoThreads) {
  Tabletop t;
  Renderer r(t.library);
  r.SetScene(t.scene);
  const Frame a = r.Render(t.scene.cameras[0], Photoreal(2, true, 1));
  const Frame b = r.Render(t.scene.cameras[0], Photoreal(2, true, 2));
  ASSERT_FALSE(a.image.color.empty());
  EXPECT_TRUE(SameBytes(a.image.color, b.image.color));
  RenderOptions other = Photoreal(2, true, 2);
  other.photoreal.seed = 18;
  EXPECT_FALSE(SameBytes(a.image.color, r.Render(t.scene.cameras[0], other).image.color));
}

TEST(PhotorealRender, DepthMasksAndGroundTruthIdenticalToFast) {
  Tabletop t;
  Renderer r(t.library);
  r.SetScene(t.scene);
  RenderOptions fast = Photoreal(1, false, 2);
  fast.color_mode = RenderOptions::ColorMode::kFast;
  const Frame f = r.Render(t.scene.cameras[0], fast);
  const Frame p = r.Render(t.scene.cameras[0], Photoreal(1, false, 2));
  EXPECT_TRUE(SameBytes(f.image.depth, p.image.depth));
  EXPECT_TRUE(SameBytes(f.gt.instance_ids, p.gt.instance_ids));
  EXPECT_TRUE(SameBytes(f.gt.normals, p.gt.normals));
  EXPECT_TRUE(SameBytes(f.gt.object_coords, p.gt.object_coords));
  ASSERT_EQ(f.gt.instances.size(), p.gt.instances.size());
  for (std::size_t k = 0; k < f.gt.instances.size(); ++k) {
    const InstanceGt &a = f.gt.instances[k], &b = p.gt.instances[k];
    EXPECT_GT(a.px_count_visib, 0);
    EXPECT_EQ(a.px_count_all, b.px_count_all);
    EXPECT_EQ(a.px_count_visib, b.px_count_visib);
    EXPECT_EQ(a.bbox_obj, b.bbox_obj);
    EXPECT_TRUE(SameBytes(a.mask, b.mask));
    EXPECT_TRUE(SameBytes(a.mask_visib, b.mask_visib));
  }
  EXPECT_FALSE(SameBytes(f.image.color, p.image.color));
}

double Psnr(const std::vector<float>& a, const std::vector<float>& ref) {
  double se = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double d = pt::LinearToSrgb(a[i]) - pt::LinearToSrgb(ref[i]);
    se += d * d;
  }
  return 10 * std::log10(1.0 / std::max(1e-12, se / a.size()));
}

TEST(PhotorealDenoise, RaisesPsnrAgainstHighSampleReference) {
  pt::Bsdf b;
  b.base_color = Vector3f(0.7f, 0.5f, 0.3f);
  b.roughness = 0.6f;
  const SphereScene scene(b, 64);  // the sphere about 50 px across
  pt::Light sun;
  sun.kind = pt::Light::Kind::kRect;
  sun.position = Vector3f(2, -2, -3);
  sun.edge_u = Vector3f(0.4f, 0.4f, 0);
  sun.edge_v = Vector3f(0, 0.3f, -0.2f);
  if (sun.edge_u.cross(sun.edge_v).dot(-sun.position) < 0) std::swap(sun.edge_u, sun.edge_v);
  sun.radiance = Vector3f::Constant(8.0f);
  pt::Environment env;
  env.scale = Vector3f::Constant(0.2f);
  const auto run = [&](int spp, std::uint64_t seed) {
    pt::Settings st;
    st.spp = spp;
    st.seed = seed;
    pt::Buffers buf;
    buf.Resize(64, 64);
    pt::TraceTile(scene, {sun}, env, st, 0, 0, 64, 64, &buf);
    return buf;
  };
  // 1 spp: since every light is sampled at the camera hit, 4 spp is already within
  // 3.5 dB of the denoised picture (33.3 raw, 34.5 denoised).
  const pt::Buffers ref = run(256, 1), noisy = run(1, 2);
  const double raw = Psnr(noisy.color, ref.color);
  const double den = Psnr(DenoiseATrous(noisy, DenoiseParams{}, 2), ref.color);
  std::printf("PSNR vs 256 spp: 1 spp raw %.2f dB, 1 spp denoised %.2f dB\n", raw, den);
  EXPECT_GT(den, raw + 3.0) << "raw " << raw << " dB, denoised " << den << " dB";
}

// Mean squared Laplacian (high-pass energy) of the grey image over rows [y0, y1).
double HighPassEnergy(const cv::Mat& bgr, int y0, int y1) {
  cv::Mat grey, lap;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  grey.convertTo(grey, CV_32F, 1.0 / 255);
  cv::Laplacian(grey, lap, CV_32F);
  const cv::Mat band = lap.rowRange(y0, y1);
  return cv::mean(band.mul(band))[0];
}

TEST(TextureFilter, MipmapsRemoveMoireOnGrazingCheckerboard) {
  ModelLibrary library;
  Scene s;
  s.name = "grazing_checker";
  s.support.size_x = 20;
  s.support.size_y = 20;
  s.support.texture = "checker";
  s.support.color = Vector3f::Ones();
  s.support.texture_scale = 0.05;  // 5 cm per 512 px tile: 4-12 checks per tile
  s.ambient = 0.4;
  CameraSpec cam;
  cam.intrinsics = CameraIntrinsics{160, 120, 140.0, 140.0, 79.5, 59.5};
  cam.world_from_cam = LookAt({0.0, 0.0, 0.25}, {0.0, 3.0, 0.0});  // ~5 deg grazing
  s.cameras.push_back(cam);
  Renderer r(library);
  r.SetScene(s);
  RenderOptions on, off;
  on.mipmaps = true;
  off.mipmaps = false;
  const Frame a = r.Render(cam, on), b = r.Render(cam, off);
  // The far half of the plane (rows below the horizon at y = 60 down to y = 90).
  const double e_mip = HighPassEnergy(a.image.color, 62, 90);
  const double e_raw = HighPassEnergy(b.image.color, 62, 90);
  EXPECT_LT(e_mip, 0.02) << "raw " << e_raw;
  EXPECT_GT(e_raw, 0.05) << "mip " << e_mip;
  EXPECT_LT(e_mip, 0.25 * e_raw);
  std::printf("high-pass energy: mip %.4f, no mip %.4f\n", e_mip, e_raw);
}

TEST(TextureFilter, PyramidLevelsAverageAndMagnificationIsBilinear) {
  const auto tex = std::make_shared<Texture>(ProceduralTexture("checker", 64, 2));
  const MipPyramid m = BuildMipPyramid(tex);
  ASSERT_EQ(m.Levels(), 7);  // 64, 32, ..., 1
  const Texture& last = m.Level(6);
  ASSERT_EQ(last.width, 1);
  double mean = 0;
  for (std::size_t i = 1; i < tex->rgb.size(); i += 3) mean += tex->rgb[i];
  mean /= tex->rgb.size() / 3;
  EXPECT_NEAR(last.rgb[1], mean, 2.0);
  const Vector3f a = SampleTrilinear(m, 0.3f, 0.7f, 0.5f), b = tex->Sample(0.3f, 0.7f);
  EXPECT_EQ(a, b);
  const Vector3f far = SampleTrilinear(m, 0.3f, 0.7f, 1e6f);
  EXPECT_NEAR(far.y() * 255, last.rgb[1], 1e-3);
}

std::string PresetError(const std::string& text) {
  try {
    ParseSensorPreset(text, "p.json");
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(PhotorealPreset, ColorModeKeysParseStrictly) {
  const SensorPreset p = ParseSensorPreset(
      R"({"color_mode": "photoreal", "photoreal": {"spp": 8, "max_bounces": 2,
          "denoise": false, "environment": "studio", "light_size_m": 0}})", "p.json");
  EXPECT_TRUE(p.photoreal);
  EXPECT_EQ(p.photoreal_options.spp, 8);
  EXPECT_EQ(p.photoreal_options.max_bounces, 2);
  EXPECT_FALSE(p.photoreal_options.denoise);
  EXPECT_EQ(p.photoreal_options.environment, PhotorealOptions::Environment::kStudio);
  EXPECT_FALSE(ParseSensorPreset(R"({"color_mode": "fast"})", "p.json").photoreal);
  EXPECT_NE(PresetError(R"({"color_mode": "pretty"})").find("/color_mode: must be"),
            std::string::npos);
  EXPECT_NE(PresetError(R"({"photoreal": {"spp": 0}})").find("/photoreal/spp"),
            std::string::npos);
  EXPECT_NE(PresetError(R"({"photoreal": {"sp": 2}})").find("/photoreal/sp: unknown key"),
            std::string::npos);
  EXPECT_NE(PresetError(R"({"photoreal": {"environment": "moon"}})")
                .find("/photoreal/environment: must be one of"),
            std::string::npos);
  EXPECT_TRUE(LoadSensorPreset("ideal_photoreal").photoreal);
}


// ---- Scene export (sim/scene_gltf.h): read back with tinygltf and with LoadMesh.

bool SkipImage(tinygltf::Image*, const int, std::string*, std::string*, int, int,
               const unsigned char*, int, void*) {
  return true;
}

tinygltf::Model ReadGltf(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&SkipImage, nullptr);
  tinygltf::Model model;
  std::string err, warn;
  const bool ok = file.extension() == ".glb"
                      ? loader.LoadBinaryFromMemory(&model, &err, &warn,
                                                    reinterpret_cast<const unsigned char*>(bytes.data()),
                                                    static_cast<unsigned>(bytes.size()))
                      : loader.LoadASCIIFromString(&model, &err, &warn, bytes.data(),
                                                   static_cast<unsigned>(bytes.size()), "");
  EXPECT_TRUE(ok) << file << ": " << err;
  return model;
}

Eigen::Matrix4d NodeMatrixOf(const tinygltf::Node& n) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  if (n.matrix.size() == 16) {
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) m(r, c) = n.matrix[4 * c + r];
  }
  return m;
}

// A generated tabletop plus a repeated model (shared meshes), a directional and a point
// light and two cameras (one with non-square pixels and an off-centre principal point).
Scene ExportTestScene(const ModelLibrary& lib) {
  ScenePreset p = FindPreset(std::string(TESTBED_SOURCE_DIR) + "/assets/scenes/tiny_test.json");
  Light point;
  point.type = Light::Type::kPoint;
  point.position = {0.4, -0.3, 1.5};
  point.intensity = 0.6;
  p.lights.push_back(point);
  Scene s = GenerateScene(p, lib, 7);
  // The generator places each model once: a second instance of the first, turned and moved.
  ObjectInstance copy = s.instances.at(0);
  copy.world_from_obj = Eigen::Translation3d(0.25, -0.2, 0) *
                        Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()) * copy.world_from_obj;
  s.instances.push_back(copy);
  CameraSpec side = s.cameras.at(0);
  side.name = "side";
  side.intrinsics.width = 80;
  side.intrinsics.height = 40;
  side.intrinsics.fx = 70;
  side.intrinsics.fy = 50;
  side.intrinsics.cx = 45;
  side.intrinsics.cy = 18;
  side.world_from_cam = LookAt({0.9, 0.2, 0.5}, {0, 0, 0.05});
  s.cameras.push_back(side);
  return s;
}

void CheckExportedMaterials(const tinygltf::Model& g, const tinygltf::Mesh& mesh,
                            const std::vector<std::pair<float, float>>& want, const std::string& what) {
  ASSERT_FALSE(mesh.primitives.empty()) << what;
  for (const tinygltf::Primitive& prim : mesh.primitives) {
    ASSERT_GE(prim.material, 0) << what;
    const auto& pbr = g.materials.at(static_cast<std::size_t>(prim.material)).pbrMetallicRoughness;
    // Primitives are in material order; find which mesh material this is by value.
    bool found = false;
    for (const auto& [metallic, roughness] : want) {
      found = found || (std::abs(pbr.metallicFactor - metallic) < 1e-6 &&
                        std::abs(pbr.roughnessFactor - roughness) < 1e-6);
    }
    EXPECT_TRUE(found) << what << ": metallic " << pbr.metallicFactor << " roughness "
                       << pbr.roughnessFactor;
  }
}

void CheckExportedScene(const tinygltf::Model& g, const Scene& s, const ModelLibrary& lib,
                        std::uint64_t material_seed) {
  ASSERT_EQ(g.scenes.size(), 1u);
  ASSERT_EQ(g.scenes[0].nodes, std::vector<int>{0});
  const tinygltf::Node& root = g.nodes.at(0);
  // z-up world -> y-up glTF: world z is glTF y, world y is glTF -z.
  const Eigen::Matrix4d gltf_from_world = NodeMatrixOf(root);
  EXPECT_NEAR((gltf_from_world.topLeftCorner<3, 3>() * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitY()).norm(), 0, 1e-12);
  EXPECT_NEAR((gltf_from_world.topLeftCorner<3, 3>() * Eigen::Vector3d::UnitY() + Eigen::Vector3d::UnitZ()).norm(), 0, 1e-12);
  const std::size_t n_inst = s.instances.size();
  ASSERT_EQ(root.children.size(), n_inst + 1 + s.cameras.size() + s.lights.size());
  ASSERT_EQ(g.nodes.size(), root.children.size() + 1);
  std::map<int, int> mesh_of_id;
  for (std::size_t k = 0; k < n_inst; ++k) {
    const tinygltf::Node& n = g.nodes.at(static_cast<std::size_t>(root.children[k]));
    EXPECT_LT((NodeMatrixOf(n) - s.instances[k].world_from_obj.matrix()).cwiseAbs().maxCoeff(), 1e-6) << k;
    ASSERT_GE(n.mesh, 0);
    const auto [it, fresh] = mesh_of_id.emplace(s.instances[k].obj_id, n.mesh);
    EXPECT_EQ(it->second, n.mesh) << "instances of one model share its mesh";
    if (!fresh) continue;
    const auto model = lib.Get(s.instances[k].obj_id);
    std::vector<std::pair<float, float>> want;
    for (std::size_t m = 0; m < model->mesh.materials.size(); ++m)
      want.push_back(PhotorealMaterialParams(s, *model, static_cast<int>(m), material_seed));
    const tinygltf::Mesh& mesh = g.meshes.at(static_cast<std::size_t>(n.mesh));
    std::size_t indices = 0;
    for (const auto& prim : mesh.primitives) indices += g.accessors.at(static_cast<std::size_t>(prim.indices)).count;
    EXPECT_EQ(indices, 3 * model->mesh.NumTriangles()) << model->name;
    CheckExportedMaterials(g, mesh, want, model->name);
  }
  EXPECT_GE(n_inst, mesh_of_id.size() + 1) << "the test wants a repeated model";
  EXPECT_EQ(g.meshes.size(), mesh_of_id.size() + 1);  // + the support plane
  const tinygltf::Node& support = g.nodes.at(static_cast<std::size_t>(root.children[n_inst]));
  EXPECT_EQ(support.name, "support_plane");
  const tinygltf::Mesh& plane = g.meshes.at(static_cast<std::size_t>(support.mesh));
  CheckExportedMaterials(g, plane, {PhotorealSupportParams(s, material_seed)}, "support");
  EXPECT_GE(g.materials.at(static_cast<std::size_t>(plane.primitives.at(0).material))
                .pbrMetallicRoughness.baseColorTexture.index, 0);

  ASSERT_EQ(g.cameras.size(), s.cameras.size());
  Eigen::Matrix4d cv_from_gl = Eigen::Matrix4d::Identity();
  cv_from_gl(1, 1) = cv_from_gl(2, 2) = -1;
  for (std::size_t c = 0; c < s.cameras.size(); ++c) {
    const tinygltf::Node& n = g.nodes.at(static_cast<std::size_t>(root.children[n_inst + 1 + c]));
    ASSERT_EQ(n.camera, static_cast<int>(c));
    const CameraIntrinsics& k = s.cameras[c].intrinsics;
    const auto& persp = g.cameras[c].perspective;
    EXPECT_NEAR(persp.yfov, 2 * std::atan(0.5 * k.height / k.fy), 1e-9);
    EXPECT_NEAR(persp.aspectRatio, (k.width / k.fx) / (k.height / k.fy), 1e-9);
    EXPECT_LT((NodeMatrixOf(n) * cv_from_gl - s.cameras[c].world_from_cam.matrix()).cwiseAbs().maxCoeff(), 1e-6);
    // The glTF camera looks down its -z: the table centre, in front of the testbed camera,
    // has negative z in the glTF camera frame and the image's "up" is +y.
    const Eigen::Vector4d centre_gl = NodeMatrixOf(n).inverse() * Eigen::Vector4d(0, 0, 0, 1);
    EXPECT_LT(centre_gl.z(), 0);
  }
  ASSERT_EQ(g.lights.size(), s.lights.size());
  for (std::size_t l = 0; l < s.lights.size(); ++l) {
    const tinygltf::Node& n = g.nodes.at(static_cast<std::size_t>(root.children[n_inst + 1 + s.cameras.size() + l]));
    ASSERT_TRUE(n.extensions.count("KHR_lights_punctual"));
    EXPECT_EQ(n.extensions.at("KHR_lights_punctual").Get("light").GetNumberAsInt(), static_cast<int>(l));
    const Light& want = s.lights[l];
    const Eigen::Matrix4d m = NodeMatrixOf(n);
    if (want.type == Light::Type::kDirectional) {
      EXPECT_EQ(g.lights[l].type, "directional");
      EXPECT_NEAR(g.lights[l].intensity, pt::kPi * want.intensity, 1e-6);
      EXPECT_LT((-m.block<3, 1>(0, 2) - want.direction.normalized()).norm(), 1e-9);
    } else {
      EXPECT_EQ(g.lights[l].type, "point");
      EXPECT_LT((m.block<3, 1>(0, 3) - want.position).norm(), 1e-12);
    }
  }
}

TEST(SceneGltf, ExportReadsBackWithPosesCamerasMaterialsAndLights) {
  const ModelLibrary lib = ModelLibrary::Builtin();
  const Scene s = ExportTestScene(lib);
  const std::uint64_t material_seed = 3;
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "testbed_scene_gltf_test";
  std::filesystem::remove_all(dir);
  for (const char* name : {"scene.glb", "scene.gltf"}) {
    SceneGltfOptions o;
    o.photoreal.material_seed = material_seed;
    WriteSceneGltf(s, lib, dir / name, o);
    SCOPED_TRACE(name);
    const tinygltf::Model g = ReadGltf(dir / name);
    CheckExportedScene(g, s, lib, material_seed);
    // The photoreal lighting for other renderers: the path tracer's own lights,
    // environment profile and background (tools/realism/cycles_render.py reads them).
    ASSERT_EQ(g.scenes.size(), 1u);
    const tinygltf::Value& ex = g.scenes[0].extras;
    const std::vector<pt::Light> lights = PhotorealLights(s, o.photoreal);
    const tinygltf::Value& vl = ex.Get("testbed_lights");
    ASSERT_EQ(vl.ArrayLen(), 16 * lights.size());
    for (std::size_t k = 0; k < lights.size(); ++k) {
      EXPECT_EQ(vl.Get(static_cast<int>(16 * k)).GetNumberAsDouble(),
                lights[k].kind == pt::Light::Kind::kDirectional ? 0 : lights[k].kind == pt::Light::Kind::kPoint ? 1 : 2);
      for (int c = 0; c < 3; ++c) {
        EXPECT_FLOAT_EQ(vl.Get(static_cast<int>(16 * k + 1 + c)).GetNumberAsDouble(), lights[k].position[c]);
        EXPECT_FLOAT_EQ(vl.Get(static_cast<int>(16 * k + 7 + c)).GetNumberAsDouble(), lights[k].edge_u[c]);
        EXPECT_FLOAT_EQ(vl.Get(static_cast<int>(16 * k + 13 + c)).GetNumberAsDouble(), lights[k].radiance[c]);
      }
    }
    const pt::Environment env = PhotorealEnvironment(s, o.photoreal);
    const tinygltf::Value& prof = ex.Get("testbed_environment_profile");
    ASSERT_EQ(prof.ArrayLen(), 3u * 181);
    for (int e : {-90, -30, 0, 45, 90}) {
      const double a = e * M_PI / 180;
      const Eigen::Vector3f want = env.Radiance(Eigen::Vector3f(static_cast<float>(std::cos(a)), 0, static_cast<float>(std::sin(a))));
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(prof.Get(3 * (e + 90) + c).GetNumberAsDouble(), want[c], 1e-6) << e;
    }
    ASSERT_EQ(ex.Get("testbed_background_linear").ArrayLen(), 3u);
    EXPECT_NEAR(ex.Get("testbed_background_linear").Get(1).GetNumberAsDouble(), pt::SrgbToLinear(s.background[1]), 1e-7);
    EXPECT_EQ(ex.Get("testbed_max_bounces").Get(0).GetNumberAsDouble(), o.photoreal.max_bounces);
  }
  // The project's own reader flattens the scene: every instance's triangles in glTF's y-up
  // frame, plus the support quad.
  const Mesh flat = LoadMesh(dir / "scene.glb");
  std::size_t triangles = 2;
  Eigen::AlignedBox3d want_box;
  Eigen::Matrix3d gltf_R_world;
  gltf_R_world << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  for (const ObjectInstance& inst : s.instances) {
    const auto model = lib.Get(inst.obj_id);
    triangles += model->mesh.NumTriangles();
    for (const Eigen::Vector3f& p : model->mesh.positions)
      want_box.extend(gltf_R_world * (inst.world_from_obj * p.cast<double>()));
  }
  const double hx = s.support.size_x / 2, hy = s.support.size_y / 2;
  want_box.extend(gltf_R_world * Eigen::Vector3d(-hx, -hy, 0));
  want_box.extend(gltf_R_world * Eigen::Vector3d(hx, hy, 0));
  EXPECT_EQ(flat.NumTriangles(), triangles);
  const Eigen::AlignedBox3f box = flat.BoundingBox();
  EXPECT_LT((box.min().cast<double>() - want_box.min()).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_LT((box.max().cast<double>() - want_box.max()).cwiseAbs().maxCoeff(), 1e-5);
  // One camera only; a camera out of range is an error.
  SceneGltfOptions one;
  one.camera = 1;
  WriteSceneGltf(s, lib, dir / "one.glb", one);
  const tinygltf::Model g1 = ReadGltf(dir / "one.glb");
  ASSERT_EQ(g1.cameras.size(), 1u);
  EXPECT_EQ(g1.cameras[0].name, "side");
  one.camera = 2;
  EXPECT_THROW(WriteSceneGltf(s, lib, dir / "bad.glb", one), std::invalid_argument);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace testbed
