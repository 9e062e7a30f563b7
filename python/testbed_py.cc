// The Python module `testbed` (its C++ part, testbed._testbed; python/README.md): the
// model library, presets and scenes generated exactly as `testbed generate` does, the
// renderer and every sensor model returning numpy arrays that share the frames' memory,
// BOP reading and writing, and scoring. C++ exceptions arrive as Python exceptions with
// the same one-line messages (std::invalid_argument and std::out_of_range: ValueError; a
// missing file: FileNotFoundError; other std::runtime_error: RuntimeError). Rendering,
// generation, writing and scoring release the GIL.
#include <pybind11/pybind11.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <algorithm>
#include <chrono>
#include <cctype>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/asset_paths.h"
#include "core/random.h"
#include "eval/bop_scoring.h"
#include "eval/dataset_scoring.h"
#include "eval/results_io.h"
#include "eval/scores_json.h"
#include "models/model_library.h"
#include "scenes/generators.h"
#include "scenes/preset.h"
#include "scenes/props.h"
#include "scenes/scene_io.h"
#include "sim/bop_dataset.h"
#include "sim/renderer.h"
#include "sim/sensor.h"
#include "tools/loop/generate.h"
#include "tools/loop/scene_capture.h"

namespace py = pybind11;

namespace testbed {
namespace {

// ------------------------------------------------------------------ numpy views of cv::Mat

py::dtype DtypeOf(const cv::Mat& m) {
  switch (m.depth()) {
    case CV_8U: return py::dtype::of<std::uint8_t>();
    case CV_16U: return py::dtype::of<std::uint16_t>();
    case CV_32S: return py::dtype::of<std::int32_t>();
    case CV_32F: return py::dtype::of<float>();
    case CV_64F: return py::dtype::of<double>();
    default: throw std::invalid_argument("cv::Mat depth " + std::to_string(m.depth()) + " has no numpy dtype");
  }
}

// A numpy array over the Mat's pixels, no copy: the capsule owns a Mat header, whose
// reference count keeps the pixels alive. `bgr_as_rgb`: a 3-channel image seen as RGB
// through a negative channel stride (still no copy). Empty Mat: None.
py::object MatArray(const cv::Mat& m, bool bgr_as_rgb = false) {
  if (m.empty()) return py::none();
  auto* owner = new cv::Mat(m);
  py::capsule free_when_done(owner, [](void* p) { delete static_cast<cv::Mat*>(p); });
  const auto elem = static_cast<py::ssize_t>(m.elemSize1());
  std::vector<py::ssize_t> shape = {m.rows, m.cols};
  std::vector<py::ssize_t> strides = {static_cast<py::ssize_t>(m.step[0]), static_cast<py::ssize_t>(m.elemSize())};
  const std::uint8_t* data = owner->data;
  if (m.channels() > 1) {
    shape.push_back(m.channels());
    strides.push_back(elem);
    if (bgr_as_rgb && m.channels() == 3) {
      data += 2 * elem;
      strides.back() = -elem;
    }
  }
  py::array a(DtypeOf(m), shape, strides, data, free_when_done);
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return std::move(a);
}

py::array_t<double> Matrix4(const Eigen::Isometry3d& t) {
  py::array_t<double> a({4, 4});
  auto r = a.mutable_unchecked<2>();
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) r(i, j) = t.matrix()(i, j);
  return a;
}

Eigen::Isometry3d IsometryFrom(const py::array_t<double, py::array::c_style | py::array::forcecast>& a) {
  if (a.ndim() != 2 || a.shape(0) != 4 || a.shape(1) != 4) throw std::invalid_argument("expected a 4x4 matrix");
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  auto r = a.unchecked<2>();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) t.matrix()(i, j) = r(i, j);
  return t;
}

// ------------------------------------------------------------------ frames

// What render / capture return: the C++ frame (BopWriter input) and its numpy dict.
struct PyFrame {
  std::shared_ptr<const SensorFrame> frame;
};

// Per-instance ground truth as arrays of length N (one row per scene instance).
void AddGroundTruth(const FrameGroundTruth& gt, py::dict& d) {
  const py::ssize_t n = static_cast<py::ssize_t>(gt.instances.size());
  py::array_t<std::int32_t> obj_ids(n), gt_ids(n), counts({n, py::ssize_t{3}}), bbox_obj({n, py::ssize_t{4}}),
      bbox_visib({n, py::ssize_t{4}});
  py::array_t<bool> is_target(n);
  py::array_t<double> visib(n), poses({n, py::ssize_t{4}, py::ssize_t{4}});
  auto o = obj_ids.mutable_unchecked<1>(), g = gt_ids.mutable_unchecked<1>();
  auto c = counts.mutable_unchecked<2>(), bo = bbox_obj.mutable_unchecked<2>(), bv = bbox_visib.mutable_unchecked<2>();
  auto t = is_target.mutable_unchecked<1>();
  auto v = visib.mutable_unchecked<1>();
  auto p = poses.mutable_unchecked<3>();
  py::list masks, masks_visib;
  for (py::ssize_t k = 0; k < n; ++k) {
    const InstanceGt& i = gt.instances[static_cast<std::size_t>(k)];
    o(k) = i.obj_id;
    g(k) = i.gt_id;
    t(k) = i.is_target;
    v(k) = i.visib_fract;
    c(k, 0) = i.px_count_all, c(k, 1) = i.px_count_valid, c(k, 2) = i.px_count_visib;
    for (int q = 0; q < 4; ++q) bo(k, q) = i.bbox_obj[q], bv(k, q) = i.bbox_visib[q];
    for (int r = 0; r < 4; ++r)
      for (int s = 0; s < 4; ++s) p(k, r, s) = i.cam_from_obj.matrix()(r, s);
    masks.append(MatArray(i.mask));
    masks_visib.append(MatArray(i.mask_visib));
  }
  d["obj_ids"] = obj_ids, d["gt_ids"] = gt_ids, d["is_target"] = is_target;
  d["cam_from_obj"] = poses, d["visib_fract"] = visib;
  d["px_counts"] = counts;  // columns: all, valid, visib
  d["bbox_obj"] = bbox_obj, d["bbox_visib"] = bbox_visib;
  d["masks"] = masks, d["masks_visib"] = masks_visib;
}

py::dict FrameDict(std::shared_ptr<const SensorFrame> f) {
  py::dict d;
  const SensorImage& im = f->frame.image;
  d["camera"] = im.camera;
  d["K"] = py::array_t<double>({3, 3}, im.intrinsics.K().transpose().eval().data());
  d["world_from_cam"] = Matrix4(im.world_from_cam);
  d["timestamp_s"] = im.timestamp_s;
  d["rgb"] = MatArray(im.color, /*bgr_as_rgb=*/true);
  d["depth"] = MatArray(im.depth);
  d["depth_exact"] = MatArray(f->depth_exact);
  d["invalid_reason"] = MatArray(f->invalid_reason);
  d["instance_ids"] = MatArray(f->frame.gt.instance_ids);
  d["normals"] = MatArray(f->frame.gt.normals);
  d["object_coords"] = MatArray(f->frame.gt.object_coords);
  d["ir_reflectance"] = MatArray(f->frame.gt.ir_reflectance);
  if (!f->disparity_measured.empty()) d["disparity"] = MatArray(f->disparity_measured);
  if (!f->right_color.empty()) d["right_rgb"] = MatArray(f->right_color, true);
  AddGroundTruth(f->frame.gt, d);
  d["frame"] = PyFrame{std::move(f)};
  return d;
}

RenderOptions MakeOptions(bool normals, bool object_coords, int threads) {
  RenderOptions o;
  o.normals = normals;
  o.object_coords = object_coords;
  o.threads = threads;
  return o;
}

// ------------------------------------------------------------------ renderer

// A renderer over the default model library (plus a preset's props), one scene at a time.
// Its methods release the GIL; calls on one object are serialised by a mutex, so two
// Python threads use two Renderers to render at once.
class PyRenderer {
 public:
  explicit PyRenderer(const std::string& preset) {
    if (!preset.empty()) AddPropModels(FindPreset(preset), &library_);
    renderer_ = std::make_unique<Renderer>(library_);
  }
  void SetScene(const Scene& scene) {
    py::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(mutex_);
    renderer_->SetScene(scene);
  }
  // The exact render (no sensor model): invalid_reason / depth_exact are None.
  py::dict Render(const CameraSpec& cam, bool normals, bool object_coords, int threads) {
    auto f = std::make_shared<SensorFrame>();
    {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mutex_);
      f->frame = renderer_->Render(cam, MakeOptions(normals, object_coords, threads));
    }
    return FrameDict(std::move(f));
  }
  // The camera through a sensor model ("" = the camera's own), with noise seed and frame
  // index as generate uses them (Generator.frames does this for you).
  py::dict Capture(const CameraSpec& cam, const std::string& sensor, std::uint64_t seed, int frame_index,
                   bool normals, bool object_coords, int threads) {
    auto f = std::make_shared<SensorFrame>();
    {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mutex_);
      const SensorSimulator sim(*renderer_, SensorModel(sensor.empty() ? cam.sensor : sensor));
      *f = sim.Capture(cam, MakeOptions(normals, object_coords, threads), seed, frame_index);
    }
    return FrameDict(std::move(f));
  }
  // C++ wall time (ms) of `repeat` Captures as Capture above does them, without numpy:
  // the baseline of the module's overhead (python/README.md).
  std::vector<double> TimeCaptureMs(const CameraSpec& cam, const std::string& sensor, int repeat, bool normals,
                                    bool object_coords, int threads) {
    py::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<double> ms;
    for (int r = 0; r < repeat; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      const SensorSimulator sim(*renderer_, SensorModel(sensor.empty() ? cam.sensor : sensor));
      const SensorFrame f = sim.Capture(cam, MakeOptions(normals, object_coords, threads), 0, 0);
      ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
    return ms;
  }
  const ModelLibrary& Library() const { return library_; }
  Renderer& Raw() { return *renderer_; }
  std::mutex& Mutex() { return mutex_; }
  const SensorPreset& SensorModel(const std::string& name) {
    auto it = sensors_.find(name);
    if (it == sensors_.end()) it = sensors_.emplace(name, LoadSensorPreset(name)).first;
    return it->second;
  }

 private:
  ModelLibrary library_ = ModelLibrary::Default();
  std::unique_ptr<Renderer> renderer_;
  std::map<std::string, SensorPreset> sensors_;
  std::mutex mutex_;
};

// ------------------------------------------------------------------ generator

// Scene i of a run (preset, seed, sensor) exactly as `testbed generate` makes it, and its
// frames as generate renders and senses them (noise seed SensorNoiseSeed(scene seed), image
// k / slots; a moving scene per time step).
class PyGenerator {
 public:
  PyGenerator(const std::string& preset, std::uint64_t seed, const std::string& sensor, int threads)
      : preset_(FindPreset(preset)), seed_(seed), sensor_(sensor), threads_(threads), renderer_(preset) {
    GenerateOptions o;  // generate's own check of the sensor, with its messages
    o.preset = preset_;
    o.sensor = sensor;
    if (std::string error; !o.IsValid(&error)) throw std::invalid_argument(error);
  }
  Scene MakeScene(int index) {
    py::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(renderer_.Mutex());
    return Layout(index);
  }
  // One dict per camera of scene `index` (keys of Renderer.capture plus split, im_id,
  // scene_id, scene_seed).
  py::list Frames(int index, bool normals, bool object_coords) {
    std::vector<std::pair<std::shared_ptr<SensorFrame>, int>> frames;
    const std::uint64_t scene_seed = SceneSeed(seed_, static_cast<std::uint64_t>(index));
    const std::size_t slots = std::max<std::size_t>(1, preset_.camera.rig_sensors.size());
    {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(renderer_.Mutex());
      const Scene scene = Layout(index);
      int step = 0;
      for (std::size_t k = 0; k < scene.cameras.size(); ++k) {
        const CameraSpec& cam = scene.cameras[k];
        if (HasMotion(scene) && cam.frame != step) {
          step = cam.frame;
          renderer_.Raw().SetScene(SceneAtFrame(scene, step));
        }
        const SensorSimulator sim(renderer_.Raw(), renderer_.SensorModel(cam.sensor));
        auto f = std::make_shared<SensorFrame>(sim.Capture(cam, MakeOptions(normals, object_coords, threads_),
                                                           SensorNoiseSeed(scene_seed), static_cast<int>(k / slots)));
        frames.emplace_back(std::move(f), static_cast<int>(k));
      }
    }
    py::list out;
    for (auto& [f, k] : frames) {
      py::dict d = FrameDict(f);
      const auto& rig = preset_.camera.rig_sensors;
      d["split"] = rig.empty() ? std::string("test") : "test_" + rig[static_cast<std::size_t>(k) % slots].name;
      d["im_id"] = k / static_cast<int>(slots);
      d["scene_id"] = index;
      d["scene_seed"] = scene_seed;
      out.append(d);
    }
    return out;
  }
  const ScenePreset& Preset() const { return preset_; }
  std::uint64_t Seed() const { return seed_; }

 private:
  Scene Layout(int index) {
    SceneCaptureOptions o;
    o.threads = threads_;
    o.camera_sensor = sensor_;
    return GenerateSceneLayout(preset_, renderer_.Library(), renderer_.Raw(),
                               SceneSeed(seed_, static_cast<std::uint64_t>(index)), o, nullptr, nullptr)
        .scene;
  }
  ScenePreset preset_;
  std::uint64_t seed_;
  std::string sensor_;
  int threads_;
  PyRenderer renderer_;
};

// ------------------------------------------------------------------ scoring

std::vector<PoseEstimate> EstimatesFrom(const py::object& results) {
  if (py::isinstance<py::str>(results) || py::hasattr(results, "__fspath__"))
    return ReadPoseResults(py::str(py::module_::import("os").attr("fspath")(results)).cast<std::string>());
  std::vector<PoseEstimate> out;
  for (const py::handle row : results) {
    const py::dict r = py::reinterpret_borrow<py::dict>(row);
    PoseEstimate e;
    e.scene_id = r["scene_id"].cast<int>();
    e.im_id = r["im_id"].cast<int>();
    e.obj_id = r["obj_id"].cast<int>();
    e.score = r["score"].cast<double>();
    e.cam_from_obj = IsometryFrom(r["cam_from_obj"].cast<py::array_t<double, py::array::c_style | py::array::forcecast>>());
    if (r.contains("time_s")) e.time_s = r["time_s"].cast<double>();
    out.push_back(e);
  }
  return out;
}

// SCORES.json of `testbed eval` as a dict: BOP19 AR and the papers' measures.
py::object Score(const std::filesystem::path& dataset, const py::object& results, const std::string& split,
                 const std::string& detections_2d, bool vsd, int threads) {
  const std::vector<PoseEstimate> estimates = EstimatesFrom(results);
  std::string text;
  {
    py::gil_scoped_release release;
    const BopReader reader(dataset);
    std::vector<Detection2d> boxes;
    if (!detections_2d.empty()) boxes = ReadDetections2d(detections_2d);
    Bop19Options bopt;
    bopt.compute_vsd = vsd;
    bopt.threads = threads;
    const Bop19Scores bop = ScoreBop19(reader, split, estimates, bopt);
    const MeasureScores m = ComputeMeasures(reader, split, estimates, detections_2d.empty() ? nullptr : &boxes);
    text = FormatScoresJson(bop, m);
  }
  return py::module_::import("json").attr("loads")(text);
}

// ------------------------------------------------------------------ BOP

py::dict BopImageDict(const BopImage& im) {
  py::dict d;
  d["im_id"] = im.im_id;
  d["K"] = py::array_t<double>({3, 3}, im.K.transpose().eval().data());
  d["depth_scale"] = im.depth_scale;
  d["world_from_cam"] = im.has_world_from_cam ? py::object(Matrix4(im.world_from_cam)) : py::none();
  py::list gts;
  for (const BopGt& g : im.gts) {
    py::dict gd;
    gd["gt_id"] = g.gt_id, gd["obj_id"] = g.obj_id, gd["cam_from_obj"] = Matrix4(g.cam_from_obj);
    if (g.has_info) {
      gd["visib_fract"] = g.visib_fract, gd["px_count_all"] = g.px_count_all;
      gd["px_count_valid"] = g.px_count_valid, gd["px_count_visib"] = g.px_count_visib;
      gd["bbox_obj"] = g.bbox_obj, gd["bbox_visib"] = g.bbox_visib;
    }
    gts.append(gd);
  }
  d["gts"] = gts;
  return d;
}

py::list TargetsList(const std::vector<BopTarget>& targets) {
  py::list out;
  for (const BopTarget& t : targets) {
    py::dict d;
    d["scene_id"] = t.scene_id, d["im_id"] = t.im_id, d["obj_id"] = t.obj_id, d["inst_count"] = t.inst_count;
    out.append(d);
  }
  return out;
}

const SensorFrame& FrameOf(const py::object& frame_or_dict) {
  const py::object f = py::isinstance<py::dict>(frame_or_dict) ? frame_or_dict["frame"] : frame_or_dict;
  return *f.cast<const PyFrame&>().frame;
}

// ------------------------------------------------------------------ errors

// "PATH: cannot open file: no such file", "PATH: not a BOP dataset folder (no such
// directory)", "PATH: cannot open for reading" (PATH absent), ...
bool NamesMissingFile(const std::string& what) {
  std::string lower = what;
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  if (lower.find("no such file") != std::string::npos || lower.find("no such directory") != std::string::npos)
    return true;
  const std::size_t colon = what.find(": ");
  std::error_code ec;
  return colon != std::string::npos && colon > 0 && lower.find("cannot open") != std::string::npos &&
         !std::filesystem::exists(what.substr(0, colon), ec);
}

void TranslateExceptions(std::exception_ptr p) {
  try {
    if (p) std::rethrow_exception(p);
  } catch (const std::out_of_range& e) {
    PyErr_SetString(PyExc_ValueError, e.what());
  } catch (const std::runtime_error& e) {
    PyErr_SetString(NamesMissingFile(e.what()) ? PyExc_FileNotFoundError : PyExc_RuntimeError, e.what());
  }
}

// ------------------------------------------------------------------ bindings

void BindModels(py::module_& m) {
  m.def("models", [] {
    py::list out;
    for (const ModelEntry& e : ModelLibrary::Default().Entries()) {
      py::dict d;
      d["id"] = e.id, d["name"] = e.name, d["category"] = e.category, d["source"] = e.source, d["textured"] = e.textured;
      out.append(d);
    }
    return out;
  }, "The default model library (built-in objects and assets/models), one dict per model.");
  m.def("model_info", [](const py::object& id_or_name) {
    const ModelLibrary lib = ModelLibrary::Default();
    const int id = py::isinstance<py::str>(id_or_name) ? lib.IdOf(id_or_name.cast<std::string>()) : id_or_name.cast<int>();
    const std::shared_ptr<const Model> model = lib.Get(id);
    const ModelInfo& i = model->info;
    py::dict d;
    d["id"] = model->id, d["name"] = model->name, d["category"] = model->category, d["source"] = model->source;
    d["vertices"] = model->mesh.positions.size(), d["triangles"] = model->mesh.NumTriangles();
    d["diameter_m"] = i.diameter;
    d["min_m"] = std::vector<double>{i.min.x(), i.min.y(), i.min.z()};
    d["size_m"] = std::vector<double>{i.size.x(), i.size.y(), i.size.z()};
    d["symmetries_discrete"] = i.symmetries_discrete.size();
    d["symmetries_continuous"] = i.symmetries_continuous.size();
    return d;
  }, py::arg("model"), "Mesh size, diameter, bounding box and symmetries of a model (id or name).");
  m.def("assets_dir", [] { return AssetsDir(); },
        "The assets folder in use (TESTBED_ASSETS, else the build's checkout; an installed package sets "
        "TESTBED_ASSETS to PREFIX/share/testbed/assets on import unless it is set already).");
  m.def("sensor_presets", &ListSensorPresets, "Names of the sensor models (assets/sensors plus ideal).");
  m.def("scene_seed", &SceneSeed, py::arg("run_seed"), py::arg("index"), "The seed of scene `index` of a run.");
}

void BindScenes(py::module_& m) {
  py::class_<CameraSpec>(m, "Camera", "One camera of a scene (OpenCV convention, metres).")
      .def_readwrite("name", &CameraSpec::name)
      .def_readwrite("sensor", &CameraSpec::sensor)
      .def_readwrite("min_depth_m", &CameraSpec::min_depth_m)
      .def_readwrite("max_depth_m", &CameraSpec::max_depth_m)
      .def_readwrite("frame", &CameraSpec::frame)
      .def_property_readonly("width", [](const CameraSpec& c) { return c.intrinsics.width; })
      .def_property_readonly("height", [](const CameraSpec& c) { return c.intrinsics.height; })
      .def_property_readonly("K", [](const CameraSpec& c) {
        return py::array_t<double>({3, 3}, c.intrinsics.K().transpose().eval().data());
      })
      .def("set_intrinsics", [](CameraSpec& c, int w, int h, double fx, double fy, double cx, double cy) {
        c.intrinsics = CameraIntrinsics{w, h, fx, fy, cx, cy};
      }, py::arg("width"), py::arg("height"), py::arg("fx"), py::arg("fy"), py::arg("cx"), py::arg("cy"))
      .def_property("world_from_cam", [](const CameraSpec& c) { return Matrix4(c.world_from_cam); },
                    [](CameraSpec& c, const py::array_t<double, py::array::c_style | py::array::forcecast>& a) {
                      c.world_from_cam = IsometryFrom(a);
                    });
  py::class_<Scene>(m, "Scene", "A scene (objects, lights, cameras); its JSON is the scene file format.")
      .def_static("load", [](const std::filesystem::path& p) { return LoadScene(p); }, py::arg("path"))
      .def_static("from_json", [](const std::string& text, const std::string& source) { return ParseScene(text, source); },
                   py::arg("text"), py::arg("source") = "<python>")
      .def("to_json", &SceneToJson)
      .def("save", [](const Scene& s, const std::filesystem::path& p) { SaveScene(s, p); }, py::arg("path"))
      .def_readwrite("name", &Scene::name)
      .def_readwrite("cameras", &Scene::cameras)
      .def_property_readonly("instances", [](const Scene& s) {
        py::list out;
        for (const ObjectInstance& i : s.instances) {
          py::dict d;
          d["obj_id"] = i.obj_id, d["world_from_obj"] = Matrix4(i.world_from_obj), d["is_target"] = i.is_target;
          out.append(d);
        }
        return out;
      })
      .def("__eq__", [](const Scene& a, const Scene& b) { return a == b; });
  py::class_<ScenePreset>(m, "Preset", "A scene preset (assets/scenes/NAME.json with a generator).")
      .def_readonly("name", &ScenePreset::name)
      .def_readonly("description", &ScenePreset::description)
      .def_readonly("generator", &ScenePreset::generator)
      .def_readonly("objects", &ScenePreset::objects)
      .def_readonly("frames_per_scene", &ScenePreset::frames_per_scene);
  m.def("load_preset", &FindPreset, py::arg("name_or_path"), "A preset by name (assets/scenes) or path.");
}

void BindRendering(py::module_& m) {
  py::class_<PyFrame>(m, "Frame", "A rendered frame held in C++ (what BopSceneWriter.add_frame writes).");
  py::class_<PyRenderer>(m, "Renderer",
                         "The Embree renderer over the default model library (plus `preset`'s props).")
      .def(py::init<const std::string&>(), py::arg("preset") = "")
      .def("set_scene", &PyRenderer::SetScene, py::arg("scene"))
      .def("render", &PyRenderer::Render, py::arg("camera"), py::arg("normals") = true,
           py::arg("object_coords") = true, py::arg("threads") = 0)
      .def("capture", &PyRenderer::Capture, py::arg("camera"), py::arg("sensor") = "", py::arg("seed") = 0,
           py::arg("frame_index") = 0, py::arg("normals") = true, py::arg("object_coords") = true,
           py::arg("threads") = 0)
      .def("time_capture_ms", &PyRenderer::TimeCaptureMs, py::arg("camera"), py::arg("sensor") = "",
           py::arg("repeat") = 5, py::arg("normals") = true, py::arg("object_coords") = true, py::arg("threads") = 0);
  py::class_<PyGenerator>(m, "Generator", "Scenes and frames of a `testbed generate` run (preset, seed, sensor).")
      .def(py::init<const std::string&, std::uint64_t, const std::string&, int>(), py::arg("preset"),
           py::arg("seed") = 0, py::arg("sensor") = "", py::arg("threads") = 0)
      .def("scene", &PyGenerator::MakeScene, py::arg("index"))
      .def("frames", &PyGenerator::Frames, py::arg("index"), py::arg("normals") = false,
           py::arg("object_coords") = false)
      .def_property_readonly("preset", &PyGenerator::Preset)
      .def_property_readonly("seed", &PyGenerator::Seed);
  m.def("depth_invalid_names", [] {
    std::vector<std::string> names;
    for (int k = 0; k < kNumDepthInvalid; ++k) names.push_back(DepthInvalidName(static_cast<DepthInvalid>(k)));
    return names;
  }, "Names of the invalid_reason codes 0..8.");
}

void BindBopReader(py::module_& m) {
  py::class_<BopScene>(m, "BopScene")
      .def_readonly("split", &BopScene::split)
      .def_readonly("scene_id", &BopScene::scene_id)
      .def_property_readonly("im_ids", &BopScene::ImIds)
      .def_property_readonly("images", [](const BopScene& s) {
        py::dict d;
        for (const auto& [id, im] : s.images) d[py::int_(id)] = BopImageDict(im);
        return d;
      });
  py::class_<BopReader>(m, "BopReader", "Strict reader of a BOP dataset folder.")
      .def(py::init<const std::filesystem::path&>(), py::arg("root"))
      .def("splits", &BopReader::Splits)
      .def("scenes", &BopReader::Scenes, py::arg("split") = "test")
      .def("load_scene", &BopReader::LoadScene, py::arg("split"), py::arg("scene_id"))
      .def("camera", [](const BopReader& r, const std::string& type) {
        const BopCamera c = r.Camera(type);
        py::dict d;
        d["width"] = c.intrinsics.width, d["height"] = c.intrinsics.height, d["depth_scale"] = c.depth_scale;
        d["K"] = py::array_t<double>({3, 3}, c.intrinsics.K().transpose().eval().data());
        return d;
      }, py::arg("camera_type") = "")
      .def("targets", [](const BopReader& r) { return TargetsList(r.Targets()); })
      .def("rgb", [](const BopReader& r, const BopScene& s, int im) { return MatArray(r.LoadRgb(s, im), true); })
      .def("depth", [](const BopReader& r, const BopScene& s, int im) { return MatArray(r.LoadDepth(s, im)); })
      .def("mask", [](const BopReader& r, const BopScene& s, int im, int gt) { return MatArray(r.LoadMask(s, im, gt)); })
      .def("mask_visib", [](const BopReader& r, const BopScene& s, int im, int gt) {
        return MatArray(r.LoadMaskVisib(s, im, gt));
      });
}

void BindBopWriter(py::module_& m) {
  py::class_<SceneWriter>(m, "BopSceneWriter", "One scene folder being written (finish() publishes it).")
      .def("add_frame", [](SceneWriter& w, int im_id, const py::object& frame, const Scene& scene) {
        const SensorFrame& f = FrameOf(frame);
        py::gil_scoped_release release;
        w.AddSensorFrame(im_id, f, scene);
      }, py::arg("im_id"), py::arg("frame"), py::arg("scene"))
      .def("finish", [](SceneWriter& w) { return TargetsList(w.Finish()); });
  py::class_<BopWriter>(m, "BopWriter", "Writer of a BOP dataset folder (as `testbed generate`).")
      .def(py::init([](const std::filesystem::path& root, int png_level, const std::string& name) {
        BopWriterOptions o;
        o.png_compression = png_level;
        o.dataset_name = name;
        return std::make_unique<BopWriter>(root, o);
      }), py::arg("root"), py::arg("png_level") = 1, py::arg("dataset_name") = "")
      .def("write_camera", [](BopWriter& w, const CameraSpec& c, double scale) { w.WriteCamera(c.intrinsics, scale); },
           py::arg("camera"), py::arg("depth_scale") = 0.1)
      .def("write_models", [](BopWriter& w, const std::vector<int>& ids, const std::string& preset) {
        ModelLibrary lib = ModelLibrary::Default();
        if (!preset.empty()) AddPropModels(FindPreset(preset), &lib);
        w.WriteModels(lib, ids);
      }, py::arg("ids"), py::arg("preset") = "")
      .def("begin_scene", &BopWriter::BeginScene, py::arg("split"), py::arg("scene_id"))
      .def("write_targets", [](const BopWriter& w, const py::list& targets) {
        std::vector<BopTarget> t;
        for (const py::handle h : targets) {
          const py::dict d = py::reinterpret_borrow<py::dict>(h);
          t.push_back({d["scene_id"].cast<int>(), d["im_id"].cast<int>(), d["obj_id"].cast<int>(),
                       d["inst_count"].cast<int>()});
        }
        w.WriteTargets(t);
      }, py::arg("targets"));
}

}  // namespace
}  // namespace testbed

PYBIND11_MODULE(_testbed, m) {
  using namespace testbed;
  m.doc() = "testbed: the simulation testbed for 3D object detection from Python (python/README.md)";
  py::register_exception_translator(&TranslateExceptions);
  BindModels(m);
  BindScenes(m);
  BindRendering(m);
  BindBopReader(m);
  BindBopWriter(m);
  m.def("score", &Score, py::arg("dataset"), py::arg("results"), py::arg("split") = "test",
        py::arg("detections_2d") = "", py::arg("vsd") = false, py::arg("threads") = 0,
        "SCORES.json of `testbed eval` as a dict; results: a BOP CSV path or a list of dicts "
        "(scene_id, im_id, obj_id, score, cam_from_obj 4x4 metres, optional time_s).");
}
