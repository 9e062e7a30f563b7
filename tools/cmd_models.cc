// testbed models list | export | info: the model library from the command line.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <vector>

#include "models/model_io.h"
#include "models/model_library.h"
#include "sim/bop_dataset.h"
#include "tools/cli_common.h"
#include "tools/commands.h"
#include "tools/progress.h"

namespace testbed {
namespace {

ModelLibrary OpenLibrary(const std::vector<std::string>& folders) {
  ModelLibrary lib = ModelLibrary::Default();
  for (const auto& f : folders) lib.AddFolder(f);
  return lib;
}

nlohmann::json InfoJson(const Model& m) {
  const ModelInfo& i = m.info;
  nlohmann::json j = {{"id", m.id},
                      {"name", m.name},
                      {"category", m.category},
                      {"source", m.source},
                      {"textured", m.textured},
                      {"vertices", m.mesh.positions.size()},
                      {"triangles", m.mesh.NumTriangles()},
                      {"materials", m.mesh.materials.size()},
                      {"diameter_m", i.diameter},
                      {"min_m", {i.min.x(), i.min.y(), i.min.z()}},
                      {"size_m", {i.size.x(), i.size.y(), i.size.z()}},
                      {"symmetries_discrete", i.symmetries_discrete.size()},
                      {"symmetries_continuous", i.symmetries_continuous.size()}};
  return j;
}

std::vector<int> ResolveIds(const ModelLibrary& lib, const std::vector<std::string>& names) {
  if (names.empty()) return lib.Ids();
  std::vector<int> ids;
  for (const auto& n : names) {
    char* end = nullptr;
    const long v = std::strtol(n.c_str(), &end, 10);
    const int id = (*end == '\0' && !n.empty()) ? static_cast<int>(v) : lib.IdOf(n);
    if (!lib.Contains(id)) throw std::out_of_range("unknown model id " + n);
    ids.push_back(id);
  }
  return ids;
}

}  // namespace

int RunModels(int argc, char** argv) {
  CLI::App app{"The model library: built-in procedural objects, real models in "
               "assets/models (real models included), and any folder of manifests.",
               "testbed models"};
  std::vector<std::string> folders;
  app.add_option("--library", folders, "extra folder(s) of model manifests (*.json)");
  app.require_subcommand(1);

  CLI::App* list = app.add_subcommand("list", "list ids, names, categories");
  bool list_json = false;
  list->add_flag("--json", list_json, "print JSON instead of a table");

  CLI::App* info = app.add_subcommand("info", "print one model's info (loads its mesh)");
  std::string info_id;
  info->add_option("model", info_id, "model id or name")->required();

  CLI::App* exp = app.add_subcommand("export", "export models as a BOP models/ folder, glTF or OBJ");
  std::string out_dir, format = "bop";
  std::vector<std::string> ids_arg;
  exp->add_option("--out", out_dir, "output folder")->required();
  exp->add_option("--format", format, "bop (PLY in mm + models_info.json), gltf, glb, obj, ply")
      ->check(CLI::IsMember({"bop", "gltf", "glb", "obj", "ply"}));
  exp->add_option("--ids", ids_arg, "model ids or names (default: all)");

  if (int rc = ParseFlags(app, argc, argv); rc >= 0) return rc;
  ModelLibrary lib = OpenLibrary(folders);

  if (*list) {
    nlohmann::json rows = nlohmann::json::array();
    for (const ModelEntry& e : lib.Entries())
      rows.push_back({{"id", e.id}, {"name", e.name}, {"category", e.category},
                      {"textured", e.textured}, {"source", e.source}});
    if (list_json) {
      std::cout << rows.dump(2) << "\n";
    } else {
      std::printf("%5s  %-28s %-10s %-8s %s\n", "id", "name", "category", "textured", "source");
      for (const auto& r : rows)
        std::printf("%5d  %-28s %-10s %-8s %s\n", r["id"].get<int>(),
                    r["name"].get<std::string>().c_str(), r["category"].get<std::string>().c_str(),
                    r["textured"].get<bool>() ? "yes" : "no", r["source"].get<std::string>().c_str());
      std::printf("%zu models\n", rows.size());
    }
    return 0;
  }
  if (*info) {
    const int id = ResolveIds(lib, {info_id}).front();
    std::cout << InfoJson(*lib.Get(id)).dump(2) << "\n";
    return 0;
  }
  // export
  const std::vector<int> ids = ResolveIds(lib, ids_arg);
  const std::filesystem::path out(out_dir);
  if (format == "bop") {
    BopWriter writer(out);
    writer.WriteModels(lib, ids);
    std::printf("wrote %zu models to %s (PLY in mm, models_info.json)\n", ids.size(),
                (out / "models").c_str());
    return 0;
  }
  std::filesystem::create_directories(out);
  Progress bar("export", static_cast<long>(ids.size()));
  for (int id : ids) {
    auto m = lib.Get(id);
    char stem[64];
    std::snprintf(stem, sizeof(stem), "obj_%06d", id);
    const std::filesystem::path file = out / (std::string(stem) + "." + format);
    if (format == "obj") SaveObj(m->mesh, file);
    else if (format == "ply") SavePly(m->mesh, file, 1000.0, true);
    else SaveGltf(m->mesh, file);
    bar.Tick();
  }
  bar.Done();
  std::printf("wrote %zu models to %s as %s\n", ids.size(), out.c_str(), format.c_str());
  return 0;
}

}  // namespace testbed
