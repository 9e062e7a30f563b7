#pragma once
// Scene JSON files: strict reading, exact writing.
//
//   Scene s = LoadScene("assets/scenes/example_scene.json");      // throws SceneError
//   Scene t = LoadScene(path, ModelLibrary::Builtin());  // also resolves "model" names
//   SaveScene(s, out_dir / "scene.json");                          // tmp file + rename
//   assert(ParseScene(SceneToJson(s), "mem") == s);                // exact round trip
//
// Reading is strict: an unknown key, a wrong type, a missing required field or a value
// outside its range throws SceneError "FILE: /json/pointer: constraint" (malformed JSON:
// "FILE:LINE:COL: malformed JSON: ..."). Writing uses the shortest decimal form that reads
// back to the same value, so ParseScene(SceneToJson(s)) == s. The file format (every key,
// pose forms, defaults and constraints) is documented in assets/scenes/README.md.
#include <filesystem>
#include <stdexcept>
#include <string>

#include "core/json_error.h"
#include "models/model_library.h"
#include "scenes/scene.h"

namespace testbed {

// Bad scene / preset input: the core reader's error ("FILE: /json/path: constraint").
using SceneError = JsonError;

// Reads and validates a scene file; the file path as given names the source in errors.
Scene LoadScene(const std::filesystem::path& path);
// Also resolves instance "model" names and checks every obj_id is in `library`.
Scene LoadScene(const std::filesystem::path& path, const ModelLibrary& library);

// Parses scene JSON text; `source_name` prefixes error messages (a file name).
Scene ParseScene(const std::string& json_text, const std::string& source_name);
Scene ParseScene(const std::string& json_text, const std::string& source_name,
                 const ModelLibrary& library);

// Pretty-printed JSON (2-space indent) that ParseScene reads back to an equal Scene.
// Poses are written as {"R": [9], "t": [3]}.
std::string SceneToJson(const Scene& scene);

// Writes SceneToJson(scene) to `path` via a temporary file in the same folder and a
// rename (readers never see a partial file). Creates the parent folder. Throws
// SceneError if the scene is invalid or on an I/O failure.
void SaveScene(const Scene& scene, const std::filesystem::path& path);

}  // namespace testbed
