// Procedural textures (textures.h): value noise, fractal sums and the texture kinds.
#include "models/textures.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/core.hpp>
#include <stdexcept>

#include "core/random.h"
#include "models/label_art.h"
#include "models/model_io.h"
#include "models/model_io_internal.h"

namespace testbed {
namespace {

constexpr float kPi = 3.14159265358979323846f;

struct ValueNoise {
  ValueNoise(std::uint64_t seed, int period_x, int period_y)
      : px_(period_x), py_(period_y), seed_(seed) {}
  // Smooth periodic value noise in [0, 1] at (x, y) in lattice units.
  float At(float x, float y) const {
    const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
    const float fx = x - x0, fy = y - y0;
    const float sx = fx * fx * (3 - 2 * fx), sy = fy * fy * (3 - 2 * fy);
    const float a = L(x0, y0), b = L(x0 + 1, y0), c = L(x0, y0 + 1), d = L(x0 + 1, y0 + 1);
    return (a * (1 - sx) + b * sx) * (1 - sy) + (c * (1 - sx) + d * sx) * sy;
  }
  float L(int x, int y) const {
    const auto wx = static_cast<std::uint64_t>(((x % px_) + px_) % px_);
    const auto wy = static_cast<std::uint64_t>(((y % py_) + py_) % py_);
    return static_cast<float>(UniformFromKey(HashKey({seed_, wx, wy})));
  }
  int px_, py_;
  std::uint64_t seed_;
};

// Fractal noise over octaves, tileable over `size` pixels with `cells` lattice cells
// across x (and cells * aspect_y along y).
cv::Mat Fbm(int size, std::uint64_t seed, int cells, int octaves, float aspect_y = 1.f) {
  cv::Mat out(size, size, CV_32F, cv::Scalar(0));
  float amp = 1.f, total = 0.f;
  for (int o = 0; o < octaves; ++o) {
    const int cx = cells << o;
    const int cy = std::max(1, static_cast<int>(std::lround(cx * aspect_y)));
    const ValueNoise n(HashKey({seed, static_cast<std::uint64_t>(o)}), cx, cy);
    for (int y = 0; y < size; ++y) {
      float* row = out.ptr<float>(y);
      const float fy = y * cy / static_cast<float>(size);
      for (int x = 0; x < size; ++x) row[x] += amp * n.At(x * cx / static_cast<float>(size), fy);
    }
    total += amp;
    amp *= 0.5f;
  }
  out /= total;
  return out;
}

cv::Mat Colorize(const cv::Mat& f, const cv::Vec3f& a, const cv::Vec3f& b) {
  cv::Mat out(f.rows, f.cols, CV_8UC3);
  for (int y = 0; y < f.rows; ++y) {
    for (int x = 0; x < f.cols; ++x) {
      const float t = std::clamp(f.at<float>(y, x), 0.f, 1.f);
      const cv::Vec3f c = a * (1 - t) + b * t;
      out.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uchar>(c[0]), cv::saturate_cast<uchar>(c[1]),
                                          cv::saturate_cast<uchar>(c[2]));
    }
  }
  return out;
}

}  // namespace

namespace {
const char* const kKinds = "wood, checker, plain, noise, concrete, carpet";
}  // namespace

bool IsTextureImagePath(const std::string& name) {
  if (name.find('/') != std::string::npos || name.find('\\') != std::string::npos) return true;
  return !std::filesystem::path(name).extension().empty();
}

std::string TextureNameError(const std::string& name) {
  if (IsTextureImagePath(name)) return "";
  for (const char* k : {"wood", "checker", "plain", "noise", "concrete", "carpet"}) {
    if (name == k) return "";
  }
  return "unknown texture kind \"" + name + "\" (valid: " + kKinds + "; or an image path)";
}

Texture NamedTexture(const std::string& name, int size_px, std::uint64_t seed) {
  return IsTextureImagePath(name) ? LoadTexture(name) : ProceduralTexture(name, size_px, seed);
}

Texture ProceduralTexture(const std::string& kind, int size_px, std::uint64_t seed) {
  if (size_px <= 0 || size_px > 16384) {
    throw std::invalid_argument("ProceduralTexture: size_px must be in [1, 16384], got " + std::to_string(size_px));
  }
  RandomStream rng(HashKey({0x7E47ull, seed}));
  const int S = size_px;
  cv::Mat img;
  if (kind == "plain") {
    const cv::Scalar c(rng.UniformInt(60, 230), rng.UniformInt(60, 230), rng.UniformInt(60, 230));
    img = cv::Mat(S, S, CV_8UC3, c);
  } else if (kind == "checker") {
    const int cells = 2 * rng.UniformInt(2, 6);
    const cv::Scalar a(rng.UniformInt(180, 245), rng.UniformInt(180, 245), rng.UniformInt(180, 245));
    const cv::Scalar b(rng.UniformInt(20, 90), rng.UniformInt(20, 90), rng.UniformInt(20, 90));
    img = cv::Mat(S, S, CV_8UC3, a);
    for (int y = 0; y < S; ++y) {
      for (int x = 0; x < S; ++x) {
        if (((x * cells / S) + (y * cells / S)) % 2) {
          img.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(b[0]), static_cast<uchar>(b[1]), static_cast<uchar>(b[2]));
        }
      }
    }
  } else if (kind == "noise") {
    const cv::Mat f = Fbm(S, rng.Next(), 4, 5);
    const cv::Vec3f a(rng.Uniform(20, 120), rng.Uniform(20, 120), rng.Uniform(20, 120));
    const cv::Vec3f b(rng.Uniform(150, 250), rng.Uniform(150, 250), rng.Uniform(150, 250));
    img = Colorize(f, a, b);
  } else if (kind == "concrete") {
    cv::Mat f = Fbm(S, rng.Next(), 6, 6);
    const float g = static_cast<float>(rng.Uniform(135, 175));
    img = Colorize(f, cv::Vec3f(g - 45, g - 45, g - 48), cv::Vec3f(g + 45, g + 45, g + 42));
    const int specks = S * S / 60;
    for (int i = 0; i < specks; ++i) {
      const int x = rng.UniformInt(0, S - 1), y = rng.UniformInt(0, S - 1);
      const int v = rng.UniformInt(40, 230);
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(v), static_cast<uchar>(v), static_cast<uchar>(v));
    }
  } else if (kind == "carpet") {
    const cv::Mat f = Fbm(S, rng.Next(), 16, 3);
    const cv::Vec3f base(rng.Uniform(40, 160), rng.Uniform(40, 140), rng.Uniform(40, 160));
    img = cv::Mat(S, S, CV_8UC3);
    for (int y = 0; y < S; ++y) {
      for (int x = 0; x < S; ++x) {
        // Fibre speckle: a per-pixel hash plus low-frequency variation.
        const float fibre = static_cast<float>(UniformFromKey(HashKey({seed, 0xCA9ull, static_cast<std::uint64_t>(y * S + x)})));
        const float t = 0.65f + 0.35f * f.at<float>(y, x) + 0.35f * (fibre - 0.5f);
        img.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uchar>(base[0] * t), cv::saturate_cast<uchar>(base[1] * t),
                                            cv::saturate_cast<uchar>(base[2] * t));
      }
    }
  } else if (kind == "wood") {
    // Rings along y distorted by noise, plus fine grain.
    const cv::Mat f = Fbm(S, rng.Next(), 3, 4);
    const cv::Mat grain = Fbm(S, rng.Next(), 32, 2, 0.125f);
    const float rings = static_cast<float>(rng.Uniform(6, 14));
    const cv::Vec3f light(rng.Uniform(200, 225), rng.Uniform(150, 175), rng.Uniform(95, 120));
    const cv::Vec3f dark = light * 0.62f;
    img = cv::Mat(S, S, CV_8UC3);
    for (int y = 0; y < S; ++y) {
      for (int x = 0; x < S; ++x) {
        const float u = static_cast<float>(x) / S;
        float r = std::sin(2 * kPi * (rings * u + 1.5f * f.at<float>(y, x)));
        r = 0.5f + 0.5f * r;
        const float t = std::clamp(0.75f * r * r + 0.35f * grain.at<float>(y, x), 0.f, 1.f);
        const cv::Vec3f c = light * (1 - t) + dark * t;
        img.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uchar>(c[0]), cv::saturate_cast<uchar>(c[1]),
                                            cv::saturate_cast<uchar>(c[2]));
      }
    }
  } else {
    throw std::invalid_argument("ProceduralTexture: unknown kind '" + kind + "' (valid: " + kKinds + ")");
  }
  return models_internal::TextureFromRgbMat(img);
}

namespace {

// Level k + 1 from level k: each texel the mean of a 2 x 2 block (wrapping for odd sizes),
// rounded to the nearest byte.
Texture HalfSize(const Texture& t) {
  Texture h;
  h.width = std::max(1, (t.width + 1) / 2);
  h.height = std::max(1, (t.height + 1) / 2);
  h.rgb.resize(static_cast<std::size_t>(h.width) * h.height * 3);
  for (int y = 0; y < h.height; ++y) {
    const int y0 = (2 * y) % t.height, y1 = (2 * y + 1) % t.height;
    for (int x = 0; x < h.width; ++x) {
      const int x0 = (2 * x) % t.width, x1 = (2 * x + 1) % t.width;
      for (int c = 0; c < 3; ++c) {
        const auto at = [&](int xi, int yi) {
          return static_cast<int>(t.rgb[(static_cast<std::size_t>(yi) * t.width + xi) * 3 + c]);
        };
        const int sum = at(x0, y0) + at(x1, y0) + at(x0, y1) + at(x1, y1);
        h.rgb[(static_cast<std::size_t>(y) * h.width + x) * 3 + c] =
            static_cast<std::uint8_t>((sum + 2) / 4);
      }
    }
  }
  return h;
}

}  // namespace

MipPyramid BuildMipPyramid(std::shared_ptr<const Texture> texture) {
  MipPyramid m;
  m.base = std::move(texture);
  if (!m.base || m.base->empty() ||
      m.base->rgb.size() < static_cast<std::size_t>(m.base->width) * m.base->height * 3) {
    m.base.reset();
    return m;
  }
  const Texture* prev = m.base.get();
  while (prev->width > 1 || prev->height > 1) {
    m.coarser.push_back(HalfSize(*prev));
    prev = &m.coarser.back();
  }
  return m;
}

MaterialKindRange MaterialKindOf(const std::string& kind) {
  if (kind == "cardboard") return {0.0f, 0.0f, 0.75f, 0.95f};
  if (kind == "painted_metal") return {0.0f, 0.15f, 0.25f, 0.5f};
  if (kind == "bare_metal") return {0.85f, 1.0f, 0.15f, 0.45f};
  if (kind == "plastic") return {0.0f, 0.0f, 0.25f, 0.6f};
  if (kind == "rubber") return {0.0f, 0.0f, 0.7f, 0.95f};
  if (kind == "wood") return {0.0f, 0.0f, 0.55f, 0.8f};
  throw std::invalid_argument("unknown material kind \"" + kind +
                              "\" (valid: cardboard, painted_metal, bare_metal, plastic, "
                              "rubber, wood)");
}

std::string MaterialKindOfCategory(const std::string& category) {
  if (category == "box" || category == "flat_or_box") return "cardboard";
  if (category == "can" || category == "cylindrical") return "painted_metal";
  if (category == "sharework" || category == "metal") return "bare_metal";
  if (category == "convex" || category == "rubber") return "rubber";
  if (category == "wood") return "wood";
  return "plastic";
}

}  // namespace testbed
