// Merging the shards of one generate run (see merge.h), as passes: inputs checked ->
// root files and models compared -> written -> scenes copied -> derived files recomputed.
#include "tools/loop/merge.h"

#include <cstdio>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "sim/bop_dataset.h"
#include "tools/loop/dataset_files.h"
#include "tools/loop/run_identity.h"

namespace testbed {
namespace {

namespace fs = std::filesystem;

std::string ReadBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw std::runtime_error(p.string() + ": cannot open for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Relative path -> bytes of every regular file under `dir`.
std::map<std::string, std::string> Files(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) files[fs::relative(e.path(), dir).generic_string()] = ReadBytes(e.path());
  }
  return files;
}

bool IsDerivedRootFile(const std::string& name) {
  // test_targets_bop19.json and, per sensor of a rig, test_targets_bop19_{type}.json.
  const bool targets = name.rfind("test_targets_bop19", 0) == 0 && name.size() > 5 &&
                       name.compare(name.size() - 5, 5, ".json") == 0;
  return targets || name == "stats.json" || name == kRunIdentityFile ||
         (name.rfind("generate_", 0) == 0 && name.size() > 5 &&
          name.compare(name.size() - 5, 5, ".json") == 0);
}

void CopyTree(const fs::path& from, const fs::path& to, bool link) {
  fs::create_directories(to);
  for (const auto& e : fs::recursive_directory_iterator(from)) {
    const fs::path target = to / fs::relative(e.path(), from);
    if (e.is_directory()) {
      fs::create_directories(target);
    } else if (e.is_regular_file()) {
      std::error_code ec;
      if (link) fs::create_hard_link(e.path(), target, ec);
      if (!link || ec) fs::copy_file(e.path(), target, fs::copy_options::overwrite_existing);
    }
  }
}


// Every input is a folder with camera.json (or a rig's camera_{type}.json), not OUT.
void CheckInputs(const MergeOptions& o) {
  std::error_code ec;
  for (const std::string& in : o.inputs) {
    if (!fs::is_directory(in, ec)) throw std::invalid_argument(in + ": not a directory");
    bool has_camera = fs::is_regular_file(fs::path(in) / "camera.json", ec);
    for (const auto& e : fs::directory_iterator(in)) {  // a rig: camera_{type}.json
      const std::string n = e.path().filename().string();
      has_camera = has_camera || (e.is_regular_file() && n.rfind("camera_", 0) == 0 &&
                                  n.size() > 5 && n.compare(n.size() - 5, 5, ".json") == 0);
    }
    if (!has_camera)
      throw std::invalid_argument(in + ": not a dataset of `testbed generate` (no camera.json)");
    if (fs::exists(o.out, ec) && fs::equivalent(in, o.out, ec))
      throw std::invalid_argument(in + ": --out must differ from the inputs");
  }
}

// What every input must share: root files (derived ones aside), models/ and the knobs.
struct RunRoot {
  std::map<std::string, std::string> root_files;  // name -> bytes
  std::string root_from;
  std::map<std::string, std::string> models;
  nlohmann::json knobs;
  bool have_knobs = false;
};

void AddRootFiles(const std::string& in, RunRoot& r) {
  std::map<std::string, std::string> mine;
  for (const auto& e : fs::directory_iterator(in)) {
    const std::string name = e.path().filename().string();
    if (e.is_regular_file() && !IsDerivedRootFile(name)) mine[name] = ReadBytes(e.path());
  }
  if (r.root_from.empty()) {
    r.root_files = mine;
    r.root_from = in;
    return;
  }
  std::set<std::string> names;
  for (const auto& [n, b] : r.root_files) names.insert(n);
  for (const auto& [n, b] : mine) names.insert(n);
  for (const std::string& n : names) {
    if (!r.root_files.count(n) || !mine.count(n) || r.root_files[n] != mine[n]) {
      throw std::invalid_argument(in + "/" + n + ": differs from " + r.root_from + "/" + n +
                                  " (not shards of one run?)");
    }
  }
}

RunRoot ReadRunRoot(const MergeOptions& o) {
  RunRoot r;
  std::error_code ec;
  for (const std::string& in : o.inputs) {
    AddRootFiles(in, r);
    const fs::path mdir = fs::path(in) / "models";
    if (fs::is_directory(mdir, ec)) {
      const auto m = Files(mdir);
      if (r.models.empty()) {
        r.models = m;
      } else if (m != r.models) {
        throw std::invalid_argument(mdir.string() + ": differs from " + r.root_from +
                                    "/models (not shards of one run?)");
      }
    }
    const fs::path stats = fs::path(in) / "stats.json";
    if (fs::is_regular_file(stats, ec)) {
      const nlohmann::json s = nlohmann::json::parse(ReadBytes(stats));
      if (s.contains("knobs")) {
        if (r.have_knobs && s["knobs"] != r.knobs)
          throw std::invalid_argument(stats.string() + ": generator knobs differ from the other inputs'");
        r.knobs = s["knobs"];
        r.have_knobs = true;
      }
    }
  }
  return r;
}

void WriteRunRoot(const RunRoot& r, const fs::path& out) {
  fs::create_directories(out);
  for (const auto& [name, bytes] : r.root_files) {
    std::ofstream(out / name, std::ios::binary) << bytes;
  }
  for (const auto& [rel, bytes] : r.models) {
    fs::create_directories((out / "models" / rel).parent_path());
    std::ofstream(out / "models" / rel, std::ios::binary) << bytes;
  }
}

// Every complete scene of every input copied once (a scene seen before must be identical);
// the inputs' generate_*.json copied. Returns the splits seen.
std::set<std::string> MergeScenes(const MergeOptions& o, MergeResult& res) {
  std::error_code ec;
  std::set<std::string> splits;
  std::map<std::pair<std::string, int>, fs::path> source_of;  // (split, scene) -> folder
  for (const std::string& in : o.inputs) {
    BopReader reader(in);
    for (const std::string& split : reader.Splits()) {
      for (int scene_id : reader.Scenes(split)) {
        char name[32];
        std::snprintf(name, sizeof(name), "%06d", scene_id);
        const fs::path from = fs::path(in) / split / name;
        const fs::path to = o.out / split / name;
        splits.insert(split);
        auto [it, fresh] = source_of.emplace(std::make_pair(split, scene_id), from);
        if (!fresh || fs::exists(to / "scene_gt.json", ec)) {
          const fs::path other = fresh ? to : it->second;
          if (Files(from) != Files(other)) {
            throw std::invalid_argument(from.string() + ": differs from " + other.string() +
                                        " (the same scene of two different runs?)");
          }
          ++res.scenes_already_present;
          continue;
        }
        const fs::path partial = o.out / split / (std::string(name) + ".partial");
        fs::remove_all(partial);
        CopyTree(from, partial, o.link);
        fs::rename(partial, to);
        ++res.scenes_copied;
      }
    }
    for (const auto& e : fs::directory_iterator(in)) {
      const std::string n = e.path().filename().string();
      if (e.is_regular_file() && n.rfind("generate_", 0) == 0)
        fs::copy_file(e.path(), o.out / n, fs::copy_options::overwrite_existing);
    }
  }
  return splits;
}

// The inputs' common identity: every input has one and they agree; together they hold
// every scene of the run (complete in every split) unless o.partial.
nlohmann::json MergedIdentity(const MergeOptions& o) {
  nlohmann::json common;
  std::string common_from;
  std::map<std::string, std::set<int>> scenes_by_split;
  for (const std::string& in : o.inputs) {
    const std::optional<nlohmann::json> id = ReadRunIdentity(in);
    if (!id) {
      throw std::invalid_argument(in + ": no " + std::string(kRunIdentityFile) +
                                  " (not a folder of `testbed generate`, or of an older version)");
    }
    if (common_from.empty()) {
      common = *id;
      common_from = in;
    } else if (const std::string diff = IdentityDifference(common, *id); !diff.empty()) {
      throw std::invalid_argument(in + ": another run than " + common_from + " (" + diff + ")");
    }
    BopReader reader(in);
    for (const std::string& split : reader.Splits())
      for (int scene : reader.Scenes(split)) scenes_by_split[split].insert(scene);
  }
  const int scenes = common.value("scenes", 0);
  std::string missing;
  int n_missing = 0;
  for (int i = 0; i < scenes; ++i) {
    bool complete = !scenes_by_split.empty();
    for (const auto& [split, ids] : scenes_by_split) complete = complete && ids.count(i);
    if (complete) continue;
    if (++n_missing <= 8) missing += (missing.empty() ? "" : ", ") + std::to_string(i);
  }
  if (n_missing > 0 && !o.partial) {
    throw std::invalid_argument(std::to_string(n_missing) + " of " + std::to_string(scenes) +
                                " scenes of the run missing from the inputs (" + missing +
                                (n_missing > 8 ? ", ..." : "") +
                                "): give the other shards, or --partial to merge what is there");
  }
  return common;
}

}  // namespace

MergeResult MergeDatasets(const MergeOptions& o) {
  CheckInputs(o);
  const nlohmann::json identity = MergedIdentity(o);
  const RunRoot root = ReadRunRoot(o);
  ClaimRunFolder(o.out, identity);  // OUT is new, empty, or holds this run already
  WriteRunRoot(root, o.out);
  MergeResult res;
  const std::set<std::string> splits = MergeScenes(o, res);
  BopWriter writer(o.out);
  for (const std::string& split : splits) WriteAllTargets(writer, split);
  if (root.have_knobs && !splits.empty()) {
    WriteDatasetStats(o.out, std::vector<std::string>(splits.begin(), splits.end()), root.knobs);
  }
  if (splits.empty()) WriteAllTargets(writer, "test");
  res.summary = {{"dataset", o.out.string()},
                 {"inputs", o.inputs},
                 {"scenes_copied", res.scenes_copied},
                 {"scenes_already_present", res.scenes_already_present},
                 {"linked", o.link}};
  return res;
}

}  // namespace testbed
