#include "models/model_library.h"

#include <algorithm>
#include <stdexcept>

#include "core/asset_paths.h"
#include "core/json_error.h"
#include "models/manifest.h"
#include "models/model_io.h"
#include "models/procedural.h"

namespace testbed {

using models_internal::Manifest;
using models_internal::ParseManifest;

namespace {

// A manifest problem found by the library (not by the reader): "MANIFEST: /KEY: what".
[[noreturn]] void ManifestError(const std::filesystem::path& manifest, const std::string& key,
                                const std::string& what) {
  throw JsonError(manifest.string(), "/" + key, what);
}

const std::vector<Model>& CachedBuiltins() {
  static const std::vector<Model> models = BuiltinModels();
  return models;
}

}  // namespace

ModelLibrary::ModelLibrary(ModelLibrary&&) noexcept = default;
ModelLibrary& ModelLibrary::operator=(ModelLibrary&&) noexcept = default;

ModelLibrary ModelLibrary::Builtin() {
  ModelLibrary lib;
  for (const Model& m : CachedBuiltins()) lib.Add(m);
  return lib;
}

ModelLibrary ModelLibrary::Default() {
  ModelLibrary lib = Builtin();
  const std::filesystem::path folder = AssetsDir() / "models";
  if (std::filesystem::is_directory(folder)) lib.AddFolder(folder);
  return lib;
}

void ModelLibrary::Add(Model model) {
  if (model.id <= 0) {
    throw std::invalid_argument("ModelLibrary::Add: model id must be > 0, got " +
                                std::to_string(model.id));
  }
  if (model.name.empty()) throw std::invalid_argument("ModelLibrary::Add: empty model name");
  std::string err;
  if (!model.mesh.IsValid(&err)) {
    throw std::invalid_argument("ModelLibrary::Add: model " + std::to_string(model.id) + " '" +
                                model.name + "' has an invalid mesh: " + err);
  }
  if (model.info.diameter <= 0 && !model.mesh.positions.empty()) {
    ModelInfo info = ComputeModelInfo(model.mesh);
    info.symmetries_discrete = std::move(model.info.symmetries_discrete);
    info.symmetries_continuous = std::move(model.info.symmetries_continuous);
    model.info = std::move(info);
  }
  std::lock_guard<std::mutex> lock(*mutex_);
  if (slots_.count(model.id)) {
    throw std::invalid_argument("ModelLibrary::Add: duplicate model id " +
                                std::to_string(model.id) + " ('" + model.name + "', already '" +
                                slots_.at(model.id).entry.name + "')");
  }
  for (const auto& [id, slot] : slots_) {
    if (slot.entry.name == model.name) {
      throw std::invalid_argument("ModelLibrary::Add: duplicate model name '" + model.name +
                                  "' (ids " + std::to_string(id) + " and " +
                                  std::to_string(model.id) + ")");
    }
  }
  Slot slot;
  slot.entry.id = model.id;
  slot.entry.name = model.name;
  slot.entry.category = model.category;
  slot.entry.source = model.source;
  slot.entry.textured = model.textured;
  slot.model = std::make_shared<const Model>(std::move(model));
  const int id = slot.entry.id;
  slots_.emplace(id, std::move(slot));
}

void ModelLibrary::AddFolder(const std::filesystem::path& folder) {
  if (!std::filesystem::is_directory(folder)) {
    throw std::runtime_error(folder.string() + ": model folder does not exist");
  }
  std::vector<std::filesystem::path> manifests;
  for (const auto& e : std::filesystem::recursive_directory_iterator(
           folder, std::filesystem::directory_options::follow_directory_symlink)) {
    if (e.is_regular_file() && e.path().extension() == ".json") manifests.push_back(e.path());
  }
  std::sort(manifests.begin(), manifests.end());
  for (const auto& m : manifests) {
    AddManifest(m);
  }
}

void ModelLibrary::AddManifest(const std::filesystem::path& manifest) {
  const Manifest parsed = ParseManifest(manifest);
  if (!std::filesystem::is_regular_file(parsed.file)) {
    ManifestError(manifest, "file", "no such file '" + parsed.file.string() + "'");
  }
  std::lock_guard<std::mutex> lock(*mutex_);
  if (slots_.count(parsed.entry.id)) {
    ManifestError(manifest, "id", "duplicate model id " + std::to_string(parsed.entry.id) +
                                      " (already '" + slots_.at(parsed.entry.id).entry.name +
                                      "')");
  }
  for (const auto& [id, slot] : slots_) {
    if (slot.entry.name == parsed.entry.name) {
      ManifestError(manifest, "name", "duplicate model name '" + parsed.entry.name +
                                          "' (already id " + std::to_string(id) + ")");
    }
  }
  Slot slot;
  slot.entry = parsed.entry;
  slot.manifest = manifest;
  slots_.emplace(parsed.entry.id, std::move(slot));
}

bool ModelLibrary::Contains(int id) const {
  std::lock_guard<std::mutex> lock(*mutex_);
  return slots_.count(id) > 0;
}

std::shared_ptr<const Model> ModelLibrary::Get(int id) const {
  std::lock_guard<std::mutex> lock(*mutex_);
  auto it = slots_.find(id);
  if (it == slots_.end()) throw std::out_of_range("unknown model id " + std::to_string(id));
  const Slot& slot = it->second;
  if (slot.model) return slot.model;
  const Manifest parsed = ParseManifest(slot.manifest);
  auto model = std::make_shared<Model>();
  model->id = slot.entry.id;
  model->name = slot.entry.name;
  model->category = slot.entry.category;
  model->source = parsed.file.string();
  try {
    model->mesh = LoadMesh(parsed.file, parsed.scale);
  } catch (const std::exception& e) {
    ManifestError(slot.manifest, "file", e.what());
  }
  bool has_texture = false;
  for (const Material& m : model->mesh.materials) has_texture |= (m.texture && !m.texture->empty());
  model->textured = slot.entry.textured || has_texture;
  model->info = ComputeModelInfo(model->mesh);
  model->info.symmetries_discrete = parsed.symmetries_discrete;
  model->info.symmetries_continuous = parsed.symmetries_continuous;
  slot.model = model;
  return slot.model;
}

std::vector<int> ModelLibrary::Ids() const {
  std::lock_guard<std::mutex> lock(*mutex_);
  std::vector<int> ids;
  for (const auto& [id, slot] : slots_) ids.push_back(id);
  return ids;
}

std::vector<ModelEntry> ModelLibrary::Entries() const {
  std::lock_guard<std::mutex> lock(*mutex_);
  std::vector<ModelEntry> out;
  for (const auto& [id, slot] : slots_) out.push_back(slot.entry);
  return out;
}

int ModelLibrary::IdOf(const std::string& name) const {
  std::lock_guard<std::mutex> lock(*mutex_);
  for (const auto& [id, slot] : slots_) {
    if (slot.entry.name == name) return id;
  }
  throw std::out_of_range("unknown model name '" + name + "'");
}

}  // namespace testbed
