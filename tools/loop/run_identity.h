#pragma once
// The identity of a run that writes a folder (ROOT/run_identity.json), and the rule that a
// tool writes only into a folder that is empty or that the same run made.
//
// `testbed generate`, `bench` and `render` record what its output is a function of (the testbed version, preset
// name and the SHA-1 of the preset file, seed, scene count, sensor, PNG level) before it
// writes anything. A
// rerun with the same identity resumes (any --shard of it: shards only choose scenes); a
// rerun with a different one, or into a folder of files the tool did not write, is refused
// with a one-line error naming the flag that differs, before anything is written or
// deleted. `testbed merge` checks that its inputs carry one identity, that together they
// hold every scene of the run (unless told --partial), and gives OUT that identity.
//
//   const nlohmann::json id = GenerateRunIdentity(options);
//   ClaimRunFolder(options.out, id);   // throws std::invalid_argument on a mismatch
#include <filesystem>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

namespace testbed {

struct ClosedLoopOptions;
struct GenerateOptions;
struct RenderSceneOptions;

inline constexpr const char* kRunIdentityFile = "run_identity.json";

// {"command":"generate","testbed_version":...,"preset":...,"preset_sha1":...,"seed":...,
//  "scenes":...,"sensor":...,"png_level":...}. Neither the shard nor the thread count is part of it:
// the output does not depend on them.
nlohmann::json GenerateRunIdentity(const GenerateOptions& options);

// {"command":"bench","testbed_version":...,"preset":...,"preset_sha1":...,"detector":...,
//  "params_sha1":...,"seed":...,"scenes":...,"sensor":...,"dataset":...,"vsd":...}: what a
// bench run folder is a function of (`sensor_flag` is the --sensor text, "" for each
// camera's own; "dataset" the absolute --dataset folder or "").
nlohmann::json BenchRunIdentity(const ClosedLoopOptions& options, const std::string& sensor_flag);

// {"command":"render","testbed_version":...,"scene":...,"scene_sha1":...,"sensor":...,
//  "preset":...}: --repeat and --normals change only render.json's timing, not the images.
nlohmann::json RenderRunIdentity(const RenderSceneOptions& options);

// The identity stored in `dir`, or nullopt when there is none. Throws std::invalid_argument
// "DIR/run_identity.json: ..." when the file is not a JSON object.
std::optional<nlohmann::json> ReadRunIdentity(const std::filesystem::path& dir);

// Creates `dir` (when missing) and writes `identity` into it, or accepts it when it already
// holds the same identity. Throws std::invalid_argument, having written nothing, when `dir`
// holds another run ("DIR/run_identity.json: another run (--seed 9, this run --seed 10) ...")
// or is a non-empty folder without an identity (files the tool did not write).
void ClaimRunFolder(const std::filesystem::path& dir, const nlohmann::json& identity);

// Throws std::invalid_argument "DIR: not empty and not made by this tool (no MARKER); ..."
// when `dir` is a non-empty folder without `marker` (the file by which a command knows its
// own folders); a missing or empty folder, or one with the marker, passes.
void RequireEmptyOrMarkedFolder(const std::filesystem::path& dir, const std::string& marker);

// The first field in which two identities differ, as the flag that sets it and both values
// ("--seed 9, this run --seed 10"); "" when they are equal.
std::string IdentityDifference(const nlohmann::json& stored, const nlohmann::json& wanted);

}  // namespace testbed
