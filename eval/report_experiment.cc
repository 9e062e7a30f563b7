// The experiment page (see report_experiment.h).
#include "eval/report_experiment.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "eval/report_html.h"

namespace testbed {
namespace {

using ojson = nlohmann::ordered_json;
namespace fs = std::filesystem;
using namespace report_html;  // NOLINT

const ojson& Need(const ojson& j, const std::string& key, const fs::path& file, const char* type) {
  auto it = j.find(key);
  if (it == j.end()) throw std::runtime_error(file.string() + ": field " + key + ": missing");
  const bool ok = std::string(type) == "array" ? it->is_array() : (std::string(type) == "object" ? it->is_object() : true);
  if (!ok) throw std::runtime_error(file.string() + ": field " + key + ": expected " + type);
  return *it;
}

}  // namespace

bool IsExperimentDir(const fs::path& dir) { return fs::is_regular_file(dir / "experiment.json"); }

bool IsExperimentFormat(const std::string& f) {
  return f == "percent" || f == "seconds" || f == "millimetres" || f == "count" || f == "number";
}

std::string FormatExperimentValue(const std::string& format, double v) {
  char buf[64];
  if (format == "percent") {
    std::snprintf(buf, sizeof(buf), "%.1f %%", 100 * v);
  } else if (format == "seconds") {
    std::snprintf(buf, sizeof(buf), v < 1 ? "%.3g ms" : "%.2f s", v < 1 ? v * 1000 : v);
  } else if (format == "millimetres") {
    std::snprintf(buf, sizeof(buf), "%.3g mm", v * 1000);
  } else if (format == "count") {
    std::snprintf(buf, sizeof(buf), v == std::floor(v) ? "%.0f" : "%.1f", v);
  } else {
    return Num(v, 3);
  }
  return buf;
}

namespace {

// Title line: the experiment, its paper and section, detector, runs, seed and wall time;
// the description and the paper's claim.
std::string ExperimentHeaderHtml(const ojson& x, const std::string& title, const VegaScripts& scripts) {
  std::ostringstream h;
  h << PageHead(title, scripts) << "</head>\n<body>\n";
  h << "<h1>" << Html(title) << "</h1>\n<p class=\"sub\">experiment <code>" << Html(x.value("name", std::string()))
    << "</code>";
  if (!x.value("paper", std::string()).empty()) {
    h << ", paper " << Html(x.value("paper", std::string())) << " section " << Html(x.value("section", std::string()));
  }
  h << "; detector <code>" << Html(x.value("detector", std::string())) << "</code>, " << x.value("runs", 0)
    << " run(s) per arm (" << Html(x.value("repeat", std::string())) << "), seed " << x.value("seed", 0ull) << ", "
    << Num(x.value("runs_wall_s", x.value("wall_s", 0.0)), 1) << " s of closed-loop runs</p>\n";
  if (!x.value("description", std::string()).empty()) {
    h << "<p id=\"description\">" << Html(x.value("description", std::string())) << "</p>\n";
  }
  if (!x.value("claim", std::string()).empty()) {
    h << "<p class=\"note\" id=\"claim\"><b>The paper reports:</b> " << Html(x.value("claim", std::string()))
      << "</p>\n";
  }
  return h.str();
}

// Table: one row per measure, one column per arm, and the arms' run folders.
std::string ResultsTableHtml(const ojson& columns, const ojson& arms, const fs::path& rel) {
  std::ostringstream h;
  h << "<h2>Results</h2>\n<table id=\"arms\">\n<tr><th>measure</th>";
  for (const ojson& a : arms) {
    h << "<th>" << Html(a.value("label", a.value("id", std::string()))) << "<br><small>" << Html(a.value("preset", std::string()))
      << ", " << a.value("scenes", 0) << " scenes</small></th>";
  }
  h << "</tr>\n";
  for (const ojson& c : columns) {
    const std::string key = c.value("key", std::string()), format = c.value("format", std::string("number"));
    h << "<tr><td>" << Html(c.value("label", key)) << "<br><small><code>" << Html(key) << "</code></small></td>";
    for (const ojson& a : arms) {
      const ojson s = a.value("stats", ojson::object()).value(key, ojson::object());
      h << "<td class=\"n\">";
      if (s.value("n", 0) > 0) {
        h << FormatExperimentValue(format, s.value("mean", 0.0));
        if (s.value("n", 0) > 1) {
          h << " &plusmn; " << FormatExperimentValue(format, s.value("std", 0.0)) << "<br><small>["
            << FormatExperimentValue(format, s.value("min", 0.0)) << ", " << FormatExperimentValue(format, s.value("max", 0.0))
            << "]</small>";
        }
      } else {
        h << "n/a";
      }
      h << "</td>";
    }
    h << "</tr>\n";
  }
  h << "<tr><td>run folders</td>";
  for (const ojson& a : arms) {
    h << "<td>";
    for (const ojson& r : a.value("runs", ojson::array())) {
      const std::string d = r.value("dir", std::string());
      h << "<a href=\"" << Html((rel / d / "report" / "index.html").generic_string()) << "\">" << r.value("run", 0)
        << "</a> ";
    }
    h << "</td>";
  }
  h << "</tr>\n</table>\n<p>Mean &plusmn; sample standard deviation over the runs, [min, max] below; each run is a bench "
       "folder with its own report (<code>testbed report DIR/ARM/run_KK</code>).</p>\n";
  return h.str();
}

std::string RatiosHtml(const ojson& x) {
  std::ostringstream h;
  const ojson ratios = x.value("ratios", ojson::array());
  if (!ratios.empty()) {
    h << "<h2>Ratios</h2>\n<table id=\"ratios\">\n<tr><th>ratio</th><th>value</th></tr>\n";
    for (const ojson& r : ratios) {
      h << "<tr><td>" << Html(r.value("label", std::string())) << "</td><td class=\"n\">"
        << (r.contains("value") ? Num(r["value"].get<double>(), 2) : std::string("n/a")) << "</td></tr>\n";
    }
    h << "</table>\n";
  }
  return h.str();
}

// Paper 002's precision / recall curves: columns keyed PREFIX.prc.recall_at_1mp_NNN
// (recall where 1 - precision <= NNN / 100) are drawn as one line per arm over
// 1 - precision, one chart per PREFIX, instead of one bar chart each.
constexpr const char* kCurveTag = ".prc.recall_at_1mp_";

std::vector<Chart> CurveCharts(const ojson& columns, const ojson& arms) {
  std::map<std::string, ojson> by_prefix;  // prefix -> values
  for (const ojson& c : columns) {
    const std::string key = c.value("key", std::string());
    const std::size_t at = key.find(kCurveTag);
    if (at == std::string::npos) continue;
    const double x = std::atof(key.c_str() + at + std::strlen(kCurveTag)) / 100.0;
    ojson& values = by_prefix.emplace(key.substr(0, at), ojson::array()).first->second;
    for (const ojson& a : arms) {
      const ojson s = a.value("stats", ojson::object()).value(key, ojson::object());
      if (s.value("n", 0) == 0) continue;
      values.push_back({{"arm", a.value("label", a.value("id", std::string()))},
                        {"one_minus_precision", x}, {"recall", s.value("mean", 0.0)}});
    }
  }
  std::vector<Chart> charts;
  int ci = 0;
  for (const auto& [prefix, values] : by_prefix) {
    if (values.empty()) continue;
    const std::string title = prefix + ": recall vs 1 - precision (PRC)";
    ojson spec = BaseSpec(title, values);
    spec["mark"] = {{"type", "line"}, {"point", true}};
    spec["encoding"] = {
        {"x", {{"field", "one_minus_precision"}, {"type", "quantitative"}, {"title", "1 - precision"},
               {"scale", {{"domain", {0.5, 1.0}}}}}},
        {"y", {{"field", "recall"}, {"type", "quantitative"}, {"title", "recall"}}},
        {"color", {{"field", "arm"}, {"type", "nominal"}, {"sort", nullptr}}},
        {"tooltip", ojson::array({{{"field", "arm"}}, {{"field", "one_minus_precision"}}, {{"field", "recall"}}})}};
    charts.push_back({"prc" + std::to_string(ci++), title, spec});
  }
  return charts;
}

// One chart per column: mean bar, min-max rule, a dot per run.
std::vector<Chart> ExperimentCharts(const ojson& columns, const ojson& arms) {
  std::vector<Chart> charts = CurveCharts(columns, arms);
  int ci = 0;
  for (const ojson& c : columns) {
    const std::string key = c.value("key", std::string()), label = c.value("label", key);
    if (key.find(kCurveTag) != std::string::npos) continue;  // drawn by CurveCharts
    const bool percent = c.value("format", std::string()) == "percent";
    ojson values = ojson::array();
    for (const ojson& a : arms) {
      const std::string arm = a.value("label", a.value("id", std::string()));
      const ojson s = a.value("stats", ojson::object()).value(key, ojson::object());
      if (s.value("n", 0) == 0) continue;
      for (const ojson& r : a.value("runs", ojson::array())) {
        const ojson v = r.value("values", ojson::object());
        if (!v.contains(key)) continue;
        values.push_back({{"arm", arm}, {"run", r.value("run", 0)}, {"value", v[key]},
                          {"mean", s.value("mean", 0.0)}, {"min", s.value("min", 0.0)}, {"max", s.value("max", 0.0)}});
      }
    }
    if (values.empty()) continue;
    ojson spec = BaseSpec(label, values);
    const ojson y_title = label;
    ojson y = {{"type", "quantitative"}, {"title", y_title}};
    if (percent) y["axis"] = {{"format", ".0%"}};
    ojson x_enc = {{"field", "arm"}, {"type", "nominal"}, {"title", nullptr}, {"sort", nullptr},
                   {"axis", {{"labelAngle", 0}}}};
    ojson bar = {{"mark", {{"type", "bar"}, {"opacity", 0.55}}},
                 {"encoding", {{"x", x_enc}, {"y", y}}}};
    bar["encoding"]["y"]["field"] = "mean";
    bar["encoding"]["y"]["aggregate"] = "max";
    ojson rule = {{"mark", {{"type", "rule"}, {"strokeWidth", 2}}},
                  {"encoding", {{"x", x_enc}, {"y", {{"field", "min"}, {"type", "quantitative"}, {"aggregate", "min"}}},
                                {"y2", {{"field", "max"}, {"aggregate", "max"}}}}}};
    ojson dots = {{"mark", {{"type", "point"}, {"filled", true}, {"size", 40}, {"color", "#222"}}},
                  {"encoding", {{"x", x_enc}, {"y", {{"field", "value"}, {"type", "quantitative"}}},
                                {"tooltip", ojson::array({{{"field", "arm"}}, {{"field", "run"}}, {{"field", "value"}}})}}}};
    spec["layer"] = ojson::array({bar, rule, dots});
    charts.push_back({"col" + std::to_string(ci++), label, spec});
  }
  return charts;
}

std::string WarningsHtml(const ojson& x) {
  std::ostringstream h;
  const ojson warnings = x.value("warnings", ojson::array());
  if (!warnings.empty()) {
    h << "<h2>Warnings</h2>\n<ul>\n";
    for (const ojson& w : warnings) h << "<li>" << Html(w.is_string() ? w.get<std::string>() : w.dump()) << "</li>\n";
    h << "</ul>\n";
  }
  return h.str();
}

}  // namespace

fs::path WriteExperimentReport(const fs::path& dir, const ReportOptions& options) {
  const fs::path file = dir / "experiment.json";
  ojson x;
  try {
    x = ojson::parse(ReadText(file));
  } catch (const ojson::parse_error& e) {
    throw std::runtime_error(file.string() + ": not valid JSON: " + e.what());
  }
  if (!x.is_object()) throw std::runtime_error(file.string() + ": expected a JSON object at the top");
  const ojson& columns = Need(x, "columns", file, "array");
  const ojson& arms = Need(x, "arms", file, "array");
  const VegaScripts scripts = FindVegaScripts(options.npm_dir);
  const fs::path out_dir = options.out_dir.empty() ? dir / "report" : options.out_dir;
  fs::create_directories(out_dir);
  const fs::path rel = fs::relative(dir, out_dir);

  const std::string title = x.value("title", x.value("name", std::string("experiment")));
  std::ostringstream h;
  h << ExperimentHeaderHtml(x, title, scripts) << ResultsTableHtml(columns, arms, rel) << RatiosHtml(x);
  const std::vector<Chart> charts = ExperimentCharts(columns, arms);
  if (!charts.empty()) h << "<h2>Plots</h2>\n" << ChartsHtml(charts);
  h << WarningsHtml(x);
  h << "<script>" << EmbedScript() << "</script>\n</body>\n</html>\n";
  const fs::path index = out_dir / "index.html";
  WriteText(index, h.str());
  return index;
}

}  // namespace testbed
