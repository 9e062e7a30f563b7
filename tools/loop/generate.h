#pragma once
// A BOP dataset of generated scenes, the library behind `testbed generate`. Scene i uses
// SceneSeed(seed, i), so any shard (shard.index of shard.count takes the scenes with
// index % count == index) is produced alone. Finished scenes are skipped on a rerun; a
// scene interrupted half-way stays in a *.partial folder that readers ignore and is redone.
// The run's identity (preset, its file's SHA-1, seed, scenes, sensor, PNG level) is
// recorded first in ROOT/run_identity.json (tools/loop/run_identity.h): a rerun with
// another identity, or into a folder of other files, is refused before anything is written.
//
//   GenerateOptions o;
//   o.preset = FindPreset("tabletop_basic");
//   o.scenes = 10;
//   o.out = "data";
//   GenerateResult r = GenerateDataset(o);   // r.summary is generate_I_of_N.json
//
// Every scene goes through GenerateAndCaptureScene (tools/loop/scene_capture.h). A
// multi-sensor rig (camera.rig_sensors) gets split test_{name} and camera_{name}.json per
// sensor (camera k of a scene belongs to sensor k % sensors, image k / sensors); otherwise
// split "test" and camera.json.
//
// Statistics: every scene folder gets scene_stats.json (objects, knob values drawn for the
// scene, per image: clutter as paper 000 measures it, camera distance / elevation, each
// target's visib_fract and distance; with the preset's "visib_fract", the occlusion
// targeting attempts). ROOT/stats.json aggregates every complete scene on disk (so a
// resumed, sharded or merged run writes the same file): counts, histograms of objects per
// scene and of visib_fract, clutter, distances, and the preset's knobs.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "scenes/generators.h"
#include "tools/loop/files.h"

namespace testbed {

struct GenerateOptions {
  ScenePreset preset;
  int scenes = 1;            // in the whole run
  std::uint64_t seed = 0;
  std::filesystem::path out;
  std::string sensor;        // sensor model for every camera (name or file); "" = each camera's own
  Shard shard;
  int png_level = 1;         // PNG compression 0-9
  int threads = 0;
  bool progress = true;      // a "generate" bar on stderr (tools/progress.h)
  // False with *error set (the message names --sensor, as the command reports it) for a
  // sensor with a multi-sensor rig preset or a sensor model that does not load.
  bool IsValid(std::string* error) const;
};

struct GenerateResult {
  nlohmann::json summary;  // as written to ROOT/generate_I_of_N.json
  nlohmann::json timing;   // the "generate_timing" line of the command
  std::filesystem::path root;
  int scenes_written = 0, scenes_skipped = 0;
  long frames = 0;
  double wall_s = 0, frames_per_s = 0, mb_per_s = 0;
  std::vector<std::string> warnings;
};

// Throws std::invalid_argument when !IsValid or the folder holds another run, and what the generator, the renderer and the writer throw.
GenerateResult GenerateDataset(const GenerateOptions& options);

}  // namespace testbed
