// The sharework detector's parameters, background subtraction with the flicker filter,
// approximate-time synchronisation, classification on its own segments, determinism.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <opencv2/core.hpp>

#include "core/random.h"
#include "detectors/background.h"
#include "detectors/detector.h"
#include "detectors/run_sensor.h"
#include "detectors/training_renderer.h"
#include "detectors/workspace/background_model.h"
#include "detectors/workspace/synchronizer.h"
#include "models/sharework_items.h"
#include "tests/detectors/sharework_test_scene.h"

namespace testbed {
namespace {

using namespace sharework;
using namespace sharework_test;

void ExpectThrowNaming(const std::string& params, const std::string& key) {
  try {
    MakeDetector("sharework", params);
    ADD_FAILURE() << params << " did not throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
  }
}

TEST(ShareworkParams, BadValuesNameTheKey) {
  ExpectThrowNaming(R"({"voxel_size_m": -1})", "voxel_size_m");
  ExpectThrowNaming(R"({"subpixels": 15})", "subpixels");
  ExpectThrowNaming(R"({"multiview": "average"})", "multiview");
  ExpectThrowNaming(R"({"extrinsics": "guess"})", "extrinsics");
  ExpectThrowNaming(R"({"z_min_m": 0.5, "z_max_m": 0.2})", "z_max_m");
  ExpectThrowNaming(R"({"canny_low": 90, "canny_high": 80})", "canny_high");
  ExpectThrowNaming(R"({"flicker_window": 1})", "flicker_window");
  ExpectThrowNaming(R"({"max_base_height_m": 0.005})", "max_base_height_m");
  ExpectThrowNaming(R"({"train_sensor": "no_such_sensor"})", "train_sensor");
  const auto d = MakeDetector("sharework", "{}");
  EXPECT_EQ(d->Params().Number("voxel_size_m"), 0.10);
  EXPECT_EQ(d->Params().Int("subpixels"), 16);
  EXPECT_EQ(d->Params().Number("canny_low"), 40);
  EXPECT_EQ(d->Params().Number("canny_high"), 80);
  EXPECT_EQ(d->Params().Int("min_segment_points"), 50);
  EXPECT_TRUE(d->Sequential());
  // The paper's ~1000 background frames with flicker, derived from one render per camera.
  EXPECT_EQ(d->Background().frames, 1000);
  EXPECT_DOUBLE_EQ(d->Background().flicker_std, 0.02);
  EXPECT_TRUE(d->Background().colour_only);
  EXPECT_DOUBLE_EQ(MakeDetector("sharework", R"({"background_flicker_std": 0})")->Background().flicker_std, 0);
  ExpectThrowNaming(R"({"background_flicker_std": 2})", "background_flicker_std");
}

TEST(ShareworkBackground, RgChromaticityIgnoresBrightness) {
  cv::Mat a(4, 4, CV_8UC3, cv::Scalar(40, 80, 120)), b(4, 4, CV_8UC3, cv::Scalar(20, 40, 60));
  const cv::Mat ra = RgChromaticity(a, 30), rb = RgChromaticity(b, 30);
  EXPECT_EQ(cv::norm(ra, rb, cv::NORM_INF), 0);  // a shadow (half the light) keeps r, g
  EXPECT_EQ(ra.at<cv::Vec2b>(0, 0)[0], 128);     // r = 120 / 240
  EXPECT_EQ(ra.at<cv::Vec2b>(0, 0)[1], 85);      // g = 80 / 240
}

// Frozen model: an object brought in stays foreground frame after frame; pixels that
// flicker in the background frames are masked.
TEST(ShareworkBackground, FrozenModelAndFlickerFilter) {
  const int w = 64, h = 48;
  RandomStream rng(3);
  std::vector<cv::Mat> frames;
  for (int f = 0; f < 40; ++f) {
    cv::Mat img(h, w, CV_8UC3, cv::Scalar(60, 90, 140));
    // Columns 0-7 flicker: in 30 % of the frames a colour shift of their own.
    for (int x = 0; x < 8; ++x) {
      if (rng.Uniform() < 0.3)
        img(cv::Rect(x, 0, 1, h)).setTo(cv::Scalar(rng.Uniform(20, 235), rng.Uniform(20, 235), rng.Uniform(20, 235)));
    }
    frames.push_back(img);
  }
  BackgroundModelOptions o;
  CameraBackground bg(o);
  const BackgroundLearnStats st = bg.Learn(frames);
  EXPECT_EQ(cv::countNonZero(bg.FlickerMask()(cv::Rect(8, 0, w - 8, h))), 0);
  EXPECT_GT(cv::countNonZero(bg.FlickerMask()(cv::Rect(0, 0, 8, h))), 8 * h * 3 / 4);
  EXPECT_NEAR(st.flicker_fraction, 8.0 / w, 0.02);
  cv::Mat scene = frames[0].clone();
  scene(cv::Rect(30, 20, 10, 10)).setTo(cv::Scalar(30, 160, 40));
  for (int k = 0; k < 3; ++k) {
    const cv::Mat fg = bg.Foreground(scene);
    EXPECT_EQ(cv::countNonZero(fg(cv::Rect(30, 20, 10, 10))), 100) << k;
    EXPECT_EQ(cv::countNonZero(fg) - 100, 0) << k;
  }
  // Half the light on the object's background: rg chromaticity removes the shadow.
  cv::Mat shadow = frames[1].clone();
  shadow(cv::Rect(20, 10, 20, 20)) *= 0.5;
  EXPECT_EQ(cv::countNonZero(bg.Foreground(shadow)), 0);
}

// Four cameras' images and, 20-60 ms later, their clouds, each with +-5 ms jitter; the
// pivot scheme pairs every image with its own cloud and the four cameras of one step.
TEST(ShareworkSync, PivotSchemePairsJitteredStreams) {
  RandomStream rng(8);
  std::vector<StampedMessage> arrivals;
  for (int step = 0; step < 20; ++step) {
    for (int c = 0; c < 4; ++c) {
      const double t = 0.1 * step + rng.Uniform(-0.005, 0.005);
      arrivals.push_back({c, t, step});
      arrivals.push_back({4 + c, t + rng.Uniform(0.02, 0.06), step});
    }
  }
  // Arrival order = stamp order (the image before its cloud).
  std::stable_sort(arrivals.begin(), arrivals.end(),
                   [](const StampedMessage& a, const StampedMessage& b) { return a.stamp_s < b.stamp_s; });
  ApproximateTimeSync sync(8);
  int sets = 0;
  for (const StampedMessage& m : arrivals) {
    sync.Push(m);
    while (auto set = sync.Pop()) {
      ++sets;
      for (const StampedMessage& s : *set) EXPECT_EQ(s.id, (*set)[0].id) << "set " << sets;
    }
  }
  EXPECT_GE(sets, 19);
  EXPECT_LT(sync.MaxSpreadS(), 0.075);
  EXPECT_THROW(sync.Push({9, 0, 0}), std::invalid_argument);
}

// End to end on two of the paper's items at test resolution: the forest trained on the
// pipeline's own segments names them, and the output depends neither on the threads nor
// on whether the background frames come all at once or streamed one at a time.
TEST(ShareworkDetector, ClassifiesItsOwnSegmentsAndIsDeterministic) {
  const ModelLibrary full = ModelLibrary::Builtin();
  ModelLibrary lib;
  for (int id : {50, 54}) lib.Add(*full.Get(id));  // bar, drill
  Scene scene = ShopScene({At(50, -0.35, 0.1, 20), At(54, 0.4, -0.1, 70)});
  TrainingRenderOptions to;
  to.intrinsics = scene.cameras[0].intrinsics;
  to.threads = 2;
  to.cache_root = std::filesystem::temp_directory_path() / ("sharework_detector_test_" + std::to_string(::getpid()));
  TrainingRenderer trainer(lib, to);
  BackgroundOptions bo;
  bo.frames = 4;
  const std::vector<Capture> empty = RenderBackground(lib, scene, 0, bo);
  const Capture capture = RenderCapture(lib, scene);
  std::vector<std::vector<std::pair<int, double>>> runs;
  for (int threads : {1, 2}) {
    const bool streamed = threads == 2;
    auto d = MakeDetector("sharework", R"({"train_placements": 6, "background_frames": 4, "train_cache": "none", "threads": )" +
                                           std::to_string(threads) + "}");
    d->Train(lib, trainer);
    EXPECT_TRUE(d->Background().streamed);
    if (streamed) {
      int handed = 0;
      RenderBackgroundStream(lib, scene, 0, bo, [&](Capture&& c) { ++handed, d->LearnBackground(0, {std::move(c)}); }, 3);
      EXPECT_EQ(handed, 4);
    } else {
      d->LearnBackground(0, empty);
    }
    const Detections dets = d->Detect(capture);
    std::vector<std::pair<int, double>> out;
    for (const Detection& det : dets.detections) {
      out.push_back({det.obj_id, det.world_position->x()});
      const int want = det.world_position->x() < 0 ? 50 : 54;
      EXPECT_EQ(det.obj_id, want) << det.sensor;
      EXPECT_FALSE(det.mask.empty());
    }
    EXPECT_GE(out.size(), 6u);  // two items in (nearly) every one of four images
    runs.push_back(out);
    EXPECT_NE(d->StatisticsJson().find("cycle_time_4cams_s"), std::string::npos);
  }
  EXPECT_EQ(runs[0], runs[1]);
  std::filesystem::remove_all(to.cache_root);
}

// Paper 5.1 with the run's sensor: a detector told a non-ideal sensor (RunSensorAware)
// trains on placements on the hall's table captured through that sensor, an ideal one on
// the item alone. A sensor whose range ends before the table (1 m; the cameras are ~4.9 m
// away) leaves every placement without points: the training sees the sensor's depth.
TEST(ShareworkTraining, PlacementsGoThroughTheRunsSensorInTheHall) {
  const ModelLibrary full = ModelLibrary::Builtin();
  ModelLibrary lib;
  for (int id : {50, 54}) lib.Add(*full.Get(id));  // bar, drill
  TrainingRenderOptions to;
  to.intrinsics = ShopScene({}).cameras[0].intrinsics;  // 552 x 310, as shopfloor_items_small
  to.threads = 2;
  TrainingRenderer trainer(lib, to);
  SensorPreset stereo = LoadSensorPreset("zed_2k");
  stereo.faithful = false;      // the cheap z^2 model: a test-sized cost
  stereo.intrinsics.reset();    // keep the run's 552 x 310
  SensorPreset short_range = stereo;
  short_range.min_depth_m = 0.2;
  short_range.max_depth_m = 1.0;
  auto train = [&](const std::optional<SensorPreset>& told) {
    auto d = MakeDetector("sharework", R"({"train_placements": 2, "train_cache": "none", "threads": 2,
                                           "train_preset": "shopfloor_items_small"})");
    if (told) dynamic_cast<RunSensorAware&>(*d).SetRunSensor(*told);
    d->Train(lib, trainer);
    return nlohmann::json::parse(d->StatisticsJson()).at("train");
  };
  const nlohmann::json ideal = train(std::nullopt), hall = train(stereo), none = train(short_range);
  EXPECT_EQ(ideal.at("in_hall"), 0);
  EXPECT_EQ(ideal.at("segments"), 4);
  EXPECT_EQ(hall.at("in_hall"), 1);
  EXPECT_EQ(hall.at("placements"), 4);
  EXPECT_EQ(hall.at("segments"), 4);  // every placement segmented through the stereo model
  EXPECT_EQ(none.at("in_hall"), 1);
  EXPECT_EQ(none.at("segments"), 0);
  EXPECT_EQ(none.at("placements_without_segment"), 4);
}

}  // namespace
}  // namespace testbed
