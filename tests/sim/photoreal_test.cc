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
#include "models/textures.h"
#include "scenes/scene.h"
#include "sim/denoise.h"
#include "sim/path_tracer.h"
#include "sim/renderer.h"
#include "sim/sensor.h"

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
  explicit SphereScene(const pt::Bsdf& b) : bsdf_(b) {}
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
    return Vector3f((x - 15.5f) / 40.0f, (y - 15.5f) / 40.0f, 1.0f).normalized();
  }

 private:
  pt::Bsdf bsdf_;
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
      Model m;
      m.id = k + 1;
      m.name = "pt_" + std::to_string(k);
      m.category = k == 0 ? "box" : k == 1 ? "can" : "sharework";
      m.source = "builtin";
      m.mesh = k == 1 ? MakeCylinder(0.03f, 0.1f, 32) : MakeBox(Eigen::Vector3f(0.08f, 0.06f, 0.05f));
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
  const SphereScene scene(b);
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
    buf.Resize(32, 32);
    pt::TraceTile(scene, {sun}, env, st, 0, 0, 32, 32, &buf);
    return buf;
  };
  const pt::Buffers ref = run(256, 1), noisy = run(4, 2);
  const double raw = Psnr(noisy.color, ref.color);
  const double den = Psnr(DenoiseATrous(noisy, DenoiseParams{}, 2), ref.color);
  std::printf("PSNR vs 256 spp: 4 spp raw %.2f dB, 4 spp denoised %.2f dB\n", raw, den);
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

}  // namespace
}  // namespace testbed
