// TOD modelbase (paper 003, 3.2.1): model features lie on the model surface; the on-disk
// cache is reused when the parameters that shape the modelbase are unchanged, and
// rebuilt when they (or the models) change; SHA-1 keys.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "detectors/detector.h"
#include "detectors/tod/modelbase.h"
#include "detectors/tod/tod_detector.h"
#include "models/model_library.h"
#include "core/sha1.h"

namespace testbed {
namespace {

std::filesystem::path Root(const std::string& tag) {
  return std::filesystem::temp_directory_path() / ("tod_modelbase_test_" + tag + "_" + std::to_string(::getpid()));
}

ModelLibrary Lib(std::vector<int> ids) {
  const ModelLibrary full = ModelLibrary::Builtin();
  ModelLibrary lib;
  for (int id : ids) lib.Add(*full.Get(id));
  return lib;
}

TodModelbaseStats TrainWith(const ModelLibrary& lib, const std::filesystem::path& root, const std::string& params) {
  TrainingRenderOptions o;
  o.cache_root = root;
  TrainingRenderer tr(lib, o);
  auto d = MakeDetector("tod", params);
  d->Train(lib, tr);
  return static_cast<const TodDetector&>(*d).ModelbaseStats();
}

TEST(TodModelbase, Sha1KnownAnswer) {
  EXPECT_EQ(Sha1Hex("abc"), "a9993e364706816aba3e25717850c26c9cd0d89d");
  EXPECT_EQ(Sha1Hex(""), "da39a3ee5e6b4b0d3255bfef95601890afd80709");
}

// Every model feature's 3D point lies on (within 5 mm of) the model's bounding box
// surface: the boxes are cuboids, so a point inside or outside means a wrong depth or pose.
TEST(TodModelbase, FeaturePointsLieOnTheModelSurface) {
  const ModelLibrary lib = Lib({2, 4});
  TrainingRenderer tr(lib, {});
  for (int id : {2, 4}) {
    const auto m = lib.Get(id);
    const Eigen::Vector3d lo = m->info.min, hi = m->info.min + m->info.size;
    const tod::ObjectModel om =
        tod::BuildObjectModel(id, tod::LearnedViewsFromTraining(tr.Turntable(id, 4, 35, 1.0)), tod::OrbOptions(), 1.0);
    ASSERT_GT(om.NumFeatures(), 200) << "obj " << id;
    ASSERT_EQ(om.descriptors.rows, om.NumFeatures());
    int off = 0;
    for (const cv::Point3f& p : om.points) {
      const Eigen::Vector3d x(p.x, p.y, p.z);
      // Distance to the box surface.
      const Eigen::Vector3d below = (lo - x).cwiseMax(0), above = (x - hi).cwiseMax(0);
      double d_out = (below + above).norm();
      double d_in = 0;
      if (d_out == 0) d_in = std::min((x - lo).minCoeff(), (hi - x).minCoeff());
      if (std::max(d_out, d_in) > 0.005) ++off;
    }
    EXPECT_LT(off, om.NumFeatures() / 50) << "obj " << id << ": " << off << " of " << om.NumFeatures();
  }
}

TEST(TodModelbase, CacheReusedWhenUnchangedRebuiltWhenChanged) {
  const auto root = Root("cache");
  std::filesystem::remove_all(root);
  const ModelLibrary lib = Lib({1, 3});
  const std::string base = R"({"poses": "renderer", "views": 3)";
  const TodModelbaseStats a = TrainWith(lib, root, base + "}");
  EXPECT_FALSE(a.loaded_from_cache);
  EXPECT_EQ(a.key.size(), 40u);
  EXPECT_TRUE(std::filesystem::exists(a.cache_file));
  EXPECT_GT(a.features, 0);

  // Unchanged: loaded, identical content. Matching / pose parameters do not shape the
  // modelbase, so they reuse it too.
  const TodModelbaseStats b = TrainWith(lib, root, base + "}");
  EXPECT_TRUE(b.loaded_from_cache);
  EXPECT_EQ(b.key, a.key);
  EXPECT_EQ(b.features, a.features);
  ASSERT_EQ(b.objects.size(), a.objects.size());
  for (size_t i = 0; i < a.objects.size(); ++i) EXPECT_EQ(b.objects[i].features, a.objects[i].features);
  const TodModelbaseStats c = TrainWith(lib, root, base + R"(, "accept_threshold": 30, "matcher": "bf"})");
  EXPECT_TRUE(c.loaded_from_cache);
  EXPECT_EQ(c.key, a.key);

  // Feature parameters change: new key, rebuilt.
  const TodModelbaseStats d = TrainWith(lib, root, base + R"(, "n_features": 1000})");
  EXPECT_FALSE(d.loaded_from_cache);
  EXPECT_NE(d.key, a.key);
  EXPECT_LT(d.features, a.features);
  const TodModelbaseStats e = TrainWith(lib, root, base + R"(, "views": 4})");
  EXPECT_FALSE(e.loaded_from_cache);
  EXPECT_NE(e.key, a.key);

  // Models change: new key.
  const TodModelbaseStats f = TrainWith(Lib({1, 2}), root, base + "}");
  EXPECT_FALSE(f.loaded_from_cache);
  EXPECT_NE(f.key, a.key);

  // A corrupt cache file is rebuilt, not trusted.
  {
    std::ofstream(a.cache_file, std::ios::binary | std::ios::trunc) << "garbage";
  }
  const TodModelbaseStats g = TrainWith(lib, root, base + "}");
  EXPECT_FALSE(g.loaded_from_cache);
  EXPECT_EQ(g.features, a.features);
  // cache: false never reads.
  const TodModelbaseStats h = TrainWith(lib, root, base + R"(, "cache": false})");
  EXPECT_FALSE(h.loaded_from_cache);
  std::filesystem::remove_all(root);
}

TEST(TodModelbase, BadParamsNameTheKey) {
  try {
    MakeDetector("tod", R"({"matcher": "kdtree"})");
    FAIL() << "expected invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("matcher"), std::string::npos) << e.what();
  }
  try {
    MakeDetector("tod", R"({"poses": "magic"})");
    FAIL() << "expected invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("poses"), std::string::npos) << e.what();
  }
  EXPECT_THROW(MakeDetector("tod", R"({"detect_knn": 0})"), std::invalid_argument);
  EXPECT_THROW(MakeDetector("tod", R"({"n_featurez": 10})"), std::invalid_argument);
  const DetectorInfo& info = FindDetector("tod");
  EXPECT_EQ(info.kind, DetectorInfo::Kind::kPipeline);
  const DetectorParams p = ParseDetectorParams("tod", "");
  EXPECT_EQ(p.Int("n_features"), 5000);
  EXPECT_EQ(p.Int("octaves"), 3);
  EXPECT_DOUBLE_EQ(p.Number("scale_factor"), 1.2);
  EXPECT_EQ(p.Int("detect_knn"), 3);
  EXPECT_EQ(p.Int("detect_min_inliers_count"), 8);
  EXPECT_EQ(p.Int("refine_min_inliers_count"), 17);
  EXPECT_DOUBLE_EQ(p.Number("accept_threshold"), 10);
  EXPECT_EQ(p.String("matcher"), "lsh");
  EXPECT_EQ(p.String("poses"), "fiducials");
}

// The cache file stores either descriptor type (ORB CV_8U x 32, SIFT CV_32F x 128).
TEST(TodModelbase, SaveLoadKeepsBinaryAndFloatDescriptors) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("tod_mb_io_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  tod::Modelbase mb;
  for (int type : {CV_8U, CV_32F}) {
    tod::ObjectModel o;
    o.obj_id = type == CV_8U ? 1 : 2;
    const int cols = type == CV_8U ? 32 : 128;
    o.descriptors = cv::Mat(3, cols, type);
    cv::randu(o.descriptors, 0, 200);
    o.points = {{0, 0, 0}, {0.1f, 0, 0}, {0, 0.1f, 0}};
    o.view_of = {0, 0, 1};
    o.features_per_view = {2, 1};
    mb.objects.push_back(o);
  }
  SaveModelbase(mb, dir / "mb.bin");
  tod::Modelbase back;
  ASSERT_TRUE(LoadModelbase(dir / "mb.bin", &back));
  ASSERT_EQ(back.objects.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    const cv::Mat& a = mb.objects[i].descriptors;
    const cv::Mat& b = back.objects[i].descriptors;
    ASSERT_EQ(b.type(), a.type());
    ASSERT_EQ(b.size(), a.size());
    EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0);
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace testbed
