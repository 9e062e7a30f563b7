// Not built by CMake (no *_test.cc): the README's failure breakdown of the segmentation
// confusion of a `testbed bench --detector sharework` run folder. Per target item and
// image: TP, or why not (no segment on it, merged with another item, mask too small =
// foreground recall, mask bloated), and per false positive where it lies.
// Build from the build folder:
//   g++ -O2 -std=c++17 ../tests/detectors/sharework_diag.cc -o sharework_diag -I/usr/include/opencv4 \
//     -lopencv_core -lopencv_imgproc -lopencv_imgcodecs
//   ./sharework_diag RUN_DIR [-v]
#include <cstdio>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

using nlohmann::json;

static cv::Mat DecodeRle(const json& seg) {
  const int h = seg["size"][0], w = seg["size"][1];
  cv::Mat colmajor(w, h, CV_8U, cv::Scalar(0));  // column-major: transpose of the image
  std::size_t pos = 0;
  bool one = false;
  for (const auto& c : seg["counts"]) {
    const std::size_t n = c.get<std::size_t>();
    if (one) std::fill(colmajor.data + pos, colmajor.data + pos + n, 255);
    pos += n;
    one = !one;
  }
  return colmajor.t();
}

static std::string Pad6(int v) {
  char b[16];
  std::snprintf(b, sizeof b, "%06d", v);
  return b;
}

int main(int argc, char** argv) {
  if (argc < 2) return 1;
  const std::string run = argv[1];
  const bool verbose = argc > 2 && std::string(argv[2]) == "-v";
  json results = json::parse(std::ifstream(run + "/results.json"));
  json targets = json::parse(std::ifstream(run + "/dataset/test_targets_bop19.json"));
  std::map<std::pair<int, int>, std::vector<cv::Mat>> segs;
  for (const auto& r : results) segs[{r["scene_id"], r["image_id"]}].push_back(DecodeRle(r["segmentation"]));
  std::map<std::pair<int, int>, std::map<int, int>> tgt;
  for (const auto& t : targets) tgt[{t["scene_id"], t["im_id"]}][t["obj_id"]] = t["inst_count"];
  std::map<std::string, int> why;
  std::map<int, std::map<std::string, int>> why_by_obj;
  for (const auto& [key, objs] : tgt) {
    const std::string dir = run + "/dataset/test/" + Pad6(key.first);
    json gt = json::parse(std::ifstream(dir + "/scene_gt.json"))[std::to_string(key.second)];
    const std::vector<cv::Mat>& ss = segs[key];
    std::vector<cv::Mat> gm;
    std::vector<int> gid;
    for (std::size_t g = 0; g < gt.size(); ++g) {
      const int obj = gt[g]["obj_id"];
      if (!objs.count(obj)) continue;
      gm.push_back(cv::imread(dir + "/mask_visib/" + Pad6(key.second) + "_" + Pad6(int(g)) + ".png", 0) != 0);
      gid.push_back(obj);
    }
    if (argc > 3 && std::string(argv[2]) == "-o") {  // overlay: GT contours green, segments red
      cv::Mat rgb = cv::imread(dir + "/rgb/" + Pad6(key.second) + ".png");
      cv::Mat any = cv::Mat::zeros(rgb.size(), CV_8U);
      for (const cv::Mat& m : ss) rgb.setTo(cv::Scalar(0, 0, 255), m), any |= m;
      for (const cv::Mat& m : gm) {
        std::vector<std::vector<cv::Point>> c;
        cv::findContours(m.clone(), c, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
        cv::drawContours(rgb, c, -1, cv::Scalar(0, 255, 0), 1);
        any |= m;
      }
      cv::Rect r = cv::boundingRect(any);
      r = cv::Rect(r.x - 60, r.y - 60, r.width + 120, r.height + 120) & cv::Rect(0, 0, rgb.cols, rgb.rows);
      cv::Mat crop;
      cv::resize(rgb(r), crop, cv::Size(), 2, 2, cv::INTER_NEAREST);
      cv::imwrite(std::string(argv[3]) + "/s" + std::to_string(key.first) + "_i" + std::to_string(key.second) + ".png", crop);
    }
    std::vector<bool> seg_used(ss.size(), false);
    for (std::size_t g = 0; g < gm.size(); ++g) {
      const int area = cv::countNonZero(gm[g]);
      int best = -1;
      double best_cov = 0, best_iou = 0;
      for (std::size_t s = 0; s < ss.size(); ++s) {
        const int inter = cv::countNonZero(gm[g] & ss[s]);
        const double cov = double(inter) / std::max(area, 1);
        if (cov > best_cov) best_cov = cov, best = int(s), best_iou = double(inter) / cv::countNonZero(gm[g] | ss[s]);
      }
      std::string w;
      if (best < 0 || best_cov < 0.05) {
        w = "FN: no segment on it";
      } else if (best_iou >= 0.5) {
        w = "TP";
        seg_used[best] = true;
      } else {
        int others = 0;
        for (std::size_t h = 0; h < gm.size(); ++h)
          if (h != g && cv::countNonZero(gm[h] & ss[best]) > 0.05 * cv::countNonZero(gm[h])) ++others;
        const double inside = double(cv::countNonZero(gm[g] & ss[best])) / cv::countNonZero(ss[best]);
        if (others) w = "FN: merged with another item";
        else if (inside > 0.7) w = "FN: mask too small (fg recall)";
        else w = "FN: mask bloated";
        seg_used[best] = true;
      }
      ++why[w];
      ++why_by_obj[gid[g]][w];
      if (verbose)
        std::printf("scene %d im %d obj %d area %d: cov %.2f iou %.2f %s\n", key.first, key.second, gid[g], area,
                    best_cov, best_iou, w.c_str());
    }
    for (std::size_t s = 0; s < ss.size(); ++s) {
      if (seg_used[s]) continue;
      int area = cv::countNonZero(ss[s]);
      ++why["FP: unmatched segment"];
      if (verbose) std::printf("scene %d im %d FP segment of %d px\n", key.first, key.second, area);
    }
  }
  for (const auto& [w, n] : why) std::printf("%-36s %d\n", w.c_str(), n);
  for (const auto& [o, m] : why_by_obj) {
    std::printf("obj %d:", o);
    for (const auto& [w, n] : m) std::printf("  %s %d", w.c_str(), n);
    std::printf("\n");
  }
}
