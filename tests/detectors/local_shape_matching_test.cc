// local-shape speed cuts that must not change a result (paper 002, 4.2): the FLANN search
// with the early-exit distance and the small result set returns the stock cvflann
// kd-tree's neighbours and distances bit for bit; models described once are loaded from
// the cache unchanged; local-shape-targets (the view's objects as the queries) returns
// local-shape's poses for those objects and searches no other model.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include <unistd.h>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/flann/dist.h>
#include <opencv2/flann/kdtree_index.h>

#include "core/random.h"
#include "detectors/detector.h"
#include "detectors/gt_oracle.h"
#include "detectors/local_shape/descriptors.h"
#include "detectors/local_shape/matching.h"
#include "detectors/local_shape/surface.h"
#include "tests/detectors/local_shape_test_util.h"

namespace testbed {
namespace {

using namespace local_shape;
using namespace local_shape_test;

// Histogram-like rows: non-negative, a few dominant bins, rows drawn around a few
// prototypes (so near neighbours and near ties exist, as with real descriptors).
// `sparse`: noise only on the prototype's non-zero bins (most groups of 4 stay 0, as in
// 3DSC / USC; the search then skips groups that are 0 in both vectors).
cv::Mat RandomHistograms(int rows, int cols, RandomStream& rng, const cv::Mat& prototypes, bool sparse) {
  cv::Mat out(rows, cols, CV_32F);
  for (int r = 0; r < rows; ++r) {
    const int p = static_cast<int>(rng.Uniform(0, prototypes.rows - 1e-9));
    for (int c = 0; c < cols; ++c) {
      const float v = prototypes.at<float>(p, c);
      out.at<float>(r, c) = sparse && v == 0 ? 0.f : std::max(0.f, v + static_cast<float>(rng.Normal() * 0.05));
    }
  }
  return out;
}

TEST(LocalShapeFlann, SearchGivesTheStockKdTreeNeighboursBitForBit) {
  for (int cols : {153, 352, 1960}) {
    const bool sparse = cols == 1960;
    RandomStream rng(1400 + static_cast<std::uint64_t>(cols));
    cv::Mat protos(40, cols, CV_32F);
    for (int r = 0; r < protos.rows; ++r)
      for (int c = 0; c < cols; ++c)
        protos.at<float>(r, c) = rng.Uniform() < (sparse ? 0.05 : 0.2) ? static_cast<float>(rng.Uniform()) : 0.f;
    const cv::Mat target = RandomHistograms(sparse ? 800 : 1500, cols, rng, protos, sparse);
    cv::Mat query = RandomHistograms(sparse ? 300 : 600, cols, rng, protos, sparse);
    target.row(7).copyTo(query.row(3));  // an exact hit: distance 0
    const std::uint64_t seed = 0xF1A77ull + static_cast<std::uint64_t>(cols);

    auto t0 = std::chrono::steady_clock::now();
    const ApproxIndex index(target, 4, seed);
    const std::vector<Match> ours = index.Search(query, 512);
    const double t_ours = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    // Stock: cvflann::L2 and knnSearch, the trees seeded as ApproxIndex seeds them.
    t0 = std::chrono::steady_clock::now();
    cv::Mat data = target.clone();
    cvflann::Matrix<float> dm(data.ptr<float>(), static_cast<size_t>(data.rows), static_cast<size_t>(data.cols));
    cvflann::KDTreeIndex<cvflann::L2<float>> stock(dm, cvflann::KDTreeIndexParams(4));
    const cv::RNG saved = cv::theRNG();
    cv::theRNG() = cv::RNG(seed | 1);
    stock.buildIndex();
    cv::theRNG() = saved;
    std::vector<int> idx(static_cast<size_t>(query.rows) * 2, -1);
    std::vector<float> dist(static_cast<size_t>(query.rows) * 2, 0);
    cvflann::Matrix<float> qm(query.ptr<float>(), static_cast<size_t>(query.rows), static_cast<size_t>(query.cols));
    cvflann::Matrix<int> im(idx.data(), static_cast<size_t>(query.rows), 2);
    cvflann::Matrix<float> dd(dist.data(), static_cast<size_t>(query.rows), 2);
    stock.knnSearch(qm, im, dd, 2, cvflann::SearchParams(512));
    const double t_stock = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    ASSERT_EQ(ours.size(), static_cast<size_t>(query.rows));
    int nontrivial = 0;
    for (int i = 0; i < query.rows; ++i) {
      const Match& m = ours[static_cast<size_t>(i)];
      ASSERT_EQ(m.query, i);
      EXPECT_EQ(m.target, idx[static_cast<size_t>(2 * i)]) << "cols " << cols << " query " << i;
      EXPECT_EQ(m.distance, std::sqrt(dist[static_cast<size_t>(2 * i)])) << "cols " << cols << " query " << i;
      const float d2 = std::sqrt(dist[static_cast<size_t>(2 * i + 1)]);
      EXPECT_EQ(m.ratio, d2 > 0 ? m.distance / d2 : (m.distance > 0 ? 1.f : 0.f)) << "cols " << cols << " query " << i;
      nontrivial += m.ratio > 0.5f && m.ratio < 1.f ? 1 : 0;
    }
    EXPECT_EQ(ours[3].target, 7);
    EXPECT_EQ(ours[3].distance, 0.f);
    EXPECT_GT(nontrivial, query.rows / 4);  // the data has near neighbours and near ties
    std::printf("cols %d: ours %.3f s (build + search), stock %.3f s\n", cols, t_ours, t_stock);
  }
}

// 3DSC and USC with the density counts cached per point (default) and searched per
// neighbour (PCL's own way): the same descriptors, bit for bit.
TEST(LocalShapeDescriptors, ShapeContextDensityCacheChangesNoDescriptor) {
  const ModelLibrary lib = ModelLibrary::Builtin();
  const Mesh surface = DenseModelSurface(lib.Get(11)->mesh, 0.004);
  std::vector<int> seeds = VoxelSeeds(surface.positions, 0.012);
  ASSERT_GE(seeds.size(), 40u);
  seeds.resize(40);
  for (Descriptor d : {Descriptor::kUSC, Descriptor::k3DSC}) {
    SCOPED_TRACE(DescriptorName(d));
    const double radius = RadiusMultiplier(d) * 0.002;
    const auto t0 = std::chrono::steady_clock::now();
    const cv::Mat cached = ComputeDescriptors(surface, seeds, d, radius, 2, 0.004);
    const auto t1 = std::chrono::steady_clock::now();
    SetShapeContextDensityCache(false);
    const cv::Mat searched = ComputeDescriptors(surface, seeds, d, radius, 2, 0.004);
    SetShapeContextDensityCache(true);
    const auto t2 = std::chrono::steady_clock::now();
    int valid = 0;
    for (int r = 0; r < cached.rows; ++r) valid += RowIsValid(cached, r) ? 1 : 0;
    EXPECT_GE(valid, 35);
    for (int r = 0; r < cached.rows; ++r) {
      ASSERT_EQ(RowIsValid(cached, r), RowIsValid(searched, r)) << "row " << r;
      if (RowIsValid(cached, r))
        EXPECT_EQ(std::memcmp(cached.ptr<float>(r), searched.ptr<float>(r), sizeof(float) * static_cast<size_t>(cached.cols)), 0)
            << "row " << r;
    }
    std::printf("%s: cached %.2f s, searched %.2f s\n", DescriptorName(d).c_str(),
                std::chrono::duration<double>(t1 - t0).count(), std::chrono::duration<double>(t2 - t1).count());
  }
}

Capture RenderView(const ModelLibrary& lib, const Scene& s, int im_id) {
  Renderer renderer(lib);
  renderer.SetScene(s);
  return Capture::FromSensorImage(0, im_id, renderer.Render(s.cameras[0], RenderOptions()).image);
}

TEST(LocalShapeTargets, SearchesOnlyTheViewsObjectsAndReturnsLocalShapesPoses) {
  const ModelLibrary full = ModelLibrary::Builtin();
  ModelLibrary lib;
  for (int id : {11, 12, 16}) lib.Add(*full.Get(id));
  const Scene s = TableScene({Upright(16, -0.06, 0, 30), Upright(12, 0.07, 0.02, 70)}, 35, 20, Eigen::Vector3d(0, 0, 0.03));
  const Capture view = RenderView(lib, s, 0);
  auto oracle = std::make_shared<GroundTruthOracle>();
  OracleInstance a, b;
  a.gt_id = 0, a.obj_id = 16, a.cam_from_obj = CamFromObj(s, 0);
  b.gt_id = 1, b.obj_id = 12, b.cam_from_obj = CamFromObj(s, 1);
  oracle->Add(0, 0, {a, b});

  const std::filesystem::path cache =
      std::filesystem::temp_directory_path() / ("local_shape_targets_test_" + std::to_string(::getpid()));
  std::filesystem::remove_all(cache);
  TrainingRenderOptions topt;
  topt.cache_root = cache;
  TrainingRenderer trainer(lib, topt);
  const std::string params = R"({"descriptor": "si", "model_seeds": 300, "model_views": 10, "threads": 2, "ransac_iterations": 1000})";
  auto all = MakeDetector("local-shape", params);
  all->Train(lib, trainer);  // describes the 3 models and stores them
  auto targets = MakeReferenceDetector("local-shape-targets", params, oracle);
  EXPECT_TRUE(targets->IsReference());
  EXPECT_THROW(MakeDetector("local-shape-targets", params), std::invalid_argument);
  targets->Train(lib, trainer);  // loads them
  const nlohmann::json train_all = nlohmann::json::parse(all->StatisticsJson()).at("train");
  const nlohmann::json train_targets = nlohmann::json::parse(targets->StatisticsJson()).at("train");
  EXPECT_EQ(train_all.at("loaded_from_cache").get<int>(), 0);
  EXPECT_EQ(train_targets.at("loaded_from_cache").get<int>(), 3);

  const Detections d_all = all->Detect(view);
  const Detections d_targets = targets->Detect(view);
  for (const Detection& t : d_targets.detections) {
    EXPECT_NE(t.obj_id, 11) << "model 11 is not in the view";
    bool found = false;
    for (const Detection& x : d_all.detections) {
      if (x.obj_id != t.obj_id) continue;
      found = true;
      EXPECT_EQ(x.score, t.score);
      EXPECT_TRUE(x.cam_from_obj->matrix() == t.cam_from_obj->matrix()) << "obj " << t.obj_id;
    }
    EXPECT_TRUE(found) << "obj " << t.obj_id;
  }
  int in_view = 0;
  for (const Detection& x : d_all.detections) in_view += x.obj_id != 11 ? 1 : 0;
  EXPECT_EQ(static_cast<int>(d_targets.detections.size()), in_view);
  EXPECT_GE(d_targets.detections.size(), 1u);
  const nlohmann::json det_all = nlohmann::json::parse(all->StatisticsJson()).at("detect");
  const nlohmann::json det_targets = nlohmann::json::parse(targets->StatisticsJson()).at("detect");
  EXPECT_EQ(det_all.at("mean_models_searched").get<double>(), 3.0);
  EXPECT_EQ(det_targets.at("mean_models_searched").get<double>(), 2.0);
  std::filesystem::remove_all(cache);
}

}  // namespace
}  // namespace testbed
