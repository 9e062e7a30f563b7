// The photoreal path tracer (sim/path_tracer.h).
//
// Per sample: a stratified sub-pixel camera ray; next-event estimation (shadow rays) to
// every light and the environment at the camera hit, to one chosen uniformly at later hits,
// weighted against BSDF sampling by the power heuristic; the BSDF-sampled ray
// continues the path and, when it reaches a rectangular light or leaves the scene, adds
// the emission with the complementary weight. Russian roulette from roulette_after on;
// delta lights (point, directional) take no MIS weight.
#include "sim/path_tracer.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/random.h"

namespace testbed {
namespace pt {
namespace {

using Eigen::Vector3f;

inline float Luminance(const Vector3f& c) {
  return 0.2126f * c.x() + 0.7152f * c.y() + 0.0722f * c.z();
}

inline float PowerHeuristic(float a, float b) {
  const float a2 = a * a, b2 = b * b;
  return a2 + b2 > 0 ? a2 / (a2 + b2) : 0.0f;
}

// Orthonormal basis with z = n (Duff et al. 2017).
struct Frame {
  Vector3f s, t, n;
  explicit Frame(const Vector3f& nn) : n(nn) {
    const float sign = std::copysign(1.0f, n.z());
    const float a = -1.0f / (sign + n.z());
    const float b = n.x() * n.y() * a;
    s = Vector3f(1.0f + sign * n.x() * n.x() * a, sign * b, -sign * n.x());
    t = Vector3f(b, sign + n.y() * n.y() * a, -n.y());
  }
  Vector3f ToLocal(const Vector3f& v) const { return {v.dot(s), v.dot(t), v.dot(n)}; }
  Vector3f ToWorld(const Vector3f& v) const { return v.x() * s + v.y() * t + v.z() * n; }
};

// splitmix64 stream keyed by (seed, pixel, sample).
struct Rng {
  std::uint64_t state;
  float Next() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return static_cast<float>(z >> 40) * (1.0f / 16777216.0f);
  }
};

inline Vector3f CosineHemisphere(float u1, float u2) {
  const float r = std::sqrt(u1), phi = 2.0f * kPi * u2;
  return {r * std::cos(phi), r * std::sin(phi), std::sqrt(std::max(0.0f, 1.0f - u1))};
}

inline float Alpha(const Bsdf& b) {
  const float r = std::clamp(b.roughness, 0.0f, 1.0f);
  return std::max(r * r, 1e-3f);
}

inline float Lambda(float alpha, const Vector3f& w) {
  const float c2 = w.z() * w.z();
  if (c2 <= 0) return 0.0f;
  const float t2 = std::max(0.0f, 1.0f - c2) / c2;
  return 0.5f * (-1.0f + std::sqrt(1.0f + alpha * alpha * t2));
}

inline Vector3f Schlick(const Vector3f& f0, float c) {
  const float m = std::clamp(1.0f - c, 0.0f, 1.0f);
  const float m5 = (m * m) * (m * m) * m;
  return f0 + (Vector3f::Ones() - f0) * m5;
}

// Fresnel at cos c: the dielectric's Schlick (F0 = 0.04) weighted by `specular`, blended
// with the metal's (F0 = base colour) by `metallic`.
inline Vector3f FresnelOf(const Bsdf& b, float c) {
  const float m = std::clamp(b.metallic, 0.0f, 1.0f);
  const float ks = std::clamp(b.specular, 0.0f, 1.0f);
  return Schlick(Vector3f::Constant(0.04f), c) * ((1.0f - m) * ks) + Schlick(b.base_color, c) * m;
}

// Probability of sampling the specular lobe for view wo (depends on wo only).
float SpecularChoice(const Bsdf& b, const Vector3f& wo) {
  const float fs = Luminance(FresnelOf(b, wo.z()));
  const float fd = Luminance(b.base_color) * (1.0f - std::clamp(b.metallic, 0.0f, 1.0f)) *
                   (1.0f - fs);
  if (fd <= 0.0f) return 1.0f;
  if (fs <= 0.0f) return 0.0f;
  return std::clamp(fs / (fs + fd), 0.1f, 0.9f);
}

}  // namespace

float SrgbToLinear(float c) {
  c = std::clamp(c, 0.0f, 1.0f);
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

float LinearToSrgb(float c) {
  c = std::clamp(c, 0.0f, 1.0f);
  return c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1.0f / 2.4f) - 0.055f;
}

Vector3f ColorTemperature(float kelvin) {
  const float t = std::clamp(kelvin, 1000.0f, 15000.0f) / 100.0f;
  float r, g, b;
  if (t <= 66) {
    r = 255;
    g = 99.4708025861f * std::log(t) - 161.1195681661f;
    b = t <= 19 ? 0 : 138.5177312231f * std::log(t - 10) - 305.0447927307f;
  } else {
    r = 329.698727446f * std::pow(t - 60, -0.1332047592f);
    g = 288.1221695283f * std::pow(t - 60, -0.0755148492f);
    b = 255;
  }
  Vector3f c(SrgbToLinear(std::clamp(r, 0.f, 255.f) / 255.f),
             SrgbToLinear(std::clamp(g, 0.f, 255.f) / 255.f),
             SrgbToLinear(std::clamp(b, 0.f, 255.f) / 255.f));
  const float y = Luminance(c);
  return y > 0 ? Vector3f(c / y) : Vector3f::Ones();
}

float GgxD(float alpha, const Vector3f& h) {
  if (h.z() <= 0) return 0.0f;
  const float a2 = alpha * alpha;
  const float d = h.z() * h.z() * (a2 - 1.0f) + 1.0f;
  return a2 / (kPi * d * d);
}

float SmithG1(float alpha, const Vector3f& w) { return 1.0f / (1.0f + Lambda(alpha, w)); }

Vector3f SampleGgxVndf(const Vector3f& wo, float alpha, float u1, float u2) {
  const Vector3f vh = Vector3f(alpha * wo.x(), alpha * wo.y(), wo.z()).normalized();
  const float lensq = vh.x() * vh.x() + vh.y() * vh.y();
  const Vector3f t1 = lensq > 0 ? Vector3f(Vector3f(-vh.y(), vh.x(), 0) / std::sqrt(lensq))
                                : Vector3f(1, 0, 0);
  const Vector3f t2 = vh.cross(t1);
  const float r = std::sqrt(u1), phi = 2.0f * kPi * u2;
  const float p1 = r * std::cos(phi);
  float p2 = r * std::sin(phi);
  const float s = 0.5f * (1.0f + vh.z());
  p2 = (1.0f - s) * std::sqrt(std::max(0.0f, 1.0f - p1 * p1)) + s * p2;
  const Vector3f nh =
      p1 * t1 + p2 * t2 + std::sqrt(std::max(0.0f, 1.0f - p1 * p1 - p2 * p2)) * vh;
  return Vector3f(alpha * nh.x(), alpha * nh.y(), std::max(1e-6f, nh.z())).normalized();
}

float GgxReflectPdf(float alpha, const Vector3f& wo, const Vector3f& wi) {
  if (wo.z() <= 0) return 0.0f;
  const Vector3f hs = wo + wi;
  if (hs.squaredNorm() <= 1e-20f) return 0.0f;
  const Vector3f h = hs.normalized();
  const float oh = wo.dot(h);
  if (oh <= 0 || h.z() <= 0) return 0.0f;
  const float pdf_h = SmithG1(alpha, wo) * oh * GgxD(alpha, h) / wo.z();
  return pdf_h / (4.0f * oh);
}

Vector3f BsdfEval(const Bsdf& b, const Vector3f& wo, const Vector3f& wi) {
  if (wo.z() <= 0 || wi.z() <= 0) return Vector3f::Zero();
  const Vector3f h = (wo + wi).normalized();
  const float alpha = Alpha(b);
  const Vector3f f = FresnelOf(b, wo.dot(h));  // wo.h == wi.h: reciprocal
  const float g2 = 1.0f / (1.0f + Lambda(alpha, wo) + Lambda(alpha, wi));
  const Vector3f spec = f * (GgxD(alpha, h) * g2 / (4.0f * wo.z() * wi.z()));
  const float m = std::clamp(b.metallic, 0.0f, 1.0f);
  // Diffuse: what the Fresnel transmits on the way in and out, (1 - F(n.wo))(1 - F(n.wi)):
  // reciprocal, and with the specular lobe's albedo at most 1 (tested).
  const Vector3f diffuse = b.base_color * ((1.0f - m) / kPi);
  const Vector3f t_o = Vector3f::Ones() - FresnelOf(b, wo.z());
  const Vector3f t_i = Vector3f::Ones() - FresnelOf(b, wi.z());
  return spec + diffuse.cwiseProduct(t_o).cwiseProduct(t_i);
}

float BsdfPdf(const Bsdf& b, const Vector3f& wo, const Vector3f& wi) {
  if (wo.z() <= 0 || wi.z() <= 0) return 0.0f;
  const float ps = SpecularChoice(b, wo);
  return ps * GgxReflectPdf(Alpha(b), wo, wi) + (1.0f - ps) * wi.z() / kPi;
}

bool BsdfSample(const Bsdf& b, const Vector3f& wo, float u0, float u1, float u2,
                Vector3f* wi, Vector3f* weight, float* pdf) {
  if (wo.z() <= 0) return false;
  if (u0 < SpecularChoice(b, wo)) {
    const Vector3f h = SampleGgxVndf(wo, Alpha(b), u1, u2);
    *wi = 2.0f * wo.dot(h) * h - wo;
  } else {
    *wi = CosineHemisphere(u1, u2);
  }
  if (wi->z() <= 0) return false;
  *pdf = BsdfPdf(b, wo, *wi);
  if (!(*pdf > 0)) return false;
  *weight = BsdfEval(b, wo, *wi) * (wi->z() / *pdf);
  return std::isfinite(weight->sum());
}

Vector3f Environment::Radiance(const Vector3f& d) const {
  const float z = std::clamp(d.z(), -1.0f, 1.0f);
  switch (kind) {
    case Kind::kUniform:
      return scale;
    case Kind::kSky: {
      if (z < 0) {  // ground: warm grey, darker towards the nadir
        const float g = 0.45f - 0.15f * (-z);
        return scale.cwiseProduct(Vector3f(0.95f, 0.88f, 0.80f) * g);
      }
      const float a = std::sqrt(z);  // horizon -> zenith
      const Vector3f horizon(1.15f, 1.12f, 1.05f), zenith(0.70f, 0.85f, 1.25f);
      return scale.cwiseProduct((1.0f - a) * horizon + a * zenith);
    }
    case Kind::kStudio: {
      const float t = std::clamp((z + 0.3f) / 1.2f, 0.0f, 1.0f);
      return scale * (0.15f + 1.45f * t * t * (3.0f - 2.0f * t));
    }
  }
  return scale;
}

void Buffers::Resize(int w, int h) {
  width = w;
  height = h;
  const std::size_t n = static_cast<std::size_t>(w) * h;
  color.assign(3 * n, 0.0f);
  albedo.assign(3 * n, 0.0f);
  normal.assign(3 * n, 0.0f);
  depth.assign(n, 0.0f);
  variance.assign(n, 0.0f);
}

namespace {

constexpr float kRayEps = 1e-4f;

// A direction towards a light with its radiance and density (solid angle).
struct LightSample {
  Vector3f wi, li;
  float dist = 0, pdf = 0;
  bool delta = false;
};

struct RectHit {
  float t = std::numeric_limits<float>::infinity();
  int light = -1;
};

inline Vector3f RectNormal(const Light& l) { return l.edge_u.cross(l.edge_v).normalized(); }
inline float RectArea(const Light& l) { return 4.0f * l.edge_u.cross(l.edge_v).norm(); }

class Integrator {
 public:
  Integrator(const Scene& scene, const std::vector<Light>& lights, const Environment& env,
             const Settings& s)
      : scene_(scene), lights_(lights), env_(env), s_(s) {
    has_env_ = env.scale.maxCoeff() > 0;
    n_sel_ = static_cast<int>(lights.size()) + (has_env_ ? 1 : 0);
  }

  // One camera path through image point (x, y); fills the primary-hit guides.
  Vector3f Path(float x, float y, Rng& rng, Vector3f* albedo, Vector3f* normal,
                float* depth) const {
    Vector3f o;
    Vector3f d = scene_.CameraRay(x, y, &o);
    Vector3f radiance = Vector3f::Zero(), beta = Vector3f::Ones();
    float prev_pdf = 0;
    float prev_sel = 1;  // probability that next-event estimation sampled a given light there
    bool prev_delta = true;
    Vector3f prev_n = Vector3f::UnitZ();
    for (int bounce = 0;; ++bounce) {
      Hit hit;
      const bool any = scene_.Intersect(o, d, s_.footprint_per_m, &hit);
      const RectHit rh = NearestRect(o, d, any ? hit.t : std::numeric_limits<float>::infinity());
      if (bounce == 0) {
        *albedo = any ? hit.bsdf.base_color : s_.background;
        *normal = any ? hit.n : Vector3f::Zero();
        *depth = any ? hit.t : 0.0f;
      }
      if (rh.light >= 0) {  // an area light in front of any surface
        const Light& l = lights_[rh.light];
        const float cos_l = -d.dot(RectNormal(l));
        if (cos_l > 0) {
          float w = 1.0f;
          if (!prev_delta) {
            const float lpdf = rh.t * rh.t / (RectArea(l) * cos_l) * prev_sel;
            w = PowerHeuristic(prev_pdf, lpdf);
          }
          Add(&radiance, beta.cwiseProduct(l.radiance) * w, bounce);
        }
        break;
      }
      if (!any) {
        if (bounce == 0) {
          radiance = s_.background;
        } else if (has_env_) {
          const float lpdf = std::max(0.0f, prev_n.dot(d)) / kPi * prev_sel;
          const float w = prev_delta ? 1.0f : PowerHeuristic(prev_pdf, lpdf);
          Add(&radiance, beta.cwiseProduct(env_.Radiance(d)) * w, bounce);
        }
        break;
      }
      const Frame frame(hit.n);
      const Vector3f wo = frame.ToLocal(-d);
      if (wo.z() <= 0) break;
      // Next-event estimation: every light at the camera hit (most of what the image shows,
      // and the scenes have few lights), one chosen uniformly at later hits.
      if (n_sel_ > 0) {
        if (bounce == 0) {
          for (int k = 0; k < n_sel_; ++k)
            Add(&radiance, beta.cwiseProduct(DirectLight(k, 1.0f, hit, frame, wo, rng)), bounce + 1);
        } else {
          const int k = std::min(n_sel_ - 1, static_cast<int>(rng.Next() * n_sel_));
          Add(&radiance, beta.cwiseProduct(DirectLight(k, 1.0f / n_sel_, hit, frame, wo, rng)), bounce + 1);
        }
      }
      if (bounce >= s_.max_bounces) break;
      Vector3f wi, weight;
      float pdf;
      const float u0 = rng.Next(), u1 = rng.Next(), u2 = rng.Next();
      if (!BsdfSample(hit.bsdf, wo, u0, u1, u2, &wi, &weight, &pdf)) break;
      beta = beta.cwiseProduct(weight);
      d = frame.ToWorld(wi).normalized();
      o = Offset(hit, d);
      prev_pdf = pdf;
      prev_sel = bounce == 0 ? 1.0f : 1.0f / n_sel_;
      prev_delta = false;
      prev_n = hit.n;
      if (bounce + 1 >= s_.roulette_after) {
        const float q = std::max(0.05f, 1.0f - beta.maxCoeff());
        if (rng.Next() < q) break;
        beta /= 1.0f - q;
      }
    }
    return radiance;
  }

 private:
  // Adds c (a path of `depth` interactions) to *r; indirect light (depth > 1) is clamped.
  void Add(Vector3f* r, Vector3f c, int depth) const {
    if (!std::isfinite(c.sum())) return;
    const float m = c.maxCoeff();
    if (depth > 1 && m > s_.clamp_indirect) c *= s_.clamp_indirect / m;
    *r += c;
  }

  static Vector3f Offset(const Hit& hit, const Vector3f& d) {
    const float side = hit.ng.dot(d) >= 0 ? 1.0f : -1.0f;
    return hit.p + side * kRayEps * std::max(1.0f, hit.p.cwiseAbs().maxCoeff()) * hit.ng;
  }

  RectHit NearestRect(const Vector3f& o, const Vector3f& d, float t_max) const {
    RectHit best;
    best.t = t_max;
    for (std::size_t k = 0; k < lights_.size(); ++k) {
      const Light& l = lights_[k];
      if (l.kind != Light::Kind::kRect) continue;
      const Vector3f n = RectNormal(l);
      const float dn = d.dot(n);
      if (std::abs(dn) < 1e-8f) continue;
      const float t = (l.position - o).dot(n) / dn;
      if (!(t > kRayEps && t < best.t)) continue;
      const Vector3f q = o + t * d - l.position;
      if (std::abs(q.dot(l.edge_u)) > l.edge_u.squaredNorm() ||
          std::abs(q.dot(l.edge_v)) > l.edge_v.squaredNorm()) {
        continue;
      }
      best.t = t;
      best.light = static_cast<int>(k);
    }
    return best;
  }

  LightSample SampleLight(int k, const Hit& hit, Rng& rng) const {
    LightSample s;
    if (k == static_cast<int>(lights_.size())) {  // the environment, cosine about n
      const float u1 = rng.Next(), u2 = rng.Next();
      const Vector3f w = CosineHemisphere(u1, u2);
      s.wi = Frame(hit.n).ToWorld(w).normalized();
      s.pdf = w.z() / kPi;
      s.dist = std::numeric_limits<float>::infinity();
      s.li = env_.Radiance(s.wi);
      return s;
    }
    const Light& l = lights_[k];
    if (l.kind == Light::Kind::kDirectional) {
      s.wi = l.to_light;
      s.dist = std::numeric_limits<float>::infinity();
      s.li = l.radiance;
      s.pdf = 1.0f;
      s.delta = true;
    } else if (l.kind == Light::Kind::kPoint) {
      const Vector3f v = l.position - hit.p;
      s.dist = v.norm();
      s.wi = v / std::max(1e-9f, s.dist);
      s.li = l.radiance / std::max(1e-12f, s.dist * s.dist);
      s.pdf = 1.0f;
      s.delta = true;
    } else {
      const float u1 = rng.Next(), u2 = rng.Next();
      const Vector3f q = l.position + (2 * u1 - 1) * l.edge_u + (2 * u2 - 1) * l.edge_v;
      const Vector3f v = q - hit.p;
      s.dist = v.norm();
      s.wi = v / std::max(1e-9f, s.dist);
      const float cos_l = -s.wi.dot(RectNormal(l));
      if (cos_l <= 0) return s;  // back face: pdf 0
      s.li = l.radiance;
      s.pdf = s.dist * s.dist / (RectArea(l) * cos_l);
    }
    return s;
  }

  // Light k (sampled with probability `sel`), its shadow ray, MIS-weighted against the BSDF.
  Vector3f DirectLight(int k, float sel, const Hit& hit, const Frame& frame, const Vector3f& wo,
                       Rng& rng) const {
    const LightSample s = SampleLight(k, hit, rng);
    if (!(s.pdf > 0)) return Vector3f::Zero();
    const Vector3f wi = frame.ToLocal(s.wi);
    if (wi.z() <= 0 || s.wi.dot(hit.ng) <= 0) return Vector3f::Zero();
    const Vector3f f = BsdfEval(hit.bsdf, wo, wi) * wi.z();
    if (f.maxCoeff() <= 0 || s.li.maxCoeff() <= 0) return Vector3f::Zero();
    const Vector3f o = Offset(hit, s.wi);
    const float t_max = std::isfinite(s.dist) ? s.dist * (1.0f - 1e-4f) - kRayEps
                                              : std::numeric_limits<float>::infinity();
    if (scene_.Occluded(o, s.wi, t_max)) return Vector3f::Zero();
    const float lpdf = s.pdf * sel;
    const float w = s.delta ? 1.0f : PowerHeuristic(lpdf, BsdfPdf(hit.bsdf, wo, wi));
    return f.cwiseProduct(s.li) * (w / lpdf);
  }

  const Scene& scene_;
  const std::vector<Light>& lights_;
  const Environment& env_;
  const Settings& s_;
  bool has_env_ = false;
  int n_sel_ = 0;
};

}  // namespace

void TraceTile(const Scene& scene, const std::vector<Light>& lights, const Environment& env,
               const Settings& settings, int x0, int y0, int x1, int y1, Buffers* out) {
  const Integrator integrator(scene, lights, env, settings);
  const int spp = std::max(1, settings.spp);
  const int grid = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(spp))));
  const float inv = 1.0f / static_cast<float>(spp);
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x) {
      const std::size_t pix = static_cast<std::size_t>(y) * out->width + x;
      Vector3f c = Vector3f::Zero(), a = Vector3f::Zero(), n = Vector3f::Zero();
      float z = 0.0f, lum2 = 0.0f;
      for (int s = 0; s < spp; ++s) {
        Rng rng{HashKey({settings.seed, static_cast<std::uint64_t>(pix),
                         static_cast<std::uint64_t>(s)})};
        // Stratified: sample s in cell (s mod grid, s / grid) of a grid x grid lattice
        // (the last row partly filled when spp is not a square), jittered in the cell.
        const int cx = s % grid, cy = s / grid;
        const int rows = (spp + grid - 1) / grid;
        const float jx = (static_cast<float>(cx) + rng.Next()) / static_cast<float>(grid);
        const float jy = (static_cast<float>(cy) + rng.Next()) / static_cast<float>(rows);
        Vector3f sa = Vector3f::Zero(), sn = Vector3f::Zero();
        float sz = 0.0f;
        const Vector3f li = integrator.Path(static_cast<float>(x) + jx - 0.5f,
                                            static_cast<float>(y) + jy - 0.5f, rng, &sa, &sn,
                                            &sz);
        c += li;
        lum2 += Luminance(li) * Luminance(li);
        a += sa;
        n += sn;
        z += sz;
      }
      for (int k = 0; k < 3; ++k) {
        out->color[3 * pix + k] = c[k] * inv;
        out->albedo[3 * pix + k] = a[k] * inv;
        out->normal[3 * pix + k] = n[k] * inv;
      }
      out->depth[pix] = z * inv;
      const float mean = Luminance(c) * inv;
      // One sample: no estimate, assume a standard deviation of the mean itself.
      out->variance[pix] = spp > 1 ? std::max(0.0f, lum2 * inv - mean * mean) /
                                         static_cast<float>(spp - 1)
                                   : mean * mean;
    }
  }
}

}  // namespace pt
}  // namespace testbed
