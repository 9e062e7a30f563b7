#pragma once
// PRIVATE to models/*.cc: the printed-label art of the built-in grocery boxes and cans
// (colour fields, logos, brand names, slogans, fine print, barcodes, nutrition tables,
// flavour bands) drawn into OpenCV images with a seeded RandomStream. Colours are RGB in
// cv::Scalar. Every call is a pure function of its arguments and the stream's state.
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>

#include "core/random.h"
#include "models/mesh.h"

namespace testbed {
namespace models_internal {

// A colour of the label palette (saturated colours plus black / white, jittered).
cv::Scalar RandomColor(RandomStream& rng);
// A palette colour whose luma differs from `bg`'s by more than 90 (or black / white).
cv::Scalar Contrasting(RandomStream& rng, const cv::Scalar& bg);

// One printed panel into the rectangle `r` of `img`: colour fields, logos, brand name,
// slogans, fine print, and optionally a barcode / nutrition table.
void DrawPanel(cv::Mat& img, cv::Rect r, RandomStream& rng, const std::string& brand, bool front,
               bool barcode, bool table, const cv::Scalar& base);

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

// The flavour band across the face `r` of `img` at height fraction [y0, y0 + h).
void DrawFlavourBand(cv::Mat& img, cv::Rect r, RandomStream& rng, const FlavourVariant& v,
                     double y0, double h);
// A round flavour badge centred at (cx, cy) (fractions of the face), radius in face widths.
void DrawFlavourBadge(cv::Mat& img, cv::Rect r, const FlavourVariant& v, double cx, double cy,
                      double radius);

}  // namespace models_internal
}  // namespace testbed
