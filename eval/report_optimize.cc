// The study page of `testbed report DIR` on a `testbed optimize` folder (see report_optimize.h).
#include "eval/report_optimize.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "eval/experiment_db.h"
#include "eval/report_html.h"
#include "eval/score_registry.h"

namespace testbed {
namespace {

namespace fs = std::filesystem;
using ojson = nlohmann::ordered_json;
using json = nlohmann::json;
using report_html::Axis;
using report_html::BaseSpec;
using report_html::Chart;
using report_html::Html;
using report_html::Num;

json ReadStudyFile(const fs::path& file) {
  json j;
  try {
    j = json::parse(report_html::ReadText(file));
  } catch (const json::parse_error& e) {
    throw std::runtime_error(file.string() + ": not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw std::runtime_error(file.string() + ": expected a JSON object at the top");
  for (const char* k : {"study", "db"}) {
    if (!j.contains(k) || !j[k].is_string() || j[k].get<std::string>().empty()) {
      throw std::runtime_error(file.string() + ": field " + k + ": expected a non-empty string");
    }
  }
  if (j.contains("detector_defaults") && !j["detector_defaults"].is_object()) {
    throw std::runtime_error(file.string() + ": field detector_defaults: expected an object");
  }
  return j;
}

// Rates live in [0, 1] (the score registry says which); the axes and bins of those are fixed to it.
bool IsRate(const std::string& key) { return IsRateScore(key); }

std::string Compact(const json& j) {
  std::string s = j.dump();
  return s == "{}" ? "(defaults)" : s;
}


struct Experiment {
  ParamSet set;
  RunRow run;
  json params;
  json diff;
};

// A parameter set's JSON; {} when it does not parse (the page shows it as the defaults).
json ParamsOrEmpty(const std::string& params_json) {
  try {
    return json::parse(params_json);
  } catch (const json::exception&) {
    return json::object();
  }
}

// Done sets with their runs (ranked order); counts per status.
std::vector<Experiment> DoneExperiments(const ExperimentDb& db, const std::vector<ParamSet>& ranked,
                                        const json& defaults, std::map<std::string, int>* counts,
                                        ReportSummary* summary) {
  std::vector<Experiment> exps;
  for (const ParamSet& p : ranked) {
    ++(*counts)[ParamStatusName(p.status)];
    if (p.status != ParamStatus::kDone || !p.run_id) continue;
    std::optional<RunRow> r = db.FindRun(*p.run_id);
    if (!r) {
      summary->notes.push_back("set " + std::to_string(p.id) + ": its run " + std::to_string(*p.run_id) +
                               " is not in the database");
      continue;
    }
    Experiment e;
    e.set = p;
    e.run = *r;
    e.params = ParamsOrEmpty(p.params_json);
    e.diff = ParamsDiff(e.params, defaults);
    exps.push_back(std::move(e));
  }
  return exps;
}

// (a) the objective of every experiment in the order the runs finished (run ids grow with
// time), with the running best; (b) its histogram.
void AddObjectiveCharts(const Study& st, const std::vector<Experiment>& exps, std::vector<Chart>* charts,
                        ReportSummary* summary) {
  const std::string& obj = st.objective;
  std::vector<const Experiment*> by_time;
  for (const Experiment& e : exps) by_time.push_back(&e);
  std::sort(by_time.begin(), by_time.end(), [](const Experiment* a, const Experiment* b) { return a->run.id < b->run.id; });
  auto better = [&](double a, double b) { return st.minimize ? a < b : a > b; };
  ojson scatter = ojson::array(), hist = ojson::array();
  std::optional<double> best;
  int n = 0, without = 0;
  for (const Experiment* e : by_time) {
    ++n;
    if (!e->set.objective) {
      ++without;
      continue;
    }
    const double v = *e->set.objective;
    if (!best || better(v, *best)) best = v;
    scatter.push_back({{"experiment", n}, {"set", e->set.id}, {"run", e->run.id}, {"objective", v},
                       {"best", *best}, {"params", Compact(e->diff)}});
    hist.push_back({{"objective", v}});
  }
  if (without > 0) {
    summary->notes.push_back(std::to_string(without) + " done set(s) have no " + obj +
                             " (the score is absent from their SCORES.json: it does not apply)");
  }
  if (scatter.empty()) {
    summary->notes.push_back("no experiment of the study is done yet (testbed optimize work --study " + st.name + ")");
    return;
  }
  const bool rate = IsRate(obj);
  const std::string title = "(a) " + obj + " of every experiment, with the running best";
  Chart c{"optimize_experiments", title, BaseSpec(title, scatter)};
  ojson y{{"field", "objective"}, {"type", "quantitative"}, {"title", obj}};
  if (rate) y["scale"] = {{"domain", {0, 1}}};
  const ojson x = Axis("experiment", "quantitative", "experiment (in the order the runs finished)");
  ojson tooltip = ojson::array({Axis("experiment", "quantitative", "experiment"), Axis("set", "quantitative", "set"),
                                Axis("run", "quantitative", "run"), Axis("objective", "quantitative", obj),
                                Axis("params", "nominal", "params")});
  ojson layers = ojson::array();
  layers.push_back({{"mark", {{"type", "point"}, {"filled", true}, {"opacity", 0.7}}},
                    {"encoding", {{"x", x}, {"y", y}, {"tooltip", tooltip}}}});
  ojson yb = y;
  yb["field"] = "best";
  layers.push_back({{"mark", {{"type", "line"}, {"interpolate", "step-after"}, {"color", "#d62728"}}},
                    {"encoding", {{"x", x}, {"y", yb}}}});
  c.spec["layer"] = layers;
  charts->push_back(c);

  const std::string htitle = "(b) distribution of " + obj + " over the experiments";
  Chart h{"optimize_histogram", htitle, BaseSpec(htitle, hist)};
  ojson bin = {{"maxbins", 20}};
  if (rate) bin = {{"extent", {0, 1}}, {"step", 0.05}};
  h.spec["mark"] = {{"type", "bar"}, {"tooltip", true}};
  h.spec["encoding"] = {{"x", {{"field", "objective"}, {"type", "quantitative"}, {"bin", bin}, {"title", obj}}},
                        {"y", {{"aggregate", "count"}, {"type", "quantitative"}, {"title", "experiments"}}}};
  charts->push_back(h);
}

// The objective vs each numeric parameter that varies over the done sets (at most 6).
void AddParameterCharts(const std::string& obj, const std::vector<Experiment>& exps, std::vector<Chart>* charts) {
  std::map<std::string, std::set<double>> seen;
  for (const Experiment& e : exps) {
    if (!e.set.objective) continue;
    for (auto it = e.params.begin(); it != e.params.end(); ++it) {
      if (it.value().is_number()) seen[it.key()].insert(it.value().get<double>());
    }
  }
  const bool rate = IsRate(obj);
  int param_charts = 0;
  for (const auto& [key, values] : seen) {
    if (values.size() < 2 || param_charts >= 6) continue;
    ojson rows = ojson::array();
    for (const Experiment& e : exps) {
      if (!e.set.objective || !e.params.contains(key) || !e.params[key].is_number()) continue;
      rows.push_back({{"value", e.params[key].get<double>()}, {"objective", *e.set.objective}, {"set", e.set.id}});
    }
    const std::string title = obj + " vs " + key;
    Chart c{"optimize_param_" + std::to_string(param_charts), title, BaseSpec(title, rows)};
    ojson y{{"field", "objective"}, {"type", "quantitative"}, {"title", obj}};
    if (rate) y["scale"] = {{"domain", {0, 1}}};
    c.spec["mark"] = {{"type", "point"}, {"filled", true}, {"tooltip", true}};
    c.spec["encoding"] = {{"x", {{"field", "value"}, {"type", "quantitative"}, {"title", key},
                                 {"scale", {{"zero", false}}}}},
                          {"y", y}};
    charts->push_back(c);
    ++param_charts;
  }
}

// The best (at most 10) done sets with an objective, in rank order.
std::vector<const Experiment*> TopExperiments(const std::vector<ParamSet>& ranked, const std::vector<Experiment>& exps) {
  std::vector<const Experiment*> top;
  for (const ParamSet& p : ranked) {
    if (top.size() >= 10) break;
    for (const Experiment& e : exps) {
      if (e.set.id == p.id && e.set.objective) top.push_back(&e);
    }
  }
  return top;
}

// Columns of the best-sets table: a few scores beside the objective, the detector's mean
// and time statistics, then the time per image.
std::vector<std::string> TopColumns(const std::vector<const Experiment*>& top, const std::string& obj) {
  std::set<std::string> stat_keys;
  for (const Experiment* e : top) {
    for (const auto& [k, v] : e->run.scores) {
      (void)v;
      if (k.rfind("detector_stats.", 0) != 0 || k.find(".objects.") != std::string::npos) continue;
      if (k.find("mean") != std::string::npos || k.find("time") != std::string::npos) stat_keys.insert(k);
    }
  }
  std::vector<std::string> columns;
  for (const char* k : {"success_rate", "recall", "precision", "bop19_average_recall"}) {
    if (k == obj) continue;
    if (std::any_of(top.begin(), top.end(), [&](const Experiment* e) { return e->run.scores.count(k) > 0; })) {
      columns.push_back(k);
    }
  }
  for (const std::string& k : stat_keys) {
    if (columns.size() >= 12) break;
    columns.push_back(k);
  }
  if (obj != "time_per_image_s") columns.push_back("time_per_image_s");
  return columns;
}

std::string StudyHeadlineHtml(const Study& st, const std::optional<ParamSet>& best_set,
                              std::map<std::string, int> counts) {
  std::ostringstream h;
  h << "<div class=\"cards\" id=\"headline\">\n";
  auto card = [&](const std::string& key, const std::string& v, const std::string& k) {
    h << "<div class=\"card\" data-key=\"" << Html(key) << "\"><div class=\"v\">" << Html(v) << "</div><div class=\"k\">"
      << Html(k) << "</div></div>\n";
  };
  card("best", best_set ? Num(*best_set->objective, 4) : "-",
       "best " + st.objective + (best_set ? " (set " + std::to_string(best_set->id) + ")" : ""));
  card("done", std::to_string(counts["done"]), "experiments done");
  card("invalid", std::to_string(counts["invalid"]), "invalid sets");
  card("queued", std::to_string(counts["queued"] + counts["running"]), "queued / running");
  h << "</div>\n";
  return h.str();
}

std::string StudyInfoHtml(const Study& st, const json& sj, const std::optional<ParamSet>& best_set,
                          const json& defaults) {
  std::ostringstream h;
  h << "<h2>Study</h2>\n<table class=\"info\" id=\"run-info\">\n";
  auto info_row = [&](const std::string& k, const std::string& v) {
    h << "<tr><th>" << Html(k) << "</th><td>" << Html(v) << "</td></tr>\n";
  };
  info_row("detector", st.detector);
  info_row("validation set", st.ValidationJson());
  info_row("validation dataset", st.dataset_dir);
  info_row("objective", st.objective + (st.minimize ? " (lower is better)" : " (higher is better)"));
  info_row("database", sj["db"].get<std::string>());
  info_row("created", st.created_utc);
  if (best_set) {
    const json bp = ParamsOrEmpty(best_set->params_json);
    info_row("best set", "set " + std::to_string(best_set->id) + ": " + Compact(ParamsDiff(bp, defaults)));
  }
  h << "</table>\n";
  return h.str();
}

std::string BestSetsHtml(const Study& st, const std::vector<const Experiment*>& top) {
  const std::vector<std::string> columns = TopColumns(top, st.objective);
  std::ostringstream h;
  h << "<h2>Best sets</h2>\n<table id=\"best-sets\">\n<tr><th>rank</th><th>set</th><th>run</th><th>"
    << Html(st.objective) << "</th><th>params (differing from the defaults)</th>";
  for (const std::string& c : columns) {
    std::string label = c;
    if (label.rfind("detector_stats.", 0) == 0) label = label.substr(15);
    h << "<th>" << Html(label) << "</th>";
  }
  h << "</tr>\n";
  int rank = 0;
  for (const Experiment* e : top) {
    h << "<tr><td class=\"n\">" << ++rank << "</td><td class=\"n\">" << e->set.id << "</td><td class=\"n\">"
      << e->run.id << "</td><td class=\"n\">" << Num(*e->set.objective, 4) << "</td><td><code>"
      << Html(Compact(e->diff)) << "</code></td>";
    for (const std::string& c : columns) {
      auto it = e->run.scores.find(c);
      h << "<td class=\"n\">" << (it == e->run.scores.end() ? "" : Num(it->second, 4)) << "</td>";
    }
    h << "</tr>\n";
  }
  h << "</table>\n<p>Each experiment is a run folder <code>runs/set_NNNNNN</code> of the study: "
       "<code>testbed report DIR/runs/set_NNNNNN</code> gives its full report; <code>testbed optimize status "
       "--study " << Html(st.name) << "</code> lists every set.</p>\n";
  return h.str();
}

std::string InvalidSetsHtml(const std::vector<ParamSet>& ranked, const json& defaults) {
  std::ostringstream h;
  h << "<h2>Invalid sets</h2>\n<table id=\"invalid-sets\">\n<tr><th>set</th><th>params</th><th>reason</th></tr>\n";
  for (const ParamSet& p : ranked) {
    if (p.status != ParamStatus::kInvalid) continue;
    const json params = ParamsOrEmpty(p.params_json);
    h << "<tr><td class=\"n\">" << p.id << "</td><td><code>" << Html(Compact(ParamsDiff(params, defaults)))
      << "</code></td><td>" << Html(p.note) << "</td></tr>\n";
  }
  h << "</table>\n";
  return h.str();
}

}  // namespace

bool IsOptimizeStudyDir(const fs::path& dir) {
  const fs::path f = dir / "study.json";
  if (!fs::is_regular_file(f)) return false;
  try {
    const json j = json::parse(report_html::ReadText(f));
    return j.is_object() && j.value("kind", std::string()) == "optimize_study";
  } catch (const std::exception&) {
    return false;
  }
}

ReportSummary WriteOptimizeReport(const fs::path& study_dir, const ReportOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument(error);
  const fs::path study_file = study_dir / "study.json";
  const json sj = ReadStudyFile(study_file);
  const VegaScripts scripts = FindVegaScripts(options.npm_dir);
  ExperimentDbOptions dbo;
  dbo.create = false;
  const ExperimentDb db = ExperimentDb::Open(sj["db"].get<std::string>(), dbo);
  const Study st = db.GetStudy(sj["study"].get<std::string>());
  const json defaults = sj.value("detector_defaults", json::object());
  const std::vector<ParamSet> ranked = db.RankedParamSets(st.name);

  ReportSummary summary;
  const fs::path out_dir = options.out_dir.empty() ? study_dir / "report" : options.out_dir;
  fs::create_directories(out_dir);
  std::map<std::string, int> counts;
  const std::vector<Experiment> exps = DoneExperiments(db, ranked, defaults, &counts, &summary);
  std::vector<Chart> charts;
  AddObjectiveCharts(st, exps, &charts, &summary);
  AddParameterCharts(st.objective, exps, &charts);
  for (const Chart& c : charts) summary.plots.push_back(c.id);

  std::ostringstream h;
  const std::string title = "optimize: " + st.detector + ", study " + st.name;
  h << report_html::PageHead(title, scripts);
  h << "</head>\n<body data-plots=\"" << charts.size() << "\" data-overlays=\"0\" data-kind=\"optimize\">\n";
  h << "<h1>" << Html(title) << "</h1>\n<p class=\"sub\">" << Html(fs::absolute(study_dir).lexically_normal().string())
    << "</p>\n";
  if (st.detector == "gt-perturbed") h << report_html::ReferenceNote("a study of it checks the optimiser");
  const std::optional<ParamSet> best_set = db.BestParamSet(st.name);
  h << StudyHeadlineHtml(st, best_set, counts) << StudyInfoHtml(st, sj, best_set, defaults);
  h << "<h2>Plots</h2>\n" << report_html::ChartsHtml(charts);
  h << BestSetsHtml(st, TopExperiments(ranked, exps));
  if (counts["invalid"] > 0) h << InvalidSetsHtml(ranked, defaults);
  h << report_html::NotesHtml(summary.notes);
  h << "<script>" << report_html::EmbedScript() << "</script>\n</body>\n</html>\n";
  summary.index_html = out_dir / "index.html";
  report_html::WriteText(summary.index_html, h.str());
  return summary;
}

nlohmann::json ParamsDiff(const nlohmann::json& params, const nlohmann::json& defaults) {
  nlohmann::json d = nlohmann::json::object();
  if (!params.is_object()) return d;
  for (auto it = params.begin(); it != params.end(); ++it) {
    auto def = defaults.find(it.key());
    if (def == defaults.end() || *def != it.value()) d[it.key()] = it.value();
  }
  return d;
}

}  // namespace testbed
