#pragma once
// The `testbed` commands: each parses its own flags (argv[0] is the command name) and
// calls library code. They return the process exit code and throw on bad input; the
// dispatcher (testbed.cc) prints the message on one line and returns 2.
namespace testbed {

int RunModels(int argc, char** argv);    // testbed models list|export|info
int RunRender(int argc, char** argv);    // testbed render --scene S.json --out DIR
int RunExportScene(int argc, char** argv);  // testbed export-scene --scene S.json | --preset P --out F.glb
int RunRealism(int argc, char** argv);      // testbed realism render|score: the realism benchmark (tools/realism_bench.sh)
int RunGenerate(int argc, char** argv);  // testbed generate --preset P --scenes N ...
int RunMerge(int argc, char** argv);     // testbed merge DIR... --out DIR
int RunDetect(int argc, char** argv);    // testbed detect --detector D --dataset DIR --out R.csv
int RunEval(int argc, char** argv);      // testbed eval --dataset DIR --results R.csv --out S.json
int RunBench(int argc, char** argv);     // testbed bench --preset P --detector D ...
int RunBenchSpeed(int argc, char** argv);  // testbed bench-speed [--case P:S] --runs R
int RunSweep(int argc, char** argv);     // testbed sweep --preset P --detector D --vary K=a:b:s ...
int RunExperiment(int argc, char** argv);  // testbed experiment NAME --out DIR
int RunReport(int argc, char** argv);    // testbed report DIR
int RunView(int argc, char** argv);      // testbed view DATASET [--results R.csv]
int RunRuns(int argc, char** argv);      // testbed runs list|show|compare
int RunOptimize(int argc, char** argv);  // testbed optimize init|enqueue|work|status

}  // namespace testbed
