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

bool Bop19Options::Check(std::string* error) const {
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
  if (!vsd.Check(&e)) {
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

Bop19Scores ScoreBop19(const BopReader& reader, const std::string& split,
                       const std::vector<PoseEstimate>& estimates, const Bop19Options& options) {
  const auto t_start = Clock::now();
  std::string err;
  if (!options.Check(&err)) throw std::invalid_argument(err);

  Bop19Scores out;
  out.has_vsd = options.compute_vsd;
  out.estimates_total = static_cast<int>(estimates.size());

  // Average time per image (eval_bop19_pose.py), with check_results' consistency check.
  {
    std::map<std::pair<int, int>, double> times;
    bool available = !estimates.empty();
    for (const PoseEstimate& e : estimates) {
      if (e.time_s < 0) {
        available = false;
        break;
      }
      auto it = times.find({e.scene_id, e.im_id});
      if (it == times.end()) {
        times[{e.scene_id, e.im_id}] = e.time_s;
      } else if (std::abs(it->second - e.time_s) > 0.001) {
        throw ResultsError("results: the running time for scene " + std::to_string(e.scene_id) +
                           " and image " + std::to_string(e.im_id) +
                           " is not the same for all estimates");
      }
    }
    if (available) {
      double s = 0;
      for (const auto& kv : times) s += kv.second;
      out.average_time_per_image_s = s / static_cast<double>(times.size());
    }
  }

  // Targets.
  const std::vector<int> split_scenes = reader.Scenes(split);
  const std::set<int> split_scene_set(split_scenes.begin(), split_scenes.end());
  std::map<int, BopScene> scenes;
  auto scene_of = [&](int scene_id) -> const BopScene& {
    auto it = scenes.find(scene_id);
    if (it != scenes.end()) return it->second;
    if (!split_scene_set.count(scene_id)) {
      throw std::runtime_error(reader.Root().string() + ": " + options.targets_file +
                               " names scene " + std::to_string(scene_id) + " which split '" +
                               split + "' does not have");
    }
    return scenes.emplace(scene_id, reader.LoadScene(split, scene_id)).first->second;
  };
  std::vector<BopTarget> targets;
  if (std::filesystem::exists(reader.Root() / options.targets_file)) {
    targets = reader.Targets(options.targets_file);
  } else {
    for (int scene_id : split_scenes) {
      const BopScene& s = scene_of(scene_id);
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
  }

  // Image tasks in (scene, image) order.
  std::map<std::pair<int, int>, ImageTask> task_map;
  for (const BopTarget& t : targets) {
    if (t.inst_count <= 0) continue;
    const BopScene& s = scene_of(t.scene_id);
    if (!s.images.count(t.im_id)) {
      throw std::runtime_error(reader.Root().string() + ": " + options.targets_file +
                               " names image " + std::to_string(t.im_id) + " of scene " +
                               std::to_string(t.scene_id) + " which the split lacks");
    }
    ImageTask& task = task_map[{t.scene_id, t.im_id}];
    task.scene = &s;
    task.im_id = t.im_id;
    task.inst_count[t.obj_id] = t.inst_count;
  }
  for (const PoseEstimate& e : estimates) {
    auto it = task_map.find({e.scene_id, e.im_id});
    if (it != task_map.end() && it->second.inst_count.count(e.obj_id)) {
      it->second.estimates.push_back(&e);
    }
  }
  std::vector<ImageTask> tasks;
  tasks.reserve(task_map.size());
  for (auto& kv : task_map) tasks.push_back(std::move(kv.second));
  out.images = static_cast<int>(tasks.size());

  // Models of the target objects.
  const std::map<int, ModelInfo> models_info = reader.ModelsInfo();
  std::set<int> needed;
  for (const ImageTask& t : tasks) {
    for (const auto& kv : t.inst_count) needed.insert(kv.first);
  }
  std::map<int, ModelPoints> models;
  ModelLibrary library;
  for (int obj_id : needed) {
    auto it = models_info.find(obj_id);
    if (it == models_info.end()) {
      throw std::runtime_error(reader.Root().string() + ": models_info.json has no object " +
                               std::to_string(obj_id) + " (a target of the dataset)");
    }
    Mesh mesh = LoadMesh(reader.ModelPath(obj_id), 0.001);
    models.emplace(obj_id, ModelPoints::FromMesh(mesh, it->second, obj_id, options.max_sym_disc_step));
    if (options.compute_vsd) {
      Model m;
      m.id = obj_id;
      char name[32];
      std::snprintf(name, sizeof(name), "obj_%06d", obj_id);
      m.name = name;
      m.category = "bop";
      m.source = reader.ModelPath(obj_id).string();
      m.info = it->second;
      m.mesh = std::move(mesh);
      library.Add(std::move(m));
    }
  }

  const std::size_t n_tau = options.vsd.taus.size();
  const std::size_t n_vsd = options.compute_vsd ? n_tau * options.vsd_thresholds.size() : 0;
  const std::size_t n_mssd = options.mssd_thresholds.size();
  const std::size_t n_mspd = options.mspd_thresholds.size();
  const std::size_t n_set = n_vsd + n_mssd + n_mspd;

  const int image_width = reader.Camera().intrinsics.width;
  tbb::enumerable_thread_specific<std::unique_ptr<ObjectDepthRenderer>> renderers;
  std::vector<ImageResult> results(tasks.size());

  auto score_image = [&](std::size_t task_index) {
    const auto t0 = Clock::now();
    const ImageTask& task = tasks[task_index];
    ImageResult& res = results[task_index];
    const BopImage& img = task.scene->images.at(task.im_id);
    const int n_gt = static_cast<int>(img.gts.size());
    res.gts = n_gt;

    // Valid GTs: the inst_count most visible of each target object (visib_gt_min = -1).
    std::vector<int> order(n_gt);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
      return img.gts[a].visib_fract > img.gts[b].visib_fract;
    });
    std::vector<bool> valid(n_gt, false);
    {
      std::map<int, int> to_add = task.inst_count;
      for (int g : order) {
        auto it = to_add.find(img.gts[g].obj_id);
        if (it != to_add.end() && it->second > 0) {
          valid[g] = true;
          --it->second;
        }
      }
    }
    std::vector<std::vector<std::uint8_t>> matched(n_gt, std::vector<std::uint8_t>(n_set, 0));

    const double mspd_factor = 640.0 / static_cast<double>(image_width);
    const Eigen::Matrix3d& K = img.K;

    cv::Mat depth_test;
    ObjectDepthRenderer* renderer = nullptr;
    if (options.compute_vsd && !task.estimates.empty()) {
      depth_test = reader.LoadDepth(*task.scene, task.im_id);
      std::unique_ptr<ObjectDepthRenderer>& r = renderers.local();
      if (!r) r = std::make_unique<ObjectDepthRenderer>(library);
      renderer = r.get();
    }
    // GT depth renders, lazily, once per GT.
    std::vector<cv::Mat> gt_depth(n_gt);
    std::vector<cv::Rect> gt_roi(n_gt);
    std::vector<bool> gt_rendered(n_gt, false);

    for (const auto& [obj_id, inst_count] : task.inst_count) {
      const ModelPoints& model = models.at(obj_id);
      std::vector<const PoseEstimate*> ests;
      for (const PoseEstimate* e : task.estimates) {
        if (e->obj_id == obj_id) ests.push_back(e);
      }
      std::stable_sort(ests.begin(), ests.end(), [](const PoseEstimate* a, const PoseEstimate* b) {
        return a->score > b->score;
      });
      if (static_cast<int>(ests.size()) > inst_count) ests.resize(inst_count);
      res.estimates_used += static_cast<int>(ests.size());
      if (ests.empty()) continue;

      std::vector<int> gts;
      for (int g = 0; g < n_gt; ++g) {
        if (img.gts[g].obj_id == obj_id) gts.push_back(g);
      }
      // errors[e][k][setting-kind]: vsd per tau, mssd (/ diameter), mspd (x 640 / width).
      const std::size_t n_g = gts.size();
      std::vector<double> e_vsd(ests.size() * n_g * n_tau, 1.0);
      std::vector<double> e_mssd(ests.size() * n_g), e_mspd(ests.size() * n_g);
      for (std::size_t ei = 0; ei < ests.size(); ++ei) {
        const Eigen::Isometry3d& est = ests[ei]->cam_from_obj;
        for (std::size_t k = 0; k < n_g; ++k) {
          const int g = gts[k];
          const Eigen::Isometry3d& gt = img.gts[g].cam_from_obj;
          ++res.error_pairs;
          const std::size_t ix = ei * n_g + k;
          if (options.compute_vsd) {
            if (OverlappingSphereProjections(0.5 * model.diameter, est.translation(), gt.translation())) {
              if (!gt_rendered[g]) {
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
              const std::vector<double> v = VsdWithGtDepth(est, gt_depth[g], gt_roi[g], model,
                                                           depth_test, K, renderer->Fn(), options.vsd);
              std::copy(v.begin(), v.end(), e_vsd.begin() + ix * n_tau);
            }
          }
          e_mssd[ix] = (est.translation() - gt.translation()).norm() < model.diameter
                           ? Mssd(est, gt, model) / model.diameter
                           : std::numeric_limits<double>::infinity();
          e_mspd[ix] = mspd_factor * Mspd(est, gt, K, model);
        }
      }
      // Greedy matching per setting (pose_matching.match_poses).
      auto match = [&](std::size_t setting, double threshold, auto error_of) {
        std::vector<bool> taken(n_g, false);
        for (std::size_t ei = 0; ei < ests.size(); ++ei) {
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
            matched[gts[best]][setting] = 1;
          }
        }
      };
      std::size_t setting = 0;
      if (options.compute_vsd) {
        for (std::size_t ti = 0; ti < n_tau; ++ti) {
          for (double th : options.vsd_thresholds) {
            match(setting++, th, [&](std::size_t ix) { return e_vsd[ix * n_tau + ti]; });
          }
        }
      }
      for (double th : options.mssd_thresholds) {
        match(setting++, th, [&](std::size_t ix) { return e_mssd[ix]; });
      }
      for (double th : options.mspd_thresholds) {
        match(setting++, th, [&](std::size_t ix) { return e_mspd[ix]; });
      }
    }
    for (int g = 0; g < n_gt; ++g) {
      if (!valid[g]) continue;
      res.valid_gts.push_back({img.gts[g].obj_id, img.gts[g].visib_fract, std::move(matched[g])});
    }
    res.seconds_work = Since(t0);
  };

  {
    tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, tasks.size(), 1),
                        [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t i = r.begin(); i != r.end(); ++i) score_image(i);
                        });
    });
  }
  for (const auto& r : renderers) {
    if (r) out.seconds_rendering += r->SecondsRendering();
  }

  // Merge in image order.
  struct Acc {
    int targets = 0;
    std::vector<long> tp;
  };
  auto new_acc = [&] { return Acc{0, std::vector<long>(n_set, 0)}; };
  Acc total = new_acc();
  std::map<int, Acc> per_obj;
  for (const auto& kv : models_info) per_obj.emplace(kv.first, new_acc());
  const std::size_t n_bins = options.visib_bin_edges.size() - 1;
  std::vector<Acc> per_bin(n_bins, new_acc());
  auto add = [&](Acc& a, const GtOutcome& g) {
    ++a.targets;
    for (std::size_t s = 0; s < n_set; ++s) a.tp[s] += g.matched[s];
  };
  for (const ImageResult& r : results) {
    out.gts += r.gts;
    out.estimates_used += r.estimates_used;
    out.error_pairs += r.error_pairs;
    out.seconds_work += r.seconds_work;
    for (const GtOutcome& g : r.valid_gts) {
      add(total, g);
      auto it = per_obj.find(g.obj_id);
      if (it == per_obj.end()) it = per_obj.emplace(g.obj_id, new_acc()).first;
      add(it->second, g);
      for (std::size_t b = 0; b < n_bins; ++b) {
        if (g.visib_fract >= options.visib_bin_edges[b] &&
            g.visib_fract < options.visib_bin_edges[b + 1]) {
          add(per_bin[b], g);
          break;
        }
      }
    }
  }
  auto summarise = [&](const Acc& a, std::vector<double>* rv, std::vector<double>* rs,
                       std::vector<double>* rp) {
    RecallSummary s;
    s.targets = a.targets;
    std::vector<double> v, m, p;
    for (std::size_t i = 0; i < n_set; ++i) {
      const double rec = a.targets > 0 ? static_cast<double>(a.tp[i]) / a.targets : 0.0;
      (i < n_vsd ? v : i < n_vsd + n_mssd ? m : p).push_back(rec);
    }
    s.ar_vsd = Mean(v);
    s.ar_mssd = Mean(m);
    s.ar_mspd = Mean(p);
    s.ar = options.compute_vsd ? (s.ar_vsd + s.ar_mssd + s.ar_mspd) / 3.0
                               : (s.ar_mssd + s.ar_mspd) / 2.0;
    if (rv) *rv = v;
    if (rs) *rs = m;
    if (rp) *rp = p;
    return s;
  };
  const RecallSummary all = summarise(total, &out.recalls_vsd, &out.recalls_mssd, &out.recalls_mspd);
  out.targets = all.targets;
  out.bop19_average_recall = all.ar;
  out.bop19_average_recall_vsd = all.ar_vsd;
  out.bop19_average_recall_mssd = all.ar_mssd;
  out.bop19_average_recall_mspd = all.ar_mspd;
  for (const auto& [obj_id, acc] : per_obj) {
    out.per_object[obj_id] = summarise(acc, nullptr, nullptr, nullptr);
  }
  for (std::size_t b = 0; b < n_bins; ++b) {
    VisibBinRecall vb;
    vb.visib_min = options.visib_bin_edges[b];
    vb.visib_max = options.visib_bin_edges[b + 1];
    vb.recall = summarise(per_bin[b], nullptr, nullptr, nullptr);
    out.per_visib_bin.push_back(vb);
  }
  out.seconds_total = Since(t_start);
  return out;
}

}  // namespace testbed
