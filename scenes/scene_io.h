#pragma once
// Scene JSON files: strict reading, exact writing.
//
//   Scene s = LoadScene("assets/scenes/example_scene.json");      // throws SceneError
//   Scene t = LoadScene(path, ModelLibrary::Builtin());  // also resolves "model" names
//   SaveScene(s, out_dir / "scene.json");                          // tmp file + rename
//   assert(ParseScene(SceneToJson(s), "mem") == s);                // exact round trip
//
// Reading is strict: an unknown key, a wrong type, a missing required field or a value
// outside its range throws SceneError with the message
//   "FILE: /json/pointer: constraint"
// e.g. "tabletop.json: /cameras/0/intrinsics/width: must be > 0, got -640", and malformed
// JSON throws "FILE:LINE:COL: malformed JSON: ...". A key given twice in one object is
// an error too. Writing uses the shortest decimal form that reads back to the same
// double (and to the same float for colours), so ParseScene(SceneToJson(s)) == s.
//
// Schema (units: metres, degrees where a key says _deg; colours sRGB in [0, 1]):
// {
//   "name": "tabletop_0",                        optional, default ""
//   "instances": [                               required (may be empty)
//     {"obj_id": 3,                              int > 0, or instead
//      "model": "screwdriver",                   a model name (needs the ModelLibrary overload)
//      "world_from_obj": POSE,                   required
//      "target": true}                           optional, default true (false: distractor)
//   ],
//   "support": {"enabled": true, "size_x": 1.2, "size_y": 0.8, "texture": "wood",
//               "color": [r, g, b], "texture_scale": 0.5},   optional; every key optional
//   "background": [r, g, b],                     optional
//   "lights": [{"type": "directional", "direction": [x, y, z], "intensity": 0.8},
//              {"type": "point", "position": [x, y, z], "intensity": 0.8}],
//                                                optional (default: one directional light);
//                                                "type" required; the other type's field
//                                                is accepted (kept, unused)
//   "ambient": 0.3,                              optional, >= 0
//   "shadows": false,                            optional
//   "cameras": [                                 required (may be empty)
//     {"name": "cam0",                           optional, default "cam<index>"; unique
//      "sensor": "ideal",                        optional
//      "intrinsics": {"width": 640, "height": 480, "fx": 525, "fy": 525,
//                     "cx": 319.5, "cy": 239.5},   required, all six keys required
//      "world_from_cam": POSE or {"look_at": {"eye": [3], "target": [3], "up": [3]}},
//                                                required; "up" optional (default z)
//      "min_depth": 0.05, "max_depth": 10.0}     optional, 0 <= min_depth < max_depth
//   ]
// }
// POSE is one of
//   {"R": [9 numbers, row-major], "t": [3]}
//   {"rpy_deg": [roll, pitch, yaw], "t": [3]}      R = Rz(yaw) * Ry(pitch) * Rx(roll)
//   {"quat_wxyz": [w, x, y, z], "t": [3]}          |q| within 1e-4 of 1, then normalised
//   [16 numbers]                                   row-major 4x4, last row 0 0 0 1
// with "t" optional (default 0). A rotation matrix with max |R^T R - I| <= 1e-6 is kept
// as written; up to 1e-4 it is re-orthonormalised (nearest rotation); beyond that, or
// with det < 0, it is an error.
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
