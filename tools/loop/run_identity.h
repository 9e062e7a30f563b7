#pragma once
// The identity of a run that writes a folder (ROOT/run_identity.json), and the rule that a
// tool writes only into a folder that is empty or that the same run made.
//
// `testbed generate` records what its output is a function of (the testbed version, preset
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

struct GenerateOptions;

inline constexpr const char* kRunIdentityFile = "run_identity.json";

// {"command":"generate","testbed_version":...,"preset":...,"preset_sha1":...,"seed":...,
//  "scenes":...,"sensor":...,"png_level":...}. Neither the shard nor the thread count is part of it:
// the output does not depend on them.
nlohmann::json GenerateRunIdentity(const GenerateOptions& options);

// The identity stored in `dir`, or nullopt when there is none. Throws std::invalid_argument
// "DIR/run_identity.json: ..." when the file is not a JSON object.
std::optional<nlohmann::json> ReadRunIdentity(const std::filesystem::path& dir);

// Creates `dir` (when missing) and writes `identity` into it, or accepts it when it already
// holds the same identity. Throws std::invalid_argument, having written nothing, when `dir`
// holds another run ("DIR/run_identity.json: another run (--seed 9, this run --seed 10) ...")
// or is a non-empty folder without an identity (files the tool did not write).
void ClaimRunFolder(const std::filesystem::path& dir, const nlohmann::json& identity);

// The first field in which two identities differ, as the flag that sets it and both values
// ("--seed 9, this run --seed 10"); "" when they are equal.
std::string IdentityDifference(const nlohmann::json& stored, const nlohmann::json& wanted);

}  // namespace testbed
