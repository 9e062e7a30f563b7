#pragma once
// Out-of-tree detectors (issue 20; python/README.md "A detector in your own repository"):
// a shared library loaded at run time (`testbed bench --plugin libmine.so`, or
// TESTBED_PLUGINS=a.so:b.so for every command) registers its pipelines from a static
// initialiser:
//
//   #include "detectors/plugin.h"
//   static const bool registered = testbed::RegisterDetector(
//       {"mine", "my pipeline", testbed::DetectorInfo::Kind::kPipeline, MySpecs()},
//       [](testbed::DetectorParams p) { return std::make_unique<Mine>(std::move(p)); });
//
// The plug-in links no testbed library: it resolves every testbed symbol from the running
// program (the `testbed` executable exports them, ENABLE_EXPORTS), so there is one
// registry and one copy of every singleton.
#include <functional>
#include <memory>
#include <string>

#include "detectors/detector.h"

namespace testbed {

using DetectorFactory = std::function<std::unique_ptr<Detector>(DetectorParams)>;
// Pipelines only. Throws std::invalid_argument when the name is taken. Thread-safe.
bool RegisterDetector(DetectorInfo info, DetectorFactory make);
// dlopen()s a plug-in (a path, or a bare name the dynamic loader finds). Throws
// std::invalid_argument "--plugin FILE: dlerror text".
void LoadDetectorPlugin(const std::string& path);

}  // namespace testbed
