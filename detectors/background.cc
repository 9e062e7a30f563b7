#include "detectors/background.h"

#include <algorithm>
#include <functional>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>

#include <opencv2/core.hpp>

#include "core/parallel.h"
#include "core/random.h"
#include "scenes/props.h"
#include "sim/renderer.h"
#include "sim/sensor.h"

namespace testbed {
namespace {

std::vector<int> RigCameraIndices(const Scene& scene, const BackgroundOptions& o) {
  if (!o.cameras.empty()) return o.cameras;
  std::vector<int> out;
  for (std::size_t k = 0; k < scene.cameras.size(); ++k)
    if (scene.cameras[k].frame == 0) out.push_back(static_cast<int>(k));
  return out;
}

// The empty scene of frame f: the lights scaled by the frame's flicker gain.
Scene FlickeredScene(const Scene& empty, const BackgroundOptions& o, int f) {
  Scene s = empty;
  if (o.flicker_std <= 0) return s;
  const double gain = BackgroundFlickerGain(o, f);
  for (Light& l : s.lights) l.intensity *= gain;
  s.ambient *= gain;
  return s;
}

// One worker's renderer, with the scene of the frame it rendered last.
struct BackgroundWorker {
  explicit BackgroundWorker(const ModelLibrary& library) : renderer(library) {}
  Renderer renderer;
  int frame = -1;
};

// One rig camera's render of the still empty scene, from which every frame is derived.
struct StillCamera {
  SensorImage image;       // frame 0's capture without the colour stage (clean colour)
  cv::Mat depth_exact;     // for the colour model's defocus
  cv::Mat surface;         // the clean colour where a surface was hit, 0 elsewhere
  cv::Mat backdrop;        // the clean colour where no surface was hit (background colour), 0 elsewhere
  const SensorPreset* preset = nullptr;
  std::uint64_t color_id = 0;
};

// Frame f of camera `c` from its still render, written into `scratch` (reused from batch
// to batch: the Capture copies it): the flicker gain on the surface pixels (a LUT; 0 stays
// 0, so the backdrop is OR-ed back in), then the sensor's colour model with the frame's
// seed (as SensorSimulator::Capture).
SensorImage DeriveFrame(const StillCamera& c, const BackgroundOptions& o, int f, int frame_index, cv::Mat& scratch) {
  SensorImage img = c.image;
  if (f > 0) img.depth = cv::Mat();  // colour only after the first frame
  if (c.image.color.empty()) return img;
  const double gain = BackgroundFlickerGain(o, f);
  const SensorPreset& p = *c.preset;
  const bool colour_model = p.effects.color && p.color;
  if (gain == 1.0 && !colour_model) return img;  // the still render itself (the Capture copies it)
  if (gain != 1.0) {
    cv::Mat lut(1, 256, CV_8U);
    for (int v = 0; v < 256; ++v) {
      const double x = std::min(1.0, std::max(0.0, gain * v / 255.0));
      lut.at<std::uint8_t>(v) = static_cast<std::uint8_t>(static_cast<float>(x) * 255.0f + 0.5f);
    }
    cv::LUT(c.surface, lut, scratch);
    cv::bitwise_or(scratch, c.backdrop, scratch);
  } else {
    c.image.color.copyTo(scratch);
  }
  img.color = scratch;
  if (colour_model) {
    SimulateColorCameraInPlace(img.color, c.depth_exact, *p.color,
                               HashKey({o.scene_seed, kBackgroundStream, static_cast<std::uint64_t>(f)}), frame_index,
                               c.color_id);
  }
  return img;
}

}  // namespace

double BackgroundFlickerGain(const BackgroundOptions& o, int f) {
  if (o.flicker_std <= 0) return 1.0;
  return std::max(0.0, 1.0 + o.flicker_std * NormalFromKey(HashKey({o.scene_seed, kFlickerStream,
                                                                     static_cast<std::uint64_t>(f)})));
}

bool BackgroundOptions::IsValid(std::string* error) const {
  std::ostringstream os;
  if (frames < 0) {
    os << "frames: must be >= 0, got " << frames;
  } else if (!(flicker_std >= 0) || flicker_std > 1) {
    os << "flicker_std: must be in [0, 1], got " << flicker_std;
  } else if (!(frame_period_s > 0) || !(frame_period_s < 1e6)) {
    os << "frame_period_s: must be > 0 and finite, got " << frame_period_s;
  } else if (threads < 0) {
    os << "threads: must be >= 0 (0 = all cores), got " << threads;
  } else {
    return true;
  }
  if (error) *error = os.str();
  return false;
}

Scene EmptyScene(const Scene& scene) {
  Scene s = scene;
  s.instances.clear();
  for (const ObjectInstance& inst : scene.instances)
    if (IsPropId(inst.obj_id) && inst.track.empty()) s.instances.push_back(inst);
  return s;
}

namespace {

// The sensor model of rig camera c (the run's for every camera when o.sensor is set).
using PresetOf = std::function<const SensorPreset&(std::size_t)>;

// Camera `cam`'s capture of the still empty scene (steady light, frame 0's seed, the
// sensor without its colour stage), split into surface and backdrop pixels.
StillCamera RenderStillCamera(const ModelLibrary& library, const Scene& empty, const CameraSpec& cam, int rig_index,
                              const SensorPreset& preset, const BackgroundOptions& o) {
  Renderer renderer(library);
  renderer.SetScene(empty);
  SensorPreset p = preset;
  p.effects.color = false;
  RenderOptions so;
  so.ground_truth = false;
  so.threads = 1;
  so.normals = true;  // zero where no surface was hit
  SensorFrame sf = SensorSimulator(renderer, p).Capture(cam, so, HashKey({o.scene_seed, kBackgroundStream, 0ull}),
                                                        rig_index);
  StillCamera sc;
  sc.image = std::move(sf.frame.image);
  sc.depth_exact = sf.depth_exact;
  cv::Mat n = sf.frame.gt.normals.reshape(1, static_cast<int>(sf.frame.gt.normals.total()));
  cv::Mat any;
  cv::reduce(cv::abs(n), any, 1, cv::REDUCE_MAX);
  const cv::Mat backdrop = any.reshape(1, sf.frame.gt.normals.rows) == 0;
  sc.surface = cv::Mat::zeros(sc.image.color.size(), sc.image.color.type());
  sc.backdrop = cv::Mat::zeros(sc.image.color.size(), sc.image.color.type());
  if (!sc.image.color.empty()) {
    sc.image.color.copyTo(sc.surface, ~backdrop);
    sc.image.color.copyTo(sc.backdrop, backdrop);
  }
  sc.preset = &preset;
  sc.color_id = HashKey({SensorIdOf(cam.name), static_cast<std::uint64_t>(SensorStream::kColor)});
  return sc;
}

// The derive path (BackgroundOptions::derive_from_one_render): one render per rig camera,
// every frame derived from it (DeriveFrame), in batches handed over in frame order.
void StreamDerivedFrames(const ModelLibrary& library, const Scene& scene, const Scene& empty, int scene_id,
                         const std::vector<int>& rig, const BackgroundOptions& o, const PresetOf& preset_of,
                         const std::function<void(Capture&&)>& sink, int batch_frames) {
  const std::size_t cams = rig.size();
  std::vector<StillCamera> still(cams);
  ParallelForWorkers(cams, o.threads, [&](std::size_t, std::size_t c) {
    still[c] = RenderStillCamera(library, empty, scene.cameras[static_cast<std::size_t>(rig[c])], rig[c], preset_of(c), o);
  });
  std::vector<cv::Mat> scratch(static_cast<std::size_t>(std::min(o.frames, batch_frames)) * cams);
  for (int f0 = 0; f0 < o.frames; f0 += batch_frames) {
    const int nf = std::min(batch_frames, o.frames - f0);
    const std::size_t n = static_cast<std::size_t>(nf) * cams;
    std::vector<SensorImage> images(n);
    ParallelForWorkers(n, o.threads, [&](std::size_t, std::size_t i) {
      const int f = f0 + static_cast<int>(i / cams);
      images[i] = DeriveFrame(still[i % cams], o, f, rig[i % cams], scratch[i]);
      images[i].timestamp_s = f * o.frame_period_s;
    });
    for (int k = 0; k < nf; ++k) {
      const auto first = images.begin() + static_cast<long>(static_cast<std::size_t>(k) * cams);
      sink(Capture::FromSensorImages(scene_id, f0 + k, std::vector<SensorImage>(first, first + static_cast<long>(cams))));
    }
  }
}

// The render path: every frame of every rig camera rendered (its own flicker, its own
// sensor noise), in batches of batch_frames frames rendered in parallel and handed over
// in frame order: at most one batch of images is held at a time.
void StreamRenderedFrames(const ModelLibrary& library, const Scene& scene, const Scene& empty, int scene_id,
                          const std::vector<int>& rig, const BackgroundOptions& o, const PresetOf& preset_of,
                          const std::function<void(Capture&&)>& sink, int batch_frames) {
  const std::size_t cams = rig.size();
  RenderOptions ro;
  ro.ground_truth = false;
  ro.threads = 1;
  std::vector<std::unique_ptr<BackgroundWorker>> workers(
      ParallelWorkers(static_cast<std::size_t>(std::min(o.frames, batch_frames)) * cams, o.threads));
  for (int f0 = 0; f0 < o.frames; f0 += batch_frames) {
    const int nf = std::min(batch_frames, o.frames - f0);
    const std::size_t n = static_cast<std::size_t>(nf) * cams;
    std::vector<SensorImage> images(n);
    ParallelForWorkers(n, o.threads, [&](std::size_t w, std::size_t i) {
      if (!workers[w]) workers[w] = std::make_unique<BackgroundWorker>(library);
      BackgroundWorker& wk = *workers[w];
      const int f = f0 + static_cast<int>(i / cams);
      // Steady light: one scene for every frame; flicker: the frame's own.
      const int scene_frame = o.flicker_std > 0 ? f : 0;
      if (wk.frame != scene_frame) {
        wk.renderer.SetScene(FlickeredScene(empty, o, f));
        wk.frame = scene_frame;
      }
      const CameraSpec& cam = scene.cameras[static_cast<std::size_t>(rig[i % cams])];
      SensorFrame sf = SensorSimulator(wk.renderer, preset_of(i % cams))
                           .Capture(cam, ro, HashKey({o.scene_seed, kBackgroundStream, static_cast<std::uint64_t>(f)}),
                                    rig[i % cams]);
      images[i] = std::move(sf.frame.image);
      images[i].timestamp_s = f * o.frame_period_s;
    });
    for (int k = 0; k < nf; ++k) {
      const auto first = images.begin() + static_cast<long>(static_cast<std::size_t>(k) * cams);
      const auto last = first + static_cast<long>(cams);
      sink(Capture::FromSensorImages(scene_id, f0 + k, std::vector<SensorImage>(first, last)));
      std::fill(first, last, SensorImage());  // the capture holds its own copy: free ours
    }
  }
}

}  // namespace

void RenderBackgroundStream(const ModelLibrary& library, const Scene& scene, int scene_id,
                            const BackgroundOptions& o, const std::function<void(Capture&&)>& sink,
                            int batch_frames) {
  std::string error;
  if (!o.IsValid(&error)) throw std::invalid_argument("BackgroundOptions." + error);
  if (batch_frames < 1) throw std::invalid_argument("RenderBackgroundStream: batch_frames must be >= 1");
  const std::vector<int> rig = RigCameraIndices(scene, o);
  std::map<std::string, SensorPreset> presets;
  for (int k : rig) {
    if (k < 0 || k >= static_cast<int>(scene.cameras.size()))
      throw std::invalid_argument("BackgroundOptions.cameras: index " + std::to_string(k) + " out of range [0, " +
                                  std::to_string(scene.cameras.size()) + ")");
    const std::string& name = scene.cameras[static_cast<std::size_t>(k)].sensor;
    if (!o.sensor && !presets.count(name)) presets.emplace(name, LoadSensorPreset(name));
  }
  const Scene empty = EmptyScene(scene);
  const PresetOf preset_of = [&](std::size_t c) -> const SensorPreset& {
    return o.sensor ? *o.sensor : presets.at(scene.cameras[static_cast<std::size_t>(rig[c])].sensor);
  };
  // Deriving needs the colour of one render to stand for every frame: not photoreal.
  bool derive = o.derive_from_one_render && o.frames > 0;
  for (std::size_t c = 0; c < rig.size() && derive; ++c) derive = !preset_of(c).photoreal;
  if (derive) {
    StreamDerivedFrames(library, scene, empty, scene_id, rig, o, preset_of, sink, batch_frames);
  } else {
    StreamRenderedFrames(library, scene, empty, scene_id, rig, o, preset_of, sink, batch_frames);
  }
}

std::vector<Capture> RenderBackground(const ModelLibrary& library, const Scene& scene, int scene_id,
                                      const BackgroundOptions& o) {
  std::vector<Capture> out;
  out.reserve(static_cast<std::size_t>(std::max(0, o.frames)));
  RenderBackgroundStream(library, scene, scene_id, o, [&](Capture&& c) { out.push_back(std::move(c)); },
                         std::max(1, o.frames));
  return out;
}

bool IsVideoPreset(const ScenePreset& preset) {
  return preset.rig.type == RigPreset::Type::kTrajectory ||
         (preset.rig.type == RigPreset::Type::kShopFloor && preset.rig.shopfloor_frames > 1);
}

double CaptureTimestamp(const ScenePreset& preset, const Scene& scene, int camera_index, double frame_period_s) {
  if (preset.rig.type == RigPreset::Type::kTrajectory) return camera_index * frame_period_s;
  if (IsVideoPreset(preset)) return scene.cameras.at(static_cast<std::size_t>(camera_index)).frame * frame_period_s;
  return 0;
}

}  // namespace testbed
