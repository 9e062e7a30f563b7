#pragma once
// The `testbed` commands: each parses its own flags (argv[0] is the command name) and
// calls library code. They return the process exit code and throw on bad input; the
// dispatcher (testbed.cc) prints the message on one line and returns 2.
namespace testbed {

int RunModels(int argc, char** argv);    // testbed models list|export|info
int RunRender(int argc, char** argv);    // testbed render --scene S.json --out DIR
int RunGenerate(int argc, char** argv);  // testbed generate --preset P --scenes N ...

}  // namespace testbed
