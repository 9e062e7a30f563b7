#include "models/procedural.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "core/random.h"

namespace testbed {
namespace {

constexpr float kPi = 3.14159265358979323846f;

// ---------------------------------------------------------------------------------------
// Small helpers
Texture TextureFromRgbMat(const cv::Mat& rgb) {
  CV_Assert(rgb.type() == CV_8UC3);
  Texture t;
  t.width = rgb.cols;
  t.height = rgb.rows;
  t.rgb.resize(static_cast<std::size_t>(t.width) * t.height * 3);
  for (int y = 0; y < rgb.rows; ++y) {
    std::memcpy(&t.rgb[static_cast<std::size_t>(y) * t.width * 3], rgb.ptr(y),
                static_cast<std::size_t>(t.width) * 3);
  }
  return t;
}

void PlaceOnGround(Mesh* mesh) {
  const Eigen::AlignedBox3f box = mesh->BoundingBox();
  const Eigen::Vector3f c = box.center();
  const Eigen::Vector3f shift(-c.x(), -c.y(), -box.min().z());
  for (auto& p : mesh->positions) p += shift;
}

Mesh Colored(Mesh m, const Eigen::Vector3f& color, const std::string& name) {
  SetSingleColor(&m, color);
  m.materials[0].name = name;
  return m;
}

Eigen::Isometry3f Pose(const Eigen::Vector3f& t, const Eigen::Matrix3f& r = Eigen::Matrix3f::Identity()) {
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.linear() = r;
  T.translation() = t;
  return T;
}

Eigen::Matrix3f RotX(float a) { return Eigen::AngleAxisf(a, Eigen::Vector3f::UnitX()).toRotationMatrix(); }
Eigen::Matrix3f RotY(float a) { return Eigen::AngleAxisf(a, Eigen::Vector3f::UnitY()).toRotationMatrix(); }

// A rotation of 180 deg about the line through `point` along `axis` (obj_from_obj).
Eigen::Isometry3d HalfTurn(const Eigen::Vector3d& axis, const Eigen::Vector3d& point) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(M_PI, axis.normalized()).toRotationMatrix();
  T.translation() = point - T.linear() * point;
  // Clean round-off so the matrices are exact.
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = std::round(T.linear()(r, c) * 1e12) / 1e12;
  }
  return T;
}

Eigen::Isometry3d RotationAboutZ(double angle) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return T;
}

// The three half-turns of a box centred at (0, 0, h/2) (distinct side lengths).
std::vector<Eigen::Isometry3d> BoxSymmetries(double h) {
  const Eigen::Vector3d c(0, 0, h / 2);
  return {HalfTurn(Eigen::Vector3d::UnitX(), c), HalfTurn(Eigen::Vector3d::UnitY(), c),
          HalfTurn(Eigen::Vector3d::UnitZ(), c)};
}

// ---------------------------------------------------------------------------------------
// Label drawing (RGB order in cv::Scalar).
cv::Scalar RandomColor(RandomStream& rng) {
  // Saturated palette plus black / white so neighbouring elements contrast.
  static const int kPalette[][3] = {{220, 30, 40},  {250, 200, 20}, {20, 90, 200},  {30, 160, 60},
                                    {250, 250, 250}, {15, 15, 20},  {240, 120, 20}, {140, 40, 160},
                                    {0, 170, 190},  {200, 0, 120},  {120, 70, 30},  {170, 220, 40}};
  const int k = rng.UniformInt(0, 11);
  const int j = rng.UniformInt(-15, 15);
  return cv::Scalar(std::clamp(kPalette[k][0] + j, 0, 255), std::clamp(kPalette[k][1] + j, 0, 255),
                    std::clamp(kPalette[k][2] + j, 0, 255));
}

double Luma(const cv::Scalar& c) { return 0.3 * c[0] + 0.59 * c[1] + 0.11 * c[2]; }

cv::Scalar Contrasting(RandomStream& rng, const cv::Scalar& bg) {
  for (int i = 0; i < 8; ++i) {
    cv::Scalar c = RandomColor(rng);
    if (std::abs(Luma(c) - Luma(bg)) > 90) return c;
  }
  return Luma(bg) > 128 ? cv::Scalar(10, 10, 10) : cv::Scalar(250, 250, 250);
}

std::string RandomWord(RandomStream& rng, int min_syl, int max_syl, bool upper) {
  static const char* kSyl[] = {"ka", "lo", "mi", "ra", "te", "nu", "po", "si", "ve", "do", "zu",
                               "fi", "ga", "be", "tor", "lin", "mar", "ex", "qua", "san", "chi",
                               "bro", "vel", "ny", "ox", "pi", "rum", "sta", "gle", "ob"};
  std::string w;
  const int n = rng.UniformInt(min_syl, max_syl);
  for (int i = 0; i < n; ++i) w += kSyl[rng.UniformInt(0, 29)];
  if (upper) {
    for (char& c : w) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  } else {
    w[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(w[0])));
  }
  return w;
}

int RandomFont(RandomStream& rng) {
  static const int kFonts[] = {cv::FONT_HERSHEY_SIMPLEX, cv::FONT_HERSHEY_DUPLEX,
                               cv::FONT_HERSHEY_COMPLEX, cv::FONT_HERSHEY_TRIPLEX,
                               cv::FONT_HERSHEY_SCRIPT_SIMPLEX, cv::FONT_HERSHEY_COMPLEX_SMALL,
                               cv::FONT_HERSHEY_PLAIN, cv::FONT_HERSHEY_SCRIPT_COMPLEX};
  int f = kFonts[rng.UniformInt(0, 7)];
  if (rng.Uniform() < 0.25) f |= cv::FONT_ITALIC;
  return f;
}

// Text fitted into a width; returns the height used.
int FitText(cv::Mat& img, const std::string& text, cv::Point org, int max_width, double max_scale,
            int font, const cv::Scalar& color, int thickness, bool outline, const cv::Scalar& outline_color) {
  int base = 0;
  cv::Size s = cv::getTextSize(text, font, 1.0, thickness, &base);
  double scale = std::min(max_scale, max_width / std::max(1.0, static_cast<double>(s.width)));
  scale = std::max(scale, 0.3);
  const int th = std::max(1, static_cast<int>(std::lround(thickness * std::sqrt(scale))));
  s = cv::getTextSize(text, font, scale, th, &base);
  cv::Point o(org.x, org.y + s.height);
  if (outline) cv::putText(img, text, o, font, scale, outline_color, th + std::max(2, th), cv::LINE_AA);
  cv::putText(img, text, o, font, scale, color, th, cv::LINE_AA);
  return s.height + base;
}

void DrawShape(cv::Mat& img, RandomStream& rng, cv::Point c, int r, const cv::Scalar& color) {
  const int kind = rng.UniformInt(0, 5);
  const bool filled = rng.Uniform() < 0.7;
  const int th = filled ? cv::FILLED : std::max(1, r / 8);
  switch (kind) {
    case 0:
      cv::circle(img, c, r, color, th, cv::LINE_AA);
      if (rng.Uniform() < 0.5) cv::circle(img, c, r / 2, Contrasting(rng, color), cv::FILLED, cv::LINE_AA);
      break;
    case 1: {  // random polygon
      std::vector<cv::Point> pts;
      const int n = rng.UniformInt(3, 7);
      for (int i = 0; i < n; ++i) {
        const double a = 2 * M_PI * (i + rng.Uniform(0.0, 0.6)) / n;
        const double rr = r * rng.Uniform(0.5, 1.0);
        pts.emplace_back(c.x + static_cast<int>(rr * std::cos(a)), c.y + static_cast<int>(rr * std::sin(a)));
      }
      if (filled) cv::fillPoly(img, std::vector<std::vector<cv::Point>>{pts}, color, cv::LINE_AA);
      else cv::polylines(img, std::vector<std::vector<cv::Point>>{pts}, true, color, th, cv::LINE_AA);
      break;
    }
    case 2: {  // star
      std::vector<cv::Point> pts;
      const int n = rng.UniformInt(4, 8);
      const double rot = rng.Uniform(0.0, M_PI);
      for (int i = 0; i < 2 * n; ++i) {
        const double a = rot + M_PI * i / n;
        const double rr = (i % 2 == 0) ? r : r * 0.45;
        pts.emplace_back(c.x + static_cast<int>(rr * std::cos(a)), c.y + static_cast<int>(rr * std::sin(a)));
      }
      cv::fillPoly(img, std::vector<std::vector<cv::Point>>{pts}, color, cv::LINE_AA);
      break;
    }
    case 3:
      cv::rectangle(img, cv::Point(c.x - r, c.y - r / 2), cv::Point(c.x + r, c.y + r / 2), color, th, cv::LINE_AA);
      break;
    case 4:
      cv::ellipse(img, c, cv::Size(r, std::max(2, r / 2)), rng.Uniform(0.0, 180.0), 0, 360, color, th, cv::LINE_AA);
      break;
    default: {  // letter logo
      const std::string s(1, static_cast<char>('A' + rng.UniformInt(0, 25)));
      cv::circle(img, c, r, color, cv::FILLED, cv::LINE_AA);
      const double scale = r / 14.0;
      int base = 0;
      const cv::Size ts = cv::getTextSize(s, cv::FONT_HERSHEY_TRIPLEX, scale, std::max(1, r / 8), &base);
      cv::putText(img, s, cv::Point(c.x - ts.width / 2, c.y + ts.height / 2), cv::FONT_HERSHEY_TRIPLEX,
                  scale, Contrasting(rng, color), std::max(1, r / 8), cv::LINE_AA);
    }
  }
}

void DrawBarcode(cv::Mat& img, RandomStream& rng, cv::Rect r) {
  cv::rectangle(img, r, cv::Scalar(255, 255, 255), cv::FILLED);
  const int unit = std::max(1, r.width / 110);
  int x = r.x + 4 * unit;
  while (x < r.x + r.width - 6 * unit) {
    const int w = unit * rng.UniformInt(1, 4);
    if (rng.Uniform() < 0.55) {
      cv::rectangle(img, cv::Rect(x, r.y + unit * 2, w, r.height - 12 * unit), cv::Scalar(0, 0, 0), cv::FILLED);
    }
    x += w;
  }
  std::string digits;
  for (int i = 0; i < 13; ++i) digits += static_cast<char>('0' + rng.UniformInt(0, 9));
  FitText(img, digits, cv::Point(r.x + 4 * unit, r.y + r.height - 9 * unit), r.width - 8 * unit, 3.0,
          cv::FONT_HERSHEY_PLAIN, cv::Scalar(0, 0, 0), 1, false, cv::Scalar());
}

void DrawFinePrint(cv::Mat& img, RandomStream& rng, cv::Rect r, const cv::Scalar& color) {
  const int font = rng.Uniform() < 0.5 ? cv::FONT_HERSHEY_PLAIN : cv::FONT_HERSHEY_SIMPLEX;
  const double scale = font == cv::FONT_HERSHEY_PLAIN ? rng.Uniform(0.8, 1.2) : rng.Uniform(0.35, 0.5);
  int base = 0;
  const int line_h = cv::getTextSize("Ag", font, scale, 1, &base).height + base + 3;
  for (int y = r.y + line_h; y < r.y + r.height; y += line_h) {
    std::string line;
    while (true) {
      std::string w = RandomWord(rng, 1, 3, false);
      for (char& c : w) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      const std::string cand = line.empty() ? w : line + " " + w;
      if (cv::getTextSize(cand, font, scale, 1, &base).width > r.width) break;
      line = cand;
    }
    cv::putText(img, line, cv::Point(r.x, y), font, scale, color, 1, cv::LINE_AA);
  }
}

void DrawTable(cv::Mat& img, RandomStream& rng, cv::Rect r, const cv::Scalar& ink) {
  cv::rectangle(img, r, cv::Scalar(250, 250, 245), cv::FILLED);
  cv::rectangle(img, r, ink, std::max(2, r.width / 120));
  const int rows = rng.UniformInt(6, 11);
  const int rh = r.height / (rows + 1);
  FitText(img, "NUTRITION FACTS", cv::Point(r.x + 6, r.y + 4), r.width - 12, 2.0, cv::FONT_HERSHEY_DUPLEX,
          ink, 2, false, cv::Scalar());
  for (int i = 1; i <= rows; ++i) {
    const int y = r.y + i * rh + rh / 3;
    cv::line(img, cv::Point(r.x, r.y + i * rh + 2), cv::Point(r.x + r.width, r.y + i * rh + 2), ink,
             std::max(1, rh / 14));
    FitText(img, RandomWord(rng, 2, 3, false), cv::Point(r.x + 8, y), r.width / 2, rh / 30.0,
            cv::FONT_HERSHEY_SIMPLEX, ink, 1, false, cv::Scalar());
    const std::string val = std::to_string(rng.UniformInt(1, 480)) + (rng.Uniform() < 0.5 ? " g" : " mg");
    FitText(img, val, cv::Point(r.x + r.width * 2 / 3, y), r.width / 3 - 8, rh / 30.0,
            cv::FONT_HERSHEY_SIMPLEX, ink, 1, false, cv::Scalar());
  }
}

// One printed panel: colour fields, logos, brand name, slogans, fine print, and
// optionally a barcode / nutrition table.
void DrawPanel(cv::Mat& img, cv::Rect r, RandomStream& rng, const std::string& brand, bool front,
               bool barcode, bool table, const cv::Scalar& base) {
  cv::Mat roi = img(r);
  const int W = r.width, H = r.height;
  const int S = std::min(W, H);
  roi.setTo(base);
  // Colour fields: bands and big polygons.
  const int fields = rng.UniformInt(3, 6);
  for (int i = 0; i < fields; ++i) {
    std::vector<cv::Point> pts;
    const int y0 = rng.UniformInt(0, H), y1 = rng.UniformInt(0, H);
    const int h = rng.UniformInt(H / 12, H / 4);
    pts = {cv::Point(0, y0), cv::Point(W, y1), cv::Point(W, y1 + h), cv::Point(0, y0 + h)};
    cv::fillPoly(roi, std::vector<std::vector<cv::Point>>{pts}, RandomColor(rng), cv::LINE_AA);
  }
  // Confetti of logos and shapes at many scales (the keypoint-rich part).
  const int shapes = static_cast<int>(W * H / (S * S / 80.0 + 1.0));
  for (int i = 0; i < std::min(shapes, 400); ++i) {
    const cv::Point c(rng.UniformInt(0, W - 1), rng.UniformInt(0, H - 1));
    const int rad = static_cast<int>(S * std::exp(rng.Uniform(std::log(0.012), std::log(0.09))));
    DrawShape(roi, rng, c, std::max(2, rad), RandomColor(rng));
  }
  // Checker / dot strip.
  {
    const int cell = std::max(4, S / rng.UniformInt(24, 40));
    const int y = rng.UniformInt(0, std::max(1, H - 2 * cell));
    const cv::Scalar a = RandomColor(rng), b = Contrasting(rng, a);
    for (int x = 0, k = 0; x < W; x += cell, ++k) {
      cv::rectangle(roi, cv::Rect(x, y, cell, cell), (k % 2) ? a : b, cv::FILLED);
      cv::rectangle(roi, cv::Rect(x, y + cell, cell, cell), (k % 2) ? b : a, cv::FILLED);
    }
  }
  // Brand name.
  int y = rng.UniformInt(H / 20, H / 6);
  const cv::Scalar brand_color = RandomColor(rng);
  if (front) {
    cv::Rect banner(W / 20, y - H / 40, W * 9 / 10, H / 5);
    cv::rectangle(roi, banner, Contrasting(rng, brand_color), cv::FILLED);
    y += FitText(roi, brand, cv::Point(W / 14, y), W * 6 / 7, 20.0, RandomFont(rng) & ~cv::FONT_ITALIC,
                 brand_color, std::max(2, S / 80), true, cv::Scalar(10, 10, 10));
    y += H / 30;
  } else {
    y += FitText(roi, brand, cv::Point(W / 10, y), W * 3 / 5, 10.0, RandomFont(rng), brand_color,
                 std::max(2, S / 120), true, Contrasting(rng, brand_color));
  }
  // Slogans and words in several fonts and sizes.
  const int lines = rng.UniformInt(4, 8);
  for (int i = 0; i < lines && y < H * 8 / 10; ++i) {
    std::string s = RandomWord(rng, 1, 3, rng.Uniform() < 0.5);
    if (rng.Uniform() < 0.6) s += " " + RandomWord(rng, 1, 3, false);
    if (rng.Uniform() < 0.3) s += " " + std::to_string(rng.UniformInt(2, 990)) + (rng.Uniform() < 0.5 ? "g" : "%");
    const int x = rng.UniformInt(W / 30, W / 4);
    const cv::Scalar col = Contrasting(rng, base);
    y += FitText(roi, s, cv::Point(x, y), W - x - W / 30, rng.Uniform(0.004, 0.012) * S, RandomFont(rng), col,
                 std::max(1, S / 300), rng.Uniform() < 0.4, Contrasting(rng, col));
    y += rng.UniformInt(S / 80, S / 25);
  }
  // Fine print block.
  const cv::Rect fine(W / 20, H * 17 / 20, W * 9 / 10, H / 8);
  cv::rectangle(roi, fine, cv::Scalar(245, 245, 240), cv::FILLED);
  DrawFinePrint(roi, rng, cv::Rect(fine.x + 4, fine.y, fine.width - 8, fine.height - 4), cv::Scalar(20, 20, 20));
  if (table) {
    const cv::Rect t(barcode ? W / 20 : W / 2, H / 3, W * 2 / 5, H * 2 / 5);
    DrawTable(roi, rng, t, cv::Scalar(10, 10, 10));
  }
  if (barcode) {
    const int bw = std::max(40, std::min(W * 2 / 5, 3 * H / 2));
    const int bh = std::max(24, bw / 2);
    DrawBarcode(roi, rng, cv::Rect(std::max(0, W - bw - W / 20), std::max(0, H * 3 / 5 - bh), bw, bh));
  }
  // Frame line.
  cv::rectangle(roi, cv::Rect(0, 0, W, H), Contrasting(rng, base), std::max(2, S / 150));
}

// ---------------------------------------------------------------------------------------
// Built-in models
struct BoxRecipe {
  int id;
  const char* name;
  const char* brand;
  float w, d, h;  // x, y, z extents in metres
  std::uint64_t seed;
};

// A flavour variant of a grocery box (the thesis' peach vs wild-berries ice tea, paper 003
// Fig. 4.7): the same recipe and label, overprinted with a flavour band of its own colour,
// text and fruit pattern across the front and back faces and a small flavour badge on the
// two side faces. Everything else of the label is pixel-identical to the original.
struct FlavourVariant {
  const char* flavour;     // band text
  cv::Scalar band;         // band colour (RGB)
  cv::Scalar ink;          // text / outline colour
  cv::Scalar fruit;        // fruit pattern colour
  std::uint64_t seed;      // jitter of the pattern
};

// The band across `r` of `img` at height fraction [y0, y0 + h) of the face: colour field,
// edge lines, the flavour word on the left, a row of fruits (disc, highlight, leaf) right.
void DrawFlavourBand(cv::Mat& img, cv::Rect r, RandomStream& rng, const FlavourVariant& v,
                     double y0, double h) {
  cv::Mat roi = img(r);
  const int W = r.width, H = r.height;
  const int by = static_cast<int>(std::lround(y0 * H)), bh = std::max(8, static_cast<int>(std::lround(h * H)));
  const cv::Rect band(0, by, W, bh);
  cv::rectangle(roi, band, v.band, cv::FILLED);
  const int line = std::max(2, bh / 18);
  cv::rectangle(roi, cv::Rect(0, by, W, line), v.ink, cv::FILLED);
  cv::rectangle(roi, cv::Rect(0, by + bh - line, W, line), v.ink, cv::FILLED);
  FitText(roi, v.flavour, cv::Point(W / 20, by + bh / 6), W * 9 / 20, bh / 26.0,
          cv::FONT_HERSHEY_DUPLEX, v.ink, std::max(2, bh / 20), true, cv::Scalar(250, 250, 245));
  const int fr = std::max(3, bh * 3 / 10);
  const cv::Scalar leaf(40, 150, 50), shine(255, 235, 215);
  for (int x = W / 2 + fr; x + fr < W; x += 5 * fr / 2) {
    const cv::Point c(x + rng.UniformInt(-fr / 6, fr / 6), by + bh / 2 + rng.UniformInt(-fr / 6, fr / 6));
    cv::circle(roi, c, fr, v.fruit, cv::FILLED, cv::LINE_AA);
    cv::circle(roi, c, fr, v.ink, std::max(1, fr / 10), cv::LINE_AA);
    cv::circle(roi, c + cv::Point(-fr / 3, -fr / 3), std::max(1, fr / 4), shine, cv::FILLED, cv::LINE_AA);
    cv::ellipse(roi, c + cv::Point(fr / 2, -fr), cv::Size(std::max(2, fr / 2), std::max(1, fr / 5)),
                rng.Uniform(-40.0, -10.0), 0, 360, leaf, cv::FILLED, cv::LINE_AA);
  }
}

// A round flavour badge centred at (cx, cy) (fractions of the face), radius in face widths.
void DrawFlavourBadge(cv::Mat& img, cv::Rect r, const FlavourVariant& v, double cx, double cy,
                      double radius) {
  cv::Mat roi = img(r);
  const cv::Point c(static_cast<int>(cx * r.width), static_cast<int>(cy * r.height));
  const int rad = std::max(6, static_cast<int>(radius * r.width));
  cv::circle(roi, c, rad, v.band, cv::FILLED, cv::LINE_AA);
  cv::circle(roi, c, rad, v.ink, std::max(2, rad / 12), cv::LINE_AA);
  cv::circle(roi, c + cv::Point(0, rad / 3), rad / 3, v.fruit, cv::FILLED, cv::LINE_AA);
  FitText(roi, v.flavour, cv::Point(c.x - rad * 3 / 4, c.y - rad * 3 / 5), rad * 3 / 2, rad / 40.0,
          cv::FONT_HERSHEY_DUPLEX, v.ink, std::max(1, rad / 25), false, cv::Scalar());
}

Model GroceryBox(const BoxRecipe& r, const FlavourVariant* variant = nullptr) {
  RandomStream rng(HashKey({0x6B0Full, r.seed}));
  const float density = 1024.f / std::max({r.w, r.d, r.h});  // px per metre
  auto px = [&](float m) { return std::max(8, static_cast<int>(std::lround(m * density))); };
  const int W = px(r.w), D = px(r.d), H = px(r.h);
  const int AW = 2 * W + 2 * D, AH = H + W;  // top/bottom need W x D; row 2 height D but keep >= D
  const int row2 = D;
  cv::Mat atlas(H + row2, AW, CV_8UC3, cv::Scalar(255, 255, 255));
  (void)AH;
  // Regions (pixel rects) in face order +x, -x, +y, -y, +z, -z.
  const cv::Rect front(0, 0, W, H), back(W, 0, W, H), right(2 * W, 0, D, H), left(2 * W + D, 0, D, H);
  const cv::Rect top(0, H, W, D), bottom(W, H, W, D);
  const cv::Scalar base = RandomColor(rng);
  const cv::Scalar base2 = RandomColor(rng);
  DrawPanel(atlas, front, rng, r.brand, true, false, false, base);
  DrawPanel(atlas, back, rng, r.brand, false, true, true, base2);
  DrawPanel(atlas, right, rng, r.brand, false, false, true, base);
  DrawPanel(atlas, left, rng, r.brand, false, true, false, base2);
  DrawPanel(atlas, top, rng, r.brand, false, false, false, base);
  DrawPanel(atlas, bottom, rng, r.brand, false, true, false, base2);
  if (variant) {
    RandomStream vrng(HashKey({0xF1A7ull, variant->seed}));
    DrawFlavourBand(atlas, front, vrng, *variant, 0.58, 0.15);
    DrawFlavourBand(atlas, back, vrng, *variant, 0.745, 0.09);
    DrawFlavourBadge(atlas, right, *variant, 0.5, 0.22, 0.3);
    DrawFlavourBadge(atlas, left, *variant, 0.5, 0.22, 0.3);
  }
  const float aw = static_cast<float>(atlas.cols), ah = static_cast<float>(atlas.rows);
  auto uv = [&](const cv::Rect& q) {
    const float in = 0.5f;  // half-texel inset against bleeding
    return Eigen::Vector4f((q.x + in) / aw, 1.f - (q.y + q.height - in) / ah, (q.x + q.width - in) / aw,
                           1.f - (q.y + in) / ah);
  };
  // +x: right side, -x: left side, +y: back, -y: front.
  const std::array<Eigen::Vector4f, 6> rects = {uv(right), uv(left), uv(back), uv(front), uv(top), uv(bottom)};
  Model m;
  m.id = r.id;
  m.name = r.name;
  m.category = "box";
  m.source = "builtin";
  m.textured = true;
  m.mesh = MakeBox(Eigen::Vector3f(r.w, r.d, r.h), &rects);
  m.mesh.materials[0].name = std::string(r.name) + "_label";
  m.mesh.materials[0].base_color.setOnes();
  m.mesh.materials[0].texture = std::make_shared<Texture>(TextureFromRgbMat(atlas));
  PlaceOnGround(&m.mesh);
  return m;
}

Model Can(int id, const char* name, const char* brand, std::uint64_t seed) {
  const float radius = 0.033f, height = 0.12f;
  RandomStream rng(HashKey({0xCA7ull, seed}));
  const int SW = 1536;  // side texture: circumference 0.207 m
  const int SH = static_cast<int>(std::lround(SW * height / (2 * kPi * radius)));
  const int C = 384;  // cap textures
  cv::Mat atlas(SH + C, SW, CV_8UC3, cv::Scalar(200, 200, 205));
  const cv::Scalar base = RandomColor(rng);
  // Two panels side by side around the can so that every view shows print.
  DrawPanel(atlas, cv::Rect(0, 0, SW / 2, SH), rng, brand, true, false, false, base);
  DrawPanel(atlas, cv::Rect(SW / 2, 0, SW - SW / 2, SH), rng, brand, false, true, true, base);
  // Rims.
  cv::rectangle(atlas, cv::Rect(0, 0, SW, SH / 30), cv::Scalar(190, 190, 195), cv::FILLED);
  cv::rectangle(atlas, cv::Rect(0, SH - SH / 30, SW, SH / 30), cv::Scalar(190, 190, 195), cv::FILLED);
  for (int k = 0; k < 2; ++k) {
    const cv::Point c(k * C + C / 2, SH + C / 2);
    cv::circle(atlas, c, C / 2 - 2, cv::Scalar(185, 185, 190), cv::FILLED, cv::LINE_AA);
    for (int ring = 1; ring < 6; ++ring) {
      cv::circle(atlas, c, C / 2 - 2 - ring * C / 16, cv::Scalar(150, 150, 155), 2, cv::LINE_AA);
    }
    if (k == 0) {  // pull tab on the lid
      cv::ellipse(atlas, cv::Point(c.x, c.y - C / 8), cv::Size(C / 10, C / 6), 90, 0, 360, cv::Scalar(120, 120, 125), 6, cv::LINE_AA);
    }
  }
  const float aw = static_cast<float>(atlas.cols), ah = static_cast<float>(atlas.rows);
  const Eigen::Vector4f side(0.f, 1.f - SH / ah, 1.f, 1.f);
  const Eigen::Vector4f top(0.f / aw, 0.f, C / aw, C / ah);
  const Eigen::Vector4f bottom(C / aw, 0.f, 2 * C / aw, C / ah);
  Model m;
  m.id = id;
  m.name = name;
  m.category = "can";
  m.source = "builtin";
  m.textured = true;
  m.mesh = MakeCylinder(radius, height, 96, &side, &top, &bottom);
  m.mesh.materials[0].name = std::string(name) + "_label";
  m.mesh.materials[0].base_color.setOnes();
  m.mesh.materials[0].texture = std::make_shared<Texture>(TextureFromRgbMat(atlas));
  ContinuousSymmetry s;
  s.axis = Eigen::Vector3d::UnitZ();
  m.info.symmetries_continuous.push_back(s);
  return m;
}

Model Plain(int id, const char* name, const char* category, Mesh mesh) {
  Model m;
  m.id = id;
  m.name = name;
  m.category = category;
  m.source = "builtin";
  m.textured = false;
  PlaceOnGround(&mesh);
  m.mesh = std::move(mesh);
  return m;
}

const Eigen::Vector3f kSteel(0.62f, 0.63f, 0.66f);

Model Screwdriver() {
  // Lying along x, resting on the handle; handle radius 0.014.
  const float rh = 0.014f;
  Mesh m;
  Mesh handle = Colored(MakeCylinder(rh, 0.10f, 24), Eigen::Vector3f(0.85f, 0.12f, 0.10f), "handle");
  m.Append(handle, Pose(Eigen::Vector3f(-0.10f, 0, rh), RotY(kPi / 2)));
  Mesh collar = Colored(MakeCylinder(0.008f, 0.012f, 24), Eigen::Vector3f(0.1f, 0.1f, 0.1f), "collar");
  m.Append(collar, Pose(Eigen::Vector3f(0.0f, 0, rh), RotY(kPi / 2)));
  Mesh shaft = Colored(MakeCylinder(0.003f, 0.10f, 16), kSteel, "shaft");
  m.Append(shaft, Pose(Eigen::Vector3f(0.012f, 0, rh), RotY(kPi / 2)));
  // Flat blade tip: a thin box in the xy plane through the axis.
  Mesh blade = Colored(MakeBox(Eigen::Vector3f(0.012f, 0.007f, 0.0012f)), kSteel, "blade");
  m.Append(blade, Pose(Eigen::Vector3f(0.118f, 0, rh)));
  Model out = Plain(7, "screwdriver", "tool", m);
  // Half-turn about the shaft axis (x through z = rh).
  out.info.symmetries_discrete.push_back(HalfTurn(Eigen::Vector3d::UnitX(), Eigen::Vector3d(0, 0, rh)));
  return out;
}

Model EDriver() {
  Mesh m;
  const Eigen::Vector3f body_c(0.20f, 0.55f, 0.25f);
  // Grip standing on its battery pack, body on top, bit pointing +x.
  Mesh pack = Colored(MakeBox(Eigen::Vector3f(0.07f, 0.05f, 0.025f)), Eigen::Vector3f(0.12f, 0.12f, 0.13f), "battery");
  m.Append(pack, Pose(Eigen::Vector3f(0.0f, 0, 0.0125f)));
  Mesh grip = Colored(MakeBox(Eigen::Vector3f(0.032f, 0.036f, 0.11f)), body_c, "grip");
  m.Append(grip, Pose(Eigen::Vector3f(-0.008f, 0, 0.025f + 0.05f), RotY(-0.2f)));
  Mesh body = Colored(MakeCylinder(0.024f, 0.13f, 32), body_c, "body");
  m.Append(body, Pose(Eigen::Vector3f(-0.05f, 0, 0.15f), RotY(kPi / 2)));
  Mesh chuck = Colored(MakeCylinder(0.014f, 0.03f, 24), Eigen::Vector3f(0.12f, 0.12f, 0.13f), "chuck");
  m.Append(chuck, Pose(Eigen::Vector3f(0.08f, 0, 0.15f), RotY(kPi / 2)));
  Mesh bit = Colored(MakeCylinder(0.003f, 0.035f, 6), kSteel, "bit");
  m.Append(bit, Pose(Eigen::Vector3f(0.11f, 0, 0.15f), RotY(kPi / 2)));
  Mesh trigger = Colored(MakeBox(Eigen::Vector3f(0.012f, 0.012f, 0.025f)), Eigen::Vector3f(0.12f, 0.12f, 0.13f), "trigger");
  m.Append(trigger, Pose(Eigen::Vector3f(0.012f, 0, 0.115f)));
  return Plain(8, "e_driver", "tool", m);
}

Model Pliers() {
  // Flat: lying in the xy plane, thickness 0.012, symmetric about the x axis.
  const float t = 0.012f;
  Mesh m;
  // Jaws: a tapered nose.
  Polygon2 jaw = {{0.0f, -0.012f}, {0.07f, -0.004f}, {0.075f, 0.0f}, {0.07f, 0.004f}, {0.0f, 0.012f}};
  m.Append(Colored(ExtrudePolygon(jaw, {}, 0, t), kSteel, "jaw"));
  // Pivot disc.
  m.Append(Colored(ExtrudePolygon(CirclePolygon({0.f, 0.f}, 0.016f, 32), {}, 0, t), kSteel, "pivot"));
  // Two diverging handles with grips.
  for (int s : {-1, 1}) {
    Polygon2 arm = {{-0.005f, 0.f}, {-0.12f, s * 0.030f}, {-0.12f, s * 0.042f}, {-0.005f, s * 0.012f}};
    if (s < 0) std::reverse(arm.begin(), arm.end());
    m.Append(Colored(ExtrudePolygon(arm, {}, 0, t), Eigen::Vector3f(0.15f, 0.25f, 0.75f), "grip"));
  }
  Model out = Plain(9, "pliers", "tool", m);
  out.info.symmetries_discrete.push_back(HalfTurn(Eigen::Vector3d::UnitX(), Eigen::Vector3d(0, 0, t / 2)));
  return out;
}

Model Wrench() {
  const float t = 0.006f;
  Mesh m;
  // Shank.
  Polygon2 shank = {{-0.075f, -0.008f}, {0.075f, -0.008f}, {0.075f, 0.008f}, {-0.075f, 0.008f}};
  m.Append(ExtrudePolygon(shank, {}, 0, t));
  // Ring end with a 12-sided hole (polygon with a hole).
  m.Append(ExtrudePolygon(CirclePolygon({-0.085f, 0.f}, 0.018f, 48), {CirclePolygon({-0.085f, 0.f}, 0.010f, 12)}, 0, t));
  // Open end: a disc with a U slot (single polygon, concave).
  Polygon2 open;
  const Eigen::Vector2f c(0.09f, 0.f);
  const float ro = 0.02f, slot = 0.0065f;
  const float a0 = std::asin(slot / ro);
  const int n = 40;
  for (int i = 0; i <= n; ++i) {
    const float a = a0 + (2 * kPi - 2 * a0) * i / n;
    open.push_back(c + ro * Eigen::Vector2f(std::cos(a), std::sin(a)));
  }
  open.push_back(c + Eigen::Vector2f(-0.002f, -slot));
  open.push_back(c + Eigen::Vector2f(-0.002f, slot));
  m.Append(ExtrudePolygon(open, {}, 0, t));
  SetSingleColor(&m, Eigen::Vector3f(0.70f, 0.71f, 0.74f));
  Model out = Plain(10, "wrench", "tool", m);
  out.info.symmetries_discrete.push_back(HalfTurn(Eigen::Vector3d::UnitX(), Eigen::Vector3d(0, 0, t / 2)));
  return out;
}

Model Stapler() {
  Mesh m;
  const Eigen::Vector3f dark(0.1f, 0.1f, 0.11f), red(0.75f, 0.1f, 0.12f);
  m.Append(Colored(MakeBox(Eigen::Vector3f(0.16f, 0.04f, 0.012f)), dark, "base"), Pose(Eigen::Vector3f(0, 0, 0.006f)));
  m.Append(Colored(MakeBox(Eigen::Vector3f(0.15f, 0.034f, 0.02f)), red, "arm"),
           Pose(Eigen::Vector3f(0.003f, 0, 0.034f), RotY(0.06f)));
  m.Append(Colored(MakeBox(Eigen::Vector3f(0.03f, 0.03f, 0.02f)), dark, "hinge_block"), Pose(Eigen::Vector3f(-0.063f, 0, 0.02f)));
  m.Append(Colored(MakeCylinder(0.006f, 0.036f, 16), kSteel, "hinge"),
           Pose(Eigen::Vector3f(-0.07f, -0.018f, 0.028f), RotX(-kPi / 2)));
  return Plain(11, "stapler", "tool", m);
}

Model Block() {
  const Eigen::Vector3f size(0.08f, 0.05f, 0.03f);
  Model out = Plain(12, "block", "block", Colored(MakeBox(size), Eigen::Vector3f(0.95f, 0.75f, 0.1f), "block"));
  out.info.symmetries_discrete = BoxSymmetries(size.z());
  return out;
}

Model OpenBox() {
  // An open-top tray of cardboard: bottom and four walls.
  const float w = 0.12f, d = 0.09f, h = 0.06f, t = 0.004f;
  Mesh m;
  m.Append(MakeBox(Eigen::Vector3f(w, d, t)), Pose(Eigen::Vector3f(0, 0, t / 2)));
  m.Append(MakeBox(Eigen::Vector3f(t, d, h - t)), Pose(Eigen::Vector3f(w / 2 - t / 2, 0, t + (h - t) / 2)));
  m.Append(MakeBox(Eigen::Vector3f(t, d, h - t)), Pose(Eigen::Vector3f(-w / 2 + t / 2, 0, t + (h - t) / 2)));
  m.Append(MakeBox(Eigen::Vector3f(w - 2 * t, t, h - t)), Pose(Eigen::Vector3f(0, d / 2 - t / 2, t + (h - t) / 2)));
  m.Append(MakeBox(Eigen::Vector3f(w - 2 * t, t, h - t)), Pose(Eigen::Vector3f(0, -d / 2 + t / 2, t + (h - t) / 2)));
  SetSingleColor(&m, Eigen::Vector3f(0.72f, 0.55f, 0.36f));
  Model out = Plain(13, "box", "box", m);
  out.info.symmetries_discrete.push_back(HalfTurn(Eigen::Vector3d::UnitZ(), Eigen::Vector3d::Zero()));
  return out;
}

Model WoodenPlank() {
  const Eigen::Vector3f size(0.30f, 0.06f, 0.02f);
  Model out = Plain(14, "wooden_plank", "block", Colored(MakeBox(size), Eigen::Vector3f(0.76f, 0.56f, 0.33f), "wood"));
  out.info.symmetries_discrete = BoxSymmetries(size.z());
  return out;
}

Model DiscWithHoles() {
  const float R = 0.06f, r = 0.02f, pitch = 0.04f, rb = 0.006f, t = 0.012f;
  const int nb = 6;
  std::vector<Polygon2> holes = {CirclePolygon({0.f, 0.f}, r, 48)};
  for (int k = 0; k < nb; ++k) {
    const float a = 2 * kPi * k / nb;
    holes.push_back(CirclePolygon(pitch * Eigen::Vector2f(std::cos(a), std::sin(a)), rb, 24));
  }
  // 96 outer segments, 48 inner and 24 per bolt hole keep the 6-fold symmetry exact.
  Mesh m = ExtrudePolygon(CirclePolygon({0.f, 0.f}, R, 96), holes, 0, t);
  SetSingleColor(&m, Eigen::Vector3f(0.55f, 0.56f, 0.6f));
  Model out = Plain(15, "disc_with_holes", "part", m);
  for (int k = 1; k < nb; ++k) out.info.symmetries_discrete.push_back(RotationAboutZ(2 * M_PI * k / nb));
  for (int k = 0; k < nb; ++k) {
    const double a = M_PI * k / nb;  // flip axes through bolt holes and between them
    out.info.symmetries_discrete.push_back(
        HalfTurn(Eigen::Vector3d(std::cos(a), std::sin(a), 0), Eigen::Vector3d(0, 0, t / 2)));
  }
  return out;
}

Model Bracket() {
  // L-shaped angle bracket: horizontal flange with two holes, vertical flange with two
  // holes, and a triangular gusset; 4 mm plate.
  const float t = 0.004f, len = 0.07f, width = 0.04f, height = 0.05f;
  Mesh m;
  // Horizontal flange in xy, from x = 0 to len, y in [-w/2, w/2], with chamfered corners.
  const float ch = 0.006f;
  Polygon2 flange = {{0.f, -width / 2}, {len - ch, -width / 2}, {len, -width / 2 + ch},
                     {len, width / 2 - ch}, {len - ch, width / 2}, {0.f, width / 2}};
  m.Append(ExtrudePolygon(flange, {CirclePolygon({0.035f, -0.01f}, 0.0035f, 20), CirclePolygon({0.055f, 0.01f}, 0.0035f, 20)}, 0, t));
  // Vertical flange: a polygon in (y, z) extruded along x over [0, t].
  Polygon2 vert = {{-width / 2, t}, {width / 2, t}, {width / 2, height - ch}, {width / 2 - ch, height},
                   {-width / 2 + ch, height}, {-width / 2, height - ch}};
  Mesh v = ExtrudePolygon(vert, {CirclePolygon({-0.01f, 0.032f}, 0.0035f, 20), CirclePolygon({0.01f, 0.032f}, 0.0035f, 20)}, 0, t);
  // Map (x, y, z) of the extrusion -> (z_e, x_e, y_e): the extrusion axis becomes +x.
  Eigen::Matrix3f perm;
  perm << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  m.Append(v, Pose(Eigen::Vector3f::Zero(), perm));
  // Gusset: triangle in (x, z) at y = 0, thickness t along y.
  Polygon2 gusset = {{t, t}, {0.03f, t}, {t, 0.03f}};
  Mesh g = ExtrudePolygon(gusset, {}, -t / 2, t / 2);
  Eigen::Matrix3f to_xz;
  to_xz << 1, 0, 0, 0, 0, -1, 0, 1, 0;  // (x, y, z) -> (x, -z, y)
  m.Append(g, Pose(Eigen::Vector3f::Zero(), to_xz));
  SetSingleColor(&m, Eigen::Vector3f(0.35f, 0.37f, 0.40f));
  return Plain(16, "bracket", "part", m);
}

// ---------------------------------------------------------------------------------------
// Procedural textures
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

// ---------------------------------------------------------------------------------------
// Primitive builders
void SetSingleColor(Mesh* mesh, const Eigen::Vector3f& color) {
  Material m;
  m.name = mesh->materials.empty() ? "plain" : mesh->materials[0].name;
  m.base_color = color;
  mesh->materials = {m};
  mesh->face_material.clear();
  mesh->colors.clear();
}

Polygon2 CirclePolygon(const Eigen::Vector2f& centre, float radius, int n) {
  Polygon2 p;
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * M_PI * i / n;
    p.push_back(centre + radius * Eigen::Vector2f(static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a))));
  }
  return p;
}

Mesh MakeBox(const Eigen::Vector3f& size, const std::array<Eigen::Vector4f, 6>* face_uv_rects) {
  Mesh m;
  const Eigen::Vector3f h = size / 2;
  // normal, right, up per face (+x, -x, +y, -y, +z, -z); right = -normal x up... seen from outside.
  const Eigen::Vector3f X = Eigen::Vector3f::UnitX(), Y = Eigen::Vector3f::UnitY(), Z = Eigen::Vector3f::UnitZ();
  const Eigen::Vector3f n[6] = {X, -X, Y, -Y, Z, -Z};
  const Eigen::Vector3f r[6] = {Y, -Y, -X, X, X, -X};
  const Eigen::Vector3f u[6] = {Z, Z, Z, Z, Y, Y};
  for (int f = 0; f < 6; ++f) {
    const int base = static_cast<int>(m.positions.size());
    const Eigen::Vector3f c = n[f].cwiseProduct(h);
    const float hr = r[f].cwiseAbs().dot(h), hu = u[f].cwiseAbs().dot(h);
    const float s[4] = {-1, 1, 1, -1}, t[4] = {-1, -1, 1, 1};
    for (int k = 0; k < 4; ++k) {
      m.positions.push_back(c + s[k] * hr * r[f] + t[k] * hu * u[f]);
      m.normals.push_back(n[f]);
      if (face_uv_rects) {
        const Eigen::Vector4f& q = (*face_uv_rects)[f];
        m.uvs.emplace_back(s[k] < 0 ? q[0] : q[2], t[k] < 0 ? q[1] : q[3]);
      }
    }
    m.triangles.emplace_back(base, base + 1, base + 2);
    m.triangles.emplace_back(base, base + 2, base + 3);
  }
  m.materials.push_back(Material{});
  return m;
}

Mesh MakeCylinder(float radius, float height, int segments, const Eigen::Vector4f* side_uv,
                  const Eigen::Vector4f* top_uv, const Eigen::Vector4f* bottom_uv) {
  Mesh m;
  const bool uv = side_uv || top_uv || bottom_uv;
  const Eigen::Vector4f su = side_uv ? *side_uv : Eigen::Vector4f(0, 0, 1, 1);
  const Eigen::Vector4f tu = top_uv ? *top_uv : Eigen::Vector4f(0, 0, 1, 1);
  const Eigen::Vector4f bu = bottom_uv ? *bottom_uv : Eigen::Vector4f(0, 0, 1, 1);
  // Side: segments + 1 columns (seam duplicated for the UVs).
  for (int i = 0; i <= segments; ++i) {
    const double a = 2.0 * M_PI * (i % segments) / segments;
    const float c = static_cast<float>(std::cos(a)), s = static_cast<float>(std::sin(a));
    const float uu = su[0] + (su[2] - su[0]) * static_cast<float>(i) / segments;
    for (int k = 0; k < 2; ++k) {
      m.positions.emplace_back(radius * c, radius * s, k * height);
      m.normals.emplace_back(c, s, 0.f);
      if (uv) m.uvs.emplace_back(uu, k == 0 ? su[1] : su[3]);
    }
  }
  for (int i = 0; i < segments; ++i) {
    const int a = 2 * i, b = 2 * (i + 1);
    m.triangles.emplace_back(a, b, b + 1);
    m.triangles.emplace_back(a, b + 1, a + 1);
  }
  // Caps: centre fan.
  for (int k = 0; k < 2; ++k) {
    const float z = k * height;
    const Eigen::Vector3f nz(0, 0, k == 0 ? -1.f : 1.f);
    const Eigen::Vector4f& q = k == 0 ? bu : tu;
    const int centre = static_cast<int>(m.positions.size());
    m.positions.emplace_back(0.f, 0.f, z);
    m.normals.push_back(nz);
    if (uv) m.uvs.emplace_back((q[0] + q[2]) / 2, (q[1] + q[3]) / 2);
    for (int i = 0; i < segments; ++i) {
      const double a = 2.0 * M_PI * i / segments;
      const float c = static_cast<float>(std::cos(a)), s = static_cast<float>(std::sin(a));
      m.positions.emplace_back(radius * c, radius * s, z);
      m.normals.push_back(nz);
      // Bottom seen from below is mirrored: flip u so the print reads correctly.
      const float cu = k == 0 ? -c : c;
      if (uv) m.uvs.emplace_back((q[0] + q[2]) / 2 + cu * (q[2] - q[0]) / 2, (q[1] + q[3]) / 2 + s * (q[3] - q[1]) / 2);
    }
    for (int i = 0; i < segments; ++i) {
      const int a = centre + 1 + i, b = centre + 1 + (i + 1) % segments;
      if (k == 0) m.triangles.emplace_back(centre, b, a);
      else m.triangles.emplace_back(centre, a, b);
    }
  }
  m.materials.push_back(Material{});
  return m;
}

namespace {
double Cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }
double SignedArea(const Polygon2& p) {
  double s = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const auto& a = p[i];
    const auto& b = p[(i + 1) % p.size()];
    s += static_cast<double>(a.x()) * b.y() - static_cast<double>(b.x()) * a.y();
  }
  return s / 2;
}
// Proper intersection of segments (p1,p2) and (q1,q2), ignoring shared endpoints.
bool SegmentsCross(const Eigen::Vector2d& p1, const Eigen::Vector2d& p2, const Eigen::Vector2d& q1,
                   const Eigen::Vector2d& q2) {
  const double eps = 1e-15;
  if ((p1 - q1).norm() < 1e-12 || (p1 - q2).norm() < 1e-12 || (p2 - q1).norm() < 1e-12 ||
      (p2 - q2).norm() < 1e-12) {
    return false;
  }
  const double d1 = Cross2(p2 - p1, q1 - p1), d2 = Cross2(p2 - p1, q2 - p1);
  const double d3 = Cross2(q2 - q1, p1 - q1), d4 = Cross2(q2 - q1, p2 - q1);
  return ((d1 > eps && d2 < -eps) || (d1 < -eps && d2 > eps)) &&
         ((d3 > eps && d4 < -eps) || (d3 < -eps && d4 > eps));
}
}  // namespace

std::vector<Eigen::Vector3i> TriangulatePolygon(const Polygon2& outer_in, const std::vector<Polygon2>& holes_in,
                                                std::vector<Eigen::Vector2f>* points_out) {
  // Points: outer (CCW) then holes (CW).
  std::vector<Eigen::Vector2d> pts;
  std::vector<std::vector<int>> rings;
  auto add_ring = [&](const Polygon2& p, bool ccw) {
    Polygon2 q = p;
    if ((SignedArea(q) > 0) != ccw) std::reverse(q.begin(), q.end());
    std::vector<int> ring;
    for (const auto& v : q) {
      ring.push_back(static_cast<int>(pts.size()));
      pts.push_back(v.cast<double>());
    }
    rings.push_back(ring);
  };
  if (outer_in.size() < 3) throw std::invalid_argument("TriangulatePolygon: outer ring has fewer than 3 points");
  add_ring(outer_in, true);
  for (const auto& h : holes_in) {
    if (h.size() < 3) throw std::invalid_argument("TriangulatePolygon: hole has fewer than 3 points");
    add_ring(h, false);
  }
  if (points_out) {
    points_out->clear();
    for (const auto& p : pts) points_out->push_back(p.cast<float>());
  }
  // Bridge holes into the outer ring, rightmost hole first.
  std::vector<int> poly = rings[0];
  std::vector<int> order;
  for (std::size_t h = 1; h < rings.size(); ++h) order.push_back(static_cast<int>(h));
  auto max_x = [&](int h) {
    double m = -1e300;
    for (int i : rings[h]) m = std::max(m, pts[i].x());
    return m;
  };
  std::sort(order.begin(), order.end(), [&](int a, int b) { return max_x(a) > max_x(b); });
  std::vector<bool> merged(rings.size(), false);
  merged[0] = true;
  for (int h : order) {
    const std::vector<int>& ring = rings[h];
    // Hole vertex with the largest x.
    int mi = 0;
    for (std::size_t k = 1; k < ring.size(); ++k) {
      if (pts[ring[k]].x() > pts[ring[mi]].x()) mi = static_cast<int>(k);
    }
    const Eigen::Vector2d M = pts[ring[mi]];
    // Closest polygon vertex visible from M.
    int best = -1;
    double best_d = 1e300;
    for (std::size_t k = 0; k < poly.size(); ++k) {
      const Eigen::Vector2d P = pts[poly[k]];
      const double d = (P - M).squaredNorm();
      if (d >= best_d) continue;
      bool blocked = false;
      for (std::size_t e = 0; e < poly.size() && !blocked; ++e) {
        blocked = SegmentsCross(M, P, pts[poly[e]], pts[poly[(e + 1) % poly.size()]]);
      }
      for (std::size_t r = 1; r < rings.size() && !blocked; ++r) {
        if (merged[r]) continue;
        const auto& rr = rings[r];
        for (std::size_t e = 0; e < rr.size() && !blocked; ++e) {
          blocked = SegmentsCross(M, P, pts[rr[e]], pts[rr[(e + 1) % rr.size()]]);
        }
      }
      // The bridge must leave P into the polygon interior (inside the corner at P).
      if (!blocked) {
        const Eigen::Vector2d prev = pts[poly[(k + poly.size() - 1) % poly.size()]];
        const Eigen::Vector2d next = pts[poly[(k + 1) % poly.size()]];
        const Eigen::Vector2d dir = M - P;
        const bool convex = Cross2(P - prev, next - P) >= 0;
        const double c1 = Cross2(next - P, dir), c2 = Cross2(dir, prev - P);
        const bool inside = convex ? (c1 > 0 && c2 > 0) : !(c1 <= 0 && c2 <= 0);
        blocked = !inside;
      }
      if (!blocked) {
        best = static_cast<int>(k);
        best_d = d;
      }
    }
    if (best < 0) throw std::runtime_error("TriangulatePolygon: cannot bridge a hole (holes overlap the outline?)");
    std::vector<int> np(poly.begin(), poly.begin() + best + 1);
    for (std::size_t k = 0; k <= ring.size(); ++k) np.push_back(ring[(mi + k) % ring.size()]);
    np.insert(np.end(), poly.begin() + best, poly.end());
    poly = np;
    merged[h] = true;
  }
  // Ear clipping.
  std::vector<Eigen::Vector3i> tris;
  std::vector<int> v = poly;
  auto in_tri = [](const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
    const double d1 = Cross2(b - a, p - a), d2 = Cross2(c - b, p - b), d3 = Cross2(a - c, p - c);
    return d1 >= 0 && d2 >= 0 && d3 >= 0;
  };
  int guard = 0;
  std::size_t i = 0;
  while (v.size() > 3 && guard < 100000) {
    ++guard;
    const std::size_t n = v.size();
    const int ia = v[(i + n - 1) % n], ib = v[i % n], ic = v[(i + 1) % n];
    const Eigen::Vector2d &a = pts[ia], &b = pts[ib], &c = pts[ic];
    bool ear = Cross2(b - a, c - b) > 1e-18;
    if (ear) {
      for (std::size_t k = 0; k < n && ear; ++k) {
        const int ik = v[k];
        if (ik == ia || ik == ib || ik == ic) continue;
        const Eigen::Vector2d& p = pts[ik];
        if ((p - a).norm() < 1e-12 || (p - b).norm() < 1e-12 || (p - c).norm() < 1e-12) continue;
        if (in_tri(p, a, b, c)) ear = false;
      }
    }
    if (ear) {
      tris.emplace_back(ia, ib, ic);
      v.erase(v.begin() + static_cast<long>(i % n));
      i = i % v.size();
      guard = 0;
    } else {
      i = (i + 1) % n;
      if (guard > static_cast<int>(3 * n)) {
        // Degenerate remainder: clip the flattest corner to make progress.
        tris.emplace_back(ia, ib, ic);
        v.erase(v.begin() + static_cast<long>(i % v.size()));
        guard = 0;
      }
    }
  }
  if (v.size() == 3) tris.emplace_back(v[0], v[1], v[2]);
  // Drop zero-area triangles.
  std::vector<Eigen::Vector3i> out;
  for (const auto& t : tris) {
    if (std::abs(Cross2(pts[t[1]] - pts[t[0]], pts[t[2]] - pts[t[0]])) > 1e-16) out.push_back(t);
  }
  return out;
}

Mesh ExtrudePolygon(const Polygon2& outer, const std::vector<Polygon2>& holes, float z0, float z1) {
  std::vector<Eigen::Vector2f> pts;
  const std::vector<Eigen::Vector3i> tris = TriangulatePolygon(outer, holes, &pts);
  Mesh m;
  // Caps.
  for (int k = 0; k < 2; ++k) {
    const int base = static_cast<int>(m.positions.size());
    const float z = k == 0 ? z0 : z1;
    for (const auto& p : pts) {
      m.positions.emplace_back(p.x(), p.y(), z);
      m.normals.emplace_back(0.f, 0.f, k == 0 ? -1.f : 1.f);
    }
    for (const auto& t : tris) {
      if (k == 0) m.triangles.emplace_back(base + t[0], base + t[2], base + t[1]);
      else m.triangles.emplace_back(base + t[0], base + t[1], base + t[2]);
    }
  }
  // Sides (flat shaded): outer CCW, holes CW, so the normal (d.y, -d.x) points outwards.
  auto side = [&](Polygon2 ring, bool ccw) {
    if ((SignedArea(ring) > 0) != ccw) std::reverse(ring.begin(), ring.end());
    for (std::size_t i = 0; i < ring.size(); ++i) {
      const Eigen::Vector2f a = ring[i], b = ring[(i + 1) % ring.size()];
      const Eigen::Vector2f d = (b - a).normalized();
      const Eigen::Vector3f n(d.y(), -d.x(), 0.f);
      const int base = static_cast<int>(m.positions.size());
      m.positions.emplace_back(a.x(), a.y(), z0);
      m.positions.emplace_back(b.x(), b.y(), z0);
      m.positions.emplace_back(b.x(), b.y(), z1);
      m.positions.emplace_back(a.x(), a.y(), z1);
      for (int k = 0; k < 4; ++k) m.normals.push_back(n);
      m.triangles.emplace_back(base, base + 1, base + 2);
      m.triangles.emplace_back(base, base + 2, base + 3);
    }
  };
  side(outer, true);
  for (const auto& h : holes) side(h, false);
  if (z1 < z0) {
    for (auto& t : m.triangles) std::swap(t[1], t[2]);
    for (auto& n : m.normals) n = -n;
  }
  m.materials.push_back(Material{});
  return m;
}

std::vector<Model> BuiltinModels() {
  std::vector<Model> models;
  const BoxRecipe boxes[] = {
      {1, "cereal_box", "CRUNCHOS", 0.19f, 0.065f, 0.25f, 101},
      {2, "cracker_box", "Biskit", 0.16f, 0.06f, 0.21f, 202},
      {3, "tea_box", "TEA TIME", 0.17f, 0.08f, 0.13f, 303},
      {4, "pasta_box", "Pasta Fina", 0.15f, 0.09f, 0.20f, 404},
  };
  for (const auto& b : boxes) models.push_back(GroceryBox(b));
  models.push_back(Can(5, "soup_can", "Zuppa", 505));
  models.push_back(Can(6, "bean_can", "BEANO", 606));
  models.push_back(Screwdriver());
  models.push_back(EDriver());
  models.push_back(Pliers());
  models.push_back(Wrench());
  models.push_back(Stapler());
  models.push_back(Block());
  models.push_back(OpenBox());
  models.push_back(WoodenPlank());
  models.push_back(DiscWithHoles());
  models.push_back(Bracket());
  // 17: the peach-flavoured look-alike of the tea box (3): same recipe, own flavour band.
  {
    const BoxRecipe tea = boxes[2];
    const BoxRecipe peach = {17, "tea_box_peach", tea.brand, tea.w, tea.d, tea.h, tea.seed};
    const FlavourVariant flavour = {"PEACH", cv::Scalar(255, 196, 128), cv::Scalar(120, 20, 30),
                                    cv::Scalar(240, 105, 55), 1717};
    models.push_back(GroceryBox(peach, &flavour));
  }
  for (Model& m : models) {
    std::vector<Eigen::Isometry3d> sd = std::move(m.info.symmetries_discrete);
    std::vector<ContinuousSymmetry> sc = std::move(m.info.symmetries_continuous);
    m.info = ComputeModelInfo(m.mesh);
    m.info.symmetries_discrete = std::move(sd);
    m.info.symmetries_continuous = std::move(sc);
  }
  return models;
}

Texture ProceduralTexture(const std::string& kind, int size_px, std::uint64_t seed) {
  static const char* kKinds = "wood, checker, plain, noise, concrete, carpet";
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
  return TextureFromRgbMat(img);
}

}  // namespace testbed
