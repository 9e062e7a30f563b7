// local-shape descriptors and feature matching (paper 002, 4.1): every PCL descriptor of
// a seed is unchanged under a rigid transform of the surface (property over random
// transforms); with ideal depth and the GT pose, the top-ranked 1 % of the matches on a
// geometrically complex object are mostly correct; the scene mesh is a Delaunay mesh of
// the depth points without long edges.
#include <gtest/gtest.h>

#include <cmath>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "core/random.h"
#include "detectors/detector.h"
#include "detectors/gt_oracle.h"
#include "detectors/local_shape/matching_benchmark.h"
#include "detectors/local_shape/pipeline.h"
#include "tests/detectors/local_shape_test_util.h"

namespace testbed {
namespace {

using namespace local_shape;
using namespace local_shape_test;

Eigen::Isometry3f RandomRigid(RandomStream& rng) {
  const Eigen::Vector3f axis = Eigen::Vector3f(static_cast<float>(rng.Normal()), static_cast<float>(rng.Normal()),
                                               static_cast<float>(rng.Normal())).normalized();
  Eigen::Isometry3f t = Eigen::Isometry3f::Identity();
  t.linear() = Eigen::AngleAxisf(static_cast<float>(rng.Uniform(0.3, M_PI)), axis).toRotationMatrix();
  t.translation() = Eigen::Vector3f(static_cast<float>(rng.Uniform(-0.5, 0.5)), static_cast<float>(rng.Uniform(-0.5, 0.5)),
                                    static_cast<float>(rng.Uniform(0.3, 1.0)));
  return t;
}

// 3DSC is left out: PCL draws its reference azimuth at random per point (not invariant by
// design; the paper's 3DSC matches over L azimuth rotations instead). FPFH is invariant
// once its circular theta bins are wrapped, USC once its density surface is thinned by
// distance instead of an axis-aligned voxel grid (descriptors.cc).
TEST(LocalShapeDescriptors, InvariantUnderRigidTransforms) {
  const ModelLibrary lib = ModelLibrary::Builtin();
  const Mesh surface = DenseModelSurface(lib.Get(16)->mesh, 0.004);
  std::vector<int> seeds = VoxelSeeds(surface.positions, 0.01);
  ASSERT_GE(seeds.size(), 20u);
  seeds.resize(20);
  RandomStream rng(7);
  for (Descriptor d : {Descriptor::kSI, Descriptor::kFPFH, Descriptor::kUSC, Descriptor::kSHOT, Descriptor::kROPS}) {
    SCOPED_TRACE(DescriptorName(d));
    // FPFH's cost grows with the square of the support's point count (an SPFH for every
    // neighbour of every seed, 16 s here at full radius): a third of its radius keeps the
    // test short; invariance does not depend on the radius.
    const double radius = RadiusMultiplier(d) * 0.0025 * (d == Descriptor::kFPFH ? 0.35 : 1.0);
    const cv::Mat ref = ComputeDescriptors(surface, seeds, d, radius, 2, 0.005);
    for (int trial = 0; trial < 2; ++trial) {
      const Eigen::Isometry3f t = RandomRigid(rng);
      Mesh moved = surface;
      for (size_t i = 0; i < moved.positions.size(); ++i) {
        moved.positions[i] = t * surface.positions[i];
        moved.normals[i] = t.linear() * surface.normals[i];
      }
      const cv::Mat got = ComputeDescriptors(moved, seeds, d, radius, 2, 0.005);
      int same = 0, valid = 0;
      for (int r = 0; r < ref.rows; ++r) {
        if (!RowIsValid(ref, r)) continue;
        ++valid;
        if (!RowIsValid(got, r)) continue;
        const double err = cv::norm(ref.row(r), got.row(r), cv::NORM_L2);
        if (err <= 0.02 * std::max(1e-9, cv::norm(ref.row(r), cv::NORM_L2))) ++same;
      }
      EXPECT_GE(valid, 18);
      // Local frames may flip sign on near-degenerate supports: allow one seed in ten.
      EXPECT_GE(same, static_cast<int>(0.9 * valid)) << "trial " << trial;
    }
  }
}

// PCL 1.13's 3DSC aborted on `assert(desc >= 0)` on the stapler (11) at the paper's 1000
// seeds: a neighbour at the support radius fell one bin past the last radius edge. The
// wrapper's search tree returns neighbours strictly inside the radius.
TEST(LocalShapeDescriptors, ThreeDscDescribesTheStaplerAtThePapersSeedCount) {
  const ModelLibrary lib = ModelLibrary::Builtin();
  PipelineOptions o;
  o.threads = 2;
  o.descriptor = Descriptor::k3DSC;
  const ModelData m = LearnModel(*lib.Get(11), o, nullptr);
  ASSERT_GT(m.descriptors.rows, 900);
  int valid = 0;
  for (int r = 0; r < m.descriptors.rows; ++r) {
    if (!RowIsValid(m.descriptors, r)) continue;
    ++valid;
    double min_bin = 0;
    cv::minMaxLoc(m.descriptors.row(r), &min_bin);
    ASSERT_GE(min_bin, 0.0) << "row " << r;
  }
  EXPECT_GE(valid, static_cast<int>(0.95 * m.descriptors.rows));
}

TEST(LocalShapeSurface, SceneMeshIsDelaunayOfDepthWithoutLongEdges) {
  const ModelLibrary full = ModelLibrary::Builtin();
  ModelLibrary lib;
  lib.Add(*full.Get(16));
  Renderer renderer(lib);
  const Scene s = TableScene({Upright(16, 0, 0, 30)}, 35, 10, Eigen::Vector3d(0, 0, 0.03));
  renderer.SetScene(s);
  const Frame f = renderer.Render(s.cameras[0], RenderOptions());
  PipelineOptions o;
  o.scene.table_margin_m = 0;
  const Mesh with_table = SceneMesh(f.image, o);
  o.scene.table_margin_m = 0.004;
  const Mesh objects = SceneMesh(f.image, o);
  ASSERT_GT(objects.positions.size(), 500u);
  EXPECT_LT(objects.positions.size(), with_table.positions.size() / 4);
  // A grid triangulation has about two triangles per point; long edges (depth steps
  // between object and table) are gone.
  EXPECT_GT(with_table.triangles.size(), 1.5 * with_table.positions.size());
  const double res = MeshResolution(with_table);
  EXPECT_GT(res, 0.001);
  EXPECT_LT(res, 0.004);
  for (const Eigen::Vector3i& t : objects.triangles)
    for (int k = 0; k < 3; ++k)
      ASSERT_LE((objects.positions[static_cast<size_t>(t[k])] - objects.positions[static_cast<size_t>(t[(k + 1) % 3])]).norm(),
                0.05);
  for (size_t i = 0; i < objects.positions.size(); ++i) ASSERT_LT(objects.normals[i].dot(objects.positions[i]), 0.f);
}

TEST(LocalShapeMatching, MatchesBetterThanChanceOnComplexObject) {
  const ModelLibrary full = ModelLibrary::Builtin();
  ModelLibrary lib;
  lib.Add(*full.Get(16));
  TrainingRenderer trainer(lib, {});
  Renderer renderer(lib);
  PipelineOptions o;
  o.threads = 2;
  o.model_seeds = 600;
  for (Descriptor d : {Descriptor::kSI, Descriptor::kROPS}) {
  o.descriptor = d;
  const ModelData model = LearnModel(*lib.Get(16), o, &trainer);
  std::vector<ScoredMatch> pooled;
  int possible = 0;
  for (int view = 0; view < 3; ++view) {
    const Scene s = TableScene({Upright(16, 0, 0, 40 + 110 * view)}, 25 + 8 * view, -40 + 45 * view,
                               Eigen::Vector3d(0, 0, 0.03));
    renderer.SetScene(s);
    const Frame f = renderer.Render(s.cameras[0], RenderOptions());
    const ObjectMatches om = MatchObjectWithGt(model, SceneMesh(f.image, o), CamFromObj(s, 0), o, {});
    EXPECT_GT(om.possible, 50) << "view " << view;
    EXPECT_GT(om.occlusion, 0.2);  // self-occlusion: a view never sees the whole model
    EXPECT_LT(om.occlusion, 0.9);
    pooled.insert(pooled.end(), om.scored.begin(), om.scored.end());
    possible += om.possible;
  }
  const Prc prc = ComputePrc(pooled, possible);
  // Better than chance: a random target lies within 5 mm of the true point for ~2 % of
  // the queries here (3-5 of ~200 targets); measured 7-9 % (SI, ROPS).
  EXPECT_GT(static_cast<double>(prc.correct) / prc.matches, 0.04) << DescriptorName(d);
  EXPECT_GE(prc.auc, 0.0);
  EXPECT_LE(prc.auc, 1.0);
  ASSERT_FALSE(prc.curve.empty());
  EXPECT_EQ(prc.matches, possible);  // one match per visible query seed
  EXPECT_NEAR(prc.curve.back().recall, static_cast<double>(prc.correct) / possible, 1e-12);
  }
  // The bracket alone is the hardest complex object (top 1 %: SI 0.17-0.5, ROPS 0-0.33 on
  // these views); the issue's bound is checked over four complex objects below.
}

// The issue's target: with ideal depth and the GT pose, the top-ranked 1 % of the matches
// pooled over geometrically complex objects (stapler 11, bracket 16, angel 18, birds 19;
// 3 views each, the paper's 1000 seeds and radius multipliers, ratio-ranked) are mostly
// correct for at least one descriptor. Measured (ideal depth, 2-core machine under load):
// SI 0.62, USC 0.73; SHOT 0.16, ROPS 0.27, FPFH 0.09 miss it (tests/detectors/
// local_shape_probe_test.cc prints them all). SI is checked here (~15 s; USC's model and scene
// descriptors would add ~50 s).
TEST(LocalShapeMatching, TopOnePercentAboveHalfOnComplexObjects) {
  const ModelLibrary full = ModelLibrary::Builtin();
  ModelLibrary lib;
  const std::vector<int> complex_objects = {16, 11, 18, 19};
  for (int id : complex_objects) lib.Add(*full.Get(id));
  TrainingRenderer trainer(lib, {});
  Renderer renderer(lib);
  PipelineOptions o;
  o.threads = 2;
  ASSERT_EQ(o.model_seeds, 1000);
  for (Descriptor d : {Descriptor::kSI}) {
    o.descriptor = d;
    std::vector<ScoredMatch> pooled;
    int possible = 0;
    for (int obj : complex_objects) {
      const ModelData model = LearnModel(*lib.Get(obj), o, &trainer);
      for (int view = 0; view < 3; ++view) {
        const Scene s = TableScene({Upright(obj, 0, 0, 40 + 110 * view)}, 25 + 8 * view, -40 + 45 * view,
                                   Eigen::Vector3d(0, 0, 0.03));
        renderer.SetScene(s);
        const Frame f = renderer.Render(s.cameras[0], RenderOptions());
        const ObjectMatches om = MatchObjectWithGt(model, SceneMesh(f.image, o), CamFromObj(s, 0), o, {});
        pooled.insert(pooled.end(), om.scored.begin(), om.scored.end());
        possible += om.possible;
      }
    }
    const Prc prc = ComputePrc(pooled, possible);
    ASSERT_GE(prc.matches, 3000) << DescriptorName(d);  // the top 1 % is 30+ matches
    EXPECT_GT(prc.PrecisionAtTop(0.01), 0.5) << DescriptorName(d);
    // Ranked by the ratio, the best matches are far more often correct than all of them.
    EXPECT_GT(prc.PrecisionAtTop(0.01), 3.0 * prc.correct / prc.matches) << DescriptorName(d);
  }
}

// The benchmark as a reference detector (local-shape-matching): it reads the GT pose from
// its oracle, detects nothing, and pools the ranked matches into the PRC statistics,
// grouped by the paper's geometric groups.
TEST(LocalShapeMatching, ReferenceDetectorPoolsMatchesIntoThePrcPerGroup) {
  const ModelLibrary full = ModelLibrary::Builtin();
  ModelLibrary lib;
  lib.Add(*full.Get(16));  // bracket: geometrically complex
  Renderer renderer(lib);
  auto oracle = std::make_shared<GroundTruthOracle>();
  std::vector<Capture> captures;
  for (int view = 0; view < 2; ++view) {
    const Scene s = TableScene({Upright(16, 0, 0, 40 + 110 * view)}, 25 + 8 * view, -40 + 45 * view,
                               Eigen::Vector3d(0, 0, 0.03));
    renderer.SetScene(s);
    const Frame f = renderer.Render(s.cameras[0], RenderOptions());
    OracleInstance gt;
    gt.obj_id = 16;
    gt.cam_from_obj = CamFromObj(s, 0);
    oracle->Add(0, view, {gt});
    captures.push_back(Capture::FromSensorImage(0, view, f.image));
  }
  std::unique_ptr<Detector> d = MakeReferenceDetector(
      "local-shape-matching", R"({"descriptor": "si", "model_seeds": 300, "model_views": 10, "threads": 2})", oracle);
  EXPECT_TRUE(d->IsReference());
  EXPECT_THROW(MakeDetector("local-shape-matching", "{}"), std::invalid_argument);
  TrainingRenderer trainer(lib, {});
  d->Train(lib, trainer);
  for (const Capture& c : captures) EXPECT_TRUE(d->Detect(c).detections.empty());
  const nlohmann::json stats = nlohmann::json::parse(d->StatisticsJson());
  const nlohmann::json& m = stats.at("matching");
  EXPECT_EQ(m.at("objects").get<int>(), 2);
  EXPECT_GT(m.at("possible").get<int>(), 60);
  EXPECT_EQ(m.at("matches").get<int>(), m.at("possible").get<int>());  // one per visible query seed
  // Better than chance (~2 % of the targets lie within 5 mm of the true point).
  EXPECT_GT(m.at("precision").get<double>(), 0.04);
  EXPECT_GE(m.at("auc").get<double>(), 0.0);
  EXPECT_LE(m.at("prc").at("recall_at_1mp_050").get<double>(), m.at("prc").at("recall_at_1mp_100").get<double>());
  EXPECT_NEAR(m.at("prc").at("recall_at_1mp_100").get<double>(), m.at("recall").get<double>(), 1e-9);
  EXPECT_EQ(m.at("groups").at("complex").at("matches").get<int>(), m.at("matches").get<int>());
}

}  // namespace
}  // namespace testbed
