// Run identities and the folder-claiming rule (see run_identity.h).
#include "tools/loop/run_identity.h"

#include <stdexcept>
#include <system_error>

#include "core/sha1.h"
#include "tools/loop/files.h"
#include "tools/loop/closed_loop.h"
#include "tools/loop/generate.h"
#include "tools/loop/render_scene.h"

namespace testbed {
namespace {

namespace fs = std::filesystem;

// The flag that sets each identity field, in the order differences are reported.
struct FieldFlag {
  const char* key;
  const char* flag;
};
constexpr FieldFlag kFieldFlags[] = {
    {"command", "the command"},
    {"testbed_version", "testbed version"},
    {"preset", "--preset"},
    {"preset_sha1", "--preset file content"},
    {"seed", "--seed"},
    {"scenes", "--scenes"},
    {"sensor", "--sensor"},
    {"png_level", "--png-level"},
    {"detector", "--detector"},
    {"params_sha1", "--params content"},
    {"dataset", "--dataset"},
    {"vsd", "VSD (--no-vsd)"},
    {"scene", "--scene"},
    {"scene_sha1", "--scene file content"},
};

// SHA-1 of a file's bytes, or of `fallback` when it is not a readable file.
std::string FileSha1(const fs::path& file, const std::string& fallback) {
  std::error_code ec;
  if (!file.empty() && fs::is_regular_file(file, ec)) return Sha1Hex(ReadTextFile(file));
  return Sha1Hex(fallback);
}

std::string AbsoluteText(const fs::path& p) {
  return p.empty() ? "" : fs::absolute(p).lexically_normal().string();
}

std::string Value(const nlohmann::json& j, const char* key) {
  if (!j.is_object() || !j.contains(key)) return "(none)";
  const nlohmann::json& v = j.at(key);
  if (v.is_string()) return v.get<std::string>().empty() ? "\"\"" : v.get<std::string>();
  return v.dump();
}

}  // namespace

nlohmann::json GenerateRunIdentity(const GenerateOptions& o) {
  nlohmann::json id = nlohmann::json::object();
  id["command"] = "generate";
  id["testbed_version"] = TESTBED_VERSION;
  id["preset"] = o.preset.name;
  id["preset_sha1"] = FileSha1(o.preset.source, o.preset.name);
  id["seed"] = o.seed;
  id["scenes"] = o.scenes;
  id["sensor"] = o.sensor;
  id["png_level"] = o.png_level;
  return id;
}

nlohmann::json BenchRunIdentity(const ClosedLoopOptions& o, const std::string& sensor_flag) {
  nlohmann::json id = nlohmann::json::object();
  id["command"] = "bench";
  id["testbed_version"] = TESTBED_VERSION;
  id["preset"] = o.preset.name;
  id["preset_sha1"] = FileSha1(o.preset.source, o.preset.name);
  id["detector"] = o.detector;
  id["params_sha1"] = Sha1Hex(o.params_text);
  id["seed"] = o.seed;
  id["scenes"] = o.scenes;
  id["sensor"] = sensor_flag;
  id["dataset"] = AbsoluteText(o.reuse_dataset);
  id["vsd"] = o.compute_vsd;
  return id;
}

nlohmann::json RenderRunIdentity(const RenderSceneOptions& o) {
  nlohmann::json id = nlohmann::json::object();
  id["command"] = "render";
  id["testbed_version"] = TESTBED_VERSION;
  id["scene"] = AbsoluteText(o.scene);
  id["scene_sha1"] = FileSha1(o.scene, o.scene.string());
  id["sensor"] = o.sensor;
  id["preset"] = o.preset;
  return id;
}

std::optional<nlohmann::json> ReadRunIdentity(const fs::path& dir) {
  const fs::path file = dir / kRunIdentityFile;
  std::error_code ec;
  if (!fs::exists(file, ec)) return std::nullopt;
  nlohmann::json j = nlohmann::json::parse(ReadTextFile(file), nullptr, /*allow_exceptions=*/false);
  if (!j.is_object()) throw std::invalid_argument(file.string() + ": not a run identity (a JSON object)");
  return j;
}

std::string IdentityDifference(const nlohmann::json& stored, const nlohmann::json& wanted) {
  for (const FieldFlag& f : kFieldFlags) {
    const bool in_s = stored.contains(f.key), in_w = wanted.contains(f.key);
    if (!in_s && !in_w) continue;
    if (in_s != in_w || stored.at(f.key) != wanted.at(f.key))
      return std::string(f.flag) + " " + Value(stored, f.key) + ", this run " + f.flag + " " +
             Value(wanted, f.key);
  }
  return stored == wanted ? "" : "fields " + stored.dump() + ", this run " + wanted.dump();
}

void RequireEmptyOrMarkedFolder(const fs::path& dir, const std::string& marker) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec) || fs::is_empty(dir, ec) || fs::exists(dir / marker, ec)) return;
  throw std::invalid_argument(dir.string() + ": not empty and not made by this tool (no " + marker +
                              "); write into a new or empty folder");
}

void ClaimRunFolder(const fs::path& dir, const nlohmann::json& identity) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw std::invalid_argument(dir.string() + ": exists and is not a folder");
  if (const std::optional<nlohmann::json> stored = ReadRunIdentity(dir)) {
    const std::string diff = IdentityDifference(*stored, identity);
    if (diff.empty()) return;  // the same run: resume
    throw std::invalid_argument((dir / kRunIdentityFile).string() + ": the folder holds another run (" +
                                diff + "); use a new --out, or the stored values to resume");
  }
  RequireEmptyOrMarkedFolder(dir, kRunIdentityFile);
  WriteJsonAtomic(dir / kRunIdentityFile, identity);
}

}  // namespace testbed
