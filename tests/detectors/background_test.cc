// Background captures (detectors/background.h) and sequences (Detector::Sequential,
// DetectAll): the empty scene has no object pixels but keeps its static props, every
// frame has its own noise yet is deterministic for any thread count, lighting flickers
// only when asked, a sequential detector sees captures one at a time in time order.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <ctime>
#include <mutex>
#include <stdexcept>

#include <opencv2/core.hpp>

#include "detectors/background.h"
#include "detectors/detector.h"
#include "detectors/run_detector.h"
#include "models/model_library.h"
#include "models/procedural.h"
#include "scenes/generators.h"
#include "sim/renderer.h"
#include "sim/sensor.h"

namespace testbed {
namespace {

constexpr int kWallId = 900;    // a static prop
constexpr int kWalkerId = 910;  // a moving prop

ModelLibrary TestLibrary() {
  ModelLibrary lib = ModelLibrary::Default();
  for (int id : {kWallId, kWalkerId}) {
    lib.Add(BuiltinModel(id, "test_prop_" + std::to_string(id), "prop", MakeBox(Eigen::Vector3f(0.06f, 0.3f, 0.2f))));
  }
  return lib;
}

Eigen::Isometry3d At(double x, double y, double z) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(x, y, z);
  return t;
}

// A target, a distractor, a static wall (prop) and a walking prop, all in view.
Scene TestScene(const ModelLibrary& lib, const std::string& sensor) {
  Scene s;
  const std::vector<int> ids = lib.Ids();
  ObjectInstance target{ids[0], At(0, 0, 0), true, {}};
  ObjectInstance distractor{ids[1], At(0.15, 0.05, 0), false, {}};
  ObjectInstance wall{kWallId, At(-0.25, 0.1, 0.1), false, {}};
  ObjectInstance walker{kWalkerId, At(0.05, 0.25, 0.1), false, {}};
  walker.track = {{kWalkerId, At(0.05, 0.25, 0.1)}, {kWalkerId, At(0.1, 0.25, 0.1)}};
  s.instances = {target, distractor, wall, walker};
  CameraSpec cam;
  cam.name = "cam0";
  cam.sensor = sensor;
  cam.world_from_cam = LookAt(Eigen::Vector3d(0.05, -0.7, 0.6), Eigen::Vector3d(0, 0.05, 0.03));
  s.cameras = {cam};
  return s;
}

int CountDifferent(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat diff;
  cv::compare(a, b, diff, cv::CMP_NE);
  if (diff.channels() > 1) diff = diff.reshape(1);
  return cv::countNonZero(diff);
}

TEST(EmptyScene, KeepsOnlyStaticProps) {
  const ModelLibrary lib = TestLibrary();
  const Scene s = TestScene(lib, "ideal");
  const Scene e = EmptyScene(s);
  ASSERT_EQ(e.instances.size(), 1u);
  EXPECT_EQ(e.instances[0].obj_id, kWallId);
  EXPECT_EQ(e.cameras.size(), s.cameras.size());
  EXPECT_EQ(e.support, s.support);
}

TEST(RenderBackground, NoObjectPixelsAndTheStaticPropsStay) {
  const ModelLibrary lib = TestLibrary();
  const Scene scene = TestScene(lib, "ideal");
  Renderer renderer(lib);
  renderer.SetScene(SceneAtFrame(scene, 0));
  const Frame full = renderer.Render(scene.cameras[0], RenderOptions{});
  // What the empty scene must look like, built by hand: table and wall only.
  Scene table_and_wall = scene;
  table_and_wall.instances = {scene.instances[2]};
  renderer.SetScene(table_and_wall);
  const Frame expected = renderer.Render(scene.cameras[0], RenderOptions{});
  BackgroundOptions bo;
  bo.frames = 2;
  bo.scene_seed = 42;
  bo.threads = 2;
  const std::vector<Capture> bg = RenderBackground(lib, scene, 7, bo);
  ASSERT_EQ(bg.size(), 2u);
  const cv::Mat& depth = bg[1].Image(0).depth;
  ASSERT_EQ(depth.size(), full.image.depth.size());
  // By the full scene's gt ids: 1 target, 2 distractor, 3 wall (static prop), 4 walker
  // (moving prop), 0 table or nothing. Every pixel must be the empty scene's; object
  // pixels must have changed.
  int wrong[5] = {0, 0, 0, 0, 0}, changed[5] = {0, 0, 0, 0, 0}, pixels[5] = {0, 0, 0, 0, 0};
  for (int v = 0; v < depth.rows; ++v) {
    for (int u = 0; u < depth.cols; ++u) {
      const int id = full.gt.instance_ids.at<std::uint16_t>(v, u);
      const float zb = depth.at<float>(v, u);
      ++pixels[id];
      if (zb != expected.image.depth.at<float>(v, u)) ++wrong[id];
      if (zb != full.image.depth.at<float>(v, u)) ++changed[id];
    }
  }
  for (int id = 0; id < 5; ++id) EXPECT_EQ(wrong[id], 0) << "gt id " << id << ": pixels not of the empty scene";
  for (int id : {1, 2, 4}) {
    EXPECT_GT(pixels[id], 50) << "gt id " << id << " not in view";
    EXPECT_GT(changed[id], 0.9 * pixels[id]) << "gt id " << id << " still seen in the background";
  }
  EXPECT_GT(pixels[3], 50) << "the static prop is not in view";
  EXPECT_EQ(changed[3], 0) << "the static prop must stay";
  EXPECT_GT(pixels[0], 1000);
  EXPECT_EQ(changed[0], 0);
  EXPECT_EQ(CountDifferent(bg[0].Image(0).color, expected.image.color), 0) << "colour of the empty scene";
}

TEST(RenderBackground, NoiseDiffersPerFrameAndEachFrameIsDeterministic) {
  const ModelLibrary lib = TestLibrary();
  const Scene scene = TestScene(lib, "kinect_v1");
  BackgroundOptions bo;
  bo.frames = 3;
  bo.scene_seed = 9;
  bo.threads = 1;
  const std::vector<Capture> a = RenderBackground(lib, scene, 3, bo);
  bo.threads = 3;
  const std::vector<Capture> b = RenderBackground(lib, scene, 3, bo);
  ASSERT_EQ(a.size(), 3u);
  ASSERT_EQ(b.size(), 3u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(a[k].SceneId(), 3);
    EXPECT_EQ(a[k].ImId(), k);
    ASSERT_EQ(a[k].NumImages(), 1u);
    EXPECT_DOUBLE_EQ(a[k].Image(0).timestamp_s, k * kDefaultFramePeriodS);
    EXPECT_EQ(CountDifferent(a[k].Image(0).depth, b[k].Image(0).depth), 0) << "frame " << k;
    EXPECT_EQ(CountDifferent(a[k].Image(0).color, b[k].Image(0).color), 0) << "frame " << k;
  }
  EXPECT_GT(CountDifferent(a[0].Image(0).depth, a[1].Image(0).depth), 100);
  EXPECT_GT(CountDifferent(a[1].Image(0).depth, a[2].Image(0).depth), 100);
  // Another scene seed, other noise.
  bo.scene_seed = 10;
  const std::vector<Capture> c = RenderBackground(lib, scene, 3, bo);
  EXPECT_GT(CountDifferent(a[0].Image(0).depth, c[0].Image(0).depth), 100);
}

// derive_from_one_render (BackgroundRequest::colour_only): without flicker every frame's
// colour is the render's bit for bit (the colour noise of frame f is the one a render of
// frame f gets), the depth is frame 0's for all frames, and thread counts change nothing.
TEST(RenderBackground, DerivedFramesEqualRendersWithoutFlicker) {
  const ModelLibrary lib = TestLibrary();
  const Scene scene = TestScene(lib, "kinect_v1");
  SensorPreset sensor = LoadSensorPreset("kinect_v1");
  sensor.color = ParseColorCameraParams(R"({"mode": "gaussian", "sigma": 0.02})", "test");
  BackgroundOptions bo;
  bo.frames = 4;
  bo.scene_seed = 11;
  bo.sensor = &sensor;
  bo.threads = 2;
  const std::vector<Capture> rendered = RenderBackground(lib, scene, 2, bo);
  bo.derive_from_one_render = true;
  const std::vector<Capture> derived = RenderBackground(lib, scene, 2, bo);
  bo.threads = 1;
  const std::vector<Capture> derived1 = RenderBackground(lib, scene, 2, bo);
  ASSERT_EQ(derived.size(), 4u);
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(derived[k].ImId(), k);
    EXPECT_DOUBLE_EQ(derived[k].Image(0).timestamp_s, k * kDefaultFramePeriodS);
    EXPECT_EQ(CountDifferent(derived[k].Image(0).color, rendered[k].Image(0).color), 0) << "frame " << k;
    if (k == 0) EXPECT_EQ(CountDifferent(derived[k].Image(0).depth, rendered[0].Image(0).depth), 0);
    else EXPECT_TRUE(derived[k].Image(0).depth.empty()) << "frame " << k << ": colour only";
    EXPECT_EQ(CountDifferent(derived[k].Image(0).color, derived1[k].Image(0).color), 0) << "frame " << k;
  }
  // Each frame has its own colour noise (and the renders their own depth noise).
  EXPECT_GT(CountDifferent(derived[0].Image(0).color, derived[1].Image(0).color), 1000);
  EXPECT_GT(CountDifferent(rendered[0].Image(0).depth, rendered[1].Image(0).depth), 100);
}

// With flicker a derived frame is the render of that frame's light up to the render's 8-bit
// rounding; its surface pixels scale by the frame's gain; and each further derived frame
// costs far less than a further render (process CPU time of 4 and 44 frames, one thread).
TEST(RenderBackground, DerivedFlickerFollowsTheGainAtAFractionOfTheRenders) {
  const ModelLibrary lib = TestLibrary();
  Scene scene = TestScene(lib, "ideal");
  scene.cameras[0].intrinsics = {320, 240, 290, 290, 159.5, 119.5};
  BackgroundOptions bo;
  bo.scene_seed = 3;
  bo.flicker_std = 0.1;
  bo.threads = 1;
  const auto cpu_s = [&](int frames, bool derive, std::vector<Capture>* out) {
    BackgroundOptions o = bo;
    o.frames = frames;
    o.derive_from_one_render = derive;
    const std::clock_t c0 = std::clock();
    *out = RenderBackground(lib, scene, 0, o);
    return double(std::clock() - c0) / CLOCKS_PER_SEC;
  };
  std::vector<Capture> rendered, derived, few;
  const double render_extra = cpu_s(44, false, &rendered) - cpu_s(4, false, &few);
  const double derive_extra = cpu_s(44, true, &derived) - cpu_s(4, true, &few);
  ASSERT_EQ(derived.size(), 44u);
  // 0.05-0.13x measured (one thread, 320 x 240); 0.25 leaves room for a loaded machine.
  EXPECT_LT(derive_extra, 0.25 * render_extra) << "40 more frames: derived " << derive_extra << " s, rendered "
                                              << render_extra << " s";
  // Surface pixels: those of frame 0 with a surface that are neither dark nor saturated.
  cv::Mat g0;
  cv::extractChannel(derived[0].Image(0).color, g0, 1);
  const cv::Mat surface = (g0 > 20) & (g0 < 200) & (derived[0].Image(0).depth > 0);
  ASSERT_GT(cv::countNonZero(surface), 5000);
  double sum = 0, sum2 = 0;
  for (int f = 0; f < 44; ++f) {
    cv::Mat d, r, diff;
    derived[f].Image(0).color.convertTo(d, CV_32F);
    rendered[f].Image(0).color.convertTo(r, CV_32F);
    cv::absdiff(d, r, diff);
    double max_diff = 0;
    cv::minMaxLoc(diff.reshape(1), nullptr, &max_diff);
    EXPECT_LE(max_diff, 1.0) << "frame " << f;  // no pixel of this scene saturates
    cv::Mat gf;
    cv::extractChannel(derived[f].Image(0).color, gf, 1);
    const double ratio = cv::mean(gf, surface)[0] / cv::mean(g0, surface)[0];
    const double expected = BackgroundFlickerGain(bo, f) / BackgroundFlickerGain(bo, 0);
    EXPECT_NEAR(ratio, expected, 0.01 * expected) << "frame " << f;
    sum += BackgroundFlickerGain(bo, f);
    sum2 += BackgroundFlickerGain(bo, f) * BackgroundFlickerGain(bo, f);
  }
  const double mean = sum / 44, sd = std::sqrt(std::max(0.0, sum2 / 44 - mean * mean));
  EXPECT_GT(sd, 0.06) << "the frames barely flicker";
  EXPECT_LT(sd, 0.14);
}

TEST(RenderBackground, LightingFlickersOnlyWhenAsked) {
  const ModelLibrary lib = TestLibrary();
  const Scene scene = TestScene(lib, "ideal");
  BackgroundOptions bo;
  bo.frames = 3;
  bo.scene_seed = 5;
  bo.threads = 2;
  const std::vector<Capture> steady = RenderBackground(lib, scene, 0, bo);
  EXPECT_EQ(CountDifferent(steady[0].Image(0).color, steady[1].Image(0).color), 0);
  bo.flicker_std = 0.2;
  const std::vector<Capture> flicker = RenderBackground(lib, scene, 0, bo);
  const double m0 = cv::mean(flicker[0].Image(0).color)[1], m1 = cv::mean(flicker[1].Image(0).color)[1],
               m2 = cv::mean(flicker[2].Image(0).color)[1];
  EXPECT_TRUE(std::abs(m0 - m1) > 0.5 || std::abs(m1 - m2) > 0.5) << m0 << " " << m1 << " " << m2;
  // Depth does not flicker.
  EXPECT_EQ(CountDifferent(flicker[0].Image(0).depth, steady[0].Image(0).depth), 0);
  bo.threads = 1;
  const std::vector<Capture> again = RenderBackground(lib, scene, 0, bo);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(CountDifferent(flicker[k].Image(0).color, again[k].Image(0).color), 0);
}

TEST(RenderBackground, RigIsTheFirstTimeStepAndOptionsAreChecked) {
  const ModelLibrary lib = TestLibrary();
  Scene scene = TestScene(lib, "ideal");
  CameraSpec second = scene.cameras[0];
  second.name = "cam1";
  CameraSpec later = scene.cameras[0];
  later.name = "cam0_t1";
  later.frame = 1;
  scene.cameras.push_back(second);
  scene.cameras.push_back(later);
  BackgroundOptions bo;
  bo.frames = 1;
  std::vector<Capture> bg = RenderBackground(lib, scene, 0, bo);
  ASSERT_EQ(bg.size(), 1u);
  ASSERT_EQ(bg[0].NumImages(), 2u);
  EXPECT_EQ(bg[0].Image(1).camera, "cam1");
  bo.cameras = {2};
  bg = RenderBackground(lib, scene, 0, bo);
  ASSERT_EQ(bg[0].NumImages(), 1u);
  EXPECT_EQ(bg[0].Image(0).camera, "cam0_t1");
  bo.frames = 0;
  EXPECT_TRUE(RenderBackground(lib, scene, 0, bo).empty());
  bo.cameras = {3};
  bo.frames = 1;
  EXPECT_THROW(RenderBackground(lib, scene, 0, bo), std::invalid_argument);
  bo.cameras.clear();
  bo.frames = -1;
  try {
    RenderBackground(lib, scene, 0, bo);
    FAIL() << "negative frames accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "BackgroundOptions.frames: must be >= 0, got -1");
  }
  bo.frames = 1;
  bo.flicker_std = -0.1;
  std::string error;
  EXPECT_FALSE(bo.IsValid(&error));
  EXPECT_EQ(error, "flicker_std: must be in [0, 1], got -0.1");
}

TEST(CaptureTimestamp, VideoPresetsCountFramesStillPresetsStayAtZero) {
  const ScenePreset video = FindPreset("tools_video");
  const ScenePreset still = FindPreset("tod_validation");
  EXPECT_TRUE(IsVideoPreset(video));
  EXPECT_FALSE(IsVideoPreset(still));
  Scene s;
  s.cameras.resize(40);
  for (std::size_t k = 0; k < s.cameras.size(); ++k) s.cameras[k].frame = static_cast<int>(k / 4);
  EXPECT_DOUBLE_EQ(CaptureTimestamp(video, s, 30), 1.0);
  EXPECT_DOUBLE_EQ(CaptureTimestamp(video, s, 3, 0.5), 1.5);
  EXPECT_EQ(CaptureTimestamp(still, s, 30), 0.0);
  ScenePreset shop = still;
  shop.rig.type = RigPreset::Type::kShopFloor;
  shop.rig.shopfloor_frames = 10;
  EXPECT_TRUE(IsVideoPreset(shop));
  EXPECT_DOUBLE_EQ(CaptureTimestamp(shop, s, 9, 0.1), 0.2);  // camera 9 is time step 2
}

// Records the order of Detect calls and how many ran at once.
class RecordingDetector : public Detector {
 public:
  explicit RecordingDetector(bool sequential) : sequential_(sequential) {}
  std::string Name() const override { return "recording"; }
  std::string Description() const override { return "test"; }
  const DetectorParams& Params() const override { return params_; }
  void Train(const ModelLibrary&, const TrainingRenderer&) override {}
  bool Sequential() const override { return sequential_; }
  BackgroundRequest Background() const override { return {5}; }
  void LearnBackground(int scene_id, const std::vector<Capture>& frames) override {
    learned_.push_back({scene_id, static_cast<int>(frames.size())});
  }
  Detections Detect(const Capture& c) const override {
    const int now = ++running_;
    int seen = max_running_.load();
    while (now > seen && !max_running_.compare_exchange_weak(seen, now)) {
    }
    volatile double sink = 0;  // some work, so that calls could overlap
    for (int i = 0; i < 200000; ++i) sink = sink + i;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      order_.push_back(c.ImId());
    }
    --running_;
    Detections d;
    d.detections.push_back(Detection{});
    d.detections.back().obj_id = c.ImId();
    return d;
  }
  mutable std::vector<int> order_;
  std::vector<std::pair<int, int>> learned_;
  mutable std::atomic<int> running_{0}, max_running_{0};

 private:
  bool sequential_;
  DetectorParams params_;
  mutable std::mutex mutex_;
};

std::vector<Capture> ShuffledInTime() {
  // im_id k at time (k * 7) % 12 / 30: not in capture order.
  std::vector<Capture> out;
  for (int k = 0; k < 12; ++k) {
    SensorImage im;
    im.camera = "cam0";
    im.timestamp_s = ((k * 7) % 12) / 30.0;
    out.push_back(Capture::FromSensorImage(0, k, im));
  }
  return out;
}

TEST(DetectAll, SequentialDetectorSeesCapturesOneAtATimeInTimeOrder) {
  const std::vector<Capture> captures = ShuffledInTime();
  RecordingDetector d(true);
  const std::vector<TimedDetections> out = DetectAll(d, captures, 4);
  ASSERT_EQ(out.size(), captures.size());
  // Results in capture order.
  for (std::size_t k = 0; k < out.size(); ++k) EXPECT_EQ(out[k].detections.detections.at(0).obj_id, static_cast<int>(k));
  // Calls in time order, never two at once.
  ASSERT_EQ(d.order_.size(), captures.size());
  for (std::size_t i = 1; i < d.order_.size(); ++i) {
    EXPECT_LT(captures[static_cast<std::size_t>(d.order_[i - 1])].Image(0).timestamp_s,
              captures[static_cast<std::size_t>(d.order_[i])].Image(0).timestamp_s);
  }
  EXPECT_EQ(d.max_running_.load(), 1);
  EXPECT_EQ(TimeOrder(captures).front(), 0u);
  EXPECT_EQ(TimeOrder(captures)[1], 7u);  // (7 * 7) % 12 = 1
}

TEST(DetectAll, OtherDetectorsSeeEveryCaptureOnceResultsInCaptureOrder) {
  const std::vector<Capture> captures = ShuffledInTime();
  RecordingDetector d(false);
  const std::vector<TimedDetections> out = DetectAll(d, captures, 3);
  ASSERT_EQ(out.size(), captures.size());
  for (std::size_t k = 0; k < out.size(); ++k) EXPECT_EQ(out[k].detections.detections.at(0).obj_id, static_cast<int>(k));
  std::vector<int> seen = d.order_;
  std::sort(seen.begin(), seen.end());
  for (int k = 0; k < 12; ++k) EXPECT_EQ(seen[static_cast<std::size_t>(k)], k);
}

TEST(Detector, DefaultsWantNoBackgroundAndAreNotSequential) {
  const std::unique_ptr<Detector> d = MakeDetector("null", "{}");
  EXPECT_EQ(d->Background().frames, 0);
  EXPECT_FALSE(d->Sequential());
  d->LearnBackground(0, {});  // a no-op, allowed
}

}  // namespace
}  // namespace testbed
