// HTML report of a run folder (see report.h).
#include "eval/report.h"

#include "eval/report_html.h"
#include "eval/bop_scoring.h"
#include "eval/score_registry.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <stdexcept>

#include "models/model_io.h"
#include "models/model_library.h"
#include "sim/bop_dataset.h"

namespace testbed {
namespace {

using ojson = nlohmann::ordered_json;  // keeps the files' key order (breakdown bins)
namespace fs = std::filesystem;
using namespace report_html;  // NOLINT: the page pieces shared with the other report pages

// CHECKOUT/third_party/npm, where tools/install_deps.sh puts the npm packages. An absolute
// path from CMake: __FILE__ is relative under ccache's base_dir (tools/build.sh sets it), so a
// path built from it only resolved from the build's subfolders.
fs::path CheckoutNpmDir() { return fs::path(TESTBED_CHECKOUT_NPM_DIR); }



ojson ParseObjectFile(const fs::path& file) {
  ojson j;
  try {
    j = ojson::parse(ReadText(file));
  } catch (const ojson::parse_error& e) {
    throw std::runtime_error(file.string() + ": not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw std::runtime_error(file.string() + ": expected a JSON object at the top");
  return j;
}




std::string Base64(const std::vector<unsigned char>& data) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((data.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < data.size(); i += 3) {
    const unsigned v = (data[i] << 16) | (data[i + 1] << 8) | data[i + 2];
    out += k[(v >> 18) & 63];
    out += k[(v >> 12) & 63];
    out += k[(v >> 6) & 63];
    out += k[v & 63];
  }
  if (i + 1 == data.size()) {
    const unsigned v = data[i] << 16;
    out += k[(v >> 18) & 63];
    out += k[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == data.size()) {
    const unsigned v = (data[i] << 16) | (data[i + 1] << 8);
    out += k[(v >> 18) & 63];
    out += k[(v >> 12) & 63];
    out += k[(v >> 6) & 63];
    out += '=';
  }
  return out;
}


// Headline order (the score registry's): also the order of columns in tables and of
// measures in breakdown plots.
std::string LabelOf(const std::string& key) { return ScoreLabel(key); }

std::string FormatMeasure(const std::string& key, double v) {
  const ScoreInfo* info = FindScore(key);
  const bool count = info ? info->count : key == "targets" || key == "gts";
  const bool seconds = info ? std::string(info->unit) == "s" : key.find("time") != std::string::npos;
  if (count) return Num(v, 0);
  if (seconds) return v < 1 ? Num(v * 1000, 1) + " ms" : Num(v, 2) + " s";
  return Num(v, 3);
}

// Numeric keys of a breakdown's entries, in headline order then first-seen order.
std::vector<std::string> NumericKeys(const ojson& groups) {
  std::vector<std::string> seen;
  for (const auto& kv : groups.items()) {
    if (!kv.value().is_object()) continue;
    for (const auto& f : kv.value().items()) {
      if (f.value().is_number() && std::find(seen.begin(), seen.end(), f.key()) == seen.end()) {
        seen.push_back(f.key());
      }
    }
  }
  std::vector<std::string> out;
  for (const std::string& k : HeadlineScoreKeys()) {
    if (std::find(seen.begin(), seen.end(), k) != seen.end()) out.push_back(k);
  }
  for (const std::string& k : seen) {
    if (std::find(out.begin(), out.end(), k) == out.end()) out.push_back(k);
  }
  return out;
}




// Line over breakdown bins: one line per rate measure.
using ObjectNames = std::map<int, std::string>;
ObjectNames ObjectNamesOf(const fs::path& dataset_dir, const ojson& bench) {
  return LibraryObjectNames(dataset_dir, bench.contains("preset"));
}

// A breakdown's bins as (key, label), in display order: the file's order, except that
// the "object" group sorts by obj_id as a number (1, 2, 10, not 1, 10, 2) and its labels
// carry the model name when known ("3 drill").
std::vector<std::pair<std::string, std::string>> BinsOf(const ojson& g, const std::string& group,
                                                        const ObjectNames& names) {
  std::vector<std::pair<std::string, std::string>> bins;
  for (const auto& kv : g.items()) bins.emplace_back(kv.key(), kv.key());
  if (group != "object") return bins;
  auto id_of = [](const std::string& k) {
    char* end = nullptr;
    const long v = std::strtol(k.c_str(), &end, 10);
    return (end && *end == '\0' && !k.empty()) ? v : std::numeric_limits<long>::max();
  };
  std::stable_sort(bins.begin(), bins.end(), [&](const auto& a, const auto& b) {
    return id_of(a.first) < id_of(b.first);
  });
  for (auto& [key, label] : bins) {
    const long id = id_of(key);
    auto it = id <= std::numeric_limits<int>::max() ? names.find(static_cast<int>(id)) : names.end();
    if (it != names.end()) label = key + " " + it->second;
  }
  return bins;
}

std::optional<Chart> BreakdownChart(const ojson& scores, const std::string& group, const std::string& id,
                                    const std::string& title, const std::string& x_title,
                                    const ObjectNames& names = {}) {
  auto b = scores.find("breakdowns");
  if (b == scores.end() || !b->is_object()) return std::nullopt;
  auto g = b->find(group);
  if (g == b->end() || !g->is_object() || g->empty()) return std::nullopt;
  std::vector<std::string> keys;
  const std::vector<std::string> numeric = NumericKeys(*g);
  for (const std::string& k : BinPlotScoreKeys()) {
    if (std::find(numeric.begin(), numeric.end(), k) != numeric.end()) keys.push_back(k);
  }
  if (keys.empty()) return std::nullopt;
  ojson values = ojson::array();
  ojson order = ojson::array();
  for (const auto& [key, label] : BinsOf(*g, group, names)) {
    order.push_back(label);
    const ojson& bin = (*g)[key];
    if (!bin.is_object()) continue;
    for (const std::string& k : keys) {
      auto v = bin.find(k);
      if (v == bin.end() || !v->is_number()) continue;
      ojson row{{"bin", label}, {"measure", LabelOf(k)}, {"value", v->get<double>()}};
      for (const char* n : {"targets", "images", "gts"}) {
        auto c = bin.find(n);
        if (c != bin.end() && c->is_number()) row[n] = c->get<double>();
      }
      values.push_back(row);
    }
  }
  Chart c{id, title, BaseSpec(title, values)};
  c.spec["mark"] = {{"type", "line"}, {"point", true}, {"tooltip", true}};
  ojson x = Axis("bin", "ordinal", x_title);
  x["sort"] = order;
  x["axis"] = {{"labelAngle", group == "object" && !names.empty() ? -40 : 0}};
  c.spec["encoding"] = {{"x", x},
                        {"y", {{"field", "value"}, {"type", "quantitative"}, {"title", "rate"},
                               {"scale", {{"domain", {0, 1}}}}}},
                        {"color", Axis("measure", "nominal", "measure")}};
  return c;
}

std::optional<Chart> CurveChart(const ojson& scores, const std::string& key, const std::string& x,
                                const std::string& y, const std::string& id, const std::string& title,
                                const std::string& x_title, const std::string& y_title, bool symlog_x) {
  auto it = scores.find(key);
  if (it == scores.end() || !it->is_array() || it->empty()) return std::nullopt;
  ojson values = ojson::array();
  for (const ojson& p : *it) {
    if (!p.is_object()) continue;
    auto px = p.find(x), py = p.find(y);
    if (px == p.end() || py == p.end() || !px->is_number() || !py->is_number()) continue;
    ojson row{{x, px->get<double>()}, {y, py->get<double>()}};
    auto t = p.find("threshold");
    if (t != p.end() && t->is_number()) row["threshold"] = t->get<double>();
    values.push_back(row);
  }
  if (values.empty()) return std::nullopt;
  Chart c{id, title, BaseSpec(title, values)};
  c.spec["mark"] = {{"type", "line"}, {"point", true}, {"tooltip", true}, {"interpolate", "linear"}};
  ojson xe = Axis(x, "quantitative", x_title);
  if (symlog_x) xe["scale"] = {{"type", "symlog"}};
  c.spec["encoding"] = {{"x", xe},
                        {"y", {{"field", y}, {"type", "quantitative"}, {"title", y_title},
                               {"scale", {{"domain", {0, 1}}}}}},
                        {"order", {{"field", x}, {"type", "quantitative"}}}};
  return c;
}

struct ImageTime {
  int scene_id = -1, im_id = -1;  // -1 when only the order is known
  double time_s = 0;
};

std::string RunTitle(const ojson& bench, const fs::path& run_dir) {
  std::string det, preset;
  if (auto it = bench.find("detector"); it != bench.end() && it->is_string()) det = it->get<std::string>();
  if (auto it = bench.find("preset"); it != bench.end() && it->is_string()) preset = it->get<std::string>();
  if (!det.empty() && !preset.empty()) return det + " on " + preset;
  if (!det.empty()) return det;
  return fs::absolute(run_dir).lexically_normal().filename().string();
}

std::string CellOf(const ojson& v) {
  if (v.is_string()) return Html(v.get<std::string>());
  if ((v.is_array() || v.is_object()) && v.empty()) return "none";
  if (v.is_number_float()) return Num(v.get<double>(), 4);
  if (v.is_array() && !v.empty() && v[0].is_number()) {
    return "list of " + std::to_string(v.size()) + " numbers";
  }
  if (v.is_array() && v.size() > 6) {  // e.g. image ids: a count and the first few, compactly
    std::string head;
    for (std::size_t i = 0; i < 3; ++i) head += (i ? ", " : "") + v[i].dump();
    return "list of " + std::to_string(v.size()) + ": " + Html(head) + ", ...";
  }
  if (v.is_object() || v.is_array()) return "<pre>" + Html(v.dump(2)) + "</pre>";
  return Html(v.dump());
}



}  // namespace

bool ReportOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (overlay_images < 0 || overlay_images > 100) {
    return fail("ReportOptions.overlay_images = " + std::to_string(overlay_images) + ": must be in [0, 100]");
  }
  if (max_estimates_drawn < 0) {
    return fail("ReportOptions.max_estimates_drawn = " + std::to_string(max_estimates_drawn) + ": must be >= 0");
  }
  if (split.empty()) return fail("ReportOptions.split is empty");
  return true;
}

VegaScripts FindVegaScripts(const fs::path& npm_dir) {
  fs::path root = npm_dir;
  if (root.empty()) {
    const char* env = std::getenv("TESTBED_NPM_DIR");
    root = env && *env ? fs::path(env) : CheckoutNpmDir();
  }
  const fs::path modules = root.filename() == "node_modules" ? root : root / "node_modules";
  VegaScripts s{modules / "vega" / "build" / "vega.min.js", modules / "vega-lite" / "build" / "vega-lite.min.js",
                modules / "vega-embed" / "build" / "vega-embed.min.js"};
  for (const fs::path& p : {s.vega, s.vega_lite, s.vega_embed}) {
    if (!fs::is_regular_file(p)) {
      throw std::runtime_error(p.string() + ": missing (the report inlines Vega-Lite; run tools/install_deps.sh, "
                               "or set TESTBED_NPM_DIR to a node_modules folder holding vega, vega-lite, vega-embed)");
    }
  }
  return s;
}

cv::Mat DrawPoseOverlay(const cv::Mat& bgr, const Eigen::Matrix3d& K, const std::vector<OverlayPose>& gts,
                        const std::vector<OverlayPose>& estimates, ObjectDepthRenderer& renderer) {
  CV_Assert(bgr.type() == CV_8UC3);
  cv::Mat out = bgr.clone();
  auto draw = [&](const std::vector<OverlayPose>& poses, const cv::Scalar& color, int thickness, bool label_below) {
    for (const OverlayPose& p : poses) {
      if (p.cam_from_obj.translation().z() <= 0) continue;  // behind the camera
      DepthRenderRequest req;
      req.obj_id = p.obj_id;
      req.cam_from_obj = p.cam_from_obj;
      req.K = K;
      req.width = bgr.cols;
      req.height = bgr.rows;
      req.roi = cv::Rect(0, 0, bgr.cols, bgr.rows);
      const cv::Mat depth = renderer.Render(req);
      cv::Mat mask = depth > 0;
      std::vector<std::vector<cv::Point>> contours;
      cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
      if (contours.empty()) continue;
      cv::drawContours(out, contours, -1, color, thickness, cv::LINE_AA);
      if (!p.label.empty()) {
        const cv::Rect box = cv::boundingRect(mask);
        const cv::Point at(std::max(2, box.x), label_below ? std::min(out.rows - 4, box.y + box.height + 14)
                                                           : std::max(12, box.y - 4));
        cv::putText(out, p.label, at, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
        cv::putText(out, p.label, at, cv::FONT_HERSHEY_SIMPLEX, 0.45, color, 1, cv::LINE_AA);
      }
    }
  };
  draw(gts, cv::Scalar(60, 220, 60), 2, true);          // green
  draw(estimates, cv::Scalar(0, 90, 255), 2, false);    // orange-red (BGR)
  return out;
}

namespace {


double NumberOr(const ojson& j, const std::string& key, double def) {
  auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : def;
}

// A sweep.json (written by `testbed sweep`) with its break rule.
struct SweepInput {
  fs::path file;
  ojson sweep;
  ojson axes, points, breaks, brk;
  std::string break_axis, score, rule;
  double level = 0.5;
};

SweepInput ReadSweep(const fs::path& sweep_file) {
  SweepInput in;
  in.file = sweep_file;
  in.sweep = ParseObjectFile(sweep_file);
  auto need_array = [&](const char* key) -> const ojson& {
    auto it = in.sweep.find(key);
    if (it == in.sweep.end() || !it->is_array()) {
      throw std::runtime_error(sweep_file.string() + ": field " + key + ": expected a list");
    }
    return *it;
  };
  in.axes = need_array("axes");
  in.points = need_array("points");
  in.breaks = need_array("breaking_points");
  if (in.axes.empty()) throw std::runtime_error(sweep_file.string() + ": field axes: empty");
  in.brk = in.sweep.value("break", ojson::object());
  in.break_axis = in.brk.value("axis", in.axes[0].value("key", std::string()));
  in.score = in.brk.value("score", std::string("recall"));
  in.level = NumberOr(in.brk, "level", 0.5);
  in.rule = in.brk.value("rule", in.score);
  return in;
}

// "series" of a point: the other axes' values.
std::string SeriesOf(const SweepInput& in, const ojson& knobs) {
  std::string s;
  for (const ojson& a : in.axes) {
    const std::string k = a.value("key", std::string());
    if (k == in.break_axis) continue;
    auto v = knobs.find(k);
    s += (s.empty() ? "" : ", ") + k + "=" + (v != knobs.end() && v->is_number() ? Num(v->get<double>(), 4) : "?");
  }
  return s.empty() ? std::string("all") : s;
}

// Rows of the sweep's charts: one per (point, measure).
struct SweepRows {
  ojson break_rows = ojson::array(), score_rows = ojson::array(), time_rows = ojson::array(),
        measured_rows = ojson::array(), break_marks = ojson::array();
  std::vector<std::string> rate_keys;
};

void AddPointRows(const SweepInput& in, const ojson& p, SweepRows* rows) {
  const ojson knobs = p.value("knobs", ojson::object());
  const ojson scores = p.value("scores", ojson::object());
  if (!knobs.contains(in.break_axis) || !knobs[in.break_axis].is_number()) {
    throw std::runtime_error(in.file.string() + ": point " + p.value("dir", std::string("?")) +
                             ": knobs has no number for " + in.break_axis);
  }
  const double x = knobs[in.break_axis].get<double>();
  const std::string series = SeriesOf(in, knobs);
  if (scores.contains(in.score) && scores[in.score].is_number()) {
    ojson r{{"knob", x}, {"value", scores[in.score].get<double>()}, {"series", series}, {"point", p.value("dir", "")}};
    if (in.score == "recall" && p.contains("ci") && p["ci"].contains("recall")) {
      r["lo"] = NumberOr(p["ci"]["recall"], "lo", 0);
      r["hi"] = NumberOr(p["ci"]["recall"], "hi", 0);
    }
    rows->break_rows.push_back(r);
  }
  for (const std::string& k : BinPlotScoreKeys()) {
    if (!scores.contains(k) || !scores[k].is_number()) continue;
    if (std::find(rows->rate_keys.begin(), rows->rate_keys.end(), k) == rows->rate_keys.end()) {
      rows->rate_keys.push_back(k);
    }
    rows->score_rows.push_back({{"knob", x}, {"value", scores[k].get<double>()}, {"measure", LabelOf(k)},
                                {"series", series}});
  }
  if (scores.contains("time_per_image_s") && scores["time_per_image_s"].is_number()) {
    rows->time_rows.push_back({{"knob", x}, {"time_ms", scores["time_per_image_s"].get<double>() * 1000},
                               {"series", series}});
  }
  if (auto mk = p.find("measured_knobs"); mk != p.end() && mk->is_object()) {
    for (const auto& kv : mk->items()) {
      if (!knobs.contains(kv.key()) || !knobs[kv.key()].is_number()) continue;
      rows->measured_rows.push_back({{"requested", knobs[kv.key()].get<double>()},
                                     {"measured", NumberOr(kv.value(), "value", 0)},
                                     {"knob", kv.key() + " (" + kv.value().value("stat", std::string()) + ")"}});
    }
  }
}

SweepRows CollectSweepRows(const SweepInput& in) {
  SweepRows rows;
  for (const ojson& p : in.points) AddPointRows(in, p, &rows);
  for (const ojson& b : in.breaks) {
    if (!b.value("found", false) || !b.contains("knob")) continue;
    const std::string series = SeriesOf(in, b.value("at", ojson::object()));
    rows.break_marks.push_back({{"knob", b["knob"].get<double>()}, {"series", series},
                                {"label", "breaks at " + Num(b["knob"].get<double>(), 4)}});
  }
  return rows;
}

// The break score over the break axis, with its CI (recall), level and breaking points.
Chart SweepBreakChart(const SweepInput& in, const SweepRows& rows, const ojson& x_enc, const ojson& color) {
  const std::string title = LabelOf(in.score) + " vs " + in.break_axis +
                            (in.score == "recall" ? " (95 % CI, per-scene bootstrap)" : "");
  Chart c{"sweep_break", title, BaseSpec(title, rows.break_rows)};
  ojson layers = ojson::array();
  if (in.score == "recall") {
    layers.push_back({{"mark", {{"type", "area"}, {"opacity", 0.25}}},
                      {"encoding", {{"x", x_enc}, {"y", {{"field", "lo"}, {"type", "quantitative"}}},
                                    {"y2", {{"field", "hi"}}}, {"color", color}}}});
  }
  ojson y{{"field", "value"}, {"type", "quantitative"}, {"title", LabelOf(in.score)}};
  if (const ScoreInfo* info = FindScore(in.score); !info || info->rate) y["scale"] = {{"domain", {0, 1}}};
  layers.push_back({{"mark", {{"type", "line"}, {"point", true}, {"tooltip", true}}},
                    {"encoding", {{"x", x_enc}, {"y", y}, {"color", color}}}});
  layers.push_back({{"data", {{"values", ojson::array({ojson{{"level", in.level}, {"rule", in.rule}}})}}},
                    {"mark", {{"type", "rule"}, {"strokeDash", {4, 4}}, {"color", "gray"}}},
                    {"encoding", {{"y", {{"field", "level"}, {"type", "quantitative"}}}}}});
  if (!rows.break_marks.empty()) {
    layers.push_back({{"data", {{"values", rows.break_marks}}},
                      {"mark", {{"type", "rule"}, {"color", "#d62728"}, {"strokeWidth", 2}}},
                      {"encoding", {{"x", {{"field", "knob"}, {"type", "quantitative"}}}}}});
    layers.push_back({{"data", {{"values", rows.break_marks}}},
                      {"mark", {{"type", "text"}, {"align", "left"}, {"dx", 4}, {"color", "#d62728"}}},
                      {"encoding", {{"x", {{"field", "knob"}, {"type", "quantitative"}}},
                                    {"y", {{"value", 12}}}, {"text", {{"field", "label"}}}}}});
  }
  c.spec["layer"] = layers;
  return c;
}

std::vector<Chart> SweepCharts(const SweepInput& in, const SweepRows& rows, ReportSummary* summary) {
  std::vector<Chart> charts;
  const std::string& axis = in.break_axis;
  const ojson x_enc = Axis("knob", "quantitative", axis);
  const ojson color = Axis("series", "nominal", "other knobs");
  if (!rows.break_rows.empty()) charts.push_back(SweepBreakChart(in, rows, x_enc, color));
  if (!rows.score_rows.empty()) {
    Chart c{"sweep_scores", "Scores vs " + axis, BaseSpec("Scores vs " + axis, rows.score_rows)};
    c.spec["mark"] = {{"type", "line"}, {"point", true}, {"tooltip", true}};
    c.spec["encoding"] = {{"x", x_enc},
                          {"y", {{"field", "value"}, {"type", "quantitative"}, {"title", "rate"},
                                 {"scale", {{"domain", {0, 1}}}}}},
                          {"color", Axis("measure", "nominal", "measure")},
                          {"strokeDash", color}};
    charts.push_back(c);
  }
  if (!rows.time_rows.empty()) {
    Chart c{"sweep_time", "Time per image (median) vs " + axis,
            BaseSpec("Time per image (median) vs " + axis, rows.time_rows)};
    c.spec["mark"] = {{"type", "line"}, {"point", true}, {"tooltip", true}};
    c.spec["encoding"] = {{"x", x_enc}, {"y", Axis("time_ms", "quantitative", "time per image (ms)")},
                          {"color", color}};
    charts.push_back(c);
  } else {
    summary->notes.push_back("no per-image times in the points' scores");
  }
  if (!rows.measured_rows.empty()) {
    Chart c{"sweep_measured", "Measured vs requested knob", BaseSpec("Measured vs requested knob", rows.measured_rows)};
    c.spec["mark"] = {{"type", "line"}, {"point", true}, {"tooltip", true}};
    c.spec["encoding"] = {{"x", Axis("requested", "quantitative", "requested value")},
                          {"y", Axis("measured", "quantitative", "measured (scene statistics)")},
                          {"color", Axis("knob", "nominal", "knob")}};
    charts.push_back(c);
  }
  for (const Chart& c : charts) summary->plots.push_back(c.id);
  return charts;
}

// Cards of the breaking points, then the sweep's own fields.
std::string SweepBreaksAndInfoHtml(const SweepInput& in) {
  std::ostringstream h;
  h << "<h2>Breaking point</h2>\n<div class=\"cards\" id=\"headline\">\n";
  for (const ojson& b : in.breaks) {
    std::string at;
    const ojson at_knobs = b.value("at", ojson::object());
    for (const auto& kv : at_knobs.items()) {
      at += " " + kv.key() + "=" + (kv.value().is_number() ? Num(kv.value().get<double>(), 4) : kv.value().dump());
    }
    h << "<div class=\"card\" data-key=\"breaking_point\"><div class=\"v\">"
      << (b.value("found", false) ? Num(b["knob"].get<double>(), 4) : std::string("not reached"))
      << "</div><div class=\"k\">" << Html(b.value("axis", std::string())) << " where " << Html(in.rule) << Html(at)
      << (b.value("at_first_point", false) ? " (already at the first point)" : "") << "</div></div>\n";
  }
  h << "</div>\n<p>" << Html(in.brk.value("semantics", std::string())) << "</p>\n";
  h << "<h2>Sweep</h2>\n<table class=\"info\" id=\"run-info\">\n";
  for (const char* k : {"preset", "detector", "detector_description", "params", "sensor", "seed", "scenes", "axes",
                        "points_total", "points_done", "timing", "note"}) {
    auto it = in.sweep.find(k);
    if (it == in.sweep.end()) continue;
    h << "<tr><th>" << k << "</th><td>" << CellOf(*it) << "</td></tr>\n";
  }
  h << "</table>\n";
  return h.str();
}

std::string SweepPointRowHtml(const SweepInput& in, const ojson& p, const std::vector<std::string>& rate_keys) {
  std::ostringstream h;
  const ojson knobs = p.value("knobs", ojson::object());
  const ojson scores = p.value("scores", ojson::object());
  h << "<tr><td>" << Html(p.value("dir", std::string())) << "</td>";
  for (const ojson& a : in.axes) {
    const std::string k = a.value("key", std::string());
    h << "<td class=\"n\">" << (knobs.contains(k) && knobs[k].is_number() ? Num(knobs[k].get<double>(), 4) : "")
      << "</td>";
  }
  std::string measured;
  const ojson measured_knobs = p.value("measured_knobs", ojson::object());
  for (const auto& kv : measured_knobs.items()) {
    measured += kv.value().value("stat", std::string()) + " " + Num(NumberOr(kv.value(), "value", 0), 3) + " ";
  }
  h << "<td>" << Html(measured) << "</td>";
  for (const std::string& k : rate_keys) {
    h << "<td class=\"n\">" << (scores.contains(k) ? FormatMeasure(k, scores[k].get<double>()) : "") << "</td>";
  }
  std::string ci;
  if (p.contains("ci") && p["ci"].contains("recall")) {
    ci = "[" + Num(NumberOr(p["ci"]["recall"], "lo", 0)) + ", " + Num(NumberOr(p["ci"]["recall"], "hi", 0)) + "]";
  }
  h << "<td class=\"n\">" << ci << "</td><td class=\"n\">"
    << (scores.contains("time_per_image_s") ? FormatMeasure("time_per_image_s", scores["time_per_image_s"].get<double>())
                                            : "")
    << "</td></tr>\n";
  return h.str();
}

std::string SweepPointsHtml(const SweepInput& in, const std::vector<std::string>& rate_keys) {
  std::ostringstream h;
  h << "<h2>Grid points</h2>\n<table id=\"points\">\n<tr><th>point</th>";
  for (const ojson& a : in.axes) h << "<th>" << Html(a.value("key", std::string())) << "</th>";
  h << "<th>measured</th>";
  for (const std::string& k : rate_keys) h << "<th>" << Html(LabelOf(k)) << "</th>";
  h << "<th>recall 95 % CI</th><th>time / image</th></tr>\n";
  for (const ojson& p : in.points) h << SweepPointRowHtml(in, p, rate_keys);
  h << "</table>\n<p>Each point is a bench run folder: <code>testbed report DIR/points/PPPP</code> gives its "
       "full report (breakdowns, overlays).</p>\n";
  return h.str();
}

// The sweep page (RUN/sweep.json, written by `testbed sweep`).
ReportSummary WriteSweepReport(const fs::path& run_dir, const ReportOptions& options) {
  const fs::path sweep_file = run_dir / "sweep.json";
  const VegaScripts scripts = FindVegaScripts(options.npm_dir);
  const SweepInput in = ReadSweep(sweep_file);
  ReportSummary summary;
  const fs::path out_dir = options.out_dir.empty() ? run_dir / "report" : options.out_dir;
  fs::create_directories(out_dir);
  const SweepRows rows = CollectSweepRows(in);
  const std::vector<Chart> charts = SweepCharts(in, rows, &summary);

  std::ostringstream h;
  const std::string detector = in.sweep.value("detector", std::string());
  std::string title = "sweep: " + detector + " on " + in.sweep.value("preset", std::string());
  h << PageHead(title, scripts);
  h << "</head>\n<body data-plots=\"" << charts.size() << "\" data-overlays=\"0\" data-kind=\"sweep\">\n";
  h << "<h1>" << Html(title) << "</h1>\n<p class=\"sub\">" << Html(fs::absolute(run_dir).lexically_normal().string())
    << "</p>\n";
  if (detector == "gt-perturbed") h << ReferenceNote("its curves check the scoring and the noise model");
  if (!in.sweep.value("complete", true)) {
    h << "<div class=\"note\" id=\"incomplete-note\">Incomplete sweep: " << in.sweep.value("points_done", 0) << " of "
      << in.sweep.value("points_total", 0) << " grid points finished (rerun the same command to go on).</div>\n";
  }
  h << SweepBreaksAndInfoHtml(in);
  h << "<h2>Plots</h2>\n" << ChartsHtml(charts);
  h << SweepPointsHtml(in, rows.rate_keys);
  h << NotesHtml(summary.notes);
  h << "<script>" << EmbedScript() << "</script>\n</body>\n</html>\n";
  summary.index_html = out_dir / "index.html";
  WriteText(summary.index_html, h.str());
  return summary;
}

}  // namespace

namespace {

// The dataset of a run: options.dataset_dir, else bench.json's "dataset" (relative to the
// run folder), else RUN/dataset.
fs::path RunDatasetDir(const fs::path& run_dir, const ojson& bench, const fs::path& bench_file,
                       const ReportOptions& options) {
  if (!options.dataset_dir.empty()) return options.dataset_dir;
  auto it = bench.find("dataset");
  if (it == bench.end()) return run_dir / "dataset";
  if (!it->is_string()) {
    throw std::runtime_error(bench_file.string() + ": field dataset: expected a string (path), got " + it->dump());
  }
  const fs::path d(it->get<std::string>());
  return d.is_absolute() ? d : run_dir / d;
}

// Per-image times: bench.json's list, else one time per image of the results.
std::vector<ImageTime> RunImageTimes(const ojson& bench, const fs::path& bench_file,
                                     const std::vector<PoseEstimate>& estimates) {
  std::vector<ImageTime> times;
  if (auto it = bench.find("time_per_image_s"); it != bench.end() && it->is_array()) {
    for (std::size_t i = 0; i < it->size(); ++i) {
      const ojson& v = (*it)[i];
      if (v.is_number()) {
        times.push_back({-1, -1, v.get<double>()});
      } else if (v.is_object() && v.contains("time_s") && v["time_s"].is_number()) {
        ImageTime t;
        t.time_s = v["time_s"].get<double>();
        if (v.contains("scene_id") && v["scene_id"].is_number_integer()) t.scene_id = v["scene_id"].get<int>();
        if (v.contains("im_id") && v["im_id"].is_number_integer()) t.im_id = v["im_id"].get<int>();
        times.push_back(t);
      } else {
        throw std::runtime_error(bench_file.string() + ": /time_per_image_s/" + std::to_string(i) +
                                 ": must be a number (seconds), got " + v.dump());
      }
    }
  }
  if (times.empty() && !estimates.empty()) {
    std::map<std::pair<int, int>, double> per_image;
    for (const PoseEstimate& e : estimates) {
      if (e.time_s >= 0) per_image[{e.scene_id, e.im_id}] = e.time_s;
    }
    for (const auto& [key, t] : per_image) times.push_back({key.first, key.second, t});
  }
  return times;
}

// Histogram and line of the per-image times.
void AddTimeCharts(const std::vector<ImageTime>& times, std::vector<Chart>* charts) {
  // Milliseconds unless the median image takes a second or more; the axis says which.
  std::vector<double> sorted;
  for (const ImageTime& t : times) sorted.push_back(t.time_s);
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const bool in_s = sorted[sorted.size() / 2] >= 1.0;
  const std::string field = in_s ? "time_s" : "time_ms", unit = in_s ? "s" : "ms";
  ojson values = ojson::array();
  for (std::size_t i = 0; i < times.size(); ++i) {
    ojson row{{"image", static_cast<int>(i)}, {field, in_s ? times[i].time_s : times[i].time_s * 1000.0}};
    if (times[i].scene_id >= 0) row["scene_id"] = times[i].scene_id;
    if (times[i].im_id >= 0) row["im_id"] = times[i].im_id;
    values.push_back(row);
  }
  Chart h{"time_hist", "Time per image (histogram)", BaseSpec("Time per image (histogram)", values)};
  h.spec["mark"] = {{"type", "bar"}, {"tooltip", true}};
  h.spec["encoding"] = {{"x", {{"field", field}, {"type", "quantitative"}, {"bin", {{"maxbins", 30}}},
                               {"title", "time per image (" + unit + ")"}}},
                        {"y", {{"aggregate", "count"}, {"type", "quantitative"}, {"title", "images"}}}};
  charts->push_back(h);
  Chart l{"time_line", "Time per image (in image order)", BaseSpec("Time per image (in image order)", values)};
  l.spec["mark"] = {{"type", "line"}, {"point", times.size() <= 200}, {"tooltip", true}};
  l.spec["encoding"] = {{"x", {{"field", "image"}, {"type", "quantitative"}, {"title", "image (order of the run)"},
                               {"axis", {{"tickCount", std::min<int>(10, std::max<int>(1, static_cast<int>(times.size()) - 1))},
                                         {"format", "d"}}}}},
                        {"y", Axis(field, "quantitative", "time (" + unit + ")")}};
  charts->push_back(l);
}

// Curves, breakdowns and times of a run.
std::vector<Chart> RunCharts(const ojson& scores, const std::vector<ImageTime>& times, const ObjectNames& names,
                             ReportSummary* summary) {
  std::vector<Chart> charts;
  if (auto c = CurveChart(scores, "pr_curve", "recall", "precision", "pr", "Precision vs recall", "recall",
                          "precision", false)) {
    charts.push_back(*c);
  }
  if (auto c = CurveChart(scores, "fppi_curve", "fppi", "detection_rate", "fppi",
                          "Detection rate vs false positives per image", "FPPI (symlog)", "detection rate", true)) {
    charts.push_back(*c);
  }
  if (auto c = BreakdownChart(scores, "visibility", "visibility", "Recall vs visibility (occlusion)",
                              "visible fraction of the object")) {
    charts.push_back(*c);
  }
  if (auto c = BreakdownChart(scores, "clutter", "clutter", "Recall vs clutter", "clutter")) charts.push_back(*c);
  if (auto c = BreakdownChart(scores, "distance", "distance", "Recall vs distance", "camera distance")) {
    charts.push_back(*c);
  }
  if (auto c = BreakdownChart(scores, "object", "object", "Recall per object", "object", names)) {
    c->spec["mark"] = {{"type", "bar"}, {"tooltip", true}};
    c->spec["encoding"]["xOffset"] = {{"field", "measure"}};
    charts.push_back(*c);
  }
  if (!times.empty()) {
    AddTimeCharts(times, &charts);
  } else {
    summary->notes.push_back("no per-image times (bench.json time_per_image_s or results.csv time)");
  }
  for (const Chart& c : charts) summary->plots.push_back(c.id);
  return charts;
}

struct OverlayFigure {
  std::string file, caption, base64;
};

using ImageKey = std::pair<int, int>;  // (scene_id, im_id)
using EstimatesByImage = std::map<ImageKey, std::vector<const PoseEstimate*>>;

// Images with estimates, evenly spread over the run.
std::vector<ImageKey> ChooseOverlayImages(const BopReader& reader, const EstimatesByImage& by_image,
                                          const ReportOptions& options) {
  const std::vector<int> scene_ids = reader.Scenes(options.split);
  const std::set<int> scene_set(scene_ids.begin(), scene_ids.end());
  std::vector<ImageKey> candidates;
  for (const auto& kv : by_image) {
    if (scene_set.count(kv.first.first)) candidates.push_back(kv.first);
  }
  std::vector<ImageKey> chosen;
  const int n = std::min<int>(options.overlay_images, static_cast<int>(candidates.size()));
  for (int i = 0; i < n; ++i) chosen.push_back(candidates[static_cast<std::size_t>(i) * candidates.size() / n]);
  return chosen;
}

// The models to outline (those of the estimates and GTs of the chosen images) in a
// library; `missing` gets the ids without a model file.
void LoadOverlayModels(const BopReader& reader, const std::set<int>& needed, ModelLibrary* library,
                       std::set<int>* missing) {
  const std::map<int, ModelInfo> info = needed.empty() ? std::map<int, ModelInfo>{} : reader.ModelsInfo();
  for (int obj_id : needed) {
    const fs::path mp = reader.ModelPath(obj_id);
    auto it = info.find(obj_id);
    if (it == info.end() || !fs::exists(mp)) {
      missing->insert(obj_id);
      continue;
    }
    library->Add(BopDatasetModel(reader, obj_id, it->second, LoadMesh(mp, 0.001)));
  }
}

// Overlays of GT (target objects only) and the top estimates on sampled images.
class OverlayPainter {
 public:
  OverlayPainter(const BopReader& reader, const fs::path& dataset_dir, const fs::path& out_dir,
                 const ReportOptions& options, const std::vector<PoseEstimate>& estimates)
      : reader_(reader), dataset_dir_(dataset_dir), out_dir_(out_dir), options_(options) {
    for (const PoseEstimate& e : estimates) by_image_[{e.scene_id, e.im_id}].push_back(&e);
  }

  std::vector<OverlayFigure> Paint(ReportSummary* summary) {
    const std::vector<ImageKey> chosen = ChooseOverlayImages(reader_, by_image_, options_);
    // Target objects per image (GTs of other objects, e.g. distractors, are not drawn).
    if (fs::exists(reader_.Root() / "test_targets_bop19.json")) {
      for (const BopTarget& t : reader_.Targets()) target_objs_[{t.scene_id, t.im_id}].insert(t.obj_id);
    }
    std::set<int> needed;
    for (const auto& key : chosen) {
      if (!scenes_.count(key.first)) scenes_.emplace(key.first, reader_.LoadScene(options_.split, key.first));
      for (const PoseEstimate* e : by_image_[key]) needed.insert(e->obj_id);
      auto img = scenes_.at(key.first).images.find(key.second);
      if (img != scenes_.at(key.first).images.end()) {
        for (const BopGt& g : img->second.gts) needed.insert(g.obj_id);
      }
    }
    ModelLibrary library;
    LoadOverlayModels(reader_, needed, &library, &missing_);
    for (int id : missing_) {
      summary->notes.push_back("object " + std::to_string(id) + " has no model in " + dataset_dir_.string() +
                               "/models: not outlined");
    }
    ObjectDepthRenderer renderer(library);
    if (!chosen.empty()) fs::create_directories(out_dir_ / "overlays");
    std::vector<OverlayFigure> figures;
    for (const auto& key : chosen) {
      const BopScene& scene = scenes_.at(key.first);
      auto img = scene.images.find(key.second);
      if (img == scene.images.end()) {
        summary->notes.push_back("scene " + std::to_string(key.first) + " has no image " +
                                 std::to_string(key.second) + " (named by the results): skipped");
        continue;
      }
      figures.push_back(PaintImage(key, scene, img->second, renderer, summary));
    }
    return figures;
  }

 private:
  OverlayFigure PaintImage(const ImageKey& key, const BopScene& scene, const BopImage& img,
                           ObjectDepthRenderer& renderer, ReportSummary* summary) {
    const cv::Mat rgb = reader_.LoadRgb(scene, key.second);
    const std::set<int>* targets = target_objs_.count(key) ? &target_objs_.at(key) : nullptr;
    std::vector<OverlayPose> gts, ests;
    for (const BopGt& g : img.gts) {
      if (missing_.count(g.obj_id) || (targets && !targets->count(g.obj_id))) continue;
      gts.push_back({g.obj_id, g.cam_from_obj, std::to_string(g.obj_id)});
    }
    std::vector<const PoseEstimate*> es = by_image_[key];
    std::stable_sort(es.begin(), es.end(),
                     [](const PoseEstimate* a, const PoseEstimate* b) { return a->score > b->score; });
    if (static_cast<int>(es.size()) > options_.max_estimates_drawn) es.resize(options_.max_estimates_drawn);
    for (const PoseEstimate* e : es) {
      if (missing_.count(e->obj_id)) continue;
      ests.push_back({e->obj_id, e->cam_from_obj, std::to_string(e->obj_id) + " " + Num(e->score, 2)});
    }
    const cv::Mat overlay = DrawPoseOverlay(rgb, img.K, gts, ests, renderer);
    char file[64];
    std::snprintf(file, sizeof(file), "%06d_%06d.png", key.first, key.second);
    std::vector<unsigned char> png;
    if (!cv::imencode(".png", overlay, png, {cv::IMWRITE_PNG_COMPRESSION, 3})) {
      throw std::runtime_error((out_dir_ / "overlays" / file).string() + ": PNG encoding failed");
    }
    const fs::path png_path = out_dir_ / "overlays" / file;
    WriteText(png_path, std::string(png.begin(), png.end()));
    summary->overlays.push_back(png_path);
    return {std::string("overlays/") + file,
            "scene " + std::to_string(key.first) + ", image " + std::to_string(key.second) + ": " +
                std::to_string(gts.size()) + " GT, " + std::to_string(ests.size()) + " of " +
                std::to_string(by_image_[key].size()) + " estimates drawn",
            Base64(png)};
  }

  const BopReader& reader_;
  const fs::path dataset_dir_, out_dir_;
  const ReportOptions& options_;
  EstimatesByImage by_image_;
  std::map<ImageKey, std::set<int>> target_objs_;
  std::map<int, BopScene> scenes_;
  std::set<int> missing_;
};

std::vector<OverlayFigure> RunOverlays(const fs::path& dataset_dir, const fs::path& out_dir,
                                       const ReportOptions& options, const std::vector<PoseEstimate>& estimates,
                                       ReportSummary* summary) {
  if (!fs::is_directory(dataset_dir)) {
    summary->notes.push_back("no dataset at " + dataset_dir.string() + ": no overlays");
    return {};
  }
  const BopReader reader(dataset_dir);
  const std::vector<std::string> splits = reader.Splits();
  if (std::find(splits.begin(), splits.end(), options.split) == splits.end()) {
    summary->notes.push_back("dataset " + dataset_dir.string() + " has no split '" + options.split + "': no overlays");
    return {};
  }
  return OverlayPainter(reader, dataset_dir, out_dir, options, estimates).Paint(summary);
}

std::string HeadlineHtml(const ojson& scores) {
  std::ostringstream h;
  h << "<h2>Headline</h2>\n<div class=\"cards\" id=\"headline\">\n";
  int cards = 0;
  for (const ScoreInfo& m : ScoreRegistry()) {
    if (!m.headline) continue;
    auto it = scores.find(m.key);
    if (it == scores.end() || !it->is_number()) continue;
    h << "<div class=\"card\" data-key=\"" << m.key << "\"><div class=\"v\">"
      << FormatMeasure(m.key, it->get<double>()) << "</div><div class=\"k\">" << m.label << "</div></div>\n";
    ++cards;
  }
  if (cards == 0) h << "<p>SCORES.json holds none of the headline measures.</p>\n";
  h << "</div>\n";
  return h.str();
}

// One collapsed section per bulky value (parameters, stage times, statistics, id lists):
// the summary line names it and says how big it is; the JSON opens on a click.
std::string DetailsOf(const std::string& name, const ojson& v) {
  std::string size = v.is_object() ? std::to_string(v.size()) + " keys" : std::to_string(v.size()) + " entries";
  return "<details class=\"raw\" data-key=\"" + Html(name) + "\"><summary>" + Html(name) + " <span class=\"sub\">(" +
         size + ")</span></summary><pre>" + Html(v.dump(2)) + "</pre></details>\n";
}

bool IsBulky(const ojson& v) { return v.is_object() || (v.is_array() && !v.empty()); }

// The run's identity as a short table (scalars), then its files' bulky values collapsed.
std::string RunInfoHtml(const ojson& bench, const ojson& scores) {
  std::ostringstream h, details;
  h << "<h2>Run</h2>\n<table class=\"info\" id=\"run-info\">\n";
  if (bench.empty()) {
    h << "<tr><th>bench.json</th><td>absent (an eval output folder)</td></tr>\n";
  } else {
    for (const auto& kv : bench.items()) {
      if (IsBulky(kv.value())) {
        details << DetailsOf("bench.json " + kv.key(), kv.value());
      } else {
        h << "<tr><th>" << Html(kv.key()) << "</th><td>" << CellOf(kv.value()) << "</td></tr>\n";
      }
    }
  }
  for (const auto& kv : scores.items()) {
    if (kv.key() == "breakdowns" || kv.value().is_number() || kv.value().is_array()) continue;
    if (IsBulky(kv.value())) {
      details << DetailsOf("SCORES.json " + kv.key(), kv.value());
    } else {
      h << "<tr><th>SCORES.json " << Html(kv.key()) << "</th><td>" << CellOf(kv.value()) << "</td></tr>\n";
    }
  }
  std::time_t now = std::time(nullptr);
  char when[32];
  std::strftime(when, sizeof(when), "%Y-%m-%d %H:%M:%S UTC", std::gmtime(&now));
  h << "<tr><th>report written</th><td>" << when << "</td></tr>\n</table>\n";
  const std::string d = details.str();
  if (!d.empty()) h << "<h2>Raw values</h2>\n<div id=\"raw\">\n" << d << "</div>\n";
  return h.str();
}

std::string PerObjectHtml(const ojson& scores, const ObjectNames& names) {
  auto b = scores.find("breakdowns");
  if (b == scores.end() || !b->is_object()) return "";
  auto g = b->find("object");
  if (g == b->end() || !g->is_object() || g->empty()) return "";
  std::ostringstream h;
  const std::vector<std::string> keys = NumericKeys(*g);
  h << "<h2>Per object</h2>\n<table id=\"per-object\">\n<tr><th>object</th>";
  for (const std::string& k : keys) h << "<th>" << Html(LabelOf(k)) << "</th>";
  h << "</tr>\n";
  for (const auto& [key, label] : BinsOf(*g, "object", names)) {
    const ojson& bin = (*g)[key];
    h << "<tr data-obj=\"" << Html(key) << "\"><td>" << Html(label) << "</td>";
    for (const std::string& k : keys) {
      h << "<td class=\"n\">";
      if (bin.is_object()) {
        auto v = bin.find(k);
        if (v != bin.end() && v->is_number()) h << FormatMeasure(k, v->get<double>());
      }
      h << "</td>";
    }
    h << "</tr>\n";
  }
  h << "</table>\n";
  return h.str();
}

std::string OverlaysHtml(const std::vector<OverlayFigure>& figures) {
  std::ostringstream h;
  h << "<h2>Detections against ground truth</h2>\n";
  if (figures.empty()) {
    h << "<p>No overlays.</p>\n";
    return h.str();
  }
  h << "<p class=\"legend\"><span style=\"background:#3cdc3c\">ground truth</span>"
       "<span style=\"background:#ff5a00\">estimates (obj_id score)</span></p>\n<div id=\"overlays\">\n";
  for (const OverlayFigure& f : figures) {
    h << "<figure><img alt=\"" << Html(f.caption) << "\" data-file=\"" << Html(f.file)
      << "\" src=\"data:image/png;base64," << f.base64 << "\"><figcaption>" << Html(f.caption)
      << "</figcaption></figure>\n";
  }
  h << "</div>\n";
  return h.str();
}

}  // namespace

ReportSummary WriteReport(const fs::path& run_dir, const ReportOptions& options) {
  std::string err;
  if (!options.IsValid(&err)) throw std::invalid_argument(err);
  if (!fs::is_directory(run_dir)) throw std::runtime_error(run_dir.string() + ": not a run folder (no such directory)");
  if (fs::exists(run_dir / "sweep.json") && !fs::exists(run_dir / "SCORES.json")) {
    return WriteSweepReport(run_dir, options);
  }
  const fs::path scores_file = run_dir / "SCORES.json";
  if (!fs::exists(scores_file)) {
    throw std::runtime_error(scores_file.string() + ": missing (testbed bench or testbed eval --out writes it)");
  }
  const VegaScripts scripts = FindVegaScripts(options.npm_dir);
  const ojson scores = ParseObjectFile(scores_file);
  const fs::path bench_file = run_dir / "bench.json";
  const ojson bench = fs::exists(bench_file) ? ParseObjectFile(bench_file) : ojson::object();

  ReportSummary summary;
  const fs::path out_dir = options.out_dir.empty() ? run_dir / "report" : options.out_dir;
  fs::create_directories(out_dir);

  const fs::path dataset_dir = RunDatasetDir(run_dir, bench, bench_file, options);
  const fs::path results_file = options.results_file.empty() ? run_dir / "results.csv" : options.results_file;
  std::vector<PoseEstimate> estimates;
  const bool have_results = fs::exists(results_file);
  if (have_results) {
    estimates = ReadPoseResults(results_file);  // ResultsError names file and line
  } else {
    summary.notes.push_back("no results file (" + results_file.string() + "): no overlays");
  }
  const std::vector<ImageTime> times = RunImageTimes(bench, bench_file, estimates);
  const ObjectNames names = ObjectNamesOf(dataset_dir, bench);
  const std::vector<Chart> charts = RunCharts(scores, times, names, &summary);
  std::vector<OverlayFigure> figures;
  if (options.overlay_images > 0 && have_results) {
    figures = RunOverlays(dataset_dir, out_dir, options, estimates, &summary);
  }

  std::ostringstream h;
  const std::string title = RunTitle(bench, run_dir);
  h << PageHead(title, scripts);
  h << "</head>\n<body data-plots=\"" << charts.size() << "\" data-overlays=\"" << figures.size() << "\">\n";
  h << "<h1>" << Html(title) << "</h1>\n<p class=\"sub\">"
    << Html(fs::absolute(run_dir).lexically_normal().string()) << "</p>\n";
  std::string detector;
  if (auto it = bench.find("detector"); it != bench.end() && it->is_string()) detector = it->get<std::string>();
  if (detector == "gt-perturbed") h << ReferenceNote("its scores check the scoring and the noise model");
  // What a reader looks at first (cards, plots, per object, overlays), then the run's
  // identity and its raw values, collapsed.
  h << HeadlineHtml(scores);
  h << "<h2>Plots</h2>\n";
  if (charts.empty()) h << "<p>No curves, breakdowns or times in this run.</p>\n";
  h << ChartsHtml(charts) << PerObjectHtml(scores, names) << OverlaysHtml(figures) << RunInfoHtml(bench, scores)
    << NotesHtml(summary.notes);
  h << "<script>" << EmbedScript() << "</script>\n</body>\n</html>\n";

  summary.index_html = out_dir / "index.html";
  WriteText(summary.index_html, h.str());
  return summary;
}

}  // namespace testbed
