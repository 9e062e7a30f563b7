// Sensor presets: every shipped preset loads, strict errors name the field, "ideal" is
// built in; the ideal model equals the renderer; the BOP writer's sensor layers.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "sim/bop_dataset.h"
#include "sim/sensor.h"
#include "tests/sim/sensor_test_util.h"
#include "tools/sensor_choice.h"

namespace testbed {
namespace {

std::string ErrorOf(const std::string& text) {
  try {
    ParseSensorPreset(text, "bad.json");
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(SensorPreset, ShippedPresetsLoad) {
  const auto names = ListSensorPresets();
  for (const char* n : {"ideal", "kinect_v1", "structured_light_hq", "azure_kinect_nfov",
                        "zed_2k", "realsense_d435", "intel_d415"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
    const SensorPreset p = LoadSensorPreset(n);
    EXPECT_EQ(p.name, n);
  }
  EXPECT_EQ(LoadSensorPreset("kinect_v1").type, SensorType::kStructuredLight);
  EXPECT_EQ(LoadSensorPreset("kinect_v1").intrinsics->fx, 580.0);
  EXPECT_EQ(LoadSensorPreset("azure_kinect_nfov").type, SensorType::kTimeOfFlight);
  EXPECT_TRUE(LoadSensorPreset("zed_2k").faithful);
}

TEST(SensorPreset, StrictErrorsNameTheField) {
  EXPECT_NE(ErrorOf(R"({"type": "structured_light", "structured_light": {"baseline_m": -0.1}})")
                .find("bad.json: /structured_light/baseline_m: must be > 0"),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"type": "tof", "tof": {"supersampl": 3}})").find("/tof/supersampl: unknown key"),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"type": "stereo", "stereo": {"occlusion": 1}})").find("/stereo/occlusion"),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"type": "sonar"})").find("/type"), std::string::npos);
  EXPECT_NE(ErrorOf(R"({"range_m": [3, 1]})").find("/range_m"), std::string::npos);
  EXPECT_NE(ErrorOf(R"({"colour": {}})").find("/colour: unknown key"), std::string::npos);
  EXPECT_NE(ErrorOf(R"({"intrinsics": {"width": 0}})").find("/intrinsics/width"), std::string::npos);
  // Issue 19 item 7: image sizes are bounded at parse (core/limits.h), naming the field.
  EXPECT_NE(ErrorOf(R"({"intrinsics": {"width": 100000, "height": 100000}})")
                .find("/intrinsics/width: must be in [1, 16384], got 100000"),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"intrinsics": {"width": 16384, "height": 16384, "fx": 500, "fy": 500}})")
                .find("/intrinsics/height: width x height must be <= 67108864 pixels"),
            std::string::npos);
  EXPECT_NE(ErrorOf("{").find("bad.json:1:2: malformed JSON"), std::string::npos);
  EXPECT_EQ(ErrorOf(R"({"type": "ideal"})"), "");
}

TEST(SensorPreset, SubConfigsAreParsedOnceAtLoad) {
  const SensorPreset p = ParseSensorPreset(
      R"({"type": "stereo", "faithful": true,
          "color": {"mode": "gaussian", "sigma": 0.03},
          "distortion": {"k1": 0.1, "p2": -0.002},
          "stereo_matching": {"active": true, "num_disparities": 64}})",
      "p.json");
  ASSERT_TRUE(p.color.has_value());
  EXPECT_EQ(p.color->mode, ColorCameraParams::Mode::kGaussian);
  EXPECT_EQ(p.color->gaussian_sigma, 0.03);
  ASSERT_TRUE(p.distortion.has_value());
  EXPECT_EQ(p.distortion->k1, 0.1);
  EXPECT_EQ(p.distortion->p2, -0.002);
  ASSERT_TRUE(p.stereo_matching.has_value());
  EXPECT_TRUE(p.stereo_matching->active);
  EXPECT_EQ(p.stereo_matching->num_disparities, 64);
  const SensorPreset q = ParseSensorPreset(R"({"type": "ideal"})", "q.json");
  EXPECT_FALSE(q.color.has_value());
  EXPECT_FALSE(q.distortion.has_value());
  EXPECT_FALSE(q.stereo_matching.has_value());
  // A bad value in a sub-object names the preset file and the whole JSON path.
  EXPECT_EQ(ErrorOf(R"({"distortion": {"k9": 1}})"),
            "bad.json: /distortion/k9: unknown key (allowed: k1, k2, p1, p2, k3)");
  EXPECT_EQ(ErrorOf(R"({"color": {"bit_depth": 16}})"),
            "bad.json: /color/bit_depth: bit_depth must be in [8, 12]");
  EXPECT_EQ(ErrorOf(R"({"type": "stereo", "stereo_matching": {"block_size": 4}})"),
            "bad.json: /stereo_matching/block_size: block_size must be odd and >= 1");
  EXPECT_EQ(ErrorOf(R"({"type": "stereo", "stereo_matching": {"subpixel": "zncc"}})"),
            "bad.json: /stereo_matching/subpixel: must be sgbm, zncc_parabola or zncc_equiangular, got \"zncc\"");
  EXPECT_EQ(ErrorOf(R"({"type": "stereo", "stereo_matching": {"subpixel_window": 17}})"),
            "bad.json: /stereo_matching/subpixel_window: subpixel_window must be odd and in [3, 15]");
  EXPECT_EQ(ErrorOf(R"({"color": [1]})"), "bad.json: /color: must be an object, got an array");
}

TEST(SensorPreset, BadFileThroughApplySensor) {
  const auto dir = std::filesystem::temp_directory_path() / "sensor_preset_test";
  std::filesystem::create_directories(dir);
  const auto file = dir / "neg.json";
  std::ofstream(file) << R"({"type": "structured_light", "structured_light": {"baseline_m": -0.075}})";
  std::vector<CameraSpec> cams(1);
  try {
    ApplySensor(file.string(), cams);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("neg.json"), std::string::npos) << m;
    EXPECT_NE(m.find("/structured_light/baseline_m"), std::string::npos) << m;
  }
  try {
    ApplySensor("warp_drive", cams);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("kinect_v1"), std::string::npos) << e.what();
  }
  EXPECT_EQ(cams[0].sensor, "ideal");
  ApplySensor("kinect_v1", cams);
  EXPECT_EQ(cams[0].sensor, "kinect_v1");
  std::filesystem::remove_all(dir);
}

TEST(SensorPreset, IdealEqualsRendererAndWriterLayers) {
  ModelLibrary lib = sensor_test::BoxLibrary(0.3f);
  Renderer r(lib);
  Scene s = sensor_test::BoxScene(1.3, 0.3f);
  s.support.size_x = s.support.size_y = 1.0;
  r.SetScene(s);
  const SensorFrame f = SensorSimulator(r, LoadSensorPreset("ideal")).Capture(s.cameras[0], RenderOptions{}, 0, 0);
  const Frame g = r.Render(s.cameras[0], RenderOptions{});
  EXPECT_EQ(cv::norm(f.frame.image.depth, g.image.depth, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(f.frame.image.color, g.image.color, cv::NORM_INF), 0.0);
  EXPECT_TRUE(f.frame.gt.normals.empty());
  EXPECT_GT(cv::countNonZero(f.invalid_reason == 1), 1000);  // beyond the 1 m plane

  const auto dir = std::filesystem::temp_directory_path() / "sensor_writer_test";
  std::filesystem::remove_all(dir);
  ModelLibrary none;
  BopWriter w(dir);
  SceneWriter sw = w.BeginScene("test", 0);
  const SensorFrame k = SensorSimulator(r, LoadSensorPreset("kinect_v1")).Capture(s.cameras[0], RenderOptions{}, 1, 0);
  sw.AddSensorFrame(0, k, s);
  sw.AddSensorFrame(1, f, s);
  sw.Finish();
  const auto sd = dir / "test" / "000000";
  const cv::Mat codes = cv::imread((sd / "depth_invalid" / "000000.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(codes.empty());
  EXPECT_EQ(cv::norm(codes, k.invalid_reason, cv::NORM_INF), 0.0);
  EXPECT_TRUE(std::filesystem::exists(sd / "depth_exact" / "000000.png"));
  EXPECT_FALSE(std::filesystem::exists(sd / "depth_exact" / "000001.png"));  // ideal: same
  std::ifstream in(sd / "scene_depth_invalid_info.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["0"]["projector_shadow"].get<int>(), cv::countNonZero(k.invalid_reason == 3));
  long total = 0;
  for (auto& [key, v] : j["1"].items()) total += v.get<long>();
  EXPECT_EQ(total, 640 * 480);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace testbed
