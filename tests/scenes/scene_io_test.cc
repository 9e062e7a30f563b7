// Scene JSON: exact round trips over random scenes, pose forms, and every kind of bad
// input giving "FILE: /json/pointer: constraint".
#include "scenes/scene_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "test_library.h"
#include "tests/test_paths.h"

namespace testbed {
namespace {

using nlohmann::json;

const char* kMinimal = R"({
  "name": "minimal",
  "instances": [
    {"obj_id": 3, "world_from_obj": {"R": [1, 0, 0, 0, 1, 0, 0, 0, 1], "t": [0.1, 0, 0]}}
  ],
  "cameras": [
    {"name": "cam0",
     "intrinsics": {"width": 640, "height": 480, "fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5},
     "world_from_cam": {"look_at": {"eye": [1, 0, 1], "target": [0, 0, 0]}}}
  ]
})";

// Parses `j` and returns the SceneError message ("" if it parsed).
std::string ErrorOf(const json& j, const std::string& source = "tabletop.json") {
  try {
    ParseScene(j.dump(), source);
  } catch (const SceneError& e) {
    return e.what();
  }
  return "";
}

std::string ErrorOfText(const std::string& text, const std::string& source = "tabletop.json") {
  try {
    ParseScene(text, source);
  } catch (const SceneError& e) {
    return e.what();
  }
  return "";
}

void ExpectError(const json& j, const std::string& path, const std::string& words) {
  const std::string msg = ErrorOf(j);
  ASSERT_FALSE(msg.empty()) << "expected an error at " << path << " for " << j.dump();
  EXPECT_EQ(msg.rfind("tabletop.json: " + path + ": ", 0), 0u) << msg;
  EXPECT_NE(msg.find(words), std::string::npos) << msg;
}

TEST(SceneIo, MinimalParsesWithDefaults) {
  const Scene s = ParseScene(kMinimal, "minimal.json");
  EXPECT_EQ(s.name, "minimal");
  ASSERT_EQ(s.instances.size(), 1u);
  EXPECT_EQ(s.instances[0].obj_id, 3);
  EXPECT_TRUE(s.instances[0].is_target);
  EXPECT_EQ(s.instances[0].world_from_obj.translation(), Eigen::Vector3d(0.1, 0, 0));
  ASSERT_EQ(s.cameras.size(), 1u);
  EXPECT_EQ(s.cameras[0].sensor, "ideal");
  EXPECT_EQ(s.cameras[0].intrinsics.width, 640);
  // look_at: the camera looks at the origin.
  const Eigen::Vector3d z = s.cameras[0].world_from_cam.linear().col(2);
  EXPECT_LT((z - Eigen::Vector3d(-1, 0, -1).normalized()).norm(), 1e-12);
  const Scene defaults;
  EXPECT_TRUE(s.support == defaults.support);
  EXPECT_TRUE(s.lights == defaults.lights);
  EXPECT_EQ(s.ambient, defaults.ambient);
}

TEST(SceneIo, RoundTripIsExactOverRandomScenes) {
  for (std::uint64_t seed = 0; seed < 300; ++seed) {
    const Scene s = scenes_test::RandomScene(seed);
    std::string err;
    ASSERT_TRUE(s.IsValid(&err)) << err;
    const std::string text = SceneToJson(s);
    const Scene back = ParseScene(text, "roundtrip.json");
    ASSERT_TRUE(back == s) << "seed " << seed << "\n" << text;
    // Writing again gives the same text.
    ASSERT_EQ(SceneToJson(back), text);
  }
}

TEST(SceneIo, PoseFormsAgree) {
  // The same pose given as R, rpy, quaternion and a 4x4 matrix.
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(-0.3, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  const Eigen::Quaterniond q(R);
  const double deg = 180.0 / M_PI;
  json r = json::array(), m = json::array();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r.push_back(R(i, j));
  }
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) m.push_back(R(i, j));
    m.push_back(i * 0.5);
  }
  for (double v : {0.0, 0.0, 0.0, 1.0}) m.push_back(v);
  const json t = {0.0, 0.5, 1.0};
  const std::vector<json> forms = {
      {{"R", r}, {"t", t}},
      {{"rpy_deg", {0.2 * deg, -0.3 * deg, 0.7 * deg}}, {"t", t}},
      {{"quat_wxyz", {q.w(), q.x(), q.y(), q.z()}}, {"t", t}},
      m};
  for (const json& pose : forms) {
    json j = json::parse(kMinimal);
    j["instances"][0]["world_from_obj"] = pose;
    const Scene s = ParseScene(j.dump(), "forms.json");
    const Eigen::Isometry3d& T = s.instances[0].world_from_obj;
    EXPECT_LT((T.linear() - R).cwiseAbs().maxCoeff(), 1e-12) << pose.dump();
    EXPECT_LT((T.translation() - Eigen::Vector3d(0, 0.5, 1)).norm(), 1e-15) << pose.dump();
  }
}

TEST(SceneIo, SlightlyOffRotationIsReorthonormalised) {
  json j = json::parse(kMinimal);
  j["instances"][0]["world_from_obj"]["R"] = {1.00002, 0, 0, 0, 1, 0.00001, 0, 0, 1};
  const Scene s = ParseScene(j.dump(), "near.json");
  const Eigen::Matrix3d R = s.instances[0].world_from_obj.linear();
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NE(R(0, 0), 1.00002);
  EXPECT_NEAR(R(0, 0), 1.0, 1e-4);
}

TEST(SceneIo, ModelNamesNeedALibrary) {
  json j = json::parse(kMinimal);
  j["instances"][0].erase("obj_id");
  j["instances"][0]["model"] = "box_7";
  const ModelLibrary lib = scenes_test::BoxLibrary();
  const Scene s = ParseScene(j.dump(), "named.json", lib);
  EXPECT_EQ(s.instances[0].obj_id, 7);
  ExpectError(j, "/instances/0/model", "model library");
  j["instances"][0]["model"] = "no_such_model";
  try {
    ParseScene(j.dump(), "named.json", lib);
    ADD_FAILURE() << "unknown model name accepted";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("named.json: /instances/0/model: unknown model name"),
              std::string::npos)
        << e.what();
  }
  json k = json::parse(kMinimal);
  k["instances"][0]["obj_id"] = 99;
  try {
    ParseScene(k.dump(), "ids.json", lib);
    ADD_FAILURE() << "unknown id accepted";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.json_path(), "/instances/0/obj_id");
  }
}

TEST(SceneIo, BadInputNamesFileAndPath) {
  const json base = json::parse(kMinimal);
  {
    json j = base;
    j["cameras"][0]["intrinsics"]["width"] = -640;
    const std::string msg = ErrorOf(j);
    EXPECT_EQ(msg, "tabletop.json: /cameras/0/intrinsics/width: must be > 0, got -640");
  }
  {
    json j = base;
    j["cameras"][0]["intrinsics"]["height"] = 0;
    ExpectError(j, "/cameras/0/intrinsics/height", "must be > 0");
  }
  {  // camera names become file names: one safe path component (issue 19, item 5)
    for (const char* bad : {"../../evil", "a/b", "..", "", "x y"}) {
      json j = base;
      j["cameras"][0]["name"] = bad;
      ExpectError(j, "/cameras/0/name", "must be a non-empty name of letters, digits");
    }
    json j = base;
    j["cameras"][0]["name"] = "left.cam_2-a";
    EXPECT_EQ(ErrorOf(j), "");
  }
  {  // absurd positions (issue 19, item 6: 1e308 m wrote null millimetres)
    json j = base;
    j["instances"][0]["world_from_obj"]["t"] = {1e308, 0, 0};
    ExpectError(j, "/instances/0/world_from_obj/t", "must be within +-10000 m of the origin");
    j = base;
    j["instances"][0]["world_from_obj"]["t"] = {9999, 0, 0};
    EXPECT_EQ(ErrorOf(j), "");
  }
  {  // unknown keys, at the root and nested
    json j = base;
    j["colour"] = 1;
    ExpectError(j, "/colour", "unknown key");
    j = base;
    j["cameras"][0]["intrinsics"]["k1"] = 0.1;
    ExpectError(j, "/cameras/0/intrinsics/k1", "unknown key");
    j = base;
    j["instances"][0]["world_from_obj"]["scale"] = 2;
    ExpectError(j, "/instances/0/world_from_obj/scale", "unknown key");
  }
  {  // wrong types
    json j = base;
    j["cameras"][0]["intrinsics"]["fx"] = "525";
    ExpectError(j, "/cameras/0/intrinsics/fx", "must be a number");
    j = base;
    j["cameras"][0]["intrinsics"]["width"] = 640.5;
    ExpectError(j, "/cameras/0/intrinsics/width", "must be an integer");
    j = base;
    j["instances"][0]["target"] = 1;
    ExpectError(j, "/instances/0/target", "true or false");
    j = base;
    j["instances"] = json::object();
    ExpectError(j, "/instances", "must be an array");
    j = base;
    j["instances"][0]["world_from_obj"]["t"] = {1, 2};
    ExpectError(j, "/instances/0/world_from_obj/t", "3 numbers");
    j = base;
    j["background"] = {0.5, 2.0, 0.1};
    ExpectError(j, "/background/1", "[0, 1]");
  }
  {  // missing required fields
    json j = base;
    j.erase("cameras");
    ExpectError(j, "/cameras", "required");
    j = base;
    j["cameras"][0]["intrinsics"].erase("cy");
    ExpectError(j, "/cameras/0/intrinsics/cy", "required");
    j = base;
    j["instances"][0].erase("world_from_obj");
    ExpectError(j, "/instances/0/world_from_obj", "required");
    j = base;
    j["lights"] = {{{"intensity", 0.5}}};
    ExpectError(j, "/lights/0/type", "required");
    j = base;
    j["lights"] = {{{"type", "point"}}};
    ExpectError(j, "/lights/0/position", "required");
  }
  {  // non-orthonormal rotation, reflection, bad quaternion, bad matrix
    json j = base;
    j["instances"][0]["world_from_obj"]["R"] = {1, 0.01, 0, 0, 1, 0, 0, 0, 1};
    ExpectError(j, "/instances/0/world_from_obj/R", "not orthonormal");
    j["instances"][0]["world_from_obj"]["R"] = {-1, 0, 0, 0, 1, 0, 0, 0, 1};
    ExpectError(j, "/instances/0/world_from_obj/R", "det");
    j = base;
    j["instances"][0]["world_from_obj"] = {{"quat_wxyz", {1, 0, 0, 0.1}}};
    ExpectError(j, "/instances/0/world_from_obj/quat_wxyz", "unit norm");
    j = base;
    j["instances"][0]["world_from_obj"] = {{"t", {0, 0, 0}}};
    ExpectError(j, "/instances/0/world_from_obj", "exactly one");
    j = base;
    j["instances"][0]["world_from_obj"] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 1, 1};
    ExpectError(j, "/instances/0/world_from_obj", "last row");
  }
  {  // other ranges and constraints
    json j = base;
    j["instances"][0]["obj_id"] = 0;
    ExpectError(j, "/instances/0/obj_id", "must be > 0");
    j = base;
    j["cameras"].push_back(j["cameras"][0]);
    ExpectError(j, "/cameras/1/name", "duplicate camera name");
    j = base;
    j["cameras"][0]["min_depth"] = 2;
    j["cameras"][0]["max_depth"] = 1;
    ExpectError(j, "/cameras/0/max_depth", "must be > min_depth");
    j = base;
    j["lights"] = {{{"type", "spot"}, {"direction", {0, 0, -1}}}};
    ExpectError(j, "/lights/0/type", "\"directional\" or \"point\"");
    j = base;
    j["support"]["size_x"] = -1;
    ExpectError(j, "/support/size_x", "must be > 0");
    j = base;
    j["ambient"] = -0.1;
    ExpectError(j, "/ambient", "must be >= 0");
    j = base;
    j["cameras"][0]["world_from_cam"] = {{"look_at", {{"eye", {0, 0, 0}}, {"target", {0, 0, 0}}}}};
    ExpectError(j, "/cameras/0/world_from_cam/look_at", "must differ");
  }
  {  // the root itself
    const std::string msg = ErrorOf(json::array());
    EXPECT_EQ(msg.rfind("tabletop.json: /: must be an object", 0), 0u) << msg;
  }
}

TEST(SceneIo, DuplicateKeyIsAnError) {
  const std::string text = R"({"instances": [], "cameras": [], "name": "a",
    "support": {"size_x": 1, "size_x": 2}})";
  const std::string msg = ErrorOfText(text);
  EXPECT_EQ(msg, "tabletop.json: /support/size_x: duplicate key");
  const std::string msg2 = ErrorOfText(
      R"({"instances": [{"obj_id": 1, "obj_id": 2, "world_from_obj": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1]}], "cameras": []})");
  EXPECT_EQ(msg2, "tabletop.json: /instances/0/obj_id: duplicate key");
}

TEST(SceneIo, MalformedJsonGivesLineAndColumn) {
  // Line 3 is missing a comma after "a".
  const std::string text = "{\n  \"name\": \"x\",\n  \"instances\": [] \"cameras\": []\n}\n";
  try {
    ParseScene(text, "broken.json");
    FAIL() << "malformed JSON accepted";
  } catch (const SceneError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(e.line(), 3);
    EXPECT_GT(e.column(), 1);
    EXPECT_EQ(msg.rfind("broken.json:3:", 0), 0u) << msg;
    EXPECT_NE(msg.find("malformed JSON"), std::string::npos) << msg;
    EXPECT_EQ(msg.find("[json.exception"), std::string::npos) << msg;
  }
  // Truncated file: error on the last line.
  try {
    ParseScene("{\n\"name\": \"x\",\n\"instances\": [", "cut.json");
    FAIL() << "truncated JSON accepted";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.line(), 3);
    EXPECT_EQ(std::string(e.what()).rfind("cut.json:3:", 0), 0u) << e.what();
  }
}

TEST(SceneIo, MissingFileNamesTheFile) {
  const std::filesystem::path p = std::filesystem::temp_directory_path() / "no_such_scene_xyz.json";
  try {
    LoadScene(p);
    FAIL() << "missing file accepted";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("no such file"), std::string::npos) << e.what();
  }
}

TEST(SceneIo, SaveAndLoadFile) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("scene_io_test_" + std::to_string(::getpid()));
  const std::filesystem::path p = dir / "sub" / "scene.json";
  const Scene s = scenes_test::RandomScene(42);
  SaveScene(s, p);
  EXPECT_TRUE(std::filesystem::exists(p));
  EXPECT_FALSE(std::filesystem::exists(p.string() + ".tmp"));
  EXPECT_TRUE(LoadScene(p) == s);
  // An invalid scene is not written.
  Scene bad = s;
  bad.instances.push_back({-1, Eigen::Isometry3d::Identity(), true});
  EXPECT_THROW(SaveScene(bad, dir / "bad.json"), SceneError);
  EXPECT_FALSE(std::filesystem::exists(dir / "bad.json"));
  // Errors in a loaded file name the file.
  {
    std::ofstream out(dir / "neg.json");
    json j = json::parse(kMinimal);
    j["cameras"][0]["intrinsics"]["width"] = -640;
    out << j.dump(2);
  }
  try {
    LoadScene(dir / "neg.json");
    ADD_FAILURE() << "bad file accepted";
  } catch (const SceneError& e) {
    EXPECT_EQ(std::string(e.what()),
              (dir / "neg.json").string() + ": /cameras/0/intrinsics/width: must be > 0, got -640");
  }
  std::filesystem::remove_all(dir);
}

TEST(SceneIo, ShippedExampleSceneLoads) {
  const std::filesystem::path p =
      std::filesystem::path(TESTBED_SOURCE_DIR) / "assets" / "scenes" / "example_scene.json";
  const Scene s = LoadScene(p);
  EXPECT_EQ(s.instances.size(), 4u);
  ASSERT_EQ(s.cameras.size(), 1u);
  std::string err;
  EXPECT_TRUE(s.IsValid(&err)) << err;
  // Every object is in front of the camera and inside the image.
  const CameraSpec& c = s.cameras[0];
  for (const ObjectInstance& inst : s.instances) {
    const Eigen::Vector3d p_cam = c.world_from_cam.inverse() * inst.world_from_obj.translation();
    ASSERT_GT(p_cam.z(), 0.3);
    const double u = c.intrinsics.fx * p_cam.x() / p_cam.z() + c.intrinsics.cx;
    const double v = c.intrinsics.fy * p_cam.y() / p_cam.z() + c.intrinsics.cy;
    EXPECT_GT(u, 0);
    EXPECT_LT(u, c.intrinsics.width);
    EXPECT_GT(v, 0);
    EXPECT_LT(v, c.intrinsics.height);
  }
  EXPECT_TRUE(ParseScene(SceneToJson(s), "again") == s);
}

}  // namespace
}  // namespace testbed
