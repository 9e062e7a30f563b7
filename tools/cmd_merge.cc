// testbed merge DIR... --out DIR: merges the shard folders of one `generate` run into one
// dataset identical to the unsharded run.
//
// Checks that every input is a dataset of the same run (camera.json, models/ and every
// other root file byte-identical, same generator knobs in stats.json), copies (or with
// --link hard-links) every complete scene folder into OUT (through a *.partial folder
// and a rename, so an interrupted merge never leaves a scene that looks complete), and
// recomputes test_targets_bop19.json and stats.json over all scenes like generate does.
// A scene present in several inputs (or already in OUT) must be byte-identical there.
// The generate_*_of_*.json timing summaries of the inputs are copied as they are; the
// merge's own JSON summary is printed (a file in OUT would break the identity).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>

#include "sim/bop_dataset.h"
#include "tools/cli_common.h"
#include "tools/dataset_common.h"
#include "tools/commands.h"

namespace testbed {

// tools/cmd_generate.cc.
void WriteDatasetStats(const std::filesystem::path& root, const std::vector<std::string>& splits,
                       const nlohmann::json& knobs);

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
  return targets || name == "stats.json" ||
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

}  // namespace

int RunMerge(int argc, char** argv) {
  CLI::App app{"Merge the shard folders of one `testbed generate` run into one dataset "
               "(identical to the unsharded run); recomputes test_targets_bop19.json and "
               "stats.json.",
               "testbed merge"};
  std::vector<std::string> inputs;
  std::string out_dir;
  int threads = 0;
  bool link = false;
  app.add_option("inputs", inputs, "shard dataset folders")->required();
  app.add_option("--out", out_dir, "merged dataset folder")->required();
  app.add_flag("--link", link, "hard-link scene files instead of copying them");
  AddThreadsFlag(app, threads);
  if (int rc = ParseFlags(app, argc, argv); rc >= 0) return rc;

  const fs::path out(out_dir);
  std::error_code ec;
  for (const std::string& in : inputs) {
    if (!fs::is_directory(in, ec)) throw std::invalid_argument(in + ": not a directory");
    bool has_camera = fs::is_regular_file(fs::path(in) / "camera.json", ec);
    for (const auto& e : fs::directory_iterator(in)) {  // a rig: camera_{type}.json
      const std::string n = e.path().filename().string();
      has_camera = has_camera || (e.is_regular_file() && n.rfind("camera_", 0) == 0 &&
                                  n.size() > 5 && n.compare(n.size() - 5, 5, ".json") == 0);
    }
    if (!has_camera)
      throw std::invalid_argument(in + ": not a dataset of `testbed generate` (no camera.json)");
    if (fs::exists(out, ec) && fs::equivalent(in, out, ec))
      throw std::invalid_argument(in + ": --out must differ from the inputs");
  }

  // Root files and models/ must agree across inputs.
  std::map<std::string, std::string> root_files;  // name -> bytes
  std::string root_from;
  std::map<std::string, std::string> models;
  nlohmann::json knobs;
  bool have_knobs = false;
  for (const std::string& in : inputs) {
    std::map<std::string, std::string> mine;
    for (const auto& e : fs::directory_iterator(in)) {
      const std::string name = e.path().filename().string();
      if (e.is_regular_file() && !IsDerivedRootFile(name)) mine[name] = ReadBytes(e.path());
    }
    if (root_from.empty()) {
      root_files = mine;
      root_from = in;
    } else {
      std::set<std::string> names;
      for (const auto& [n, b] : root_files) names.insert(n);
      for (const auto& [n, b] : mine) names.insert(n);
      for (const std::string& n : names) {
        if (!root_files.count(n) || !mine.count(n) || root_files[n] != mine[n]) {
          throw std::invalid_argument(in + "/" + n + ": differs from " + root_from + "/" + n +
                                      " (not shards of one run?)");
        }
      }
    }
    const fs::path mdir = fs::path(in) / "models";
    if (fs::is_directory(mdir, ec)) {
      const auto m = Files(mdir);
      if (models.empty()) {
        models = m;
      } else if (m != models) {
        throw std::invalid_argument(mdir.string() + ": differs from " + root_from +
                                    "/models (not shards of one run?)");
      }
    }
    const fs::path stats = fs::path(in) / "stats.json";
    if (fs::is_regular_file(stats, ec)) {
      const nlohmann::json s = nlohmann::json::parse(ReadBytes(stats));
      if (s.contains("knobs")) {
        if (have_knobs && s["knobs"] != knobs)
          throw std::invalid_argument(stats.string() + ": generator knobs differ from the other inputs'");
        knobs = s["knobs"];
        have_knobs = true;
      }
    }
  }

  fs::create_directories(out);
  for (const auto& [name, bytes] : root_files) {
    std::ofstream(out / name, std::ios::binary) << bytes;
  }
  if (!models.empty()) {
    for (const auto& [rel, bytes] : models) {
      fs::create_directories((out / "models" / rel).parent_path());
      std::ofstream(out / "models" / rel, std::ios::binary) << bytes;
    }
  }

  // Scenes.
  int copied = 0, identical = 0;
  std::set<std::string> splits;
  std::map<std::pair<std::string, int>, fs::path> source_of;  // (split, scene) -> folder
  for (const std::string& in : inputs) {
    BopReader reader(in);
    for (const std::string& split : reader.Splits()) {
      for (int scene_id : reader.Scenes(split)) {
        char name[32];
        std::snprintf(name, sizeof(name), "%06d", scene_id);
        const fs::path from = fs::path(in) / split / name;
        const fs::path to = out / split / name;
        splits.insert(split);
        auto [it, fresh] = source_of.emplace(std::make_pair(split, scene_id), from);
        if (!fresh || fs::exists(to / "scene_gt.json", ec)) {
          const fs::path other = fresh ? to : it->second;
          if (Files(from) != Files(other)) {
            throw std::invalid_argument(from.string() + ": differs from " + other.string() +
                                        " (the same scene of two different runs?)");
          }
          ++identical;
          continue;
        }
        const fs::path partial = out / split / (std::string(name) + ".partial");
        fs::remove_all(partial);
        CopyTree(from, partial, link);
        fs::rename(partial, to);
        ++copied;
      }
    }
    for (const auto& e : fs::directory_iterator(in)) {
      const std::string n = e.path().filename().string();
      if (e.is_regular_file() && n.rfind("generate_", 0) == 0)
        fs::copy_file(e.path(), out / n, fs::copy_options::overwrite_existing);
    }
  }

  BopWriter writer(out);
  for (const std::string& split : splits) WriteAllTargets(writer, split);
  if (have_knobs && !splits.empty()) {
    WriteDatasetStats(out, std::vector<std::string>(splits.begin(), splits.end()), knobs);
  }
  if (splits.empty()) WriteAllTargets(writer, "test");

  const nlohmann::json summary = {{"dataset", out.string()},
                                  {"inputs", inputs},
                                  {"scenes_copied", copied},
                                  {"scenes_already_present", identical},
                                  {"linked", link}};
  // No summary file in OUT: the merged folder must equal the unsharded run's. The JSON
  // summary goes to stdout after the human one.
  std::printf("%s: merged %zu inputs, %d scenes copied%s, %d already present\n%s\n", out.c_str(),
              inputs.size(), copied, link ? " (hard links)" : "", identical, summary.dump().c_str());
  return 0;
}

}  // namespace testbed
