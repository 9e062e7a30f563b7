// The closed loop's background captures and sequences (Detector::Background /
// LearnBackground / Sequential): a probe pipeline of the test's own, run through
// RunClosedLoop exactly as a registered one, sees each scene's empty rig before that
// scene's first capture, with the objects gone from it, and a video preset's frames in
// time order.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include <opencv2/core.hpp>

#include "detectors/background.h"
#include "detectors/run_sensor.h"
#include "tests/test_util.h"
#include "tools/loop/closed_loop.h"

namespace testbed {
namespace {

// What the probe saw, kept after the loop has destroyed the detector.
struct ProbeLog {
  std::mutex mutex;
  std::vector<int> background_scenes;           // LearnBackground calls, in order
  std::map<int, std::vector<cv::Mat>> empty_depth;  // scene -> depth of each empty frame
  std::map<int, std::vector<cv::Mat>> empty_color;  // scene -> colour of each empty frame
  std::map<int, std::vector<cv::Mat>> depth;        // scene -> depth of each capture
  std::vector<double> timestamps;               // Detect calls, in call order
  int detects_before_background = 0;
  int concurrent = 0, busy = 0;
};

class BackgroundProbe : public Detector {
 public:
  BackgroundProbe(std::shared_ptr<ProbeLog> log, int frames, bool sequential, double flicker_std = 0,
                  bool colour_only = false)
      : log_(std::move(log)), frames_(frames), sequential_(sequential), flicker_std_(flicker_std),
        colour_only_(colour_only) {}
  std::string Name() const override { return "background-probe"; }
  std::string Description() const override { return "records what the loop hands it"; }
  const DetectorParams& Params() const override { return params_; }
  void Train(const ModelLibrary&, const TrainingRenderer&) override {}
  BackgroundRequest Background() const override {
    BackgroundRequest r;
    r.frames = frames_;
    r.flicker_std = flicker_std_;
    r.colour_only = colour_only_;
    return r;
  }
  bool Sequential() const override { return sequential_; }
  void LearnBackground(int scene_id, const std::vector<Capture>& empty) override {
    std::lock_guard<std::mutex> lock(log_->mutex);
    log_->background_scenes.push_back(scene_id);
    for (const Capture& c : empty) {
      log_->empty_depth[scene_id].push_back(c.Image(0).depth.clone());
      log_->empty_color[scene_id].push_back(c.Image(0).color.clone());
    }
  }
  Detections Detect(const Capture& c) const override {
    {
      std::lock_guard<std::mutex> lock(log_->mutex);
      if (log_->busy++ > 0) ++log_->concurrent;
      const auto& seen = log_->background_scenes;
      if (frames_ > 0 && std::find(seen.begin(), seen.end(), c.SceneId()) == seen.end()) {
        ++log_->detects_before_background;
      }
      log_->depth[c.SceneId()].push_back(c.Image(0).depth.clone());
      log_->timestamps.push_back(c.Image(0).timestamp_s);
    }
    std::lock_guard<std::mutex> lock(log_->mutex);
    --log_->busy;
    return {};
  }

 private:
  std::shared_ptr<ProbeLog> log_;
  int frames_;
  bool sequential_;
  double flicker_std_;
  bool colour_only_;
  DetectorParams params_;
};

ClosedLoopOptions ProbeRun(const std::shared_ptr<ProbeLog>& log, const std::string& preset, int frames,
                           bool sequential) {
  ClosedLoopOptions o;
  o.preset = FindPreset(preset);
  o.detector = "background-probe";
  o.make_detector = [log, frames, sequential] { return std::make_unique<BackgroundProbe>(log, frames, sequential); };
  o.scenes = 2;
  o.seed = 5;
  o.threads = 2;
  o.compute_vsd = false;
  return o;
}

TEST(ClosedLoopBackground, EachSceneLearnsItsEmptyRigBeforeItsFirstCapture) {
  auto log = std::make_shared<ProbeLog>();
  RunClosedLoop(ProbeRun(log, "tiny_test", 3, false), test::TempDir("bg"));
  EXPECT_EQ(log->background_scenes, (std::vector<int>{0, 1}));
  EXPECT_EQ(log->detects_before_background, 0);
  for (int scene : {0, 1}) {
    ASSERT_EQ(log->empty_depth[scene].size(), 3u) << scene;
    ASSERT_EQ(log->depth[scene].size(), 1u) << scene;
    const cv::Mat& full = log->depth[scene][0];
    const cv::Mat& empty = log->empty_depth[scene][0];
    ASSERT_EQ(full.size(), empty.size());
    // The objects stand on the table: where they are, the capture is nearer than the
    // empty rig; everywhere else the two agree (the ideal sensor has no noise).
    int nearer = 0, farther = 0;
    for (int y = 0; y < full.rows; ++y) {
      for (int x = 0; x < full.cols; ++x) {
        const float a = full.at<float>(y, x), b = empty.at<float>(y, x);
        if (a > 0 && (b == 0 || a < b - 0.005f)) ++nearer;
        if (b > 0 && a > b + 0.005f) ++farther;
      }
    }
    EXPECT_GT(nearer, 20) << "scene " << scene << ": the objects are missing from the capture";
    EXPECT_EQ(farther, 0) << "scene " << scene << ": the empty rig holds something the scene lacks";
  }
}

// Paper 004's request: many frames with lighting flicker, derived from one render per
// camera (colour_only). The loop carries both: each frame's surface pixels scale by the
// frame's own gain (std flicker_std over the frames); only frame 0 has depth.
TEST(ClosedLoopBackground, FlickerReachesTheDetectorAndFramesAreDerived) {
  auto log = std::make_shared<ProbeLog>();
  static constexpr int kFrames = 40;
  static constexpr double kFlicker = 0.05;
  ClosedLoopOptions o = ProbeRun(log, "tiny_test", kFrames, false);
  o.scenes = 1;
  o.sensor = LoadSensorPreset("kinect_v1");  // depth noise: a render per frame would differ
  o.make_detector = [log] { return std::make_unique<BackgroundProbe>(log, kFrames, false, kFlicker, true); };
  RunClosedLoop(o, test::TempDir("flicker"));
  ASSERT_EQ(log->empty_color[0].size(), static_cast<std::size_t>(kFrames));
  ASSERT_FALSE(log->empty_depth[0][0].empty());
  BackgroundOptions bo;
  bo.scene_seed = SceneSeed(o.seed, 0);
  bo.flicker_std = kFlicker;
  cv::Mat g0;
  cv::extractChannel(log->empty_color[0][0], g0, 1);
  const cv::Mat surface = (g0 > 20) & (g0 < 200) & (log->empty_depth[0][0] > 0);  // lit, not the backdrop
  ASSERT_GT(cv::countNonZero(surface), 2000);
  double sum = 0, sum2 = 0;
  for (int f = 0; f < kFrames; ++f) {
    cv::Mat gf;
    cv::extractChannel(log->empty_color[0][static_cast<std::size_t>(f)], gf, 1);
    const double ratio = cv::mean(gf, surface)[0] / cv::mean(g0, surface)[0];
    EXPECT_NEAR(ratio, BackgroundFlickerGain(bo, f) / BackgroundFlickerGain(bo, 0), 0.01) << "frame " << f;
    sum += ratio;
    sum2 += ratio * ratio;
    // Derived (colour only after frame 0); rendered frames would carry kinect_v1 depth.
    if (f > 0) EXPECT_TRUE(log->empty_depth[0][static_cast<std::size_t>(f)].empty()) << "frame " << f;
  }
  // The frames differ by about the requested std (40 draws: within +-40 %).
  const double mean = sum / kFrames, sd = std::sqrt(std::max(0.0, sum2 / kFrames - mean * mean)) / mean;
  EXPECT_GT(sd, 0.6 * kFlicker);
  EXPECT_LT(sd, 1.4 * kFlicker);
}

TEST(ClosedLoopBackground, NoRequestNoBackground) {
  auto log = std::make_shared<ProbeLog>();
  RunClosedLoop(ProbeRun(log, "tiny_test", 0, false), test::TempDir("none"));
  EXPECT_TRUE(log->background_scenes.empty());
  EXPECT_EQ(log->depth.size(), 2u);
}

TEST(ClosedLoopBackground, AVideoComesInTimeOrderOneFrameAtATime) {
  auto log = std::make_shared<ProbeLog>();
  ClosedLoopOptions o = ProbeRun(log, "tools_video", 0, true);
  o.scenes = 1;
  o.preset.rig.trajectory.frames = 12;  // a short video of the preset
  o.preset.camera.intrinsics = {160, 120, 145, 145, 79.5, 59.5};
  RunClosedLoop(o, test::TempDir("video"));
  ASSERT_EQ(log->timestamps.size(), 12u);
  EXPECT_EQ(log->concurrent, 0);
  for (std::size_t k = 1; k < log->timestamps.size(); ++k) {
    EXPECT_GT(log->timestamps[k], log->timestamps[k - 1]) << "frame " << k;
  }
  EXPECT_NEAR(log->timestamps.back() - log->timestamps.front(), 11.0 / 30.0, 1e-9);
}

// An arm on the images of an earlier arm (testbed experiment) reads its dataset; the
// background captures it renders anew go through the sensor those images were sensed
// with, not the preset camera's own: the same frames as the run that wrote the dataset.
TEST(ClosedLoopBackground, AReusedDatasetLearnsItsBackgroundThroughItsSensor) {
  auto first = std::make_shared<ProbeLog>(), reused = std::make_shared<ProbeLog>(), plain = std::make_shared<ProbeLog>();
  ClosedLoopOptions o = ProbeRun(first, "tiny_test", 2, false);
  o.scenes = 1;
  o.sensor = LoadSensorPreset("kinect_v1");
  const std::filesystem::path dir = test::TempDir("reused_sensor");
  RunClosedLoop(o, dir / "first");
  o.reuse_dataset = dir / "first" / "dataset";
  o.make_detector = [reused] { return std::make_unique<BackgroundProbe>(reused, 2, false); };
  RunClosedLoop(o, dir / "reused");
  o.sensor.reset();
  o.make_detector = [plain] { return std::make_unique<BackgroundProbe>(plain, 2, false); };
  RunClosedLoop(o, dir / "plain");
  ASSERT_EQ(first->empty_depth[0].size(), 2u);
  ASSERT_EQ(reused->empty_depth[0].size(), 2u);
  ASSERT_EQ(plain->empty_depth[0].size(), 2u);
  const auto same = [](const cv::Mat& a, const cv::Mat& b) {
    return a.size() == b.size() && cv::norm(a, b, cv::NORM_INF) == 0;
  };
  for (std::size_t f = 0; f < 2; ++f) {
    EXPECT_TRUE(same(first->empty_depth[0][f], reused->empty_depth[0][f])) << "frame " << f;
    // Without the sensor: the preset camera's own (ideal, its own resolution).
    EXPECT_FALSE(same(first->empty_depth[0][f], plain->empty_depth[0][f])) << "frame " << f;
  }
}

// A detector that trains through the run's sensor (RunSensorAware, paper 004) is told it
// before Train: --sensor when given, else the preset camera's own.
class SensorProbe : public Detector, public RunSensorAware {
 public:
  explicit SensorProbe(std::shared_ptr<std::vector<std::string>> log) : log_(std::move(log)) {}
  std::string Name() const override { return "sensor-probe"; }
  std::string Description() const override { return "records the sensor it is told"; }
  const DetectorParams& Params() const override { return params_; }
  void SetRunSensor(const SensorPreset& sensor) override { log_->push_back(sensor.name); }
  void Train(const ModelLibrary&, const TrainingRenderer&) override { log_->push_back("train"); }
  Detections Detect(const Capture&) const override { return {}; }

 private:
  std::shared_ptr<std::vector<std::string>> log_;
  DetectorParams params_;
};

TEST(ClosedLoopRunSensor, TheDetectorIsToldTheRunsSensorBeforeTrain) {
  for (const std::string sensor : {"", "kinect_v1"}) {
    auto log = std::make_shared<std::vector<std::string>>();
    ClosedLoopOptions o = ProbeRun(std::make_shared<ProbeLog>(), "tiny_test", 0, false);
    o.scenes = 1;
    if (!sensor.empty()) o.sensor = LoadSensorPreset(sensor);
    o.make_detector = [log] { return std::make_unique<SensorProbe>(log); };
    RunClosedLoop(o, test::TempDir("run_sensor"));
    const std::string want = sensor.empty() ? o.preset.camera.sensor : sensor;
    EXPECT_EQ(*log, (std::vector<std::string>{want, "train"})) << "--sensor " << sensor;
  }
}

}  // namespace
}  // namespace testbed
