// A measurement, not a check (disabled; run with --gtest_also_run_disabled_tests): the
// feature-matching benchmark (paper 002, 4.1) per descriptor on single objects on a table,
// ideal depth, GT pose, the views of LocalShapeMatching.TopOnePercentAboveHalfOnComplexObjects;
// prints pooled top-1 % / top-5 % / overall precision, AUC, model and scene description time
// and per object top-1 % / overall precision. Figures in detectors/local_shape/README.md.
// Environment: PROBE_DESC (comma list, default si,fpfh,usc,shot,rops), PROBE_OBJS
// (16,11,9,18,19,20), PROBE_VIEWS (3), PROBE_SEEDS (1000), PROBE_RES (resolution_m 0.002),
// PROBE_MODEL_RES (0.003), PROBE_STRIDE (scene pixel stride 1), PROBE_RANK (ratio | distance).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "detectors/local_shape/matching_benchmark.h"
#include "detectors/local_shape/pipeline.h"
#include "tests/detectors/local_shape_test_util.h"

namespace testbed {
namespace {

using namespace local_shape;
using namespace local_shape_test;

std::string Env(const char* k, const char* def) {
  const char* v = std::getenv(k);
  return v ? v : def;
}
std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string t;
  while (std::getline(ss, t, ',')) out.push_back(t);
  return out;
}

TEST(LocalShapeProbe, DISABLED_TopOnePercent) {
  const ModelLibrary full = ModelLibrary::Builtin();
  ModelLibrary lib;
  std::vector<int> objs;
  for (const std::string& o : Split(Env("PROBE_OBJS", "16,11,9,18,19,20"))) {
    objs.push_back(std::stoi(o));
    lib.Add(*full.Get(objs.back()));
  }
  TrainingRenderer trainer(lib, {});
  Renderer renderer(lib);
  PipelineOptions o;
  o.threads = 2;
  o.model_seeds = std::stoi(Env("PROBE_SEEDS", "1000"));
  o.model_views = std::stoi(Env("PROBE_MODEL_VIEWS", "42"));
  o.resolution_m = std::stod(Env("PROBE_RES", "0.002"));
  o.model_resolution_m = std::stod(Env("PROBE_MODEL_RES", "0.003"));
  o.scene.stride_px = std::stoi(Env("PROBE_STRIDE", "1"));
  const int views = std::stoi(Env("PROBE_VIEWS", "3"));
  const bool by_distance = Env("PROBE_RANK", "ratio") == "distance";
  for (const std::string& dn : Split(Env("PROBE_DESC", "si,fpfh,usc,shot,rops"))) {
    o.descriptor = ParseDescriptor(dn);
    std::vector<ScoredMatch> pooled;
    int possible = 0;
    double t_model = 0, t_scene = 0;
    std::string per;
    for (int obj : objs) {
      auto t0 = std::chrono::steady_clock::now();
      const ModelData model = LearnModel(*lib.Get(obj), o, &trainer);
      t_model += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::vector<ScoredMatch> mine;
      int my_possible = 0;
      for (int view = 0; view < views; ++view) {
        const Scene s = TableScene({Upright(obj, 0, 0, 40 + 110 * view)}, 25 + 8 * (view % 3), -40 + 45 * view,
                                   Eigen::Vector3d(0, 0, 0.03));
        renderer.SetScene(s);
        const Frame f = renderer.Render(s.cameras[0], RenderOptions());
        t0 = std::chrono::steady_clock::now();
        const Mesh sm = SceneMesh(f.image, o);
        if (view == 0 && dn == Split(Env("PROBE_DESC", "si,fpfh,usc,shot,rops"))[0])
          std::printf("RES obj %d model %.4f (%zu v, %zu seeds) scene %.4f (%zu v)\n", obj, MeshResolution(model.surface),
                      model.surface.positions.size(), model.seeds.size(), MeshResolution(sm), sm.positions.size());
        const ObjectMatches om = MatchObjectWithGt(model, sm, CamFromObj(s, 0), o, {});
        t_scene += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        mine.insert(mine.end(), om.scored.begin(), om.scored.end());
        my_possible += om.possible;
      }
      const Prc p = ComputePrc(mine, my_possible);
      char buf[200];
      std::snprintf(buf, sizeof buf, " %d:%.2f/%.3f(n%d)", obj, p.PrecisionAtTop(0.01),
                    p.matches ? double(p.correct) / p.matches : 0.0, p.matches);
      per += buf;
      pooled.insert(pooled.end(), mine.begin(), mine.end());
      possible += my_possible;
    }
    if (by_distance)
      for (ScoredMatch& m : pooled) m.ratio = m.distance;
    const Prc prc = ComputePrc(pooled, possible);
    std::printf("PROBE %s res %.4f seeds %d: top1%% %.3f top5%% %.3f all %.3f auc %.5f matches %d | model %.1fs scene %.1fs |%s\n",
                dn.c_str(), o.resolution_m, o.model_seeds, prc.PrecisionAtTop(0.01), prc.PrecisionAtTop(0.05),
                prc.matches ? double(prc.correct) / prc.matches : 0.0, prc.auc, prc.matches, t_model, t_scene,
                per.c_str());
    std::fflush(stdout);
  }
}

}  // namespace
}  // namespace testbed
