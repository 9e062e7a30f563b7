#pragma once
// PRIVATE to the BOP writer and reader (sim/bop_writer.cc, sim/bop_reader.cc): the
// deterministic BOP-style JSON text (bop_toolkit's inout.save_json layout), atomic text
// files, zero-padded ids and the id keys of the BOP files. Formats:
// assets/datasets/README.md.
#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "core/json_reader.h"

namespace testbed {
namespace bop_internal {

namespace fs = std::filesystem;
// The writer's documents: nlohmann's sorted objects, so keys come out sorted.
using BopJson = nlohmann::json;

// Compact JSON with Python's json.dumps separators (", " and ": "), keys sorted and
// floats in their shortest round-trip form.
std::string Compact(const BopJson& j);
// bop_toolkit's inout.save_json layout: one top-level entry per line.
std::string FormatTopDict(const std::vector<std::pair<std::string, BopJson>>& entries);
std::string FormatTopList(const std::vector<BopJson>& entries);
// COCO: top-level keys one per line, the elements of list values one per line.
std::string FormatCoco(const BopJson& coco);

void WriteText(const fs::path& path, const std::string& text);
// Writes to a temporary sibling, then renames over `path` (readers never see half a file).
void WriteTextAtomic(const fs::path& path, const std::string& text);

std::string Im6(int id);  // "%06d"
BopJson RowMajor(const Eigen::Matrix3d& m);
BopJson Vec(const Eigen::Vector3d& v);
BopJson Box(const std::array<int, 4>& b);

// The whole file through the core reader (errors "FILE: /json/path: constraint").
Json LoadBopJson(const fs::path& path);
// `c` as an object (JsonError "must be an object" otherwise).
const Json& ObjectOf(const JsonCursor& c);
// An image or object id key of object `parent`: a plain non-negative integer ("0", "12";
// not "007").
int ParseIdKey(const JsonCursor& parent, const std::string& key);
bool IsDigits(const std::string& s);
// The keys of ROOT/models/models_info.json (for COCO categories), sorted; empty when absent.
std::vector<int> ModelIdsOnDisk(const fs::path& root);

}  // namespace bop_internal
}  // namespace testbed
