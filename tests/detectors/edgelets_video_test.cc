// Paper 000 on video-like frames (the tools_video preset at its 0.85-1.25 m): the detector
// must find a fair share of the visible objects with the video set-up. This is where the
// pipeline failed (issue 12, README "Video recall"): outlines missing from training views
// whose grey background matched the object, and false detections deleting the true
// object's edgelets before it was found.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <memory>
#include <unistd.h>
#include <vector>

#include "core/random.h"
#include "detectors/detector.h"
#include "detectors/training_renderer.h"
#include "models/model_library.h"
#include "scenes/generators.h"
#include "scenes/preset.h"
#include "sim/renderer.h"

namespace testbed {
namespace {

double Iou(const std::array<double, 4>& a, const std::array<int, 4>& b) {
  const double x0 = std::max(a[0], double(b[0])), y0 = std::max(a[1], double(b[1]));
  const double x1 = std::min(a[0] + a[2], double(b[0] + b[2])), y1 = std::min(a[1] + a[3], double(b[1] + b[3]));
  const double inter = std::max(0.0, x1 - x0) * std::max(0.0, y1 - y0);
  return inter / (a[2] * a[3] + double(b[2]) * b[3] - inter);
}

struct Recall {
  int found = 0, gts = 0, false_positives = 0;
};

// Two frames of one tools_video scene (tuning seed 2) with their ground truth.
class EdgeletsVideo : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    lib_ = new ModelLibrary(ModelLibrary::Builtin());
    const Scene scene = GenerateScene(FindPreset("tools_video"), *lib_, SceneSeed(2, 0));
    ids_ = new std::string;
    for (const ObjectInstance& o : scene.instances)
      if (o.is_target) *ids_ += (ids_->empty() ? "" : ",") + std::to_string(o.obj_id);
    Renderer renderer(*lib_);
    renderer.SetScene(scene);
    RenderOptions opt;
    opt.threads = 2;
    frames_ = new std::vector<Frame>;
    for (int k : {0, 30}) frames_->push_back(renderer.Render(scene.cameras[k], opt));
    TrainingRenderOptions ro;
    ro.cache_root = CacheRoot();
    ro.threads = 2;
    trainer_ = new TrainingRenderer(*lib_, ro);
  }
  static void TearDownTestSuite() {
    delete trainer_;
    delete frames_;
    delete ids_;
    delete lib_;
    std::filesystem::remove_all(CacheRoot());
  }
  static std::filesystem::path CacheRoot() {
    return std::filesystem::temp_directory_path() / ("edgelets_video_test_" + std::to_string(::getpid()));
  }
  // Recall (PASCAL, boxes against bbox_visib) over the targets at least half visible; the
  // detector trained on the scene's targets only, with fewer views than the experiments.
  static Recall Run(const std::string& extra_params) {
    std::unique_ptr<Detector> det = MakeDetector(
        "edgelets", R"({"views": 30, "min_contrast": 30, "max_link_px": 100, "time_budget_ms": 0, "threads": 2, "only_objects": ")" +
                        *ids_ + "\"" + extra_params + "}");
    det->Train(*lib_, *trainer_);  // the views from the cache after the first
    Recall r;
    for (std::size_t k = 0; k < frames_->size(); ++k) {
      const Frame& f = (*frames_)[k];
      const Detections d = det->Detect(Capture::FromSensorImage(1, static_cast<int>(k), f.image));
      std::vector<char> used(d.detections.size(), 0);
      for (const InstanceGt& g : f.gt.instances) {
        if (!g.is_target || g.visib_fract < 0.5) continue;
        ++r.gts;
        for (std::size_t i = 0; i < d.detections.size(); ++i) {
          const Detection& x = d.detections[i];
          if (!used[i] && x.obj_id == g.obj_id && x.box && Iou(*x.box, g.bbox_visib) >= 0.5) {
            used[i] = 1, ++r.found;
            break;
          }
        }
      }
      r.false_positives += static_cast<int>(std::count(used.begin(), used.end(), 0));
    }
    return r;
  }
  static ModelLibrary* lib_;
  static std::string* ids_;
  static std::vector<Frame>* frames_;
  static TrainingRenderer* trainer_;
};
ModelLibrary* EdgeletsVideo::lib_ = nullptr;
std::string* EdgeletsVideo::ids_ = nullptr;
std::vector<Frame>* EdgeletsVideo::frames_ = nullptr;
TrainingRenderer* EdgeletsVideo::trainer_ = nullptr;

TEST_F(EdgeletsVideo, CompetingDetectionsFindMoreObjectsThanFirstFoundRemoval) {
  // Measured on these 2 frames (11 targets at least half visible): explain best with
  // explain_pairs 3 found, 23 false positives; the paper's removal (first) 2 found, 38
  // false positives: a false detection found first deleted the true object's edgelets.
  const Recall best = Run(R"(, "explain": "best", "explain_pairs": true)");
  const Recall first = Run(R"(, "explain": "first")");
  std::printf("explain best: %d of %d found, %d false positives; first: %d found, %d false positives\n", best.found, best.gts,
              best.false_positives, first.found, first.false_positives);
  ASSERT_GE(best.gts, 8);
  EXPECT_GE(best.found, 3) << best.found << " of " << best.gts;
  EXPECT_GT(best.found, first.found) << "best " << best.found << ", first " << first.found;
  EXPECT_LT(best.false_positives, first.false_positives);
  EXPECT_LE(best.false_positives, 15 * 2) << "over 2 frames";
}

}  // namespace
}  // namespace testbed
