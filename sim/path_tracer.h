#pragma once
// The photoreal colour mode (RenderOptions::color_mode = kPhotoreal, sim/renderer.h): a
// unidirectional path tracer with next-event estimation, multiple importance sampling
// (power heuristic) between BSDF and light sampling, Russian roulette and a bounded
// number of bounces, over a metallic-roughness BSDF (Lambert diffuse + GGX specular,
// Smith G, Schlick Fresnel, visible-normal sampling). Sim-internal: the renderer adapts
// its Embree scene to PtScene (no Embree here), tests use the BSDF functions directly.
//
// Units: radiance in linear RGB; a directional light gives irradiance `radiance` at
// normal incidence, a point light has radiant intensity `radiance` (per steradian), a
// rectangular light emits `radiance` from its front face (edge_u x edge_v side).
// Determinism: every sample draws from a stream keyed by (seed, pixel, sample), so the
// image is a pure function of the inputs for any tiling and thread count.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace testbed {
namespace pt {

constexpr float kPi = 3.14159265358979323846f;

// Metallic-roughness material at a hit (glTF 2.0 pbrMetallicRoughness semantics).
struct Bsdf {
  Eigen::Vector3f base_color{0.8f, 0.8f, 0.8f};  // linear [0, 1]
  float metallic = 0.0f;                         // [0, 1]
  float roughness = 0.5f;                        // [0, 1]; GGX alpha = roughness^2
  float specular = 1.0f;  // dielectric specular weight (F0 = 0.04 x this); 0: pure Lambert
};

// Directions in the local shading frame (z = normal), unit, pointing away from the
// surface: wo towards the viewer, wi towards the light.
Eigen::Vector3f BsdfEval(const Bsdf& b, const Eigen::Vector3f& wo, const Eigen::Vector3f& wi);
// Solid-angle density of BsdfSample's wi.
float BsdfPdf(const Bsdf& b, const Eigen::Vector3f& wo, const Eigen::Vector3f& wi);
// Draws wi from (u0 chooses the lobe, u1, u2 the direction); false when the sample is
// below the horizon. *weight = f * cos(wi) / pdf.
bool BsdfSample(const Bsdf& b, const Eigen::Vector3f& wo, float u0, float u1, float u2,
                Eigen::Vector3f* wi, Eigen::Vector3f* weight, float* pdf);

// GGX (Trowbridge-Reitz) pieces, alpha = roughness^2.
float GgxD(float alpha, const Eigen::Vector3f& h);
float SmithG1(float alpha, const Eigen::Vector3f& w);
// Visible-normal sample (Heitz 2018) of the half vector for view wo.
Eigen::Vector3f SampleGgxVndf(const Eigen::Vector3f& wo, float alpha, float u1, float u2);
// Density of wi = reflect(wo, h) with h from SampleGgxVndf, over the whole sphere (the
// part below the horizon is what BsdfSample rejects).
float GgxReflectPdf(float alpha, const Eigen::Vector3f& wo, const Eigen::Vector3f& wi);

struct Light {
  enum class Kind { kDirectional, kPoint, kRect };
  Kind kind = Kind::kPoint;
  Eigen::Vector3f position = Eigen::Vector3f::Zero();   // point; rect centre (world, m)
  Eigen::Vector3f to_light = Eigen::Vector3f::UnitZ();  // directional: unit, towards it
  Eigen::Vector3f edge_u = Eigen::Vector3f::Zero();     // rect: half edges (m)
  Eigen::Vector3f edge_v = Eigen::Vector3f::Zero();
  Eigen::Vector3f radiance = Eigen::Vector3f::Ones();   // see the header comment
};

// Light from every direction that leaves the scene: a smooth function of direction.
struct Environment {
  enum class Kind { kUniform, kSky, kStudio };
  Kind kind = Kind::kSky;
  Eigen::Vector3f scale = Eigen::Vector3f::Constant(0.3f);  // radiance multiplier
  Eigen::Vector3f Radiance(const Eigen::Vector3f& dir) const;  // dir unit, world (z up)
};

// What the integrator needs at a surface hit.
struct Hit {
  Eigen::Vector3f p, n, ng;  // world; n, ng unit and facing the incoming ray
  float t = 0;               // distance along the unit ray
  Bsdf bsdf;
};

// The scene as the integrator sees it (the renderer's Embree scene).
class Scene {
 public:
  virtual ~Scene() = default;
  // First hit of o + t d (d unit) with t > 0; footprint_m: the ray's footprint at
  // distance 1 m (texture filtering), growing linearly. False on a miss.
  virtual bool Intersect(const Eigen::Vector3f& o, const Eigen::Vector3f& d,
                         float footprint_per_m, Hit* hit) const = 0;
  // Whether anything lies on o + t d for t in (0, t_max).
  virtual bool Occluded(const Eigen::Vector3f& o, const Eigen::Vector3f& d,
                        float t_max) const = 0;
  // Unit world direction and origin of the camera ray through image point (x, y)
  // (pixel centres at integers).
  virtual Eigen::Vector3f CameraRay(float x, float y, Eigen::Vector3f* origin) const = 0;
};

struct Settings {
  int spp = 4;                 // samples per pixel, stratified over the pixel
  int max_bounces = 4;         // surface interactions after the camera hit
  int roulette_after = 3;      // Russian roulette from this bounce on
  std::uint64_t seed = 0;
  float clamp_indirect = 16.0f;  // max component of one indirect sample's radiance
  float footprint_per_m = 0;   // camera pixel angle (radians per pixel)
  Eigen::Vector3f background = Eigen::Vector3f::Zero();  // linear, camera rays that miss
};

// Linear per-pixel outputs of the tracer: radiance and the denoiser's guides (primary
// hit albedo, world normal, distance; averaged over the samples; distance 0 = miss) and
// the variance of the pixel's mean luminance (sample variance / spp).
struct Buffers {
  int width = 0, height = 0;
  std::vector<float> color, albedo, normal;  // 3 floats per pixel
  std::vector<float> depth, variance;        // 1 float per pixel
  void Resize(int w, int h);
};

// Traces the pixels [x0, x1) x [y0, y1) into `out` (already sized).
void TraceTile(const Scene& scene, const std::vector<Light>& lights, const Environment& env,
               const Settings& settings, int x0, int y0, int x1, int y1, Buffers* out);

// Linear light <-> sRGB encoding, [0, 1].
float SrgbToLinear(float c);
float LinearToSrgb(float c);
// Linear RGB of a blackbody-like source of colour temperature `kelvin` (1000-15000),
// luminance 1 (Tanner Helland's fit, linearised).
Eigen::Vector3f ColorTemperature(float kelvin);

}  // namespace pt
}  // namespace testbed
