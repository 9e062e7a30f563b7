#include "scenes/scene_io.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <set>
#include <sstream>
#include <system_error>

#include "scenes/scene_json.h"

namespace testbed {

using scenes_internal::Json;
using scenes_internal::JsonCursor;
using scenes_internal::JsonObject;

namespace {

std::string ReadFileText(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    throw SceneError(path.string(), "", "cannot open file: no such file");
  }
  if (std::filesystem::is_directory(path, ec)) {
    throw SceneError(path.string(), "", "cannot open file: is a directory");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SceneError(path.string(), "", "cannot open file for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw SceneError(path.string(), "", "read error");
  return ss.str();
}

ObjectInstance ParseInstance(const JsonCursor& c, const ModelLibrary* lib) {
  ObjectInstance inst;
  JsonObject o(c, {"obj_id", "model", "world_from_obj", "target", "track"});
  auto id = o.Optional("obj_id");
  auto model = o.Optional("model");
  if (id && model) c.Fail("give one of \"obj_id\" or \"model\", not both");
  if (!id && !model) c.Fail("needs \"obj_id\" (or \"model\")");
  if (id) {
    inst.obj_id = id->Int();
    if (inst.obj_id <= 0) id->Fail("must be > 0, got " + std::to_string(inst.obj_id));
    if (lib && !lib->Contains(inst.obj_id)) {
      id->Fail("unknown model id " + std::to_string(inst.obj_id));
    }
  } else {
    const std::string name = model->String();
    if (!lib) model->Fail("model names need a model library; give \"obj_id\" instead");
    try {
      inst.obj_id = lib->IdOf(name);
    } catch (const std::out_of_range&) {
      model->Fail("unknown model name \"" + name + "\"");
    }
  }
  inst.world_from_obj = scenes_internal::ParsePose(o.Required("world_from_obj"), false);
  if (auto t = o.Optional("target")) inst.is_target = t->Bool();
  if (auto t = o.Optional("track")) {
    for (std::size_t f = 0, n = t->ArraySize(); f < n; ++f) {
      const JsonCursor e = t->At(f);
      JsonObject k(e, {"obj_id", "world_from_obj"});
      InstanceKey key;
      const JsonCursor kid = k.Required("obj_id");
      key.obj_id = kid.Int();
      if (key.obj_id <= 0) kid.Fail("must be > 0, got " + std::to_string(key.obj_id));
      if (lib && !lib->Contains(key.obj_id)) kid.Fail("unknown model id " + std::to_string(key.obj_id));
      key.world_from_obj = scenes_internal::ParsePose(k.Required("world_from_obj"), false);
      inst.track.push_back(key);
    }
    if (inst.track.empty()) t->Fail("must list at least one key (omit it for a static instance)");
    if (!(inst.track[0] == InstanceKey{inst.obj_id, inst.world_from_obj})) {
      t->At(0).Fail("must equal the instance's obj_id and world_from_obj (the step-0 key)");
    }
  }
  return inst;
}

CameraSpec ParseCamera(const JsonCursor& c, std::size_t index) {
  CameraSpec cam;
  cam.name = "cam" + std::to_string(index);
  JsonObject o(c, {"name", "sensor", "intrinsics", "world_from_cam", "min_depth", "max_depth",
                   "frame"});
  if (auto v = o.Optional("name")) {
    cam.name = v->String();
    // Names become file names (NAME_rgb.png previews): one path component of safe
    // characters, never "." or "..".
    const bool safe = std::all_of(cam.name.begin(), cam.name.end(), [](char ch) {
      return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-' || ch == '.';
    });
    if (cam.name.empty() || !safe || cam.name == "." || cam.name == "..") {
      v->Fail("must be a non-empty name of letters, digits, '_', '-' and '.' (it names files), got \"" +
              cam.name + "\"");
    }
  }
  if (auto v = o.Optional("sensor")) {
    cam.sensor = v->String();
    if (cam.sensor.empty()) v->Fail("must not be empty");
  }
  cam.intrinsics = scenes_internal::ParseIntrinsics(o.Required("intrinsics"));
  cam.world_from_cam = scenes_internal::ParsePose(o.Required("world_from_cam"), true);
  if (auto v = o.Optional("min_depth")) cam.min_depth_m = v->NonNegativeDouble();
  if (auto v = o.Optional("max_depth")) {
    cam.max_depth_m = v->PositiveDouble();
    if (cam.max_depth_m <= cam.min_depth_m) {
      std::ostringstream os;
      os.precision(17);
      os << "must be > min_depth (" << cam.min_depth_m << "), got " << cam.max_depth_m;
      v->Fail(os.str());
    }
  } else if (cam.max_depth_m <= cam.min_depth_m) {
    o.Required("min_depth").Fail("must be < max_depth (10 by default)");
  }
  if (auto v = o.Optional("frame")) {
    cam.frame = v->Int();
    if (cam.frame < 0) v->Fail("must be >= 0, got " + std::to_string(cam.frame));
  }
  return cam;
}

Scene ParseSceneImpl(const std::string& text, const std::string& source,
                     const ModelLibrary* lib) {
  const Json j = scenes_internal::ParseJsonText(text, source);
  const JsonCursor root{&j, source, ""};
  JsonObject o(root, {"name", "instances", "support", "background", "lights", "ambient",
                      "shadows", "cameras"});
  Scene s;
  if (auto v = o.Optional("name")) s.name = v->String();
  const JsonCursor instances = o.Required("instances");
  for (std::size_t i = 0, n = instances.ArraySize(); i < n; ++i) {
    s.instances.push_back(ParseInstance(instances.At(i), lib));
  }
  if (auto v = o.Optional("support")) s.support = scenes_internal::ParseSupport(*v);
  if (auto v = o.Optional("background")) s.background = v->Color();
  if (auto v = o.Optional("lights")) {
    s.lights.clear();
    for (std::size_t i = 0, n = v->ArraySize(); i < n; ++i) {
      s.lights.push_back(scenes_internal::ParseLight(v->At(i)));
    }
  }
  if (auto v = o.Optional("ambient")) s.ambient = v->NonNegativeDouble();
  if (auto v = o.Optional("shadows")) s.shadows = v->Bool();
  const JsonCursor cameras = o.Required("cameras");
  std::set<std::string> names;
  for (std::size_t i = 0, n = cameras.ArraySize(); i < n; ++i) {
    s.cameras.push_back(ParseCamera(cameras.At(i), i));
    if (!names.insert(s.cameras.back().name).second) {
      const JsonCursor c = cameras.At(i);
      (c.value->contains("name") ? c.Key("name") : c)
          .Fail("duplicate camera name \"" + s.cameras.back().name + "\"");
    }
  }
  std::string error;
  if (!s.IsValid(&error)) throw SceneError(source, "/", error);  // safety net
  return s;
}

}  // namespace

Scene ParseScene(const std::string& json_text, const std::string& source_name) {
  return ParseSceneImpl(json_text, source_name, nullptr);
}

Scene ParseScene(const std::string& json_text, const std::string& source_name,
                 const ModelLibrary& library) {
  return ParseSceneImpl(json_text, source_name, &library);
}

Scene LoadScene(const std::filesystem::path& path) {
  return ParseSceneImpl(ReadFileText(path), path.string(), nullptr);
}

Scene LoadScene(const std::filesystem::path& path, const ModelLibrary& library) {
  return ParseSceneImpl(ReadFileText(path), path.string(), &library);
}

std::string SceneToJson(const Scene& s) {
  Json j;
  j["name"] = s.name;
  j["instances"] = Json::array();
  for (const ObjectInstance& inst : s.instances) {
    Json ij{{"obj_id", inst.obj_id},
            {"world_from_obj", scenes_internal::PoseToJson(inst.world_from_obj)},
            {"target", inst.is_target}};
    if (!inst.track.empty()) {
      ij["track"] = Json::array();
      for (const InstanceKey& k : inst.track) {
        ij["track"].push_back(Json{{"obj_id", k.obj_id},
                                   {"world_from_obj", scenes_internal::PoseToJson(k.world_from_obj)}});
      }
    }
    j["instances"].push_back(ij);
  }
  j["support"] = scenes_internal::SupportToJson(s.support);
  j["background"] = Json::array({scenes_internal::ReadableFloat(s.background.x()),
                                 scenes_internal::ReadableFloat(s.background.y()),
                                 scenes_internal::ReadableFloat(s.background.z())});
  j["lights"] = Json::array();
  for (const Light& l : s.lights) j["lights"].push_back(scenes_internal::LightToJson(l));
  j["ambient"] = s.ambient;
  j["shadows"] = s.shadows;
  j["cameras"] = Json::array();
  for (const CameraSpec& c : s.cameras) {
    j["cameras"].push_back(Json{{"name", c.name},
                                {"sensor", c.sensor},
                                {"intrinsics", scenes_internal::IntrinsicsToJson(c.intrinsics)},
                                {"world_from_cam", scenes_internal::PoseToJson(c.world_from_cam)},
                                {"min_depth", c.min_depth_m},
                                {"max_depth", c.max_depth_m}});
    if (c.frame != 0) j["cameras"].back()["frame"] = c.frame;
  }
  return scenes_internal::PrettyDump(j) + "\n";
}

void SaveScene(const Scene& scene, const std::filesystem::path& path) {
  std::string error;
  if (!scene.IsValid(&error)) throw SceneError(path.string(), "", "invalid scene: " + error);
  const std::string text = SceneToJson(scene);
  std::error_code ec;
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ec);
  if (ec) throw SceneError(path.string(), "", "cannot create folder: " + ec.message());
  std::filesystem::path tmp = path;
  tmp += ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw SceneError(tmp.string(), "", "cannot open file for writing");
    out << text;
    out.flush();
    if (!out) throw SceneError(tmp.string(), "", "write error");
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw SceneError(path.string(), "", "cannot rename temporary file into place");
  }
}

}  // namespace testbed
