// BOP19 Average Recall (eval/bop_scoring.h).
#include "eval/bop_scoring.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <numeric>
#include <set>
#include <sstream>
#include <stdexcept>

#include "models/model_io.h"

namespace testbed {
namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct ImageTask {
  const BopScene* scene = nullptr;
  int im_id = 0;
  std::map<int, int> inst_count;              // obj_id -> inst_count (targets)
  std::vector<const PoseEstimate*> estimates;  // of this image, file order
};

struct GtOutcome {
  int obj_id = 0;
  double visib_fract = 0;
  std::vector<std::uint8_t> matched;  // per setting: vsd (tau-major), mssd, mspd
};

struct ImageResult {
  std::vector<GtOutcome> valid_gts;
  int gts = 0;
  int estimates_used = 0;
  int error_pairs = 0;
  double seconds_work = 0;
};

double Mean(const std::vector<double>& v) {
  if (v.empty()) return 0;
  return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

}  // namespace

std::vector<double> Bop19Options::Steps(double start, double step, int n) {
  std::vector<double> v;
  for (int i = 0; i < n; ++i) v.push_back(start + i * step);  // as np.arange computes them
  return v;
}

bool Bop19Options::IsValid(std::string* error) const {
  std::ostringstream os;
  std::string e;
  auto positive_list = [&](const std::vector<double>& v, const char* name) {
    if (v.empty()) {
      os << "Bop19Options." << name << ": must not be empty";
      return false;
    }
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (!(v[i] > 0) || !std::isfinite(v[i])) {
        os << "Bop19Options." << name << "[" << i << "] = " << v[i] << ": must be finite and > 0";
        return false;
      }
    }
    return true;
  };
  if (!vsd.IsValid(&e)) {
    os << e;
  } else if (!positive_list(vsd_thresholds, "vsd_thresholds") ||
             !positive_list(mssd_thresholds, "mssd_thresholds") ||
             !positive_list(mspd_thresholds, "mspd_thresholds")) {
  } else if (!(max_sym_disc_step > 0) || !(max_sym_disc_step <= M_PI)) {
    os << "Bop19Options.max_sym_disc_step = " << max_sym_disc_step << ": must be in (0, pi]";
  } else if (threads < 0) {
    os << "Bop19Options.threads = " << threads << ": must be >= 0";
  } else if (targets_file.empty()) {
    os << "Bop19Options.targets_file: must not be empty";
  } else if (visib_bin_edges.size() < 2 ||
             !std::is_sorted(visib_bin_edges.begin(), visib_bin_edges.end())) {
    os << "Bop19Options.visib_bin_edges: need >= 2 ascending edges";
  }
  if (os.str().empty()) return true;
  if (error) *error = os.str();
  return false;
}

std::string Bop19Scores::BriefReport() const {
  char buf[512];
  std::snprintf(buf, sizeof(buf),
                "BOP19 AR %.4f (VSD %s, MSSD %.4f, MSPD %.4f) | %d images, %d targets, "
                "%d/%d estimates used, %d error pairs | %.2f s (rendering %.2f s of %.2f s work)",
                bop19_average_recall,
                has_vsd ? std::to_string(bop19_average_recall_vsd).substr(0, 6).c_str() : "n/a",
                bop19_average_recall_mssd, bop19_average_recall_mspd, images, targets,
                estimates_used, estimates_total, error_pairs, seconds_total, seconds_rendering,
                seconds_work);
  return buf;
}

Model BopDatasetModel(const BopReader& reader, int obj_id, const ModelInfo& info, Mesh mesh) {
  Model m;
  m.id = obj_id;
  char name[32];
  std::snprintf(name, sizeof(name), "obj_%06d", obj_id);
  m.name = name;
  m.category = "bop";
  m.source = reader.ModelPath(obj_id).string();
  m.info = info;
  m.mesh = std::move(mesh);
  return m;
}

std::vector<bool> ValidGtMask(const BopImage& img, const std::map<int, int>& inst_count) {
  const int n_gt = static_cast<int>(img.gts.size());
  std::vector<int> order(n_gt);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return img.gts[a].visib_fract > img.gts[b].visib_fract; });
  std::vector<bool> valid(n_gt, false);
  std::map<int, int> to_add = inst_count;
  for (int g : order) {
    auto it = to_add.find(img.gts[g].obj_id);
    if (it != to_add.end() && it->second > 0) {
      valid[g] = true;
      --it->second;
    }
  }
  return valid;
}

namespace {

// Average time per image (eval_bop19_pose.py), with check_results' consistency check;
// -1 when unknown.
double AverageTimePerImage(const std::vector<PoseEstimate>& estimates) {
  std::map<std::pair<int, int>, double> times;
  if (estimates.empty()) return -1;
  for (const PoseEstimate& e : estimates) {
    if (e.time_s < 0) return -1;
    auto it = times.find({e.scene_id, e.im_id});
    if (it == times.end()) {
      times[{e.scene_id, e.im_id}] = e.time_s;
    } else if (std::abs(it->second - e.time_s) > 0.001) {
      throw ResultsError("results: the running time for scene " + std::to_string(e.scene_id) + " and image " +
                         std::to_string(e.im_id) + " is not the same for all estimates");
    }
  }
  double s = 0;
  for (const auto& kv : times) s += kv.second;
  return s / static_cast<double>(times.size());
}

// The scenes of a split, loaded on first use.
class SceneCache {
 public:
  SceneCache(const BopReader& reader, const std::string& split, const std::string& targets_file,
             const std::vector<int>& only)
      : reader_(reader), split_(split), targets_file_(targets_file), ids_(only.empty() ? reader.Scenes(split) : only),
        id_set_(ids_.begin(), ids_.end()) {}
  const std::vector<int>& Ids() const { return ids_; }
  const BopScene& Get(int scene_id) {
    auto it = scenes_.find(scene_id);
    if (it != scenes_.end()) return it->second;
    if (!id_set_.count(scene_id)) {
      throw std::runtime_error(reader_.Root().string() + ": " + targets_file_ + " names scene " +
                               std::to_string(scene_id) + " which split '" + split_ + "' does not have");
    }
    return scenes_.emplace(scene_id, reader_.LoadScene(split_, scene_id)).first->second;
  }

 private:
  const BopReader& reader_;
  const std::string split_, targets_file_;
  const std::vector<int> ids_;
  const std::set<int> id_set_;
  std::map<int, BopScene> scenes_;
};

// The targets file's targets; without it, per image and object the GTs with
// visib_fract >= targets_visib_min.
std::vector<BopTarget> ReadOrComputeTargets(const BopReader& reader, SceneCache& scenes,
                                            const Bop19Options& options) {
  if (std::filesystem::exists(reader.Root() / options.targets_file)) {
    std::vector<BopTarget> targets = reader.Targets(options.targets_file);
    if (!options.scenes.empty()) {
      const std::set<int> keep(options.scenes.begin(), options.scenes.end());
      targets.erase(std::remove_if(targets.begin(), targets.end(),
                                   [&](const BopTarget& t) { return !keep.count(t.scene_id); }),
                    targets.end());
    }
    return targets;
  }
  std::vector<BopTarget> targets;
  for (int scene_id : scenes.Ids()) {
    const BopScene& s = scenes.Get(scene_id);
    for (const auto& [im_id, img] : s.images) {
      std::map<int, int> counts;
      for (const BopGt& g : img.gts) {
        if (!g.has_info) {
          throw std::runtime_error(s.dir.string() + ": scene_gt_info.json is needed to compute "
                                   "targets (no " + options.targets_file + " in the dataset)");
        }
        if (g.visib_fract >= options.targets_visib_min) ++counts[g.obj_id];
      }
      for (const auto& [obj_id, n] : counts) targets.push_back({scene_id, im_id, obj_id, n});
    }
  }
  return targets;
}

// Image tasks in (scene, image) order, each with the estimates of its target objects.
std::vector<ImageTask> ImageTasks(const BopReader& reader, SceneCache& scenes, const std::vector<BopTarget>& targets,
                                  const std::vector<PoseEstimate>& estimates, const Bop19Options& options) {
  std::map<std::pair<int, int>, ImageTask> task_map;
  for (const BopTarget& t : targets) {
    if (t.inst_count <= 0) continue;
    const BopScene& s = scenes.Get(t.scene_id);
    if (!s.images.count(t.im_id)) {
      throw std::runtime_error(reader.Root().string() + ": " + options.targets_file + " names image " +
                               std::to_string(t.im_id) + " of scene " + std::to_string(t.scene_id) +
                               " which the split lacks");
    }
    ImageTask& task = task_map[{t.scene_id, t.im_id}];
    task.scene = &s;
    task.im_id = t.im_id;
    task.inst_count[t.obj_id] = t.inst_count;
  }
  for (const PoseEstimate& e : estimates) {
    auto it = task_map.find({e.scene_id, e.im_id});
    if (it != task_map.end() && it->second.inst_count.count(e.obj_id)) it->second.estimates.push_back(&e);
  }
  std::vector<ImageTask> tasks;
  tasks.reserve(task_map.size());
  for (auto& kv : task_map) tasks.push_back(std::move(kv.second));
  return tasks;
}

// Models of the target objects: points for the errors, and a library to render for VSD.
struct TargetModels {
  std::map<int, ModelPoints> points;
  ModelLibrary library;
};

void LoadTargetModels(const BopReader& reader, const std::map<int, ModelInfo>& models_info,
                      const std::vector<ImageTask>& tasks, const Bop19Options& options, TargetModels* out) {
  std::set<int> needed;
  for (const ImageTask& t : tasks)
    for (const auto& kv : t.inst_count) needed.insert(kv.first);
  for (int obj_id : needed) {
    auto it = models_info.find(obj_id);
    if (it == models_info.end()) {
      throw std::runtime_error(reader.Root().string() + ": models_info.json has no object " +
                               std::to_string(obj_id) + " (a target of the dataset)");
    }
    Mesh mesh = LoadMesh(reader.ModelPath(obj_id), 0.001);
    out->points.emplace(obj_id, ModelPoints::FromMesh(mesh, it->second, obj_id, options.max_sym_disc_step));
    if (options.compute_vsd) out->library.Add(BopDatasetModel(reader, obj_id, it->second, std::move(mesh)));
  }
}

// Numbers of matching settings: vsd (tau-major), mssd, mspd.
struct Settings {
  std::size_t n_tau = 0, n_vsd = 0, n_mssd = 0, n_mspd = 0, n_set = 0;
  explicit Settings(const Bop19Options& o)
      : n_tau(o.vsd.taus.size()), n_vsd(o.compute_vsd ? n_tau * o.vsd_thresholds.size() : 0),
        n_mssd(o.mssd_thresholds.size()), n_mspd(o.mspd_thresholds.size()), n_set(n_vsd + n_mssd + n_mspd) {}
};

// What scoring one image needs beside its task.
struct ScoringContext {
  const BopReader& reader;
  const Bop19Options& options;
  const TargetModels& models;
  const Settings& settings;
  int image_width = 0;
  tbb::enumerable_thread_specific<std::unique_ptr<ObjectDepthRenderer>>& renderers;
};

// Depth of the test image and the GT renders for VSD, rendered lazily once per GT.
struct VsdImage {
  cv::Mat depth_test;
  ObjectDepthRenderer* renderer = nullptr;
  std::vector<cv::Mat> gt_depth;
  std::vector<cv::Rect> gt_roi;
  std::vector<bool> gt_rendered;

  void RenderGt(int g, int obj_id, const Eigen::Isometry3d& gt, const ModelPoints& model, const Eigen::Matrix3d& K) {
    if (gt_rendered[g]) return;
    gt_roi[g] = SilhouetteBounds(gt, model, K, depth_test.cols, depth_test.rows);
    if (!gt_roi[g].empty()) {
      DepthRenderRequest req;
      req.obj_id = obj_id;
      req.cam_from_obj = gt;
      req.K = K;
      req.width = depth_test.cols;
      req.height = depth_test.rows;
      req.roi = gt_roi[g];
      gt_depth[g] = renderer->Render(req);
    }
    gt_rendered[g] = true;
  }
};

// Errors of each kept estimate of one object to each of its GTs, index e * n_g + k:
// vsd per tau (1 when the bounding spheres' projections do not overlap), mssd / diameter,
// mspd x 640 / width.
struct ObjectErrors {
  std::vector<double> vsd, mssd, mspd;
};

ObjectErrors ComputeObjectErrors(const ScoringContext& ctx, const BopImage& img, int obj_id,
                                 const std::vector<const PoseEstimate*>& ests, const std::vector<int>& gts,
                                 VsdImage* vsd, int* error_pairs) {
  const ModelPoints& model = ctx.models.points.at(obj_id);
  const std::size_t n_g = gts.size(), n_tau = ctx.settings.n_tau;
  const double mspd_factor = 640.0 / static_cast<double>(ctx.image_width);
  const Eigen::Matrix3d& K = img.K;
  ObjectErrors err;
  err.vsd.assign(ests.size() * n_g * n_tau, 1.0);
  err.mssd.resize(ests.size() * n_g);
  err.mspd.resize(ests.size() * n_g);
  for (std::size_t ei = 0; ei < ests.size(); ++ei) {
    const Eigen::Isometry3d& est = ests[ei]->cam_from_obj;
    for (std::size_t k = 0; k < n_g; ++k) {
      const int g = gts[k];
      const Eigen::Isometry3d& gt = img.gts[g].cam_from_obj;
      ++*error_pairs;
      const std::size_t ix = ei * n_g + k;
      if (ctx.options.compute_vsd &&
          OverlappingSphereProjections(0.5 * model.diameter, est.translation(), gt.translation())) {
        vsd->RenderGt(g, obj_id, gt, model, K);
        const std::vector<double> v = VsdWithGtDepth(est, vsd->gt_depth[g], vsd->gt_roi[g], model, vsd->depth_test,
                                                     K, vsd->renderer->Fn(), ctx.options.vsd);
        std::copy(v.begin(), v.end(), err.vsd.begin() + ix * n_tau);
      }
      err.mssd[ix] = (est.translation() - gt.translation()).norm() < model.diameter
                         ? Mssd(est, gt, model) / model.diameter
                         : std::numeric_limits<double>::infinity();
      err.mspd[ix] = mspd_factor * Mspd(est, gt, K, model);
    }
  }
  return err;
}

// Greedy matching per setting (pose_matching.match_poses): estimates in score order, each
// takes the unmatched valid GT with the lowest error strictly below the threshold.
void MatchPerSetting(const Bop19Options& options, const Settings& settings, const ObjectErrors& err,
                     std::size_t n_est, const std::vector<int>& gts, const std::vector<bool>& valid,
                     std::vector<std::vector<std::uint8_t>>* matched) {
  const std::size_t n_g = gts.size(), n_tau = settings.n_tau;
  auto match = [&](std::size_t setting, double threshold, auto error_of) {
    std::vector<bool> taken(n_g, false);
    for (std::size_t ei = 0; ei < n_est; ++ei) {
      int best = -1;
      double best_err = threshold;
      for (std::size_t k = 0; k < n_g; ++k) {
        if (!valid[gts[k]] || taken[k]) continue;
        const double e = error_of(ei * n_g + k);
        if (e < best_err) {
          best_err = e;
          best = static_cast<int>(k);
        }
      }
      if (best >= 0) {
        taken[best] = true;
        (*matched)[gts[best]][setting] = 1;
      }
    }
  };
  std::size_t setting = 0;
  if (options.compute_vsd) {
    for (std::size_t ti = 0; ti < n_tau; ++ti)
      for (double th : options.vsd_thresholds)
        match(setting++, th, [&](std::size_t ix) { return err.vsd[ix * n_tau + ti]; });
  }
  for (double th : options.mssd_thresholds) match(setting++, th, [&](std::size_t ix) { return err.mssd[ix]; });
  for (double th : options.mspd_thresholds) match(setting++, th, [&](std::size_t ix) { return err.mspd[ix]; });
}

ImageResult ScoreImage(const ScoringContext& ctx, const ImageTask& task) {
  const auto t0 = Clock::now();
  ImageResult res;
  const BopImage& img = task.scene->images.at(task.im_id);
  const int n_gt = static_cast<int>(img.gts.size());
  res.gts = n_gt;
  // Valid GTs: the inst_count most visible of each target object (visib_gt_min = -1).
  const std::vector<bool> valid = ValidGtMask(img, task.inst_count);
  std::vector<std::vector<std::uint8_t>> matched(n_gt, std::vector<std::uint8_t>(ctx.settings.n_set, 0));
  VsdImage vsd;
  if (ctx.options.compute_vsd && !task.estimates.empty()) {
    vsd.depth_test = ctx.reader.LoadDepth(*task.scene, task.im_id);
    std::unique_ptr<ObjectDepthRenderer>& r = ctx.renderers.local();
    if (!r) r = std::make_unique<ObjectDepthRenderer>(ctx.models.library);
    vsd.renderer = r.get();
  }
  vsd.gt_depth.resize(n_gt);
  vsd.gt_roi.resize(n_gt);
  vsd.gt_rendered.assign(n_gt, false);

  for (const auto& [obj_id, inst_count] : task.inst_count) {
    std::vector<const PoseEstimate*> ests;
    for (const PoseEstimate* e : task.estimates)
      if (e->obj_id == obj_id) ests.push_back(e);
    std::stable_sort(ests.begin(), ests.end(),
                     [](const PoseEstimate* a, const PoseEstimate* b) { return a->score > b->score; });
    if (static_cast<int>(ests.size()) > inst_count) ests.resize(inst_count);
    res.estimates_used += static_cast<int>(ests.size());
    if (ests.empty()) continue;
    std::vector<int> gts;
    for (int g = 0; g < n_gt; ++g)
      if (img.gts[g].obj_id == obj_id) gts.push_back(g);
    const ObjectErrors err = ComputeObjectErrors(ctx, img, obj_id, ests, gts, &vsd, &res.error_pairs);
    MatchPerSetting(ctx.options, ctx.settings, err, ests.size(), gts, valid, &matched);
  }
  for (int g = 0; g < n_gt; ++g) {
    if (!valid[g]) continue;
    res.valid_gts.push_back({img.gts[g].obj_id, img.gts[g].visib_fract, std::move(matched[g])});
  }
  res.seconds_work = Since(t0);
  return res;
}

// Matched counts of one group of valid GTs, per setting.
struct Acc {
  int targets = 0;
  std::vector<long> tp;
  explicit Acc(std::size_t n_set = 0) : tp(n_set, 0) {}
  void Add(const GtOutcome& g) {
    ++targets;
    for (std::size_t s = 0; s < tp.size(); ++s) tp[s] += g.matched[s];
  }
};

RecallSummary Summarise(const Acc& a, const Settings& st, bool compute_vsd, std::vector<double>* rv = nullptr,
                        std::vector<double>* rs = nullptr, std::vector<double>* rp = nullptr) {
  RecallSummary s;
  s.targets = a.targets;
  std::vector<double> v, m, p;
  for (std::size_t i = 0; i < st.n_set; ++i) {
    const double rec = a.targets > 0 ? static_cast<double>(a.tp[i]) / a.targets : 0.0;
    (i < st.n_vsd ? v : i < st.n_vsd + st.n_mssd ? m : p).push_back(rec);
  }
  s.ar_vsd = Mean(v);
  s.ar_mssd = Mean(m);
  s.ar_mspd = Mean(p);
  s.ar = compute_vsd ? (s.ar_vsd + s.ar_mssd + s.ar_mspd) / 3.0 : (s.ar_mssd + s.ar_mspd) / 2.0;
  if (rv) *rv = v;
  if (rs) *rs = m;
  if (rp) *rp = p;
  return s;
}

// Merges the per-image results in image order into the scores.
void MergeResults(const std::vector<ImageResult>& results, const std::map<int, ModelInfo>& models_info,
                  const Settings& st, const Bop19Options& options, Bop19Scores* out) {
  Acc total(st.n_set);
  std::map<int, Acc> per_obj;
  for (const auto& kv : models_info) per_obj.emplace(kv.first, Acc(st.n_set));
  const std::size_t n_bins = options.visib_bin_edges.size() - 1;
  std::vector<Acc> per_bin(n_bins, Acc(st.n_set));
  for (const ImageResult& r : results) {
    out->gts += r.gts;
    out->estimates_used += r.estimates_used;
    out->error_pairs += r.error_pairs;
    out->seconds_work += r.seconds_work;
    for (const GtOutcome& g : r.valid_gts) {
      total.Add(g);
      auto it = per_obj.find(g.obj_id);
      if (it == per_obj.end()) it = per_obj.emplace(g.obj_id, Acc(st.n_set)).first;
      it->second.Add(g);
      for (std::size_t b = 0; b < n_bins; ++b) {
        if (g.visib_fract >= options.visib_bin_edges[b] && g.visib_fract < options.visib_bin_edges[b + 1]) {
          per_bin[b].Add(g);
          break;
        }
      }
    }
  }
  const RecallSummary all =
      Summarise(total, st, options.compute_vsd, &out->recalls_vsd, &out->recalls_mssd, &out->recalls_mspd);
  out->targets = all.targets;
  out->bop19_average_recall = all.ar;
  out->bop19_average_recall_vsd = all.ar_vsd;
  out->bop19_average_recall_mssd = all.ar_mssd;
  out->bop19_average_recall_mspd = all.ar_mspd;
  for (const auto& [obj_id, acc] : per_obj) out->per_object[obj_id] = Summarise(acc, st, options.compute_vsd);
  for (std::size_t b = 0; b < n_bins; ++b) {
    VisibBinRecall vb;
    vb.visib_min = options.visib_bin_edges[b];
    vb.visib_max = options.visib_bin_edges[b + 1];
    vb.recall = Summarise(per_bin[b], st, options.compute_vsd);
    out->per_visib_bin.push_back(vb);
  }
}

}  // namespace

Bop19Scores ScoreBop19(const BopReader& reader, const std::string& split,
                       const std::vector<PoseEstimate>& estimates, const Bop19Options& options) {
  const auto t_start = Clock::now();
  std::string err;
  if (!options.IsValid(&err)) throw std::invalid_argument(err);

  Bop19Scores out;
  out.has_vsd = options.compute_vsd;
  out.estimates_total = static_cast<int>(estimates.size());
  out.average_time_per_image_s = AverageTimePerImage(estimates);

  SceneCache scenes(reader, split, options.targets_file, options.scenes);
  const std::vector<BopTarget> targets = ReadOrComputeTargets(reader, scenes, options);
  const std::vector<ImageTask> tasks = ImageTasks(reader, scenes, targets, estimates, options);
  out.images = static_cast<int>(tasks.size());

  const std::map<int, ModelInfo> models_info = reader.ModelsInfo();
  TargetModels models;
  LoadTargetModels(reader, models_info, tasks, options, &models);
  const Settings settings(options);

  tbb::enumerable_thread_specific<std::unique_ptr<ObjectDepthRenderer>> renderers;
  const ScoringContext ctx{reader, options, models, settings, reader.Camera().intrinsics.width, renderers};
  std::vector<ImageResult> results(tasks.size());
  {
    tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, tasks.size(), 1),
                        [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t i = r.begin(); i != r.end(); ++i) results[i] = ScoreImage(ctx, tasks[i]);
                        });
    });
  }
  for (const auto& r : renderers) {
    if (r) out.seconds_rendering += r->SecondsRendering();
  }
  MergeResults(results, models_info, settings, options, &out);
  out.seconds_total = Since(t_start);
  return out;
}

}  // namespace testbed
