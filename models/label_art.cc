// The label art of the built-in grocery boxes and cans (label_art.h).
#include "models/label_art.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <vector>

namespace testbed {
namespace models_internal {
namespace {

double Luma(const cv::Scalar& c) { return 0.3 * c[0] + 0.59 * c[1] + 0.11 * c[2]; }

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

}  // namespace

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

cv::Scalar Contrasting(RandomStream& rng, const cv::Scalar& bg) {
  for (int i = 0; i < 8; ++i) {
    cv::Scalar c = RandomColor(rng);
    if (std::abs(Luma(c) - Luma(bg)) > 90) return c;
  }
  return Luma(bg) > 128 ? cv::Scalar(10, 10, 10) : cv::Scalar(250, 250, 250);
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

}  // namespace models_internal
}  // namespace testbed
