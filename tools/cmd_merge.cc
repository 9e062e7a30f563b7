// testbed merge DIR... --out DIR: merges the shard folders of one `generate` run into one
// dataset identical to the unsharded run (tools/loop/merge.h): flags, MergeDatasets, the
// summary (a human line, then the JSON one; no summary file in OUT).
#include <cstdio>

#include "tools/cli_common.h"
#include "tools/commands.h"
#include "tools/loop/merge.h"

namespace testbed {

int RunMerge(int argc, char** argv) {
  CLI::App app{"Merge the shard folders of one `testbed generate` run into one dataset "
               "(identical to the unsharded run); recomputes test_targets_bop19.json and "
               "stats.json.",
               "testbed merge"};
  std::vector<std::string> inputs;
  std::string out_dir;
  int threads = 0;
  bool link = false, partial = false;
  app.add_option("inputs", inputs, "shard dataset folders")->required();
  app.add_option("--out", out_dir, "merged dataset folder")->required();
  app.add_flag("--link", link, "hard-link scene files instead of copying them");
  app.add_flag("--partial", partial, "merge the inputs even when scenes (shards) of the run are missing");
  AddThreadsFlag(app, threads);
  if (int rc = ParseFlags(app, argc, argv); rc >= 0) return rc;

  MergeOptions o;
  o.inputs = inputs;
  o.out = out_dir;
  o.link = link;
  o.partial = partial;
  const MergeResult r = MergeDatasets(o);
  std::printf("%s: merged %zu inputs, %d scenes copied%s, %d already present\n%s\n", o.out.c_str(),
              inputs.size(), r.scenes_copied, link ? " (hard links)" : "", r.scenes_already_present,
              r.summary.dump().c_str());
  return 0;
}

}  // namespace testbed
