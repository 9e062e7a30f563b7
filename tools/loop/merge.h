#pragma once
// Merging the shard folders of one `generate` run into one dataset identical to the
// unsharded run, the library behind `testbed merge`.
//
//   MergeOptions o;
//   o.inputs = {"shard0", "shard1"};
//   o.out = "data";
//   MergeResult r = MergeDatasets(o);
//
// Checks that every input is a dataset of the same run (one run_identity.json, and every
// scene of the run complete in some input unless `partial`; camera.json, models/ and
// every other root file byte-identical, same generator knobs in stats.json), gives OUT the
// run's identity (refusing an OUT that holds another run or files the tool
// did not write: tools/loop/run_identity.h), copies (or with
// `link` hard-links) every complete scene folder into OUT (through a *.partial folder and
// a rename, so an interrupted merge never leaves a scene that looks complete), and
// recomputes test_targets_bop19.json and stats.json over all scenes like generate does.
// A scene present in several inputs (or already in OUT) must be byte-identical there.
// The generate_*_of_*.json timing summaries of the inputs are copied as they are; no
// summary file is written to OUT (it would break the identity).
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace testbed {

struct MergeOptions {
  std::vector<std::string> inputs;  // shard dataset folders
  std::filesystem::path out;
  bool link = false;     // hard-link scene files instead of copying them
  bool partial = false;  // merge what is there when scenes (shards) of the run are missing
};

struct MergeResult {
  int scenes_copied = 0, scenes_already_present = 0;
  nlohmann::json summary;  // dataset, inputs, scenes_copied, scenes_already_present, linked
};

// Throws std::invalid_argument naming the input that is not a shard of the same run.
MergeResult MergeDatasets(const MergeOptions& options);

}  // namespace testbed
