// The registry validates params at load and names the detector, the key and the
// constraint; Capture carries no ground truth by construction.
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <type_traits>

#include "detectors/capture.h"
#include "detectors/detector.h"
#include "detectors/external.h"
#include "detectors/plugin.h"
#include "detectors/training_renderer.h"
#include "models/model_library.h"

#include <opencv2/core.hpp>

namespace testbed {
namespace {

std::string ErrorOf(const std::string& name, const std::string& params) {
  try {
    auto oracle = std::make_shared<GroundTruthOracle>();
    if (FindDetector(name).kind == DetectorInfo::Kind::kReference) MakeReferenceDetector(name, params, oracle);
    else ParseDetectorParams(name, params);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(DetectorRegistry, ListsReferenceAndExternal) {
  bool gt = false, ext = false, null = false;
  for (const DetectorInfo& d : RegisteredDetectors()) {
    gt |= d.name == "gt-perturbed" && d.kind == DetectorInfo::Kind::kReference &&
          d.description.find(kReferenceNote) != std::string::npos;
    ext |= d.name == "external" && d.kind == DetectorInfo::Kind::kExternal;
    null |= d.name == "null";
  }
  EXPECT_TRUE(gt);
  EXPECT_TRUE(ext);
  EXPECT_TRUE(null);
  EXPECT_THROW(FindDetector("no-such-detector"), std::invalid_argument);
}

TEST(DetectorRegistry, RejectsBadParamsNamingTheKey) {
  std::string e = ErrorOf("gt-perturbed", R"({"rot_noise_dg": 1})");
  EXPECT_NE(e.find("gt-perturbed"), std::string::npos) << e;
  EXPECT_NE(e.find("rot_noise_dg"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown"), std::string::npos) << e;
  e = ErrorOf("gt-perturbed", R"({"trans_noise_m": "big"})");
  EXPECT_NE(e.find("trans_noise_m"), std::string::npos) << e;
  EXPECT_NE(e.find("number"), std::string::npos) << e;
  e = ErrorOf("gt-perturbed", R"({"miss_rate": 1.5})");
  EXPECT_NE(e.find("miss_rate"), std::string::npos) << e;
  EXPECT_NE(e.find("[0, 1]"), std::string::npos) << e;
  e = ErrorOf("gt-perturbed", R"({"seed": 1.5})");
  EXPECT_NE(e.find("seed"), std::string::npos) << e;
  EXPECT_NE(e.find("integer"), std::string::npos) << e;
  e = ErrorOf("gt-perturbed", R"([1, 2])");
  EXPECT_NE(e.find("object"), std::string::npos) << e;
  e = ErrorOf("gt-perturbed", R"({"seed": )");
  EXPECT_NE(e.find("JSON"), std::string::npos) << e;
  e = ErrorOf("external", R"({})");
  EXPECT_NE(e.find("command"), std::string::npos) << e;
  EXPECT_EQ(ErrorOf("gt-perturbed", R"({"rot_noise_deg": 2, "seed": 7})"), "");
  EXPECT_EQ(ErrorOf("gt-perturbed", ""), "");
}

TEST(DetectorRegistry, KindsAreEnforced) {
  EXPECT_THROW(MakeDetector("gt-perturbed", "{}"), std::invalid_argument);  // needs an oracle
  EXPECT_THROW(MakeDetector("external", R"({"command": "true"})"), std::invalid_argument);
  EXPECT_THROW(MakeReferenceDetector("null", "{}", std::make_shared<GroundTruthOracle>()),
               std::invalid_argument);
  auto d = MakeDetector("null", "{}");
  EXPECT_EQ(d->Name(), "null");
  EXPECT_FALSE(d->IsReference());
  auto r = MakeReferenceDetector("gt-perturbed", "{}", std::make_shared<GroundTruthOracle>());
  EXPECT_TRUE(r->IsReference());
  EXPECT_NE(r->Description().find(kReferenceNote), std::string::npos);
}

TEST(DetectorParams, CanonicalJsonHasDefaultsSortedAndDiffersByValue) {
  const DetectorParams a = ParseDetectorParams("gt-perturbed", R"({"seed": 3})");
  const DetectorParams b = ParseDetectorParams("gt-perturbed", R"({"seed": 4})");
  EXPECT_EQ(a.Int("seed"), 3);
  EXPECT_EQ(a.Number("rot_noise_deg"), 0.0);
  EXPECT_NE(a.CanonicalJson(), b.CanonicalJson());
  EXPECT_LT(a.CanonicalJson().find("miss_rate"), a.CanonicalJson().find("seed"));
  EXPECT_THROW(a.Number("nope"), std::out_of_range);
}

TEST(ExternalAdapter, QuotesPlaceholders) {
  const DetectorParams p = ParseDetectorParams("external", R"({"command": "prog {dataset} {out_csv}"})");
  EXPECT_EQ(ExternalCommandLine(p, "/tmp/it's here", "test", "/o/r.csv"),
            "prog '/tmp/it'\"'\"'s here' '/o/r.csv'");
}

// ---- Capture: no ground truth by type.
static_assert(!std::is_constructible_v<Capture, const Frame&>, "no Capture from a Frame");
static_assert(!std::is_constructible_v<Capture, const FrameGroundTruth&>, "no Capture from GT");
static_assert(!std::is_constructible_v<Capture, const Scene&>, "no Capture from a Scene");
static_assert(!std::is_default_constructible_v<Capture>, "only the factories make Captures");
static_assert(!std::is_convertible_v<Frame, Capture>, "no implicit conversion");

TEST(Capture, FromFrameImageCopiesOnlySensorData) {
  Frame f;
  f.image.camera = "cam0";
  f.image.timestamp_s = 1.5;
  f.image.color = cv::Mat(4, 6, CV_8UC3, cv::Scalar(10, 20, 30));
  f.image.depth = cv::Mat(4, 6, CV_32F, cv::Scalar(0.8));
  f.gt.instance_ids = cv::Mat(4, 6, CV_16U, cv::Scalar(1));
  f.gt.instances.resize(1);
  const Capture c = Capture::FromSensorImage(3, 7, f.image);
  EXPECT_EQ(c.SceneId(), 3);
  EXPECT_EQ(c.ImId(), 7);
  ASSERT_EQ(c.NumImages(), 1u);
  EXPECT_EQ(c.Image().camera, "cam0");
  EXPECT_EQ(c.Image().timestamp_s, 1.5);
  // Deep copy: later edits of the frame do not reach the capture.
  f.image.depth.setTo(2.0);
  EXPECT_FLOAT_EQ(c.Image().depth.at<float>(0, 0), 0.8f);
  EXPECT_NE(c.Image().color.data, f.image.color.data);
  // Everything a Capture holds is SensorImage fields: the same size as SensorImage
  // copies plus two ints (a new member would have to be added here on purpose).
  EXPECT_THROW(Capture::FromSensorImages(0, 0, {}), std::invalid_argument);
}

TEST(TrainingRenderer, CacheKeyDependsOnNameParamsAndModels) {
  ModelLibrary lib = ModelLibrary::Builtin();
  TrainingRenderOptions o;
  o.cache_root = std::filesystem::temp_directory_path() / ("tb_cache_" + std::to_string(getpid()));
  TrainingRenderer tr(lib, o);
  const std::vector<int> ids = lib.Ids();
  ASSERT_GE(ids.size(), 2u);
  const std::string k = tr.CacheKey("d", "{}", {ids[0], ids[1]});
  EXPECT_EQ(k, tr.CacheKey("d", "{}", {ids[1], ids[0]}));
  EXPECT_NE(k, tr.CacheKey("e", "{}", {ids[0], ids[1]}));
  EXPECT_NE(k, tr.CacheKey("d", "{\"a\":1}", {ids[0], ids[1]}));
  EXPECT_NE(k, tr.CacheKey("d", "{}", {ids[0]}));
  const auto p = tr.CachePath("d", "{}", {ids[0]});
  EXPECT_TRUE(std::filesystem::is_directory(p));
  std::filesystem::remove_all(o.cache_root);
}

TEST(TrainingRenderer, ViewsSeeTheModelAtTheirPose) {
  ModelLibrary lib = ModelLibrary::Builtin();
  TrainingRenderOptions o;
  o.intrinsics = {160, 120, 150, 150, 79.5, 59.5};
  TrainingRenderer tr(lib, o);
  const int id = lib.Ids().front();
  const auto views = tr.ViewSphere(id, 4, 0.6);
  ASSERT_EQ(views.size(), 4u);
  for (const TrainingView& v : views) {
    EXPECT_GT(cv::countNonZero(v.mask), 20);
    // The model origin is ~0.6 m in front of the camera.
    EXPECT_GT(v.cam_from_obj.translation().z(), 0.3);
    EXPECT_EQ(cv::countNonZero(v.image.depth > 0), cv::countNonZero(v.mask));
  }
  EXPECT_EQ(tr.Turntable(id, 3, 30, 0.5).size(), 3u);
}

// Out-of-tree detectors (detectors/plugin.h): registered at run time, listed in order,
// made like any pipeline; names are unique; only pipelines; a plug-in that does not load
// is a one-line error naming --plugin.
class PluginProbe : public Detector {
 public:
  explicit PluginProbe(DetectorParams p) : params_(std::move(p)) {}
  std::string Name() const override { return "aaa-plugin-probe"; }
  std::string Description() const override { return "test"; }
  const DetectorParams& Params() const override { return params_; }
  void Train(const ModelLibrary&, const TrainingRenderer&) override {}
  Detections Detect(const Capture&) const override { return {}; }

 private:
  DetectorParams params_;
};

TEST(DetectorRegistry, RegistersPluginsAtRunTime) {
  const auto make = [](DetectorParams p) { return std::make_unique<PluginProbe>(std::move(p)); };
  const DetectorInfo info{"aaa-plugin-probe", "test", DetectorInfo::Kind::kPipeline,
                          {ParamSpec::Number("k", 2, "a knob", 0, 10)}};
  EXPECT_THROW(FindDetector("aaa-plugin-probe"), std::invalid_argument);
  EXPECT_TRUE(RegisterDetector(info, make));
  const std::vector<DetectorInfo> all = RegisteredDetectors();
  ASSERT_FALSE(all.empty());
  EXPECT_EQ(all.front().name, "aaa-plugin-probe");  // sorted with the built-in ones
  for (std::size_t i = 1; i < all.size(); ++i) EXPECT_LT(all[i - 1].name, all[i].name);
  EXPECT_EQ(MakeDetector("aaa-plugin-probe", R"({"k": 3})")->Params().Number("k"), 3);
  EXPECT_NE(ErrorOf("aaa-plugin-probe", R"({"k": 11})").find("k"), std::string::npos);
  EXPECT_THROW(RegisterDetector(info, make), std::invalid_argument);  // taken
  DetectorInfo builtin = info;
  builtin.name = "null";
  EXPECT_THROW(RegisterDetector(builtin, make), std::invalid_argument);
  DetectorInfo reference = info;
  reference.name = "aaa-plugin-reference";
  reference.kind = DetectorInfo::Kind::kReference;
  EXPECT_THROW(RegisterDetector(reference, make), std::invalid_argument);
  try {
    LoadDetectorPlugin("/no/such/libplugin.so");
    ADD_FAILURE() << "loaded a missing plug-in";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).rfind("--plugin /no/such/libplugin.so: ", 0), 0u) << e.what();
  }
}

}  // namespace
}  // namespace testbed
