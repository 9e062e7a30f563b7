// testbed: the one command-line entry point. `testbed <command> --help` for each command.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <stdexcept>
#include <string>

#include "detectors/plugin.h"
#include "tools/commands.h"

namespace {

struct Command {
  const char* name;
  int (*run)(int, char**);
  const char* help;
};

const Command kCommands[] = {
    {"models", testbed::RunModels, "list, export or describe the model library"},
    {"render", testbed::RunRender, "render one scene file from every camera of its rig"},
    {"export-scene", testbed::RunExportScene, "write one scene (file or generated) as glTF 2.0 for Blender / viewers"},
    {"realism", testbed::RunRealism, "realism benchmark: time photoreal renders, score renders against a Cycles reference"},
    {"generate", testbed::RunGenerate, "write a BOP dataset of generated scenes"},
    {"merge", testbed::RunMerge, "merge shards of one generate run into one dataset"},
    {"detect", testbed::RunDetect, "run a detector over a BOP dataset, write BOP results"},
    {"eval", testbed::RunEval, "score results against a dataset's ground truth"},
    {"bench", testbed::RunBench, "closed loop in memory: generate, detect, evaluate, report"},
    {"bench-speed", testbed::RunBenchSpeed, "generation speed table: frames/s, time shares, ratio to raw Embree"},
    {"sweep", testbed::RunSweep, "stress test: bench over a grid of knobs, curves, breaking point"},
    {"experiment", testbed::RunExperiment, "regenerate a paper experiment: arms x runs, pooled table, report"},
    {"report", testbed::RunReport, "HTML report from a bench / sweep / eval output folder"},
    {"view", testbed::RunView, "HTML page to browse a BOP dataset: masks, boxes, axes, depth, invalid reasons"},
    {"runs", testbed::RunRuns, "the experiment database: list, show, compare runs"},
    {"optimize", testbed::RunOptimize, "parameter optimisation on a fixed validation set (studies, workers)"},
};

// TESTBED_PLUGINS=a.so:b.so: detector plug-ins for every command (bench also has --plugin).
void LoadEnvPlugins() {
  const char* env = std::getenv("TESTBED_PLUGINS");
  if (!env) return;
  std::string list = env;
  for (std::size_t start = 0; start <= list.size();) {
    const std::size_t end = std::min(list.find(':', start), list.size());
    if (end > start) {
      try {
        testbed::LoadDetectorPlugin(list.substr(start, end - start));
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(std::string("TESTBED_PLUGINS: ") + e.what());
      }
    }
    start = end + 1;
  }
}

void PrintUsage() {
  std::printf(
      "testbed: simulation-backed synthetic testbed for 3D object detection\n\n"
      "usage: testbed <command> [options]   (testbed <command> --help for its options)\n\n"
      "commands:\n");
  for (const Command& c : kCommands) std::printf("  %-10s %s\n", c.name, c.help);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h") ||
      !std::strcmp(argv[1], "help")) {
    PrintUsage();
    return argc < 2 ? 1 : 0;
  }
  for (const Command& c : kCommands) {
    if (std::strcmp(argv[1], c.name) != 0) continue;
    try {
      LoadEnvPlugins();
      return c.run(argc - 1, argv + 1);
    } catch (const std::exception& e) {
      std::string msg = e.what();
      for (char& ch : msg) if (ch == '\n') ch = ' ';
      std::fprintf(stderr, "testbed %s: error: %s\n", c.name, msg.c_str());
      return 2;
    }
  }
  std::fprintf(stderr, "testbed: error: unknown command '%s' (run testbed --help)\n", argv[1]);
  return 2;
}
