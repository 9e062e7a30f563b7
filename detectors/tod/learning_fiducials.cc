#include "detectors/tod/learning_fiducials.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

namespace testbed::tod_learning {
namespace {

cv::Mat CameraMatrix(const CameraIntrinsics& k) {
  cv::Mat K;
  cv::eigen2cv(k.K(), K);
  return K;
}

Eigen::Isometry3d ToIsometry(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix3d Re;
  cv::cv2eigen(R, Re);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Re;
  T.translation() = Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  return T;
}

double Rms(const std::vector<cv::Point3f>& obj, const std::vector<cv::Point2f>& img,
           const cv::Mat& rvec, const cv::Mat& tvec, const cv::Mat& K) {
  std::vector<cv::Point2f> proj;
  cv::projectPoints(obj, rvec, tvec, K, cv::noArray(), proj);
  double s = 0;
  for (std::size_t i = 0; i < img.size(); ++i) {
    const cv::Point2f d = proj[i] - img[i];
    s += d.dot(d);
  }
  return std::sqrt(s / std::max<std::size_t>(1, img.size()));
}

double Sample(const cv::Mat& grey, const cv::Point2f& p) {
  const int x = static_cast<int>(std::lround(p.x)), y = static_cast<int>(std::lround(p.y));
  if (x < 1 || y < 1 || x >= grey.cols - 1 || y >= grey.rows - 1) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  double s = 0;
  for (int dy = -1; dy <= 1; ++dy) {
    for (int dx = -1; dx <= 1; ++dx) s += grey.at<std::uint8_t>(y + dy, x + dx);
  }
  return s / 9.0;
}

struct PatternFit {
  bool ok = false;
  std::vector<cv::Point2f> image;  // in the pattern's row-major model order
  std::vector<cv::Point3f> object;
  cv::Mat rvec, tvec;
};

// The detected corners in one of the four orders a grid of this size allows (identity,
// 180 degrees, and the two mirror images): the order whose pose reprojects well and
// whose squares have the board's colours wins.
PatternFit Orient(const std::vector<cv::Point2f>& detected, const ChessPattern& p,
                  const cv::Mat& grey, const cv::Mat& K) {
  PatternFit best;
  const int nx = p.InnerX(), ny = p.InnerY();
  const std::vector<cv::Point3f> object = p.CornersInBoard();
  double best_score = 0;
  for (int variant = 0; variant < 4; ++variant) {
    std::vector<cv::Point2f> img(detected.size());
    for (int b = 0; b < ny; ++b) {
      for (int a = 0; a < nx; ++a) {
        const int sa = (variant & 1) ? nx - 1 - a : a;
        const int sb = (variant & 2) ? ny - 1 - b : b;
        img[static_cast<std::size_t>(b * nx + a)] = detected[static_cast<std::size_t>(sb * nx + sa)];
      }
    }
    cv::Mat rvec, tvec;
    if (!cv::solvePnP(object, img, K, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_IPPE)) continue;
    if (tvec.at<double>(2) <= 0) continue;
    {
      // A mirrored order fits the plane seen from below: the board's +z must face the camera.
      cv::Mat R;
      cv::Rodrigues(rvec, R);
      const double facing = R.at<double>(0, 2) * tvec.at<double>(0) +
                            R.at<double>(1, 2) * tvec.at<double>(1) +
                            R.at<double>(2, 2) * tvec.at<double>(2);
      if (facing >= 0) continue;
    }
    const double rms = Rms(object, img, rvec, tvec, K);
    if (rms > 2.0) continue;  // a mirror image does not fit a rigid pose
    // Colour check over every square, border squares included.
    std::vector<cv::Point3f> centres;
    std::vector<int> black;
    for (int j = 0; j < p.squares_y; ++j) {
      for (int i = 0; i < p.squares_x; ++i) {
        const Eigen::Vector3d c = p.SquareCentre(i, j);
        centres.emplace_back(static_cast<float>(c.x()), static_cast<float>(c.y()), 0.f);
        black.push_back((i + j) % 2 == 0);
      }
    }
    std::vector<cv::Point2f> proj;
    cv::projectPoints(centres, rvec, tvec, K, cv::noArray(), proj);
    double sb = 0, sw = 0;
    int nb = 0, nw = 0;
    for (std::size_t q = 0; q < proj.size(); ++q) {
      const double g = Sample(grey, proj[q]);
      if (std::isnan(g)) continue;
      if (black[q]) {
        sb += g;
        ++nb;
      } else {
        sw += g;
        ++nw;
      }
    }
    if (nb == 0 || nw == 0) continue;
    const double score = sw / nw - sb / nb;  // white minus black: > 0 for the right order
    if (score > best_score) {
      best_score = score;
      best.ok = true;
      best.image = img;
      best.object = object;
      best.rvec = rvec;
      best.tvec = tvec;
    }
  }
  return best;
}

// Candidate regions for the patterns: clusters of dark, compact blobs of similar size
// (a chessboard's black squares), found on the grey image with a threshold relative to
// the local mean and the image's contrast. cv::findChessboardCorners then runs on each
// crop: on a whole 1280 x 1024 view its search can take minutes when a pattern is hidden
// (it tries every group of quads the box's print offers), on a crop milliseconds.
struct Candidate {
  cv::Rect roi;
  int blobs = 0;
};

std::vector<Candidate> CandidateRegions(const cv::Mat& grey) {
  cv::Mat g;
  cv::GaussianBlur(grey, g, cv::Size(3, 3), 0);
  int hist[256] = {0};
  for (int y = 0; y < g.rows; ++y) {
    const std::uint8_t* r = g.ptr<std::uint8_t>(y);
    for (int x = 0; x < g.cols; ++x) ++hist[r[x]];
  }
  const double n = static_cast<double>(g.total());
  int lo = 0, hi = 255;
  for (double acc = 0; lo < 255 && (acc += hist[lo]) < 0.01 * n;) ++lo;
  for (double acc = 0; hi > 0 && (acc += hist[hi]) < 0.01 * n;) --hi;
  const double t = std::max(2.0, 0.12 * (hi - lo));
  const int block = (std::max(15, g.cols / 32)) | 1;
  cv::Mat mean;
  cv::blur(g, mean, cv::Size(block, block));
  cv::Mat dark(g.size(), CV_8U);
  for (int y = 0; y < g.rows; ++y) {
    const std::uint8_t* a = g.ptr<std::uint8_t>(y);
    const std::uint8_t* m = mean.ptr<std::uint8_t>(y);
    std::uint8_t* d = dark.ptr<std::uint8_t>(y);
    for (int x = 0; x < g.cols; ++x) d[x] = a[x] + t < m[x] ? 255 : 0;
  }
  cv::erode(dark, dark, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3)));
  cv::Mat labels, stats, centroids;
  const int nl = cv::connectedComponentsWithStats(dark, labels, stats, centroids, 4, CV_32S);
  struct Blob {
    cv::Point2d c;
    double area;
    cv::Rect box;
  };
  std::vector<Blob> blobs;
  const double max_area = g.total() / 300.0;
  for (int i = 1; i < nl; ++i) {
    const int area = stats.at<int>(i, cv::CC_STAT_AREA);
    const int w = stats.at<int>(i, cv::CC_STAT_WIDTH), h = stats.at<int>(i, cv::CC_STAT_HEIGHT);
    if (area < 8 || area > max_area || w < 3 || h < 3) continue;
    if (area < 0.35 * w * h || w > 6 * h || h > 6 * w) continue;
    blobs.push_back({{centroids.at<double>(i, 0), centroids.at<double>(i, 1)}, double(area),
                     cv::Rect(stats.at<int>(i, cv::CC_STAT_LEFT), stats.at<int>(i, cv::CC_STAT_TOP), w, h)});
  }
  // Union-find over neighbouring blobs of similar size.
  std::vector<int> parent(blobs.size());
  for (std::size_t i = 0; i < parent.size(); ++i) parent[i] = static_cast<int>(i);
  std::function<int(int)> root = [&](int i) { return parent[i] == i ? i : parent[i] = root(parent[i]); };
  for (std::size_t i = 0; i < blobs.size(); ++i) {
    for (std::size_t j = i + 1; j < blobs.size(); ++j) {
      const double ai = blobs[i].area, aj = blobs[j].area;
      if (std::max(ai, aj) > 2.5 * std::min(ai, aj)) continue;
      const double reach = 2.6 * std::sqrt(std::max(ai, aj));
      if (cv::norm(blobs[i].c - blobs[j].c) > reach) continue;
      parent[root(static_cast<int>(i))] = root(static_cast<int>(j));
    }
  }
  std::map<int, std::vector<int>> groups;
  for (std::size_t i = 0; i < blobs.size(); ++i) groups[root(static_cast<int>(i))].push_back(static_cast<int>(i));
  std::vector<Candidate> out;
  for (const auto& [r, members] : groups) {
    if (members.size() < 5) continue;
    cv::Rect box = blobs[members[0]].box;
    double area = 0;
    for (int m : members) {
      box |= blobs[m].box;
      area += blobs[m].area;
    }
    const int margin = static_cast<int>(2.0 * std::sqrt(area / members.size())) + 4;
    box.x -= margin;
    box.y -= margin;
    box.width += 2 * margin;
    box.height += 2 * margin;
    box &= cv::Rect(0, 0, g.cols, g.rows);
    out.push_back({box, static_cast<int>(members.size())});
  }
  std::sort(out.begin(), out.end(), [](const Candidate& a, const Candidate& b) {
    return a.blobs != b.blobs ? a.blobs > b.blobs : (a.roi.y != b.roi.y ? a.roi.y < b.roi.y : a.roi.x < b.roi.x);
  });
  if (out.size() > 6) out.resize(6);
  return out;
}

// Searches pattern p in `search` (grey or dithered); corners refined on `grey`.
bool FindPattern(const cv::Mat& search, const cv::Mat& grey, const ChessPattern& p,
                 std::vector<cv::Point2f>* corners) {
  corners->clear();
  const int flags = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE |
                    cv::CALIB_CB_FAST_CHECK;
  if (!cv::findChessboardCorners(search, p.PatternSize(), *corners, flags)) return false;
  // Refinement window: a third of the smallest corner spacing, at least 2 px.
  double spacing = std::numeric_limits<double>::infinity();
  const int nx = p.InnerX();
  for (std::size_t i = 0; i + 1 < corners->size(); ++i) {
    if (static_cast<int>((i + 1) % nx) != 0) {
      spacing = std::min(spacing, static_cast<double>(cv::norm((*corners)[i + 1] - (*corners)[i])));
    }
    if (i + nx < corners->size()) {
      spacing = std::min(spacing, static_cast<double>(cv::norm((*corners)[i + nx] - (*corners)[i])));
    }
  }
  const int win = std::clamp(static_cast<int>(spacing / 3), 2, 11);
  cv::cornerSubPix(grey, *corners, cv::Size(win, win), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.01));
  return true;
}

// Both patterns on one image (grey or its dithered version), searched inside the
// candidate regions; a region gives at most one pattern.
void FindBoth(const cv::Mat& search, const cv::Mat& grey, const std::vector<Candidate>& cands,
              const BoardGeometry& board, const cv::Mat& K, PatternFit fits[2]) {
  std::vector<cv::Point2f> corners;
  for (const Candidate& c : cands) {
    if (fits[0].ok && fits[1].ok) break;
    // Pattern 1 has more black squares (20 vs 18): try it first on the larger clusters.
    const int order[2] = {c.blobs > 18 ? 1 : 0, c.blobs > 18 ? 0 : 1};
    const cv::Mat crop_search = search(c.roi), crop_grey = grey(c.roi);
    for (int k : order) {
      if (fits[k].ok) continue;
      if (!FindPattern(crop_search, crop_grey, board.patterns[k], &corners)) continue;
      for (cv::Point2f& p : corners) p += cv::Point2f(static_cast<float>(c.roi.x), static_cast<float>(c.roi.y));
      PatternFit f = Orient(corners, board.patterns[k], grey, K);
      if (!f.ok) continue;
      fits[k] = std::move(f);
      break;
    }
  }
}

}  // namespace

cv::Mat DitheredBinary(const cv::Mat& grey_in) {
  CV_Assert(grey_in.type() == CV_8U);
  // Stretch the 1st..99th percentile (so a dim image dithers to the full range).
  int hist[256] = {0};
  for (int y = 0; y < grey_in.rows; ++y) {
    const std::uint8_t* r = grey_in.ptr<std::uint8_t>(y);
    for (int x = 0; x < grey_in.cols; ++x) ++hist[r[x]];
  }
  const double n = static_cast<double>(grey_in.total());
  int lo = 0, hi = 255;
  double acc = 0;
  for (int i = 0; i < 256; ++i) {
    acc += hist[i];
    if (acc >= 0.01 * n) {
      lo = i;
      break;
    }
  }
  acc = 0;
  for (int i = 255; i >= 0; --i) {
    acc += hist[i];
    if (acc >= 0.01 * n) {
      hi = i;
      break;
    }
  }
  if (hi <= lo) hi = lo + 1;
  cv::Mat f(grey_in.size(), CV_32F);
  for (int y = 0; y < grey_in.rows; ++y) {
    const std::uint8_t* r = grey_in.ptr<std::uint8_t>(y);
    float* o = f.ptr<float>(y);
    for (int x = 0; x < grey_in.cols; ++x) {
      o[x] = std::clamp(255.f * (r[x] - lo) / static_cast<float>(hi - lo), 0.f, 255.f);
    }
  }
  cv::Mat out(grey_in.size(), CV_8U);
  const int W = f.cols, H = f.rows;
  for (int y = 0; y < H; ++y) {
    float* row = f.ptr<float>(y);
    float* next = y + 1 < H ? f.ptr<float>(y + 1) : nullptr;
    std::uint8_t* o = out.ptr<std::uint8_t>(y);
    const bool ltr = (y % 2) == 0;  // serpentine
    for (int i = 0; i < W; ++i) {
      const int x = ltr ? i : W - 1 - i;
      const int fwd = ltr ? 1 : -1;
      const float v = row[x];
      const float q = v >= 128.f ? 255.f : 0.f;
      o[x] = static_cast<std::uint8_t>(q);
      const float e = v - q;
      if (x + fwd >= 0 && x + fwd < W) row[x + fwd] += e * (7.f / 16.f);
      if (next) {
        if (x - fwd >= 0 && x - fwd < W) next[x - fwd] += e * (3.f / 16.f);
        next[x] += e * (5.f / 16.f);
        if (x + fwd >= 0 && x + fwd < W) next[x + fwd] += e * (1.f / 16.f);
      }
    }
  }
  return out;
}

FiducialResult EstimateBoardPose(const cv::Mat& image, const CameraIntrinsics& k,
                                 const BoardGeometry& board, const FiducialOptions& options) {
  FiducialResult r;
  cv::Mat grey;
  if (image.channels() == 3) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  } else {
    grey = image;
  }
  const cv::Mat K = CameraMatrix(k);
  PatternFit fits[2];
  const std::vector<Candidate> cands = CandidateRegions(grey);
  if (options.try_plain) FindBoth(grey, grey, cands, board, K, fits);
  if (!fits[0].ok && !fits[1].ok && options.dithered_fallback) {
    FindBoth(DitheredBinary(grey), grey, cands, board, K, fits);
    r.fallback_used = fits[0].ok || fits[1].ok;
  }
  if (!fits[0].ok && !fits[1].ok) return r;
  // One pose from every corner found, started from the better pattern's IPPE pose.
  std::vector<cv::Point3f> obj;
  std::vector<cv::Point2f> img;
  int first = -1;
  for (int q = 0; q < 2; ++q) {
    r.pattern_found[q] = fits[q].ok;
    if (!fits[q].ok) continue;
    if (first < 0 || fits[q].image.size() > fits[first].image.size()) first = q;
    obj.insert(obj.end(), fits[q].object.begin(), fits[q].object.end());
    img.insert(img.end(), fits[q].image.begin(), fits[q].image.end());
  }
  cv::Mat rvec = fits[first].rvec.clone(), tvec = fits[first].tvec.clone();
  cv::solvePnP(obj, img, K, cv::noArray(), rvec, tvec, true, cv::SOLVEPNP_ITERATIVE);
  r.rms_px = Rms(obj, img, rvec, tvec, K);
  if (!(r.rms_px < 3.0)) {  // the two patterns disagree: keep the better one alone
    obj = fits[first].object;
    img = fits[first].image;
    rvec = fits[first].rvec.clone();
    tvec = fits[first].tvec.clone();
    cv::solvePnP(obj, img, K, cv::noArray(), rvec, tvec, true, cv::SOLVEPNP_ITERATIVE);
    r.pattern_found[1 - first] = false;
    r.rms_px = Rms(obj, img, rvec, tvec, K);
  }
  r.found = true;
  r.cam_from_board = ToIsometry(rvec, tvec);
  r.corners = img;
  return r;
}

}  // namespace testbed::tod_learning
