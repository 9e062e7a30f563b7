// testbed runs list|show|compare|params: the experiment database (eval/experiment_db.h).
//
//   testbed runs list [--db F] [--detector D] [--preset P] [--kind K] [--limit N] [--json]
//   testbed runs show ID [--db F] [--all] [--json]
//   testbed runs compare ID ID... [--db F] [--all] [--json]
//   testbed runs params [--db F] [--study S] [--detector D] [--status S] [--json]
//                                             (parameter sets; a study's best first)
//   testbed runs record DIR [--db F]          (what `testbed bench` does at its end)
//
// The database is --db, else env TESTBED_DB, else ./experiments.sqlite; list / show /
// compare never create it. Scores shown are SCORES.json's top-level numbers (--all adds
// the flattened breakdowns).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <set>
#include <sstream>

#include "eval/experiment_db.h"
#include "tools/cli_common.h"
#include "tools/commands.h"
#include "tools/loop/optimizer.h"
#include "eval/score_registry.h"

namespace testbed {
namespace {

using nlohmann::json;

// Order of well-known scores in tables; others follow alphabetically.

std::vector<std::string> OrderedKeys(const std::set<std::string>& keys) {
  std::vector<std::string> out;
  for (const std::string& k : HeadlineScoreKeys()) {
    if (keys.count(k)) out.push_back(k);
  }
  for (const std::string& k : keys) {
    if (std::find(out.begin(), out.end(), k) == out.end()) out.push_back(k);
  }
  return out;
}

bool Shown(const std::string& key, bool all) { return all || key.find('.') == std::string::npos; }

std::string Fmt(double v) {
  char buf[64];
  if (std::fabs(v) >= 1000 || v == std::floor(v)) {
    std::snprintf(buf, sizeof(buf), "%.0f", v);
  } else {
    std::snprintf(buf, sizeof(buf), "%.4f", v);
  }
  return buf;
}

std::string OptStr(const std::optional<std::int64_t>& v) { return v ? std::to_string(*v) : "-"; }
std::string OptStr(const std::optional<int>& v) { return v ? std::to_string(*v) : "-"; }
std::string Or(const std::string& s) { return s.empty() ? "-" : s; }

std::string Score(const RunRow& r, const std::string& key) {
  auto it = r.scores.find(key);
  return it == r.scores.end() ? "-" : Fmt(it->second);
}

json RunJson(const RunRow& r, bool all) {
  json j;
  j["id"] = r.id;
  j["created_utc"] = r.created_utc;
  j["kind"] = RunKindName(r.kind);
  j["preset"] = r.preset.empty() ? json() : json(r.preset);
  j["detector"] = r.detector.empty() ? json() : json(r.detector);
  j["seed"] = r.seed ? json(*r.seed) : json();
  j["scenes"] = r.scenes ? json(*r.scenes) : json();
  j["images"] = r.images ? json(*r.images) : json();
  j["params_id"] = r.params_id ? json(*r.params_id) : json();
  j["params"] = r.params_json.empty() ? json() : json::parse(r.params_json);
  if (!r.study.empty()) j["study"] = r.study;
  j["run_dir"] = r.run_dir;
  if (!r.git.empty()) j["git"] = r.git;
  if (!r.note.empty()) j["note"] = r.note;
  json scores = json::object();
  for (const auto& [k, v] : r.scores) {
    if (Shown(k, all)) scores[k] = v;
  }
  j["scores"] = scores;
  return j;
}

ExperimentDb OpenExisting(const std::string& db) {
  ExperimentDbOptions o;
  o.create = false;
  return ExperimentDb::Open(db.empty() ? DefaultExperimentDbPath() : std::filesystem::path(db), o);
}

std::int64_t ParseId(const std::string& s) {
  std::size_t used = 0;
  long long v = 0;
  try {
    v = std::stoll(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != s.size() || v <= 0) throw std::invalid_argument("run id '" + s + "' is not a positive integer");
  return v;
}

int List(const std::string& db_path, const RunFilter& filter, bool as_json) {
  ExperimentDb db = OpenExisting(db_path);
  const std::vector<RunRow> runs = db.ListRuns(filter);
  if (as_json) {
    json j = json::array();
    for (const RunRow& r : runs) j.push_back(RunJson(r, false));
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  if (runs.empty()) {
    std::cout << "no runs in " << db.Path().string() << (filter.detector.empty() && filter.preset.empty() ? "" : " matching the filter")
              << "\n";
    return 0;
  }
  std::vector<std::vector<std::string>> rows = {
      {"id", "created_utc", "kind", "detector", "preset", "seed", "images", "AR", "recall", "time/img s", "run_dir"}};
  for (const RunRow& r : runs) {
    rows.push_back({std::to_string(r.id), r.created_utc, RunKindName(r.kind), Or(r.detector), Or(r.preset),
                    OptStr(r.seed), OptStr(r.images), Score(r, "bop19_average_recall"), Score(r, "recall"),
                    Score(r, "time_per_image_s"), r.run_dir});
  }
  PrintTextTable(rows);
  return 0;
}

int Show(const std::string& db_path, const std::string& id_arg, bool all, bool as_json) {
  ExperimentDb db = OpenExisting(db_path);
  const RunRow r = db.GetRun(ParseId(id_arg));
  const std::vector<ImageResultRow> images = db.ImageResults(r.id);
  std::vector<double> times;
  int n_est = 0;
  for (const ImageResultRow& i : images) {
    if (i.time_s >= 0) times.push_back(i.time_s);
    n_est += i.n_estimates;
  }
  std::sort(times.begin(), times.end());
  if (as_json) {
    json j = RunJson(r, all);
    j["bench"] = r.bench_json.empty() ? json() : json::parse(r.bench_json);
    j["image_results"] = json::array();
    for (const ImageResultRow& i : images) {
      j["image_results"].push_back({{"scene_id", i.scene_id}, {"im_id", i.im_id},
                                    {"time_s", i.time_s >= 0 ? json(i.time_s) : json()},
                                    {"n_estimates", i.n_estimates}, {"max_score", i.max_score},
                                    {"mean_score", i.mean_score}});
    }
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::vector<std::vector<std::string>> rows = {{"field", "value"}};
  rows.push_back({"id", std::to_string(r.id)});
  rows.push_back({"created_utc", r.created_utc});
  rows.push_back({"kind", RunKindName(r.kind)});
  rows.push_back({"detector", Or(r.detector)});
  rows.push_back({"preset", Or(r.preset)});
  rows.push_back({"seed", OptStr(r.seed)});
  rows.push_back({"scenes", OptStr(r.scenes)});
  rows.push_back({"images", OptStr(r.images)});
  rows.push_back({"params", r.params_json.empty() ? "-" : r.params_json + " (set " + OptStr(r.params_id) + ")"});
  if (!r.study.empty()) rows.push_back({"study", r.study});
  rows.push_back({"run_dir", r.run_dir});
  if (!r.git.empty()) rows.push_back({"git", r.git});
  if (!r.note.empty()) rows.push_back({"note", r.note});
  rows.push_back({"image rows", std::to_string(images.size()) + " (" + std::to_string(n_est) + " estimates)"});
  if (!times.empty()) rows.push_back({"median time/img s", Fmt(times[times.size() / 2])});
  std::set<std::string> keys;
  for (const auto& kv : r.scores) {
    if (Shown(kv.first, all)) keys.insert(kv.first);
  }
  for (const std::string& k : OrderedKeys(keys)) rows.push_back({k, Fmt(r.scores.at(k))});
  PrintTextTable(rows);
  return 0;
}

int Compare(const std::string& db_path, const std::vector<std::string>& id_args, bool all, bool as_json) {
  if (id_args.size() < 2) throw std::invalid_argument("compare needs at least two run ids");
  ExperimentDb db = OpenExisting(db_path);
  std::vector<RunRow> runs;
  for (const std::string& a : id_args) runs.push_back(db.GetRun(ParseId(a)));
  std::set<std::string> key_set;
  for (const RunRow& r : runs) {
    for (const auto& kv : r.scores) {
      if (Shown(kv.first, all)) key_set.insert(kv.first);
    }
  }
  const std::vector<std::string> keys = OrderedKeys(key_set);
  if (as_json) {
    json j;
    j["runs"] = json::array();
    for (const RunRow& r : runs) j["runs"].push_back(RunJson(r, false));
    j["scores"] = json::object();
    for (const std::string& k : keys) {
      json vals = json::array(), deltas = json::array();
      const RunRow& base = runs.front();
      for (const RunRow& r : runs) {
        auto it = r.scores.find(k);
        vals.push_back(it == r.scores.end() ? json() : json(it->second));
        auto b = base.scores.find(k);
        deltas.push_back(it == r.scores.end() || b == base.scores.end() ? json() : json(it->second - b->second));
      }
      j["scores"][k] = {{"values", vals}, {"delta_vs_first", deltas}};
    }
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> header = {"score"};
  for (std::size_t i = 0; i < runs.size(); ++i) {
    header.push_back("run " + std::to_string(runs[i].id));
    if (i > 0) header.push_back("delta");
  }
  rows.push_back(header);
  auto info_row = [&](const std::string& name, auto get) {
    std::vector<std::string> row = {name};
    for (std::size_t i = 0; i < runs.size(); ++i) {
      row.push_back(get(runs[i]));
      if (i > 0) row.push_back("");
    }
    rows.push_back(row);
  };
  info_row("detector", [](const RunRow& r) { return Or(r.detector); });
  info_row("preset", [](const RunRow& r) { return Or(r.preset); });
  info_row("seed", [](const RunRow& r) { return OptStr(r.seed); });
  for (const std::string& k : keys) {
    std::vector<std::string> row = {k};
    auto b = runs.front().scores.find(k);
    for (std::size_t i = 0; i < runs.size(); ++i) {
      auto it = runs[i].scores.find(k);
      row.push_back(it == runs[i].scores.end() ? "-" : Fmt(it->second));
      if (i == 0) continue;
      if (it == runs[i].scores.end() || b == runs.front().scores.end()) {
        row.push_back("-");
      } else {
        char buf[64];
        std::snprintf(buf, sizeof(buf), "%+.4f", it->second - b->second);
        row.push_back(buf);
      }
    }
    rows.push_back(row);
  }
  PrintTextTable(rows);
  std::cout << "(delta: against run " << runs.front().id << "; '-': the score does not apply to that run)\n";
  return 0;
}

int Params(const std::string& db_path, const ParamSetFilter& filter, bool as_json) {
  ExperimentDb db = OpenExisting(db_path);
  std::vector<ParamSet> sets;
  std::string objective;
  if (!filter.study.empty()) {
    const Study st = db.GetStudy(filter.study);
    objective = st.objective;
    for (const ParamSet& p : db.RankedParamSets(st.name)) {
      if (!filter.detector.empty() && p.detector != filter.detector) continue;
      if (filter.status && p.status != *filter.status) continue;
      sets.push_back(p);
    }
  } else {
    sets = db.ListParamSets(filter);
  }
  if (as_json) {
    std::cout << ParamSetsJson(sets).dump(2) << "\n";
    return 0;
  }
  if (sets.empty()) {
    std::cout << "no parameter sets in " << db.Path().string()
              << (filter.study.empty() && filter.detector.empty() && !filter.status ? "" : " matching the filter")
              << "\n";
    return 0;
  }
  PrintParamSetTable(sets, objective, filter.study.empty(), std::cout);
  return 0;
}

}  // namespace

int RunRuns(int argc, char** argv) {
  CLI::App app{"The experiment database: runs recorded by `testbed bench`, `sweep`, `optimize` (and `testbed runs "
               "record`), and the parameter sets of optimisation studies (`runs params`). "
               "The database is --db, else env TESTBED_DB, else ./experiments.sqlite.",
               "testbed runs"};
  app.require_subcommand(1);
  std::string db;
  bool as_json = false, all = false;
  RunFilter filter;
  std::string kind;

  CLI::App* list = app.add_subcommand("list", "list runs (oldest first)");
  list->add_option("--db", db, "experiment database file");
  list->add_option("--detector", filter.detector, "only runs of this detector");
  list->add_option("--preset", filter.preset, "only runs on this scene preset");
  list->add_option("--kind", kind, "only runs of this kind")
      ->check(CLI::IsMember({"bench", "eval", "sweep", "optimize", "experiment"}));
  list->add_option("--limit", filter.limit, "only the newest N runs")->check(CLI::NonNegativeNumber);
  list->add_flag("--json", as_json, "print JSON instead of a table");

  std::string show_id;
  CLI::App* show = app.add_subcommand("show", "one run: its fields, parameters and scores");
  show->add_option("id", show_id, "run id")->required();
  show->add_option("--db", db, "experiment database file");
  show->add_flag("--all", all, "also the flattened breakdowns");
  show->add_flag("--json", as_json, "print JSON (with bench.json and per-image rows)");

  std::vector<std::string> compare_ids;
  CLI::App* compare = app.add_subcommand("compare", "scores of several runs side by side, with deltas");
  compare->add_option("ids", compare_ids, "two or more run ids")->required();
  compare->add_option("--db", db, "experiment database file");
  compare->add_flag("--all", all, "also the flattened breakdowns");
  compare->add_flag("--json", as_json, "print JSON");

  ParamSetFilter pfilter;
  std::string pstatus;
  CLI::App* params = app.add_subcommand(
      "params", "parameter sets (of `testbed optimize` studies and of recorded runs): id, status, objective, "
                "params differing from the detector's defaults, run id, invalid reason; a study's best first");
  params->add_option("--db", db, "experiment database file");
  params->add_option("--study", pfilter.study, "only the sets of this study (ranked by its objective)");
  params->add_option("--detector", pfilter.detector, "only sets of this detector");
  params->add_option("--status", pstatus, "only sets with this status")
      ->check(CLI::IsMember({"queued", "running", "done", "invalid"}));
  params->add_flag("--json", as_json, "print JSON instead of a table");

  std::string record_dir;
  CLI::App* record = app.add_subcommand("record", "add a run folder (SCORES.json, bench.json, results.csv)");
  record->add_option("dir", record_dir, "run folder")->required();
  record->add_option("--db", db, "experiment database file (created if missing)");

  if (int rc = ParseFlags(app, argc, argv); rc >= 0) return rc;
  if (!kind.empty()) filter.kind = ParseRunKind(kind);

  if (list->parsed()) return List(db, filter, as_json);
  if (show->parsed()) return Show(db, show_id, all, as_json);
  if (compare->parsed()) return Compare(db, compare_ids, all, as_json);
  if (params->parsed()) {
    if (!pstatus.empty()) pfilter.status = ParseParamStatus(pstatus);
    return Params(db, pfilter, as_json);
  }
  if (record->parsed()) {
    const std::filesystem::path path = db.empty() ? DefaultExperimentDbPath() : std::filesystem::path(db);
    const std::int64_t id = RecordRun(path, record_dir);
    std::cout << "recorded run " << id << " in " << path.string() << "\n";
    std::cout << json{{"run_id", id}, {"db", path.string()}}.dump() << "\n";
    return 0;
  }
  return 1;
}

}  // namespace testbed
