#pragma once
// Parameter optimisation of a detector on a fixed validation set (paper 003, sections
// 3.4.3-3.4.4): the parameter-set pieces of the studies (tools/loop/study.h) that
// `testbed runs params` and `testbed sweep --params-from-study` share. The queue, the
// studies and the results live in the experiment database (eval/experiment_db.h).
//
//   std::string why;
//   std::string set = CanonicalQueuedParams("tod", R"({"detect_knn": 5})", &why);  // defaults filled
//   std::string problem = ValidityProblem("tod", set);   // "" when the set can run
//   for (const nlohmann::json& n : Neighbours(nlohmann::json::parse(set), FindDetector("tod"), {}))
//     db.Enqueue("tod", n.dump(), "study");
//
// Neighbours of a set (the search of `work --search`): one parameter changed at a time,
// in the order of the detector's ParamSpecs, for each numeric / bool parameter that is
// not frozen: integers v - 1, v + 1 and, when |v| >= 10, round(v * 1.5) and
// round(v / 1.5); reals v * (1 - 0.15) and v * (1 + 0.15) (12 significant digits; a
// real at 0 has no relative neighbour and is left alone); every value clamped to the
// spec's [min, max] and dropped when equal to v; bools flipped; strings only when
// candidate values are given (then each other candidate). Frozen by default: "seed",
// keys ending in "_seed", "cache" (they change nothing worth searching).
#include <map>
#include <ostream>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "detectors/detector.h"
#include "eval/experiment_db.h"
#include "eval/report_optimize.h"

namespace testbed {

// The detector's defaults (from its ParamSpecs; nothing validated) as a JSON object.
nlohmann::json DefaultParamsJson(const DetectorInfo& info);

// The canonical form a set is queued in: the full set with the defaults filled in
// (DetectorParams::CanonicalJson) when it validates, so {} and {"k": default} are one
// set; otherwise the text as given, canonicalised, and *invalid_reason says why it will
// be marked invalid. Throws std::invalid_argument naming `what` when the text is not a
// JSON object.
std::string CanonicalQueuedParams(const std::string& detector, const std::string& params_text,
                                  std::string* invalid_reason = nullptr, const std::string& what = "params");

// The computationally cheap validity tests of a set, before any scene is rendered:
// ParseDetectorParams (keys, types, ranges) and constructing the detector (MakeDetector
// for pipelines, MakeReferenceDetector with an empty oracle for references; constructors
// throw std::invalid_argument on bad combinations). "" when valid, else the reason.
std::string ValidityProblem(const std::string& detector, const std::string& params_json);

// ParamsDiff (the keys of a set that differ from the defaults): eval/report_optimize.h.

// "--params" value: JSON object text when it starts with '{', else a file holding one.
// Throws std::invalid_argument naming the file (or the flag) on errors.
std::string ReadParamsArg(const std::string& arg);

// One --grid KEY=a:b:step or KEY=v1,v2,...: values typed by the parameter's spec
// (integers, reals, true/false, strings). Throws std::invalid_argument "--grid 'ARG': ..."
// naming an unknown key with the detector's parameters.
struct ParamGridAxis {
  std::string key;
  std::vector<nlohmann::json> values;
};
ParamGridAxis ParseParamGridAxis(const std::string& arg, const DetectorInfo& info);
// Every base set with every grid point laid over it (bases in order, last axis fastest).
std::vector<nlohmann::json> ExpandParamGrid(const std::vector<nlohmann::json>& bases,
                                            const std::vector<ParamGridAxis>& axes);

struct NeighbourOptions {
  std::set<std::string> only;    // non-empty: change only these keys
  std::set<std::string> frozen;  // never change these (plus the default frozen ones)
  std::map<std::string, std::vector<std::string>> candidates;  // string parameters' values
  double real_step = 0.15;
  double int_factor = 1.5;
  long long int_factor_from = 10;  // |v| at which integers also get * / factor
};
// The neighbours of `params` (a full set), see the header comment; deterministic.
std::vector<nlohmann::json> Neighbours(const nlohmann::json& params, const DetectorInfo& info,
                                       const NeighbourOptions& options = {});
// "KEY=v1,v2,..." of --candidates. Throws std::invalid_argument.
void ParseCandidates(const std::string& arg, std::map<std::string, std::vector<std::string>>* out);

// Throws std::invalid_argument "--score KEY: ..." with the list of names.
void CheckObjectiveName(const std::string& key);

// The table of `testbed optimize status` and `testbed runs params`: one row per set in
// the given order (id, study when `show_study`, status, objective, params that differ
// from the detector's defaults, run id, invalid reason / note).
void PrintParamSetTable(const std::vector<ParamSet>& sets, const std::string& objective_label, bool show_study,
                        std::ostream& out);
// The same as JSON (a list of objects; "params_diff" beside the full "params").
nlohmann::json ParamSetsJson(const std::vector<ParamSet>& sets);

}  // namespace testbed
