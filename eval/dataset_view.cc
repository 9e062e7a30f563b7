// The dataset viewer page (see dataset_view.h).
#include "eval/dataset_view.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "eval/report.h"
#include "eval/report_html.h"
#include "eval/results_io.h"
#include "models/image_decode.h"
#include "sim/bop_dataset.h"
#include "sim/false_colour.h"
#include "sim/sensor.h"

namespace testbed {
namespace {

namespace fs = std::filesystem;
using ojson = nlohmann::ordered_json;
using namespace report_html;  // NOLINT: the page pieces shared with the report pages
using ObjectNames = std::map<int, std::string>;
using ImageKey = std::pair<int, int>;  // (scene_id, im_id)

const char* const kViewCss = R"css(
.controls{position:sticky;top:0;background:#fff;padding:8px 0;border-bottom:1px solid #ddd;z-index:2;display:flex;flex-wrap:wrap;gap:14px;align-items:center}
.frame{border:1px solid #ddd;border-radius:8px;padding:8px 12px;margin:14px 0}
.frame h3{margin:4px 0 8px 0;font-size:1.05em}
.panels{display:flex;flex-wrap:wrap;gap:10px}
.panel{flex:1 1 420px;max-width:calc(50% - 5px);min-width:280px}.panel .cap{font-size:.85em;color:#555}
.panel svg{display:block;width:100%;height:auto;border:1px solid #ccc;background:#000}
.hidden{display:none !important}
body.no-masks .mask,body.no-boxes .box,body.no-axes .axes,body.no-sil .sil,body.no-est .est{display:none}
.swatch{display:inline-block;width:12px;height:12px;border:1px solid #999;margin:0 4px 0 10px;vertical-align:middle}
.ramp{display:inline-block;width:140px;height:12px;vertical-align:middle;margin:0 6px;
 background:linear-gradient(to right,#7a0403,#fb8022,#a4fc3c,#28bceb,#30123b)}
table.inst td,table.inst th{font-size:.85em;padding:2px 6px}
)css";

const char* const kViewScript = R"js(
(function () {
  var sel = document.getElementById('f-obj'), vis = document.getElementById('f-visib'),
      visOut = document.getElementById('f-visib-v');
  function apply() {
    var obj = sel.value, minv = parseFloat(vis.value);
    visOut.textContent = minv.toFixed(2);
    var filtering = obj !== 'all' || minv > 0;
    document.querySelectorAll('[data-obj]').forEach(function (el) {
      var ok = (obj === 'all' || el.getAttribute('data-obj') === obj) &&
               parseFloat(el.getAttribute('data-visib')) >= minv;
      el.classList.toggle('hidden', !ok);
    });
    var shown = 0;
    document.querySelectorAll('.frame').forEach(function (f) {
      var any = f.querySelector('tr.inst:not(.hidden)') !== null;
      var hide = filtering && !any;
      f.classList.toggle('hidden', hide);
      if (!hide) ++shown;
    });
    document.getElementById('n-shown').textContent = String(shown);
  }
  // A link can carry the filters: view.html#obj=3&visib=0.5
  location.hash.replace(/^#/, '').split('&').forEach(function (kv) {
    var p = kv.split('=');
    if (p[0] === 'obj' && sel.querySelector('option[value="' + p[1] + '"]')) sel.value = p[1];
    if (p[0] === 'visib' && !isNaN(parseFloat(p[1]))) vis.value = p[1];
  });
  sel.addEventListener('change', apply);
  vis.addEventListener('input', apply);
  document.querySelectorAll('input[data-layer]').forEach(function (cb) {
    cb.addEventListener('change', function () {
      document.body.classList.toggle('no-' + cb.getAttribute('data-layer'), !cb.checked);
    });
  });
  apply();
})();
)js";

std::string B64(const std::vector<unsigned char>& bytes) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    const unsigned v = bytes[i] << 16 | (i + 1 < bytes.size() ? bytes[i + 1] << 8 : 0) |
                       (i + 2 < bytes.size() ? bytes[i + 2] : 0);
    out += t[v >> 18 & 63];
    out += t[v >> 12 & 63];
    out += i + 1 < bytes.size() ? t[v >> 6 & 63] : '=';
    out += i + 2 < bytes.size() ? t[v & 63] : '=';
  }
  return out;
}

std::string DataUri(const cv::Mat& img, const std::string& ext) {
  std::vector<unsigned char> buf;
  std::vector<int> params;
  if (ext == ".jpg") params = {cv::IMWRITE_JPEG_QUALITY, 88};
  if (!cv::imencode(ext, img, buf, params)) throw std::runtime_error("dataset view: cannot encode an image");
  return std::string("data:image/") + (ext == ".jpg" ? "jpeg" : "png") + ";base64," + B64(buf);
}

// The images to show: every image of the chosen scenes, `max` of them spread evenly.
std::vector<ImageKey> ChooseImages(const BopReader& reader, const DatasetViewOptions& o,
                                   std::map<int, BopScene>* scenes, int* total) {
  std::vector<int> ids = reader.Scenes(o.split);
  if (o.scene_id >= 0) {
    if (std::find(ids.begin(), ids.end(), o.scene_id) == ids.end()) {
      throw std::runtime_error((reader.Root() / o.split).string() + ": no complete scene " +
                               std::to_string(o.scene_id));
    }
    ids = {o.scene_id};
  }
  if (ids.empty()) throw std::runtime_error((reader.Root() / o.split).string() + ": no complete scene");
  std::vector<ImageKey> all;
  for (int s : ids) {
    BopScene scene = reader.LoadScene(o.split, s);
    for (int im : scene.ImIds()) all.emplace_back(s, im);
    scenes->emplace(s, std::move(scene));
  }
  *total = static_cast<int>(all.size());
  std::vector<ImageKey> chosen;
  const int n = std::min<int>(o.max_images, static_cast<int>(all.size()));
  for (int i = 0; i < n; ++i) chosen.push_back(all[static_cast<std::size_t>(i) * all.size() / n]);
  return chosen;
}

cv::Point2d Project(const Eigen::Matrix3d& K, const Eigen::Isometry3d& T, const Eigen::Vector3d& p_obj) {
  const Eigen::Vector3d c = T * p_obj;
  const double z = std::max(c.z(), 1e-6);
  return {K(0, 0) * c.x() / z + K(0, 2), K(1, 1) * c.y() / z + K(1, 2)};
}

std::string Pt(const cv::Point2d& p) {
  std::ostringstream s;
  s.precision(1);
  s << std::fixed << p.x << "," << p.y;
  return s.str();
}

// The model's 3D bounding box (12 edges) and its axes (x red, y green, z blue) at a pose.
std::string PoseSvg(const Eigen::Matrix3d& K, const Eigen::Isometry3d& T, const ModelInfo& info,
                    const std::string& cls, const std::string& colour, const std::string& attrs) {
  if ((T * Eigen::Vector3d::Zero()).z() <= 0) return "";
  std::array<cv::Point2d, 8> c;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d p = info.min + Eigen::Vector3d((i & 1) ? info.size.x() : 0, (i & 2) ? info.size.y() : 0,
                                                         (i & 4) ? info.size.z() : 0);
    c[i] = Project(K, T, p);
  }
  std::ostringstream h;
  h << "<g class=\"" << cls << "\"" << attrs << "><path fill=\"none\" stroke=\"" << colour
    << "\" stroke-width=\"1.5\" d=\"";
  for (int i = 0; i < 8; ++i) {
    for (int bit : {1, 2, 4}) {
      if (!(i & bit)) h << "M" << Pt(c[i]) << "L" << Pt(c[i | bit]);
    }
  }
  h << "\"/>";
  const double len = 0.4 * std::max(info.diameter, 1e-3);
  const cv::Point2d o = Project(K, T, Eigen::Vector3d::Zero());
  const char* axis_colour[3] = {"#ff3030", "#30e030", "#3080ff"};
  for (int a = 0; a < 3; ++a) {
    h << "<line class=\"axes\" stroke=\"" << axis_colour[a] << "\" stroke-width=\"2\" x1=\"" << o.x << "\" y1=\"" << o.y
      << "\" x2=\"" << Project(K, T, len * Eigen::Vector3d::Unit(a)).x << "\" y2=\""
      << Project(K, T, len * Eigen::Vector3d::Unit(a)).y << "\"/>";
  }
  h << "</g>";
  return h.str();
}

// The visible mask as a translucent image and the amodal mask's outline.
std::string MaskSvg(const cv::Mat& visib, const cv::Mat& amodal, const cv::Vec3b& bgr) {
  std::ostringstream h;
  if (!visib.empty()) {
    cv::Mat rgba(visib.size(), CV_8UC4, cv::Scalar(0, 0, 0, 0));
    rgba.setTo(cv::Scalar(bgr[0], bgr[1], bgr[2], 120), visib);
    h << "<image class=\"mask\" width=\"" << visib.cols << "\" height=\"" << visib.rows << "\" href=\""
      << DataUri(rgba, ".png") << "\"/>";
  }
  if (!amodal.empty()) {
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(amodal.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
    for (const auto& contour : contours) {
      std::vector<cv::Point> poly;
      cv::approxPolyDP(contour, poly, 1.0, true);
      if (poly.size() < 3) continue;
      h << "<polygon class=\"sil\" fill=\"none\" stroke=\"#ffffff\" stroke-width=\"1.5\" stroke-dasharray=\"5 3\" points=\"";
      for (const cv::Point& p : poly) h << p.x << "," << p.y << " ";
      h << "\"/>";
    }
  }
  return h.str();
}

struct ViewInput {
  const BopReader* reader = nullptr;
  std::map<int, ModelInfo> info;
  ObjectNames names;
  std::map<ImageKey, std::vector<PoseEstimate>> estimates;  // best first, capped
  DatasetViewOptions options;
};

std::string InstAttrs(int obj_id, double visib) {
  return " data-obj=\"" + std::to_string(obj_id) + "\" data-visib=\"" + Num(visib, 3) + "\"";
}

// The colour image with its GT layers, and the rows of its instance table.
std::string GtPanel(const ViewInput& in, const BopScene& scene, const BopImage& image, const cv::Mat& bgr,
                    const std::string& bgr_uri, std::string* rows, DatasetViewSummary* summary, ojson* visib_values) {
  std::ostringstream h, r;
  h << "<div class=\"panel\"><svg viewBox=\"0 0 " << bgr.cols << " " << bgr.rows << "\" width=\"" << bgr.cols
    << "\"><image width=\"" << bgr.cols << "\" height=\"" << bgr.rows << "\" href=\"" << bgr_uri
    << "\"/>";
  for (const BopGt& gt : image.gts) {
    const std::string attrs = InstAttrs(gt.obj_id, gt.has_info ? gt.visib_fract : 1.0);
    const cv::Vec3b colour = IdColour(static_cast<std::uint64_t>(gt.obj_id) * 131 + 7);
    h << "<g class=\"inst-layers\"" << attrs << ">";
    cv::Mat visib, amodal;
    if (fs::exists(scene.dir / "mask_visib")) visib = in.reader->LoadMaskVisib(scene, image.im_id, gt.gt_id);
    if (fs::exists(scene.dir / "mask")) amodal = in.reader->LoadMask(scene, image.im_id, gt.gt_id);
    h << MaskSvg(visib, cv::Mat(), colour);
    if (auto it = in.info.find(gt.obj_id); it != in.info.end()) {
      char hex[8];
      std::snprintf(hex, sizeof(hex), "#%02x%02x%02x", colour[2], colour[1], colour[0]);
      h << PoseSvg(image.K, gt.cam_from_obj, it->second, "axes", hex, "");
    }
    h << MaskSvg(cv::Mat(), amodal, colour);
    if (gt.has_info && gt.bbox_visib[2] > 0) {
      h << "<rect class=\"box\" fill=\"none\" stroke=\"#ffe000\" stroke-width=\"1.5\" x=\"" << gt.bbox_visib[0]
        << "\" y=\"" << gt.bbox_visib[1] << "\" width=\"" << gt.bbox_visib[2] << "\" height=\"" << gt.bbox_visib[3]
        << "\"/>";
    }
    h << "</g>";
    r << "<tr class=\"inst\"" << attrs << "><td>" << gt.gt_id << "</td><td>" << Html(ObjectLabel(gt.obj_id, in.names))
      << "</td><td class=\"n\">" << (gt.has_info ? Num(gt.visib_fract, 3) : "n/a") << "</td><td class=\"n\">"
      << gt.px_count_visib << "</td><td>" << gt.bbox_visib[0] << ", " << gt.bbox_visib[1] << ", "
      << gt.bbox_visib[2] << ", " << gt.bbox_visib[3] << "</td></tr>\n";
    if (gt.has_info) {
      visib_values->push_back({{"object", ObjectLabel(gt.obj_id, in.names)}, {"visib_fract", gt.visib_fract}});
    }
    ++summary->instances_shown;
  }
  h << "</svg><div class=\"cap\">ground truth: visible masks, visible boxes (yellow), 3D boxes (object colour) "
       "with axes x red / y green / z blue, amodal silhouettes (white dashes)</div></div>";
  *rows = r.str();
  return h.str();
}

std::string EstimatePanel(const ViewInput& in, const BopImage& image, const cv::Mat& bgr, const std::string& bgr_uri,
                          const ImageKey& key, DatasetViewSummary* summary) {
  auto it = in.estimates.find(key);
  const std::size_t n = it == in.estimates.end() ? 0 : it->second.size();
  std::ostringstream h;
  h << "<div class=\"panel est\"><svg viewBox=\"0 0 " << bgr.cols << " " << bgr.rows << "\" width=\"" << bgr.cols
    << "\"><image width=\"" << bgr.cols << "\" height=\"" << bgr.rows << "\" href=\"" << bgr_uri
    << "\"/>";
  for (std::size_t i = 0; i < n; ++i) {
    const PoseEstimate& e = it->second[i];
    auto info = in.info.find(e.obj_id);
    if (info == in.info.end()) continue;
    h << PoseSvg(image.K, e.cam_from_obj, info->second, "estimate", "#ff5a00", InstAttrs(e.obj_id, 1.0));
    const cv::Point2d o = Project(image.K, e.cam_from_obj, Eigen::Vector3d::Zero());
    h << "<text" << InstAttrs(e.obj_id, 1.0) << " x=\"" << o.x + 4 << "\" y=\"" << o.y - 4
      << "\" fill=\"#ffb000\" font-size=\"12\">" << e.obj_id << " " << Num(e.score, 2) << "</text>";
    ++summary->estimates_shown;
  }
  h << "</svg><div class=\"cap\">estimates: " << n << " drawn (3D boxes and axes, obj_id score)</div></div>";
  return h.str();
}

// Depth on the turbo scale with its range, and the invalid-depth reasons with counts.
std::string SensorPanels(const BopReader& reader, const BopScene& scene, int im_id) {
  std::ostringstream h;
  double lo = 0, hi = 0;
  const cv::Mat depth_colour = ColourDepth(reader.LoadDepth(scene, im_id), &lo, &hi);
  h << "<div class=\"panel\"><svg viewBox=\"0 0 " << depth_colour.cols << " " << depth_colour.rows << "\" width=\""
    << depth_colour.cols << "\"><image width=\"" << depth_colour.cols << "\" height=\"" << depth_colour.rows
    << "\" href=\"" << DataUri(depth_colour, ".png") << "\"/></svg><div class=\"cap depth-legend\">depth: "
    << Num(lo, 3) << " m<span class=\"ramp\"></span>" << Num(hi, 3) << " m; black: no depth</div></div>";
  char name[16];
  std::snprintf(name, sizeof(name), "%06d.png", im_id);
  const fs::path reasons_file = scene.dir / "depth_invalid" / name;
  if (!fs::exists(reasons_file)) return h.str();
  const cv::Mat reasons = ReadImageFile(reasons_file, cv::IMREAD_UNCHANGED);
  if (reasons.type() != CV_8U) throw std::runtime_error(reasons_file.string() + ": expected an 8-bit reason image");
  std::array<long, kNumDepthInvalid> counts{};
  for (int v = 0; v < reasons.rows; ++v) {
    for (int u = 0; u < reasons.cols; ++u) {
      const uint8_t c = reasons.at<uint8_t>(v, u);
      if (c < kNumDepthInvalid) ++counts[c];
    }
  }
  cv::Mat shown;
  cv::cvtColor(ColourInvalidReasons(reasons), shown, cv::COLOR_BGRA2BGR);
  h << "<div class=\"panel\"><svg viewBox=\"0 0 " << shown.cols << " " << shown.rows << "\" width=\"" << shown.cols
    << "\"><image width=\"" << shown.cols << "\" height=\"" << shown.rows << "\" href=\"" << DataUri(shown, ".png")
    << "\"/></svg><div class=\"cap reason-legend\">invalid depth:";
  for (int c = 1; c < kNumDepthInvalid; ++c) {
    if (!counts[c]) continue;
    const cv::Vec3b b = InvalidReasonColours()[c];
    char hex[8];
    std::snprintf(hex, sizeof(hex), "#%02x%02x%02x", b[2], b[1], b[0]);
    h << "<span class=\"swatch\" style=\"background:" << hex << "\"></span>"
      << DepthInvalidName(static_cast<DepthInvalid>(c)) << " " << Num(100.0 * counts[c] / reasons.total(), 1) << " %";
  }
  h << "</div></div>";
  return h.str();
}

std::string FrameHtml(const ViewInput& in, const BopScene& scene, const ImageKey& key, DatasetViewSummary* summary,
                      ojson* visib_values) {
  const BopImage& image = scene.images.at(key.second);
  const cv::Mat bgr = in.reader->LoadRgb(scene, key.second);
  const std::string bgr_uri = DataUri(bgr, ".jpg");
  std::string rows;
  std::ostringstream h;
  h << "<div class=\"frame\" data-scene=\"" << key.first << "\" data-im=\"" << key.second << "\"><h3>scene "
    << key.first << ", image " << key.second << " <span class=\"sub\">(" << image.gts.size() << " GT)</span></h3>"
    << "<div class=\"panels\">" << GtPanel(in, scene, image, bgr, bgr_uri, &rows, summary, visib_values);
  if (!in.options.results_file.empty()) h << EstimatePanel(in, image, bgr, bgr_uri, key, summary);
  h << SensorPanels(*in.reader, scene, key.second) << "</div>";
  h << "<table class=\"inst\"><tr><th>gt_id</th><th>object</th><th>visib_fract</th><th>visible px</th>"
       "<th>bbox_visib</th></tr>\n"
    << rows << "</table></div>\n";
  return h.str();
}

std::map<ImageKey, std::vector<PoseEstimate>> EstimatesByImage(const fs::path& file, int cap) {
  std::map<ImageKey, std::vector<PoseEstimate>> by;
  if (file.empty()) return by;
  for (PoseEstimate& e : ReadPoseResults(file)) by[{e.scene_id, e.im_id}].push_back(std::move(e));
  for (auto& [key, v] : by) {
    std::stable_sort(v.begin(), v.end(), [](const PoseEstimate& a, const PoseEstimate& b) { return a.score > b.score; });
    if (static_cast<int>(v.size()) > cap) v.resize(static_cast<std::size_t>(cap));
  }
  return by;
}

std::string ControlsHtml(const std::vector<int>& obj_ids, const ObjectNames& names, bool estimates) {
  std::ostringstream h;
  h << "<div class=\"controls\"><label>object <select id=\"f-obj\"><option value=\"all\">all</option>";
  for (int id : obj_ids) h << "<option value=\"" << id << "\">" << Html(ObjectLabel(id, names)) << "</option>";
  h << "</select></label><label>visible fraction &ge; <input id=\"f-visib\" type=\"range\" min=\"0\" max=\"1\" "
       "step=\"0.05\" value=\"0\"> <span id=\"f-visib-v\">0.00</span></label>";
  for (auto [layer, label] : std::vector<std::pair<const char*, const char*>>{
           {"masks", "masks"}, {"boxes", "boxes"}, {"axes", "3D boxes / axes"}, {"sil", "silhouettes"}}) {
    h << "<label><input type=\"checkbox\" data-layer=\"" << layer << "\" checked> " << label << "</label>";
  }
  if (estimates) h << "<label><input type=\"checkbox\" data-layer=\"est\" checked> estimates</label>";
  h << "<span><span id=\"n-shown\"></span> images shown</span></div>\n";
  return h.str();
}

}  // namespace

bool DatasetViewOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (out_file.empty()) return fail("out_file: empty (the HTML file to write)");
  if (split.empty()) return fail("split: empty");
  if (max_images < 1 || max_images > 500) return fail("max_images: " + std::to_string(max_images) + " not in [1, 500]");
  if (max_estimates < 1 || max_estimates > 1000) {
    return fail("max_estimates: " + std::to_string(max_estimates) + " not in [1, 1000]");
  }
  if (scene_id < -1) return fail("scene_id: " + std::to_string(scene_id) + " (>= 0, or -1 for every scene)");
  return true;
}

DatasetViewSummary WriteDatasetView(const fs::path& dataset_dir, const DatasetViewOptions& options) {
  std::string err;
  if (!options.IsValid(&err)) throw std::invalid_argument(err);
  const VegaScripts scripts = FindVegaScripts(options.npm_dir);
  const BopReader reader(dataset_dir);
  ViewInput in;
  in.reader = &reader;
  in.options = options;
  in.info = reader.ModelsInfo();
  // A bench's DIR/dataset has no run identity of its own; DIR/bench.json says it is the testbed's.
  in.names = LibraryObjectNames(dataset_dir, fs::exists(fs::absolute(dataset_dir).lexically_normal().parent_path() / "bench.json"));
  in.estimates = EstimatesByImage(options.results_file, options.max_estimates);

  DatasetViewSummary summary;
  std::map<int, BopScene> scenes;
  const std::vector<ImageKey> chosen = ChooseImages(reader, options, &scenes, &summary.images_total);
  std::set<int> objs;
  for (const ImageKey& k : chosen) {
    for (const BopGt& gt : scenes.at(k.first).images.at(k.second).gts) objs.insert(gt.obj_id);
  }
  summary.obj_ids.assign(objs.begin(), objs.end());

  std::ostringstream frames;
  ojson visib_values = ojson::array();
  for (const ImageKey& k : chosen) frames << FrameHtml(in, scenes.at(k.first), k, &summary, &visib_values);
  summary.images_shown = static_cast<int>(chosen.size());

  Chart chart{"visib", "Visible fraction per object", BaseSpec("Visible fraction of the shown instances", visib_values)};
  chart.spec["mark"] = {{"type", "bar"}, {"tooltip", true}};
  chart.spec["encoding"] = {
      {"x", {{"field", "visib_fract"}, {"type", "quantitative"}, {"bin", {{"step", 0.1}}}, {"title", "visib_fract"}}},
      {"y", {{"aggregate", "count"}, {"type", "quantitative"}, {"title", "instances"}}},
      {"color", {{"field", "object"}, {"type", "nominal"}, {"title", "object"}}}};

  const std::string title = "dataset " + fs::absolute(dataset_dir).lexically_normal().filename().string();
  std::ostringstream h;
  h << PageHead(title, scripts) << "<style>" << kViewCss << "</style>\n</head>\n<body data-images=\""
    << summary.images_shown << "\">\n<h1>" << Html(title) << "</h1>\n<p class=\"sub\">"
    << Html(fs::absolute(dataset_dir).lexically_normal().string()) << ", split " << Html(options.split) << ": "
    << summary.images_shown << " of " << summary.images_total << " images, " << summary.instances_shown
    << " instances";
  if (!options.results_file.empty()) {
    h << "; estimates from " << Html(options.results_file.string()) << " (" << summary.estimates_shown << " drawn)";
  }
  h << "</p>\n" << ControlsHtml(summary.obj_ids, in.names, !options.results_file.empty());
  h << ChartsHtml({chart}) << frames.str();
  h << "<script>" << kViewScript << "</script>\n<script>" << EmbedScript() << "</script>\n</body>\n</html>\n";
  if (!options.out_file.parent_path().empty()) fs::create_directories(options.out_file.parent_path());
  WriteText(options.out_file, h.str());
  summary.html = options.out_file;
  return summary;
}

}  // namespace testbed
