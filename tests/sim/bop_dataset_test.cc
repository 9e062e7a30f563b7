// BOP writer / reader: round trips of rendered and hand-built frames, COCO RLE, the
// partial-folder protocol, determinism and strict error messages.
#include "sim/bop_dataset.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "core/random.h"
#include "models/image_decode.h"
#include "sim/png_encode.h"
#include "sim/renderer.h"
#include "tests/test_util.h"

namespace testbed {
namespace {
namespace fs = std::filesystem;
using testbed::test::ReadFile;
fs::path TempDir(const std::string& name) { return testbed::test::TempDir(name, /*create=*/false); }

void WriteFile(const fs::path& p, const std::string& s) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f << s;
}

Mesh Box(const Eigen::Vector3f& size, const Eigen::Vector3f& color) {
  Mesh m;
  const Eigen::Vector3f h = size / 2;
  for (int axis = 0; axis < 3; ++axis) {
    for (int sign = -1; sign <= 1; sign += 2) {
      Eigen::Vector3f n = Eigen::Vector3f::Zero();
      n[axis] = static_cast<float>(sign);
      Eigen::Vector3f u = Eigen::Vector3f::Zero(), v = Eigen::Vector3f::Zero();
      u[(axis + 1) % 3] = 1;
      v[(axis + 2) % 3] = 1;
      if (u.cross(v).dot(n) < 0) std::swap(u, v);
      const int base = static_cast<int>(m.positions.size());
      const float cs[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
      for (const auto& c : cs) {
        m.positions.push_back(n.cwiseProduct(h) + c[0] * u.cwiseProduct(h) +
                              c[1] * v.cwiseProduct(h));
        m.normals.push_back(n);
      }
      m.triangles.emplace_back(base, base + 1, base + 2);
      m.triangles.emplace_back(base, base + 2, base + 3);
    }
  }
  Material mat;
  mat.base_color = color;
  m.materials.push_back(mat);
  return m;
}

ModelLibrary TestLibrary() {
  ModelLibrary lib;
  const struct {
    int id;
    const char* name;
    Eigen::Vector3f size;
  } boxes[] = {{1, "cube", {0.1f, 0.1f, 0.1f}},
               {2, "slab", {0.2f, 0.12f, 0.03f}},
               {5, "tall", {0.05f, 0.06f, 0.2f}}};
  for (const auto& b : boxes) {
    Model m;
    m.id = b.id;
    m.name = b.name;
    m.category = "box";
    m.source = "test";
    m.mesh = Box(b.size, {0.6f, 0.5f, 0.4f});
    if (b.id == 1) {  // a symmetry to round-trip
      Eigen::Isometry3d s = Eigen::Isometry3d::Identity();
      s.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      s.translation() = Eigen::Vector3d(0.001, 0, 0);
      m.info.symmetries_discrete.push_back(s);
      ContinuousSymmetry c;
      c.axis = Eigen::Vector3d(0, 0, 1);
      c.offset = Eigen::Vector3d(0, 0, 0.002);
      m.info.symmetries_continuous.push_back(c);
    }
    lib.Add(std::move(m));
  }
  return lib;
}

Scene TestScene(std::uint64_t seed) {
  RandomStream rng(seed);
  Scene scene;
  scene.support.texture = "plain";
  for (int k = 0; k < 6; ++k) {
    ObjectInstance inst;
    inst.obj_id = k % 3 == 0 ? 1 : (k % 3 == 1 ? 2 : 5);
    inst.is_target = k != 4;  // one distractor
    inst.world_from_obj.linear() =
        Eigen::AngleAxisd(rng.Uniform(0, 2 * M_PI), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    inst.world_from_obj.translation() =
        Eigen::Vector3d(rng.Uniform(-0.2, 0.2), rng.Uniform(-0.15, 0.15), 0.1);
    scene.instances.push_back(inst);
  }
  for (int c = 0; c < 2; ++c) {
    CameraSpec cam;
    cam.name = "cam" + std::to_string(c);
    cam.intrinsics.width = 160;
    cam.intrinsics.height = 120;
    cam.intrinsics.fx = 140.5;
    cam.intrinsics.fy = 141.25;
    cam.intrinsics.cx = 79.3;
    cam.intrinsics.cy = 60.1;
    const double az = rng.Uniform(0, 2 * M_PI);
    cam.world_from_cam =
        LookAt(Eigen::Vector3d(0.7 * std::cos(az), 0.7 * std::sin(az), 0.6), {0, 0, 0.05});
    scene.cameras.push_back(cam);
  }
  return scene;
}

std::vector<Frame> RenderFrames(const ModelLibrary& lib, const Scene& scene) {
  Renderer r(lib);
  r.SetScene(scene);
  RenderOptions opt;
  opt.threads = 2;
  std::vector<Frame> frames;
  for (const CameraSpec& c : scene.cameras) frames.push_back(r.Render(c, opt));
  return frames;
}

// Writes camera, models and scene 0 of `split` with the frames; returns the targets.
std::vector<BopTarget> WriteDataset(const fs::path& root, const ModelLibrary& lib,
                                    const Scene& scene, const std::vector<Frame>& frames,
                                    BopWriterOptions opt = {}) {
  BopWriter w(root, opt);
  w.WriteCamera(scene.cameras[0].intrinsics, opt.depth_scale);
  w.WriteModels(lib, lib.Ids());
  SceneWriter sw = w.BeginScene("test", 3);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    sw.AddFrame(static_cast<int>(i), frames[i], scene);
  }
  std::vector<BopTarget> t = sw.Finish();
  w.WriteTargets(t);
  return t;
}

TEST(BopDataset, RoundTripOfRenderedFrames) {
  const ModelLibrary lib = TestLibrary();
  const Scene scene = TestScene(1);
  const std::vector<Frame> frames = RenderFrames(lib, scene);
  const fs::path root = TempDir("roundtrip");
  const std::vector<BopTarget> targets = WriteDataset(root, lib, scene, frames);

  BopReader reader(root);
  const BopCamera cam = reader.Camera();
  EXPECT_EQ(cam.intrinsics.width, 160);
  EXPECT_EQ(cam.intrinsics.fx, 140.5);
  EXPECT_EQ(cam.intrinsics.cy, 60.1);
  EXPECT_EQ(cam.depth_scale, 0.1);

  const std::map<int, ModelInfo> info = reader.ModelsInfo();
  ASSERT_EQ(info.size(), 3u);
  for (const auto& [id, mi] : info) {
    const ModelInfo& want = lib.Get(id)->info;
    EXPECT_NEAR(mi.diameter, want.diameter, 1e-12);
    EXPECT_LT((mi.min - want.min).norm(), 1e-12);
    EXPECT_LT((mi.size - want.size).norm(), 1e-12);
    ASSERT_EQ(mi.symmetries_discrete.size(), want.symmetries_discrete.size());
    for (std::size_t s = 0; s < mi.symmetries_discrete.size(); ++s) {
      EXPECT_LT((mi.symmetries_discrete[s].matrix() - want.symmetries_discrete[s].matrix())
                    .cwiseAbs()
                    .maxCoeff(),
                1e-12);
    }
    ASSERT_EQ(mi.symmetries_continuous.size(), want.symmetries_continuous.size());
    for (std::size_t s = 0; s < mi.symmetries_continuous.size(); ++s) {
      EXPECT_LT((mi.symmetries_continuous[s].offset - want.symmetries_continuous[s].offset).norm(),
                1e-12);
    }
    EXPECT_TRUE(fs::exists(reader.ModelPath(id))) << reader.ModelPath(id);
  }

  EXPECT_EQ(reader.Splits(), std::vector<std::string>{"test"});
  EXPECT_EQ(reader.Scenes("test"), std::vector<int>{3});
  const BopScene s = reader.LoadScene("test", 3);
  ASSERT_EQ(s.ImIds(), (std::vector<int>{0, 1}));
  int visible_instances = 0;
  for (int im_id : s.ImIds()) {
    const Frame& f = frames[im_id];
    const BopImage& im = s.images.at(im_id);
    EXPECT_LT((im.K - f.image.intrinsics.K()).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_EQ(im.depth_scale, 0.1);
    ASSERT_TRUE(im.has_world_from_cam);
    EXPECT_LT((im.world_from_cam.matrix() - f.image.world_from_cam.matrix()).cwiseAbs().maxCoeff(),
              1e-9);
    ASSERT_EQ(im.gts.size(), scene.instances.size());
    for (std::size_t k = 0; k < im.gts.size(); ++k) {
      const BopGt& g = im.gts[k];
      const InstanceGt& want = f.gt.instances[k];
      EXPECT_EQ(g.obj_id, want.obj_id);
      EXPECT_LT((g.cam_from_obj.linear() - want.cam_from_obj.linear()).cwiseAbs().maxCoeff(), 1e-6);
      EXPECT_LT((g.cam_from_obj.translation() - want.cam_from_obj.translation()).norm(), 1e-6);
      ASSERT_TRUE(g.has_info);
      EXPECT_EQ(g.px_count_all, want.px_count_all);
      EXPECT_EQ(g.px_count_valid, want.px_count_valid);
      EXPECT_EQ(g.px_count_visib, want.px_count_visib);
      EXPECT_EQ(g.visib_fract, want.visib_fract);
      EXPECT_EQ(g.bbox_obj, want.bbox_obj);
      EXPECT_EQ(g.bbox_visib, want.bbox_visib);
      if (want.px_count_visib > 0) ++visible_instances;
      const cv::Mat m = reader.LoadMask(s, im_id, static_cast<int>(k));
      const cv::Mat mv = reader.LoadMaskVisib(s, im_id, static_cast<int>(k));
      ASSERT_EQ(m.type(), CV_8U);
      EXPECT_EQ(cv::norm(m, want.mask, cv::NORM_INF), 0.0);
      EXPECT_EQ(cv::norm(mv, want.mask_visib, cv::NORM_INF), 0.0);
      // Masks are 0/255 only.
      EXPECT_EQ(cv::countNonZero(mv) , cv::countNonZero(mv == 255));
    }
    const cv::Mat depth = reader.LoadDepth(s, im_id);
    ASSERT_EQ(depth.type(), CV_32F);
    double max_err = 0;
    for (int y = 0; y < depth.rows; ++y) {
      for (int x = 0; x < depth.cols; ++x) {
        const float a = f.image.depth.at<float>(y, x), b = depth.at<float>(y, x);
        EXPECT_EQ(a > 0, b > 0);
        max_err = std::max(max_err, static_cast<double>(std::abs(a - b)));
      }
    }
    EXPECT_LE(max_err, 0.1e-3 * 0.5 + 1e-7);  // half a depth step (0.1 mm)
    EXPECT_GT(cv::countNonZero(depth), depth.rows * depth.cols / 2);
    const cv::Mat rgb = reader.LoadRgb(s, im_id);
    EXPECT_EQ(cv::norm(rgb, f.image.color, cv::NORM_INF), 0.0);  // PNG is lossless
  }
  EXPECT_GT(visible_instances, 6);

  // Targets: only is_target instances with visib_fract >= 0.1, counted per (image, object).
  std::map<std::pair<int, int>, int> want;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    for (std::size_t k = 0; k < scene.instances.size(); ++k) {
      const InstanceGt& g = frames[i].gt.instances[k];
      if (scene.instances[k].is_target && g.visib_fract >= 0.1) ++want[{int(i), g.obj_id}];
    }
  }
  std::vector<BopTarget> want_list;
  for (const auto& [key, n] : want) want_list.push_back({3, key.first, key.second, n});
  EXPECT_EQ(targets, want_list);
  EXPECT_EQ(reader.Targets(), want_list);
  fs::remove_all(root);
}

TEST(BopDataset, CocoAnnotationsFollowBopToolkit) {
  const ModelLibrary lib = TestLibrary();
  const Scene scene = TestScene(2);
  const std::vector<Frame> frames = RenderFrames(lib, scene);
  const fs::path root = TempDir("coco");
  WriteDataset(root, lib, scene, frames);
  BopReader reader(root);
  const BopScene s = reader.LoadScene("test", 3);
  const nlohmann::json coco = nlohmann::json::parse(ReadFile(s.dir / "scene_gt_coco.json"));
  ASSERT_EQ(coco["categories"].size(), 3u);
  EXPECT_EQ(coco["categories"][2]["id"], 5);
  ASSERT_EQ(coco["images"].size(), 2u);
  EXPECT_EQ(coco["images"][1]["id"], 1);
  EXPECT_EQ(coco["images"][1]["file_name"], "rgb/000001.png");
  EXPECT_TRUE(fs::exists(s.dir / coco["images"][1]["file_name"].get<std::string>()));
  int expected_id = 1;
  std::size_t a = 0;
  for (int im_id : s.ImIds()) {
    const Frame& f = frames[im_id];
    for (std::size_t k = 0; k < f.gt.instances.size(); ++k) {
      const InstanceGt& g = f.gt.instances[k];
      if (g.px_count_visib == 0) continue;  // no annotation, id not consumed
      ASSERT_LT(a, coco["annotations"].size());
      const nlohmann::json& ann = coco["annotations"][a++];
      EXPECT_EQ(ann["id"], expected_id++);
      EXPECT_EQ(ann["image_id"], im_id);
      EXPECT_EQ(ann["category_id"], g.obj_id);
      EXPECT_EQ(ann["iscrowd"], 0);
      EXPECT_EQ(ann["ignore"], g.visib_fract < 0.1);
      EXPECT_EQ(ann["area"], g.px_count_visib);
      CocoRle rle;
      rle.counts = ann["segmentation"]["counts"].get<std::vector<int>>();
      rle.height = ann["segmentation"]["size"][0];
      rle.width = ann["segmentation"]["size"][1];
      EXPECT_EQ(rle.height, 120);
      EXPECT_EQ(rle.width, 160);
      const cv::Mat decoded = DecodeRle(rle);
      EXPECT_EQ(cv::norm(decoded, g.mask_visib, cv::NORM_INF), 0.0) << "gt " << k;
      // Amodal box of the in-image mask, +1 in w / h (pycoco_utils.bbox_from_binary_mask);
      // equal to bbox_obj + 1 when the object is not truncated by the image border.
      const cv::Rect r = cv::boundingRect(g.mask);
      EXPECT_EQ(ann["bbox"], nlohmann::json({r.x, r.y, r.width, r.height}));
      if (g.px_count_valid == g.px_count_all && g.bbox_obj[0] >= 0) {
        EXPECT_EQ(ann["bbox"][2], g.bbox_obj[2] + 1);
        EXPECT_EQ(ann["bbox"][3], g.bbox_obj[3] + 1);
      }
    }
  }
  EXPECT_EQ(a, coco["annotations"].size());
  EXPECT_GT(a, 4u);
  fs::remove_all(root);
}

TEST(BopDataset, RleMatchesPycocoUtilsConvention) {
  // Column-major runs starting with zeros.
  cv::Mat m = (cv::Mat_<std::uint8_t>(2, 3) << 255, 0, 0,  //
                                                255, 0, 255);
  CocoRle r = EncodeRle(m);
  EXPECT_EQ(r.height, 2);
  EXPECT_EQ(r.width, 3);
  // Column-major: 1 1 | 0 0 | 0 1  -> 0 zeros, 2 ones, 3 zeros, 1 one.
  EXPECT_EQ(r.counts, (std::vector<int>{0, 2, 3, 1}));
  cv::Mat z = cv::Mat::zeros(4, 5, CV_8U);
  EXPECT_EQ(EncodeRle(z).counts, std::vector<int>{20});
  // Property: decode(encode(m)) == m over random masks.
  RandomStream rng(3);
  for (int t = 0; t < 50; ++t) {
    cv::Mat mask(rng.UniformInt(1, 30), rng.UniformInt(1, 30), CV_8U);
    const double p = rng.Uniform();
    for (int y = 0; y < mask.rows; ++y)
      for (int x = 0; x < mask.cols; ++x) mask.at<std::uint8_t>(y, x) = rng.Uniform() < p ? 255 : 0;
    const CocoRle e = EncodeRle(mask);
    long long sum = 0;
    for (int c : e.counts) sum += c;
    EXPECT_EQ(sum, static_cast<long long>(mask.total()));
    EXPECT_EQ(cv::norm(DecodeRle(e), mask, cv::NORM_INF), 0.0);
  }
  CocoRle bad{{3, 4}, 2, 2};
  EXPECT_THROW(DecodeRle(bad), std::invalid_argument);
}

// The word-at-a-time run search equals a pixel-by-pixel column-major scan, for any
// non-zero values, widths that are not multiples of 8 and runs crossing columns.
TEST(BopDataset, RleEqualsPixelByPixelScan) {
  const auto reference = [](const cv::Mat& m) {
    std::vector<int> counts;
    bool last = false;
    int run = 0;
    for (int x = 0; x < m.cols; ++x) {
      for (int y = 0; y < m.rows; ++y) {
        const bool v = m.at<std::uint8_t>(y, x) != 0;
        if (v != last) {
          counts.push_back(run);
          run = 0;
          last = v;
        }
        ++run;
      }
    }
    counts.push_back(run);
    return counts;
  };
  RandomStream rng(17);
  for (int t = 0; t < 40; ++t) {
    const int w = rng.UniformInt(1, 200), h = rng.UniformInt(1, 150);
    cv::Mat m = cv::Mat::zeros(h, w, CV_8U);
    if (t % 4 == 1) m.setTo(cv::Scalar(7));  // all set: counts {0, w * h}
    for (int k = 0; k < rng.UniformInt(0, 4); ++k) {
      const cv::Point c(rng.UniformInt(0, w - 1), rng.UniformInt(0, h - 1));
      cv::circle(m, c, rng.UniformInt(0, 40), cv::Scalar(rng.UniformInt(0, 255)), cv::FILLED);
    }
    if (t % 5 == 2) {  // isolated pixels
      for (int k = 0; k < 30; ++k) m.at<std::uint8_t>(rng.UniformInt(0, h - 1), rng.UniformInt(0, w - 1)) = 1;
    }
    const cv::Mat roi = t % 3 == 0 && w > 2 ? m.colRange(1, w - 1) : m;  // non-continuous input
    EXPECT_EQ(EncodeRle(roi).counts, reference(roi)) << w << "x" << h << " trial " << t;
  }
}

// A hand-built frame: truncated and invisible instances, far depth, a distractor.
TEST(BopDataset, HandBuiltFrameEdgeCases) {
  ModelLibrary lib = TestLibrary();
  Scene scene;
  scene.instances.resize(3);
  scene.instances[0].obj_id = 1;
  scene.instances[1].obj_id = 2;
  scene.instances[2].obj_id = 1;
  scene.instances[2].is_target = false;
  Frame f;
  CameraIntrinsics in;
  in.width = 20;
  in.height = 10;
  in.fx = in.fy = 20;
  in.cx = 9.5;
  in.cy = 4.5;
  f.image.intrinsics = in;
  f.image.world_from_cam.translation() = Eigen::Vector3d(0.1, -0.2, 0.3);
  f.image.color = cv::Mat(10, 20, CV_8UC3, cv::Scalar(10, 20, 30));
  f.image.depth = cv::Mat(10, 20, CV_32F, cv::Scalar(0.5f));
  f.image.depth.at<float>(0, 0) = 7.0f;  // beyond 6.5535 m: clamped
  f.image.depth.at<float>(0, 1) = 0.0f;  // invalid stays invalid
  f.image.depth.at<float>(0, 2) = std::numeric_limits<float>::quiet_NaN();
  f.gt.instance_ids = cv::Mat::zeros(10, 20, CV_16U);
  f.gt.instance_ids(cv::Rect(0, 0, 5, 10)).setTo(1);  // instance 0, truncated on the left
  f.gt.instance_ids(cv::Rect(12, 2, 4, 4)).setTo(3);  // distractor
  f.gt.instances.resize(3);
  for (int k = 0; k < 3; ++k) {
    InstanceGt& g = f.gt.instances[k];
    g.gt_id = k;
    g.obj_id = scene.instances[k].obj_id;
    g.cam_from_obj.translation() = Eigen::Vector3d(0.01 * k, 0.02, 0.5 + 1e-9 * k);
    g.cam_from_obj.linear() =
        Eigen::AngleAxisd(0.3 + k, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  }
  // Instance 0: 50 visible of 80 amodal (30 outside the image), box starts at x = -3.
  f.gt.instances[0].px_count_all = 80;
  f.gt.instances[0].px_count_valid = 50;
  f.gt.instances[0].px_count_visib = 50;
  f.gt.instances[0].visib_fract = 50.0 / 80.0;
  f.gt.instances[0].bbox_obj = {-3, 0, 7, 9};
  f.gt.instances[0].bbox_visib = {0, 0, 4, 9};
  // Instance 1: fully occluded (not visible): no mask pixels, no COCO annotation.
  f.gt.instances[1].px_count_all = 12;
  f.gt.instances[1].bbox_obj = {1, 1, 3, 2};
  // Masks left empty: the writer derives mask_visib from the ids (and mask = mask_visib).
  f.gt.instances[2].px_count_all = 16;
  f.gt.instances[2].px_count_valid = 16;
  f.gt.instances[2].px_count_visib = 16;
  f.gt.instances[2].visib_fract = 1.0;
  f.gt.instances[2].bbox_obj = {12, 2, 3, 3};
  f.gt.instances[2].bbox_visib = {12, 2, 3, 3};

  const fs::path root = TempDir("handbuilt");
  BopWriter w(root);
  SceneWriter sw = w.BeginScene("val", 12);
  sw.AddFrame(7, f, scene);
  EXPECT_THROW(sw.AddFrame(7, f, scene), std::invalid_argument);  // duplicate im_id
  Scene wrong = scene;
  wrong.instances[1].obj_id = 5;
  EXPECT_THROW(sw.AddFrame(8, f, wrong), std::invalid_argument);
  const std::vector<BopTarget> t = sw.Finish();
  // The distractor is visible but not a target; instance 1 is invisible.
  EXPECT_EQ(t, (std::vector<BopTarget>{{12, 7, 1, 1}}));

  BopReader r(root);
  const BopScene s = r.LoadScene("val", 12);
  const BopGt& g0 = s.images.at(7).gts[0];
  EXPECT_EQ(g0.bbox_obj, (std::array<int, 4>{-3, 0, 7, 9}));
  EXPECT_EQ(g0.visib_fract, 50.0 / 80.0);
  EXPECT_EQ(s.images.at(7).gts[1].bbox_visib, (std::array<int, 4>{-1, -1, -1, -1}));
  for (int k = 0; k < 3; ++k) {
    const Eigen::Isometry3d& want = f.gt.instances[k].cam_from_obj;
    EXPECT_LT((s.images.at(7).gts[k].cam_from_obj.matrix() - want.matrix()).cwiseAbs().maxCoeff(),
              1e-12);
  }
  const cv::Mat raw = cv::imread((s.dir / "depth" / "000007.png").string(), cv::IMREAD_ANYDEPTH);
  ASSERT_EQ(raw.type(), CV_16U);
  EXPECT_EQ(raw.at<std::uint16_t>(0, 0), 65535);
  EXPECT_EQ(raw.at<std::uint16_t>(0, 1), 0);
  EXPECT_EQ(raw.at<std::uint16_t>(0, 2), 0);
  EXPECT_EQ(raw.at<std::uint16_t>(5, 5), 5000);  // 0.5 m = 500 mm = 5000 x 0.1 mm
  EXPECT_FLOAT_EQ(r.LoadDepth(s, 7).at<float>(5, 5), 0.5f);
  EXPECT_EQ(cv::countNonZero(r.LoadMaskVisib(s, 7, 2)), 16);
  EXPECT_EQ(cv::countNonZero(r.LoadMask(s, 7, 2)), 16);
  EXPECT_EQ(cv::countNonZero(r.LoadMaskVisib(s, 7, 1)), 0);
  const nlohmann::json coco = nlohmann::json::parse(ReadFile(s.dir / "scene_gt_coco.json"));
  ASSERT_EQ(coco["annotations"].size(), 2u);  // instance 1 has no visible pixel
  EXPECT_EQ(coco["annotations"][1]["id"], 2);
  EXPECT_EQ(coco["annotations"][0]["bbox"], nlohmann::json({0, 0, 5, 10}));
  // Categories from models_info.json when present, else the ids seen: {1, 2}.
  EXPECT_EQ(coco["categories"].size(), 2u);
  // Keys are plain image ids.
  const std::string gt_text = ReadFile(s.dir / "scene_gt.json");
  EXPECT_NE(gt_text.find("\"7\": [{\"cam_R_m2c\": ["), std::string::npos) << gt_text;
  fs::remove_all(root);
}

TEST(BopDataset, UnfinishedSceneIsNeverListed) {
  const ModelLibrary lib = TestLibrary();
  const Scene scene = TestScene(4);
  const std::vector<Frame> frames = RenderFrames(lib, scene);
  const fs::path root = TempDir("partial");
  BopWriter w(root);
  fs::path partial;
  {
    SceneWriter sw = w.BeginScene("test", 0);
    sw.AddFrame(0, frames[0], scene);
    sw.AddFrame(1, frames[1], scene);
    partial = sw.PartialDir();
    // Destroyed without Finish(): a crash after writing every image.
  }
  EXPECT_TRUE(fs::exists(partial / "rgb" / "000001.png"));
  BopReader r(root);
  EXPECT_EQ(r.Splits(), std::vector<std::string>{"test"});
  EXPECT_TRUE(r.Scenes("test").empty());
  EXPECT_THROW(r.LoadScene("test", 0), std::runtime_error);

  // A finished scene is listed; finishing again replaces it (no leftovers).
  {
    SceneWriter sw = w.BeginScene("test", 0);
    sw.AddFrame(0, frames[0], scene);
    sw.AddFrame(1, frames[1], scene);
    sw.Finish();
  }
  EXPECT_EQ(r.Scenes("test"), std::vector<int>{0});
  EXPECT_FALSE(fs::exists(partial));
  {
    SceneWriter sw = w.BeginScene("test", 0);
    sw.AddFrame(5, frames[1], scene);
    // Mid-rewrite, the old complete scene is still what readers see.
    EXPECT_EQ(r.LoadScene("test", 0).ImIds(), (std::vector<int>{0, 1}));
    sw.Finish();
  }
  EXPECT_EQ(r.LoadScene("test", 0).ImIds(), std::vector<int>{5});
  EXPECT_FALSE(fs::exists(root / "test" / "000000" / "rgb" / "000000.png"));
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(root / "test")) names.push_back(e.path().filename());
  EXPECT_EQ(names, std::vector<std::string>{"000000"});
  fs::remove_all(root);
}

TEST(BopDataset, SameInputsGiveByteIdenticalFiles) {
  const ModelLibrary lib = TestLibrary();
  const Scene scene = TestScene(5);
  const std::vector<Frame> frames = RenderFrames(lib, scene);
  const fs::path a = TempDir("det_a") / "ds", b = TempDir("det_b") / "ds";
  WriteDataset(a, lib, scene, frames);
  WriteDataset(b, lib, scene, frames);
  int files = 0;
  for (const auto& e : fs::recursive_directory_iterator(a)) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), a);
    ASSERT_TRUE(fs::exists(b / rel)) << rel;
    EXPECT_EQ(ReadFile(e.path()), ReadFile(b / rel)) << rel;
    ++files;
  }
  EXPECT_GT(files, 20);
  fs::remove_all(a.parent_path());
  fs::remove_all(b.parent_path());
}

TEST(BopDataset, MalformedFilesNameFileFieldAndConstraint) {
  const ModelLibrary lib = TestLibrary();
  const Scene scene = TestScene(6);
  const std::vector<Frame> frames = RenderFrames(lib, scene);
  const fs::path root = TempDir("malformed");
  WriteDataset(root, lib, scene, frames);
  const fs::path dir = root / "test" / "000003";
  const fs::path gt_path = dir / "scene_gt.json";
  const std::string good = ReadFile(gt_path);
  BopReader r(root);
  ASSERT_NO_THROW(r.LoadScene("test", 3));

  const auto expect_error = [&](const fs::path& file, const std::string& text,
                                const std::vector<std::string>& parts) {
    const std::string saved = ReadFile(file);
    WriteFile(file, text);
    try {
      r.LoadScene("test", 3);
      ADD_FAILURE() << "no exception for " << text.substr(0, 200);
    } catch (const std::runtime_error& e) {
      const std::string msg = e.what();
      std::printf("error: %s\n", msg.c_str());
      EXPECT_NE(msg.find(file.string()), std::string::npos) << msg;
      for (const std::string& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << msg;
    }
    WriteFile(file, saved);
  };

  nlohmann::json j = nlohmann::json::parse(good);
  nlohmann::json bad = j;
  bad["1"][1]["cam_t_m2c"] = {1.0, 2.0};
  expect_error(gt_path, bad.dump(), {"scene_gt.json: /1/1/cam_t_m2c: must be an array of 3 numbers, got an array of 2"});
  bad = j;
  bad["0"][2].erase("obj_id");
  expect_error(gt_path, bad.dump(), {"scene_gt.json: /0/2/obj_id: required key missing"});
  bad = j;
  bad["0"][0]["obj_id"] = "one";
  expect_error(gt_path, bad.dump(), {"scene_gt.json: /0/0/obj_id: must be an integer, got a string"});
  bad = j;
  bad["1"][0]["cam_R_m2c"] = {1, 0, 0, 0, 1, 0, 0, 0, 2};
  expect_error(gt_path, bad.dump(), {"scene_gt.json: /1/0/cam_R_m2c: not a rotation matrix"});
  bad = nlohmann::json::object();
  bad["01"] = j["1"];
  expect_error(gt_path, bad.dump(), {"scene_gt.json: /01: key must be a plain non-negative integer id"});
  expect_error(gt_path, good.substr(0, good.size() / 2), {"scene_gt.json:2:", ": malformed JSON: "});

  const fs::path info_path = dir / "scene_gt_info.json";
  nlohmann::json info = nlohmann::json::parse(ReadFile(info_path));
  nlohmann::json bad_info = info;
  bad_info["0"][1]["bbox_obj"] = {1, 2, 3};
  expect_error(info_path, bad_info.dump(), {"scene_gt_info.json: /0/1/bbox_obj: must be [x, y, w, h] (4 integers), got an array of 3"});
  bad_info = info;
  bad_info["1"].erase(bad_info["1"].begin());
  expect_error(info_path, bad_info.dump(), {"scene_gt_info.json: /1: has ", " entries, scene_gt.json has "});

  const fs::path cam_path = dir / "scene_camera.json";
  nlohmann::json camj = nlohmann::json::parse(ReadFile(cam_path));
  camj["1"]["depth_scale"] = -1;
  expect_error(cam_path, camj.dump(), {"scene_camera.json: /1/depth_scale: must be > 0"});
  ASSERT_NO_THROW(r.LoadScene("test", 3));  // restored
  if (!std::getenv("BOP_TEST_KEEP")) fs::remove_all(root);
}

// Measures PNG compression levels of the writer's encoder on a rendered frame (the
// default is level 1).
TEST(BopDataset, PngCompressionLevelsTradeSizeForTime) {
  const ModelLibrary lib = TestLibrary();
  Scene scene = TestScene(7);
  scene.support.texture = "wood";
  for (CameraSpec& c : scene.cameras) {
    c.intrinsics.width = 640;
    c.intrinsics.height = 480;
    c.intrinsics.fx = c.intrinsics.fy = 570;
    c.intrinsics.cx = 319.5;
    c.intrinsics.cy = 239.5;
  }
  Renderer rr(lib);
  rr.SetScene(scene);
  const Frame f = rr.Render(scene.cameras[0], RenderOptions{});
  cv::Mat d16;
  f.image.depth.convertTo(d16, CV_16U, 10000.0);
  std::size_t prev_size = SIZE_MAX;
  for (int level : {0, 1, 3, 6, 9}) {
    std::vector<std::uint8_t> rgb, depth;
    const auto t0 = std::chrono::steady_clock::now();
    for (int rep = 0; rep < 3; ++rep) {
      rgb = EncodePng(f.image.color, {level, PngFilter::kSub, false});
      depth = EncodePng(d16, {level, PngFilter::kUp, false});
    }
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() / 3;
    std::printf("png level %d: rgb %zu B + depth %zu B, %.1f ms per frame\n", level, rgb.size(),
                depth.size(), ms);
    EXPECT_LE(rgb.size() + depth.size(), prev_size + prev_size / 20);
    prev_size = rgb.size() + depth.size();
  }
}

TEST(BopDataset, OptionsAreValidated) {
  BopWriterOptions o;
  std::string err;
  EXPECT_TRUE(o.IsValid(&err));
  o.png_compression = 12;
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_NE(err.find("png_compression"), std::string::npos);
  o = BopWriterOptions{};
  o.depth_scale = 0;
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_NE(err.find("depth_scale"), std::string::npos);
  EXPECT_THROW(BopWriter(TempDir("opts"), o), std::invalid_argument);
}

// The writer's PNGs (libdeflate / run-length, sim/png_encode.h) decode to exactly what the
// files cv::imwrite wrote before decode to: rgb, 16-bit depth, depth_exact, masks and
// depth_invalid, read back with the project's reader.
TEST(BopDataset, WrittenPngsDecodeAsImwriteFiles) {
  const ModelLibrary lib = TestLibrary();
  const Scene scene = TestScene(4);
  const std::vector<Frame> frames = RenderFrames(lib, scene);
  const fs::path root = TempDir("png_before_after");
  BopWriterOptions opt;
  BopWriter w(root, opt);
  w.WriteCamera(scene.cameras[0].intrinsics, opt.depth_scale);
  SceneWriter sw = w.BeginScene("test", 0);
  SensorFrame sf;
  sf.frame = frames[0];
  sf.depth_exact = frames[0].image.depth.clone();
  sf.frame.image.depth = frames[0].image.depth * 1.01;  // "measured": differs, so depth_exact/ is written
  sf.invalid_reason = cv::Mat(sf.frame.image.depth.size(), CV_8U);
  RandomStream rng(6);
  for (int y = 0; y < sf.invalid_reason.rows; ++y) {
    for (int x = 0; x < sf.invalid_reason.cols; ++x) {
      sf.invalid_reason.at<std::uint8_t>(y, x) = sf.frame.image.depth.at<float>(y, x) > 0 ? 0 : static_cast<std::uint8_t>(rng.UniformInt(1, 4));
    }
  }
  sw.AddSensorFrame(0, sf, scene);
  const fs::path dir = sw.PartialDir();
  // What the old writer handed cv::imwrite: depth_mm / depth_scale rounded, 0 invalid.
  const auto depth16 = [&](const cv::Mat& depth_m) {
    cv::Mat d(depth_m.size(), CV_16U);
    for (int y = 0; y < d.rows; ++y) {
      for (int x = 0; x < d.cols; ++x) {
        const float z = depth_m.at<float>(y, x);
        d.at<std::uint16_t>(y, x) = z > 0 ? static_cast<std::uint16_t>(std::min(65535.0, std::round(z * 1000.0 / opt.depth_scale))) : 0;
      }
    }
    return d;
  };
  const auto expect_same = [&](const fs::path& file, const cv::Mat& before_input) {
    std::vector<unsigned char> before;
    ASSERT_TRUE(cv::imencode(".png", before_input, before, {cv::IMWRITE_PNG_COMPRESSION, opt.png_compression}));
    const cv::Mat old_pixels = DecodeImage(before.data(), before.size(), cv::IMREAD_UNCHANGED, "before");
    const cv::Mat new_pixels = ReadImageFile(file, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(new_pixels.type(), old_pixels.type()) << file;
    ASSERT_EQ(new_pixels.size(), old_pixels.size()) << file;
    EXPECT_EQ(cv::norm(new_pixels, old_pixels, cv::NORM_INF), 0.0) << file;
  };
  expect_same(dir / "rgb" / "000000.png", sf.frame.image.color);
  expect_same(dir / "depth" / "000000.png", depth16(sf.frame.image.depth));
  expect_same(dir / "depth_exact" / "000000.png", depth16(sf.depth_exact));
  expect_same(dir / "depth_invalid" / "000000.png", sf.invalid_reason);
  int masks = 0;
  for (std::size_t k = 0; k < sf.frame.gt.instances.size(); ++k) {
    const InstanceGt& g = sf.frame.gt.instances[k];
    const std::string name = "000000_" + std::string(6 - std::to_string(k).size(), '0') + std::to_string(k) + ".png";
    expect_same(dir / "mask" / name, cv::Mat(g.mask != 0));
    expect_same(dir / "mask_visib" / name, cv::Mat(g.mask_visib != 0));
    masks += cv::countNonZero(g.mask_visib) > 0;
  }
  EXPECT_GT(masks, 2);
  sw.Finish();
  fs::remove_all(root);
}

TEST(BopDataset, JpgRgbOption) {
  const ModelLibrary lib = TestLibrary();
  const Scene scene = TestScene(8);
  const std::vector<Frame> frames = RenderFrames(lib, scene);
  const fs::path root = TempDir("jpg");
  BopWriterOptions o;
  o.rgb_jpg = true;
  WriteDataset(root, lib, scene, frames, o);
  BopReader r(root);
  const BopScene s = r.LoadScene("test", 3);
  EXPECT_TRUE(fs::exists(s.dir / "rgb" / "000000.jpg"));
  const cv::Mat rgb = r.LoadRgb(s, 0);
  ASSERT_EQ(rgb.size(), frames[0].image.color.size());
  cv::Mat diff;
  cv::absdiff(rgb, frames[0].image.color, diff);
  EXPECT_LT(cv::mean(diff)[0], 6.0);
  const nlohmann::json coco = nlohmann::json::parse(ReadFile(s.dir / "scene_gt_coco.json"));
  EXPECT_EQ(coco["images"][0]["file_name"], "rgb/000000.jpg");
  fs::remove_all(root);
}

}  // namespace
}  // namespace testbed
