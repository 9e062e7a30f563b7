#include "detectors/detector.h"
#include "detectors/plugin.h"

#include <dlfcn.h>

#include <algorithm>
#include <mutex>
#include <deque>
#include <functional>
#include <tuple>
#include <stdexcept>

#include "detectors/edgelets/edgelets_detector.h"
#include "detectors/external.h"
#include "detectors/fast3d/fast3d_detector.h"
#include "detectors/gt_perturbed.h"
#include "detectors/linemod/linemod_detector.h"
#include "detectors/local_shape/local_shape_detector.h"
#include "detectors/ppf/ppf_detector.h"
#include "detectors/rococo/rococo_detector.h"
#include "detectors/tod/tod_detector.h"
#include "detectors/vfh/vfh_detector.h"
#include "detectors/workspace/sharework_detector.h"

namespace testbed {
namespace {

// "null": detects nothing. The floor of every score and a check that commands handle
// images without detections.
class NullDetector : public Detector {
 public:
  explicit NullDetector(DetectorParams p) : params_(std::move(p)) {}
  std::string Name() const override { return "null"; }
  std::string Description() const override { return "detects nothing (the floor of every score)"; }
  const DetectorParams& Params() const override { return params_; }
  void Train(const ModelLibrary&, const TrainingRenderer&) override {}
  Detections Detect(const Capture&) const override { return {}; }

 private:
  DetectorParams params_;
};

struct Entry {
  DetectorInfo info;
  std::function<std::unique_ptr<Detector>(DetectorParams)> make;  // pipelines
  std::function<std::unique_ptr<Detector>(DetectorParams, std::shared_ptr<const GroundTruthOracle>)>
      make_reference;
};

const std::vector<Entry>& Registry() {
  static const std::vector<Entry> entries = [] {
    std::vector<Entry> e;
    // Paper 000 (issue 12): edgelet constellations.
    e.push_back({{"edgelets",
                  "paper 000 edgelet constellations: LSD edgelets over fixed paths, hash libraries, affine "
                  "+ ICE, anytime; depth background subtraction to 6D",
                  DetectorInfo::Kind::kPipeline, EdgeletsParamSpecs()},
                 [](DetectorParams p) { return std::make_unique<EdgeletsDetector>(std::move(p)); },
                 nullptr});
    e.push_back({{"vfh",
                  "paper 000's comparison: PCL VFH per training view and per depth-foreground cluster, "
                  "histogram intersection",
                  DetectorInfo::Kind::kPipeline, VfhParamSpecs()},
                 [](DetectorParams p) { return std::make_unique<VfhDetector>(std::move(p)); },
                 nullptr});
    e.push_back({{"external",
                  "any program that reads a BOP dataset and writes BOP results (dataset-level)",
                  DetectorInfo::Kind::kExternal, ExternalParamSpecs()},
                 nullptr,
                 nullptr});
    e.push_back({{"gt-perturbed",
                  std::string("ground truth plus known noise (") + kReferenceNote +
                      "): calibrates the scoring",
                  DetectorInfo::Kind::kReference, GtPerturbedParamSpecs()},
                 nullptr,
                 [](DetectorParams p, std::shared_ptr<const GroundTruthOracle> o) {
                   return std::make_unique<GtPerturbedDetector>(std::move(p), std::move(o));
                 }});
    e.push_back({{"local-shape",
                  "paper 002 local shape descriptors (SI, 3DSC, FPFH, USC, SHOT, ROPS from PCL): scene mesh, "
                  "voxel seeds, FLANN ratio matching, quality-weighted RANSAC + ICP",
                  DetectorInfo::Kind::kPipeline, LocalShapeParamSpecs()},
                 [](DetectorParams p) { return std::make_unique<LocalShapeDetector>(std::move(p)); },
                 nullptr});
    e.push_back({{"local-shape-targets",
                  std::string("paper 002 recognition as the paper runs it (") + kReferenceNote +
                      ": which objects each view holds, not their poses): local-shape with the view's objects as the query models",
                  DetectorInfo::Kind::kReference, LocalShapeParamSpecs()},
                 nullptr,
                 [](DetectorParams p, std::shared_ptr<const GroundTruthOracle> o) {
                   return std::make_unique<LocalShapeTargetsDetector>(std::move(p), std::move(o));
                 }});
    e.push_back({{"local-shape-matching",
                  std::string("paper 002 feature-matching benchmark (") + kReferenceNote +
                      "): local-shape's descriptors matched against the GT-moved target seeds, PRC and AUC",
                  DetectorInfo::Kind::kReference, LocalShapeParamSpecs()},
                 nullptr,
                 [](DetectorParams p, std::shared_ptr<const GroundTruthOracle> o) {
                   return std::make_unique<LocalShapeMatchingBenchmark>(std::move(p), std::move(o));
                 }});
    e.push_back({{"null", "detects nothing (the floor of every score)",
                  DetectorInfo::Kind::kPipeline, {}},
                 [](DetectorParams p) { return std::make_unique<NullDetector>(std::move(p)); },
                 nullptr});
    e.push_back({{"tod",
                  "paper 003 TOD / CLUTSEG: ORB features, LSH matching, iterated RANSAC-PnP per "
                  "object, guess refinement and rejection",
                  DetectorInfo::Kind::kPipeline, TodParamSpecs()},
                 [](DetectorParams p) { return std::make_unique<TodDetector>(std::move(p)); },
                 nullptr});
    // Paper 001 (issue 13): FAST+3D place localisation.
    e.push_back({{"fast3d",
                  "paper 001 FAST+3D place localisation: FAST with a depth-uniformity check, plane-rectified "
                  "SIFT histograms, FLANN, RANSAC + Horn absolute orientation",
                  DetectorInfo::Kind::kPipeline, Fast3dParamSpecs()},
                 [](DetectorParams p) { return std::make_unique<Fast3dDetector>(std::move(p)); },
                 nullptr});
    // Paper 001 (issue 13): RFCH / ROCOCO / ROCOCO+3D, one implementation with a mode.
    for (const auto& [name, mode, what] :
         std::vector<std::tuple<const char*, RococoDetector::Mode, const char*>>{
             {"rfch", RococoDetector::Mode::kRfch, "receptive-field co-occurrence histograms, windowed intersection"},
             {"rococo", RococoDetector::Mode::kRococo, "RFCH + Haar-wavelet texture check"},
             {"rococo3d", RococoDetector::Mode::kRococo3d, "ROCOCO + 3D distance-histogram words and phrases"}}) {
      const RococoDetector::Mode m = mode;
      e.push_back({{name, std::string("paper 001 ") + what, DetectorInfo::Kind::kPipeline, RococoParamSpecs()},
                   [m](DetectorParams p) { return std::make_unique<RococoDetector>(m, std::move(p)); },
                   nullptr});
    }
    e.push_back({{"sharework",
                  "paper 004 SHAREWORK: rg-chromaticity MOG2 background per camera, 10 cm world voxel merge, "
                  "ground-plane Canny/Suzuki contours, ESF + random forest classes",
                  DetectorInfo::Kind::kPipeline, ShareworkParamSpecs()},
                 [](DetectorParams p) { return std::make_unique<ShareworkDetector>(std::move(p)); },
                 nullptr});
    // The field's baselines (issue 16): point-pair features and LINEMOD.
    e.push_back({{"ppf",
                  "baseline: point-pair features (Drost 2010 + Vidal 2018): normal-aware sampling, spread "
                  "voting, view-dependent re-scoring, OpenCV ICP",
                  DetectorInfo::Kind::kPipeline, PpfParamSpecs()},
                 [](DetectorParams p) { return std::make_unique<PpfDetector>(std::move(p), false); },
                 nullptr});
    e.push_back({{"ppf_opencv",
                  "baseline: OpenCV PPF3DDetector + ICP (surface_matching), mended: gridded model, relative "
                  "clustering, orthonormal poses, camera-facing ICP",
                  DetectorInfo::Kind::kPipeline, PpfOpencvParamSpecs()},
                 [](DetectorParams p) { return std::make_unique<PpfDetector>(std::move(p), true); },
                 nullptr});
    e.push_back({{"linemod",
                  "baseline: OpenCV LINEMOD (rgbd): colour-gradient + depth-normal templates over a view "
                  "sphere, pose from the best template refined by ICP",
                  DetectorInfo::Kind::kPipeline, LinemodParamSpecs()},
                 [](DetectorParams p) { return std::make_unique<LinemodDetector>(std::move(p)); },
                 nullptr});
    std::sort(e.begin(), e.end(),
              [](const Entry& a, const Entry& b) { return a.info.name < b.info.name; });
    return e;
  }();
  return entries;
}

// Detectors registered at run time (plug-ins), in registration order. Entries are never
// removed, so references into the deque stay valid.
struct PluginEntries {
  std::mutex mutex;
  std::deque<Entry> entries;
};
PluginEntries& Plugins() {
  static PluginEntries plugins;
  return plugins;
}

const Entry* FindOrNull(const std::string& name) {
  for (const Entry& e : Registry()) {
    if (e.info.name == name) return &e;
  }
  PluginEntries& p = Plugins();
  std::lock_guard<std::mutex> lock(p.mutex);
  for (const Entry& e : p.entries) {
    if (e.info.name == name) return &e;
  }
  return nullptr;
}

const Entry& Find(const std::string& name) {
  if (const Entry* e = FindOrNull(name)) return *e;
  std::string list;
  for (const DetectorInfo& info : RegisteredDetectors()) list += (list.empty() ? "" : ", ") + info.name;
  throw std::invalid_argument("unknown detector '" + name + "' (available: " + list + ")");
}

}  // namespace

bool RegisterDetector(DetectorInfo info, DetectorFactory make) {
  if (info.kind != DetectorInfo::Kind::kPipeline || !make)
    throw std::invalid_argument("RegisterDetector '" + info.name + "': only pipelines with a factory");
  if (FindOrNull(info.name)) throw std::invalid_argument("RegisterDetector: detector '" + info.name + "' exists");
  PluginEntries& p = Plugins();
  std::lock_guard<std::mutex> lock(p.mutex);
  p.entries.push_back({std::move(info), std::move(make), nullptr});
  return true;
}

void LoadDetectorPlugin(const std::string& path) {
  if (!dlopen(path.c_str(), RTLD_NOW | RTLD_GLOBAL)) {
    const char* why = dlerror();
    throw std::invalid_argument("--plugin " + path + ": " + (why ? why : "cannot load"));
  }
}

std::vector<DetectorInfo> RegisteredDetectors() {
  std::vector<DetectorInfo> out;
  for (const Entry& e : Registry()) out.push_back(e.info);
  {
    PluginEntries& p = Plugins();
    std::lock_guard<std::mutex> lock(p.mutex);
    for (const Entry& e : p.entries) out.push_back(e.info);
  }
  std::sort(out.begin(), out.end(), [](const DetectorInfo& a, const DetectorInfo& b) { return a.name < b.name; });
  return out;
}

const DetectorInfo& FindDetector(const std::string& name) { return Find(name).info; }

DetectorParams ParseDetectorParams(const std::string& name, const std::string& params_json) {
  return DetectorParams::Parse(name, Find(name).info.params, params_json);
}

std::unique_ptr<Detector> MakeDetector(const std::string& name, const std::string& params_json) {
  const Entry& e = Find(name);
  DetectorParams p = DetectorParams::Parse(name, e.info.params, params_json);
  if (e.info.kind == DetectorInfo::Kind::kReference) {
    throw std::invalid_argument("detector '" + name + "' is a reference that reads ground truth: "
                                "make it with MakeReferenceDetector and an oracle");
  }
  if (e.info.kind == DetectorInfo::Kind::kExternal) {
    throw std::invalid_argument("detector '" + name + "' runs on a dataset on disk "
                                "(RunExternalDetector), not per capture");
  }
  return e.make(std::move(p));
}

std::unique_ptr<Detector> MakeReferenceDetector(const std::string& name,
                                                const std::string& params_json,
                                                std::shared_ptr<const GroundTruthOracle> oracle) {
  const Entry& e = Find(name);
  DetectorParams p = DetectorParams::Parse(name, e.info.params, params_json);
  if (e.info.kind != DetectorInfo::Kind::kReference) {
    throw std::invalid_argument("detector '" + name + "' is not a reference detector");
  }
  return e.make_reference(std::move(p), std::move(oracle));
}

}  // namespace testbed
