// testbed realism: the realism benchmark's testbed side (tools/realism_bench.sh, sim/README_photoreal.md
// "Realism benchmark"): `render` times photoreal renders of one scene at a series of
// samples per pixel; `score` compares every render listed in a runs table with the
// scene's reference (PSNR, SSIM; sim/image_quality.h), checks the two targets and
// plots SSIM against seconds.
//
// Runs table (TSV, one render a line, appended to by `render` and by
// tools/realism/cycles_render.py): label, renderer, samples, wall s, CPU s, png path.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/cpu_time.h"
#include "sim/image_quality.h"
#include "tools/cli_common.h"
#include "tools/commands.h"
#include "tools/scene_choice.h"

namespace testbed {
namespace {

std::vector<int> ParseList(const std::string& s) {
  std::vector<int> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (item.empty()) continue;
    std::size_t used = 0;
    const int v = std::stoi(item, &used);
    if (used != item.size() || v < 1) throw std::invalid_argument("--spp: bad entry '" + item + "'");
    out.push_back(v);
  }
  if (out.empty()) throw std::invalid_argument("--spp: empty list");
  return out;
}

struct Run {
  std::string label, renderer;
  int samples = 0;
  double wall = 0, cpu = 0;
  std::string png;
  double psnr = 0, ssim = 0;
  double Seconds(bool cpu_time) const { return cpu_time ? cpu : wall; }
};

std::vector<Run> ReadRuns(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read");
  std::vector<Run> runs;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string x;
    while (std::getline(ss, x, '\t')) f.push_back(x);
    if (f.size() != 6) throw std::runtime_error(path + ":" + std::to_string(n) + ": need 6 tab-separated fields");
    Run r;
    r.label = f[0];
    r.renderer = f[1];
    r.samples = std::stoi(f[2]);
    r.wall = std::stod(f[3]);
    r.cpu = std::stod(f[4]);
    r.png = f[5];
    runs.push_back(r);
  }
  return runs;
}

// SSIM of a curve (points sorted by time) at time t, linear in log t; NaN outside.
double SsimAt(const std::vector<const Run*>& curve, bool cpu, double t) {
  for (std::size_t k = 0; k + 1 < curve.size(); ++k) {
    const double t0 = curve[k]->Seconds(cpu), t1 = curve[k + 1]->Seconds(cpu);
    if (t >= t0 && t <= t1) {
      const double a = t1 > t0 ? (std::log(t) - std::log(t0)) / (std::log(t1) - std::log(t0)) : 0;
      return curve[k]->ssim + a * (curve[k + 1]->ssim - curve[k]->ssim);
    }
  }
  return std::nan("");
}

// First time at which a curve reaches `ssim` (linear in log t between points); NaN if never.
double TimeToReach(const std::vector<const Run*>& curve, bool cpu, double ssim) {
  if (curve.empty()) return std::nan("");
  if (curve[0]->ssim >= ssim) return curve[0]->Seconds(cpu);
  for (std::size_t k = 0; k + 1 < curve.size(); ++k) {
    const double s0 = curve[k]->ssim, s1 = curve[k + 1]->ssim;
    if (s1 >= ssim && s1 > s0) {
      const double a = (ssim - s0) / (s1 - s0);
      const double l0 = std::log(curve[k]->Seconds(cpu)), l1 = std::log(curve[k + 1]->Seconds(cpu));
      return std::exp(l0 + a * (l1 - l0));
    }
  }
  return std::nan("");
}

// SSIM against seconds (log), one panel per label, one colour per renderer.
void Plot(const std::map<std::string, std::map<std::string, std::vector<const Run*>>>& curves, bool cpu,
          const std::string& file) {
  const int pw = 520, ph = 400, ml = 60, mr = 15, mt = 30, mb = 45;
  const int n = static_cast<int>(curves.size());
  cv::Mat img(ph, pw * std::max(1, n), CV_8UC3, cv::Scalar(255, 255, 255));
  double tmin = 1e30, tmax = 0, smin = 1;
  for (const auto& [label, by] : curves)
    for (const auto& [renderer, c] : by)
      for (const Run* r : c) {
        const double t = r->Seconds(cpu);
        tmin = std::min(tmin, t);
        tmax = std::max(tmax, t);
        smin = std::min(smin, r->ssim);
      }
  const double lx0 = std::floor(std::log10(std::max(1e-3, tmin))), lx1 = std::ceil(std::log10(std::max(tmax, 1e-2)));
  const double y0 = std::max(0.0, std::floor(smin * 10) / 10), y1 = 1.0;
  const std::vector<std::pair<std::string, cv::Scalar>> colours = {
      {"testbed_dn", cv::Scalar(40, 40, 220)}, {"testbed", cv::Scalar(60, 160, 255)},
      {"cycles", cv::Scalar(200, 90, 20)}};
  int p = 0;
  for (const auto& [label, by] : curves) {
    const int ox = p++ * pw;
    const auto X = [&](double t) {
      return ox + ml + static_cast<int>((std::log10(t) - lx0) / (lx1 - lx0) * (pw - ml - mr));
    };
    const auto Y = [&](double s) { return mt + static_cast<int>((y1 - s) / (y1 - y0) * (ph - mt - mb)); };
    cv::rectangle(img, {ox + ml, mt}, {ox + pw - mr, ph - mb}, cv::Scalar(0, 0, 0));
    for (double e = lx0; e <= lx1 + 1e-9; e += 1) {
      const int x = X(std::pow(10.0, e));
      cv::line(img, {x, mt}, {x, ph - mb}, cv::Scalar(220, 220, 220));
      char buf[32];
      std::snprintf(buf, sizeof buf, "%g", std::pow(10.0, e));
      cv::putText(img, buf, {x - 12, ph - mb + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0));
    }
    for (double s = y0; s <= y1 + 1e-9; s += 0.1) {
      const int y = Y(s);
      cv::line(img, {ox + ml, y}, {ox + pw - mr, y}, cv::Scalar(220, 220, 220));
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.1f", s);
      cv::putText(img, buf, {ox + 22, y + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0));
    }
    cv::putText(img, label, {ox + ml, mt - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0));
    cv::putText(img, cpu ? "CPU seconds (2 threads)" : "wall seconds (2 threads)",
                {ox + ml + 120, ph - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0));
    cv::putText(img, "SSIM", {ox + 5, mt - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0));
    int legend = 0;
    for (const auto& [name, colour] : colours) {
      auto it = by.find(name);
      if (it == by.end()) continue;
      cv::Point prev(-1, -1);
      for (const Run* r : it->second) {
        const cv::Point q(X(r->Seconds(cpu)), Y(r->ssim));
        cv::circle(img, q, 3, colour, cv::FILLED);
        if (prev.x >= 0) cv::line(img, prev, q, colour, 2, cv::LINE_AA);
        prev = q;
      }
      const cv::Point l(ox + pw - mr - 170, ph - mb - 20 - 18 * legend++);
      cv::line(img, l, l + cv::Point(20, 0), colour, 2);
      const std::string text = name == "testbed_dn" ? "testbed, denoised" : name == "testbed" ? "testbed, raw" : "Cycles";
      cv::putText(img, text, l + cv::Point(26, 5), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0));
    }
  }
  if (!cv::imwrite(file, img)) throw std::runtime_error(file + ": cannot write");
}

int Render(int argc, char** argv) {
  CLI::App app{"Photoreal renders of one scene's camera at a series of samples per pixel, timed "
               "(scene set-up, BVH build and render, median of --repeat); writes "
               "OUT_DIR/LABEL_testbed[_dn]_sN.png and appends rows to the runs table.",
               "testbed realism render"};
  std::string scene_path, preset_name, out_dir, runs, label, spp_list = "1,2,4,8,16", denoise = "both";
  std::uint64_t seed = 0, sample_seed = 1;
  int index = 0, camera = 0, threads = 2, repeat = 1;
  auto* scene_opt = app.add_option("--scene", scene_path, "scene JSON file");
  auto* preset_opt = app.add_option("--preset", preset_name, "scene preset (as testbed export-scene)");
  app.add_option("--seed", seed, "run seed of the generated scene")->check(SeedValue());
  app.add_option("--index", index, "scene index in that run")->check(CLI::Range(0, 100000000));
  app.add_option("--camera", camera, "rig camera")->check(CLI::Range(0, 100000));
  app.add_option("--spp", spp_list, "samples per pixel, comma-separated");
  app.add_option("--denoise", denoise, "on, off or both")->check(CLI::IsMember({"on", "off", "both"}));
  app.add_option("--sample-seed", sample_seed, "photoreal sample seed")->check(SeedValue());
  app.add_option("--repeat", repeat, "timed renders per point (median)")->check(CLI::Range(1, 1000));
  app.add_option("--label", label, "scene label in the runs table")->required();
  app.add_option("--out-dir", out_dir, "folder for the PNGs")->required();
  app.add_option("--runs", runs, "runs table to append to")->required();
  double resolution_scale = 1;
  app.add_option("--resolution-scale", resolution_scale, "scale the camera image (as testbed export-scene)");
  bool warm = false;
  app.add_flag("--warm", warm,
               "time the frame only: one renderer, scene set up before the timed renders (as "
               "a generator reuses it; default: renderer, scene set-up and BVH build timed too, "
               "as Cycles' render is)");
  AddThreadsFlag(app, threads);
  if (int rc = ParseFlags(app, argc, argv); rc >= 0) return rc;
  if (!scene_opt->count() && !preset_opt->count()) throw std::invalid_argument("give --scene FILE or --preset P");
  const std::vector<int> spps = ParseList(spp_list);
  ModelLibrary lib = ModelLibrary::Default();
  Scene scene = ChosenScene(scene_opt->count() ? scene_path : "", preset_name, seed, index, threads, &lib);
  if (resolution_scale != 1) ScaleCameras(&scene, resolution_scale);
  if (camera >= static_cast<int>(scene.cameras.size())) throw std::invalid_argument("--camera out of range");
  const CameraSpec& cam = scene.cameras[camera];
  std::filesystem::create_directories(out_dir);
  std::ofstream table(runs, std::ios::app);
  if (!table) throw std::runtime_error(runs + ": cannot append");
  std::vector<bool> modes;
  if (denoise != "on") modes.push_back(false);
  if (denoise != "off") modes.push_back(true);
  {  // warm-up: textures decoded, mip pyramids and caches built before the timed renders
    Renderer r(lib);
    r.SetScene(SceneAtFrame(scene, cam.frame));
    RenderOptions o;
    o.threads = threads;
    o.color_mode = RenderOptions::ColorMode::kPhotoreal;
    o.photoreal.spp = 1;
    r.Render(cam, o);
  }
  Renderer warm_renderer(lib);
  if (warm) warm_renderer.SetScene(SceneAtFrame(scene, cam.frame));
  for (bool dn : modes) {
    for (int spp : spps) {
      std::vector<double> walls, cpus;
      cv::Mat img;
      for (int k = 0; k < repeat; ++k) {
        const auto t0 = std::chrono::steady_clock::now();
        const double c0 = ProcessCpuSeconds();
        std::optional<Renderer> fresh;
        if (!warm) {
          fresh.emplace(lib);
          fresh->SetScene(SceneAtFrame(scene, cam.frame));
        }
        Renderer& r = warm ? warm_renderer : *fresh;
        RenderOptions o;
        o.threads = threads;
        o.depth = false;
        o.ground_truth = false;
        o.color_mode = RenderOptions::ColorMode::kPhotoreal;
        o.photoreal.spp = spp;
        o.photoreal.denoise = dn;
        o.photoreal.seed = sample_seed;
        img = r.Render(cam, o).image.color;
        cpus.push_back(ProcessCpuSeconds() - c0);
        walls.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      }
      std::sort(walls.begin(), walls.end());
      std::sort(cpus.begin(), cpus.end());
      const std::string renderer = dn ? "testbed_dn" : "testbed";
      const std::filesystem::path png =
          std::filesystem::absolute(std::filesystem::path(out_dir) / (label + "_" + renderer + "_s" + std::to_string(spp) + ".png"));
      if (!cv::imwrite(png.string(), img)) throw std::runtime_error(png.string() + ": cannot write");
      char row[512];
      std::snprintf(row, sizeof row, "%s\t%s\t%d\t%.4f\t%.4f\t%s\n", label.c_str(), renderer.c_str(), spp,
                    walls[walls.size() / 2], cpus[cpus.size() / 2], png.string().c_str());
      table << row << std::flush;
      std::printf("realism: %s %s %d spp: %.3f s wall, %.3f s CPU\n", label.c_str(), renderer.c_str(), spp,
                  walls[walls.size() / 2], cpus[cpus.size() / 2]);
    }
  }
  return 0;
}

int Score(int argc, char** argv) {
  CLI::App app{"PSNR and SSIM of every render in a runs table against its label's reference (the "
               "reference renderer's row with the most samples); the two targets (equal time: "
               "the denoised testbed's SSIM above Cycles'; time to Cycles' 64-sample SSIM at most "
               "a fifth of Cycles'); writes OUT_DIR/scores.tsv and OUT_DIR/ssim_vs_seconds.png.",
               "testbed realism score"};
  std::string runs_path, out_dir, reference = "cycles_ref", time_axis = "cpu";
  int target_samples = 64;
  app.add_option("--runs", runs_path, "runs table")->required();
  app.add_option("--out-dir", out_dir, "output folder")->required();
  app.add_option("--reference", reference, "renderer name of the reference rows");
  app.add_option("--time", time_axis, "time axis: cpu or wall")->check(CLI::IsMember({"cpu", "wall"}));
  app.add_option("--target-samples", target_samples, "Cycles samples of the time target")->check(CLI::Range(1, 1 << 20));
  if (int rc = ParseFlags(app, argc, argv); rc >= 0) return rc;
  const bool cpu = time_axis == "cpu";
  std::vector<Run> runs = ReadRuns(runs_path);
  std::map<std::string, const Run*> refs;
  for (const Run& r : runs)
    if (r.renderer == reference && (!refs.count(r.label) || refs[r.label]->samples < r.samples)) refs[r.label] = &r;
  for (const Run& r : runs)
    if (r.renderer != reference && !refs.count(r.label))
      throw std::runtime_error("no " + reference + " row for label " + r.label + " in " + runs_path);
  std::filesystem::create_directories(out_dir);
  std::ofstream scores(std::filesystem::path(out_dir) / "scores.tsv");
  scores << "label\trenderer\tsamples\twall_s\tcpu_s\tpsnr_db\tssim\n";
  std::map<std::string, std::map<std::string, std::vector<const Run*>>> curves;
  std::printf("| scene | renderer | samples | wall s | CPU s | PSNR dB | SSIM |\n|---|---|---|---|---|---|---|\n");
  std::map<std::string, cv::Mat> ref_img;
  for (Run& r : runs) {
    if (r.renderer == reference) continue;
    auto it = refs.find(r.label);
    if (it == refs.end()) throw std::runtime_error("no " + reference + " row for label " + r.label);
    if (!ref_img.count(r.label)) {
      ref_img[r.label] = cv::imread(it->second->png, cv::IMREAD_COLOR);
      if (ref_img[r.label].empty()) throw std::runtime_error(it->second->png + ": cannot read");
    }
    const cv::Mat img = cv::imread(r.png, cv::IMREAD_COLOR);
    if (img.empty()) throw std::runtime_error(r.png + ": cannot read");
    r.psnr = Psnr(img, ref_img[r.label]);
    r.ssim = Ssim(img, ref_img[r.label]);
    char row[512];
    std::snprintf(row, sizeof row, "%s\t%s\t%d\t%.4f\t%.4f\t%.3f\t%.5f\n", r.label.c_str(), r.renderer.c_str(),
                  r.samples, r.wall, r.cpu, r.psnr, r.ssim);
    scores << row;
    std::printf("| %s | %s | %d | %.2f | %.2f | %.2f | %.4f |\n", r.label.c_str(), r.renderer.c_str(), r.samples,
                r.wall, r.cpu, r.psnr, r.ssim);
    curves[r.label][r.renderer].push_back(&r);
  }
  for (auto& [label, by] : curves)
    for (auto& [renderer, c] : by)
      std::sort(c.begin(), c.end(), [cpu](const Run* a, const Run* b) { return a->Seconds(cpu) < b->Seconds(cpu); });
  // Targets, per label.
  std::printf("\nTargets (%s time):\n", cpu ? "CPU" : "wall");
  for (const auto& [label, by] : curves) {
    auto cy = by.find("cycles");
    if (cy == by.end()) continue;
    for (const char* name : {"testbed_dn", "testbed"}) {
      auto tb = by.find(name);
      if (tb == by.end()) continue;
      const char* what = tb->first == "testbed_dn" ? "testbed denoised" : "testbed raw";
      int wins = 0, compared = 0;
      for (const Run* c : cy->second) {
        const double s = SsimAt(tb->second, cpu, c->Seconds(cpu));
        if (std::isnan(s)) continue;
        ++compared;
        wins += s > c->ssim;
        std::printf("  %s: at %.2f s Cycles %d samples SSIM %.4f, %s %.4f\n", label.c_str(), c->Seconds(cpu), c->samples,
                    c->ssim, what, s);
      }
      for (const Run* t : tb->second) {
        const double s = SsimAt(cy->second, cpu, t->Seconds(cpu));
        if (std::isnan(s)) continue;
        ++compared;
        wins += t->ssim > s;
        std::printf("  %s: at %.2f s %s %d spp SSIM %.4f, Cycles %.4f\n", label.c_str(), t->Seconds(cpu), what, t->samples,
                    t->ssim, s);
      }
      std::printf("  %s: equal time: %s higher at %d of %d common times%s\n", label.c_str(), what, wins, compared,
                  compared > 0 && wins == compared ? " (target met)" : "");
      const Run* c64 = nullptr;
      for (const Run* c : cy->second)
        if (c->samples == target_samples) c64 = c;
      if (!c64) continue;
      const double t = TimeToReach(tb->second, cpu, c64->ssim);
      if (std::isnan(t)) {
        double best = 0;
        for (const Run* r : tb->second) best = std::max(best, r->ssim);
        std::printf("  %s: Cycles %d samples SSIM %.4f in %.2f s; %s never reaches it (max %.4f)\n", label.c_str(),
                    target_samples, c64->ssim, c64->Seconds(cpu), what, best);
      } else {
        std::printf("  %s: Cycles %d samples SSIM %.4f in %.2f s; %s reaches it in %.2f s: %.1fx less%s\n",
                    label.c_str(), target_samples, c64->ssim, c64->Seconds(cpu), what, t, c64->Seconds(cpu) / t,
                    c64->Seconds(cpu) / t >= 5 ? " (target met)" : " (target: 5x)");
      }
    }
  }
  const std::string plot = (std::filesystem::path(out_dir) / "ssim_vs_seconds.png").string();
  Plot(curves, cpu, plot);
  std::printf("wrote %s/scores.tsv and %s\n", out_dir.c_str(), plot.c_str());
  return 0;
}

}  // namespace

int RunRealism(int argc, char** argv) {
  if (argc < 2 || (std::string(argv[1]) != "render" && std::string(argv[1]) != "score")) {
    std::printf("testbed realism render|score ... (--help on each): the realism benchmark's testbed side; "
                "tools/realism_bench.sh runs it with Blender Cycles\n");
    return argc < 2 ? 2 : (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h" ? 0 : 2);
  }
  const std::string mode = argv[1];
  return mode == "render" ? Render(argc - 1, argv + 1) : Score(argc - 1, argv + 1);
}

}  // namespace testbed
