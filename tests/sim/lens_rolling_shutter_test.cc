// Rolling shutter (sim/lens.h RenderRollingShutter): a static camera equals the global
// shutter render; a camera panning during readout shears a vertical edge by the
// expected number of pixels per row; GT stays consistent.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <opencv2/core.hpp>

#include "models/model_library.h"
#include "models/primitives.h"
#include "scenes/scene.h"
#include "sim/lens.h"
#include "sim/renderer.h"
#include "tests/sim/test_meshes.h"

namespace testbed {
namespace {

using test_meshes::MakeModel;

TEST(RollingShutter, StaticCameraEqualsGlobalShutterAndPanShears) {
  ModelLibrary lib;
  lib.Add(MakeModel(1, MakeBox(Eigen::Vector3f::Constant(0.3f))));
  Renderer r(lib);
  Scene s;
  s.support.enabled = false;
  ObjectInstance inst;
  inst.obj_id = 1;
  inst.world_from_obj.translation() = Eigen::Vector3d(0, 0, 1.5);
  s.instances.push_back(inst);
  r.SetScene(s);
  CameraSpec cam;
  const Frame g = r.Render(cam, RenderOptions{});
  RollingShutterParams p;
  const Frame rs = RenderRollingShutter(r, cam, cam, p, RenderOptions{});
  EXPECT_EQ(std::memcmp(g.image.depth.data, rs.image.depth.data, g.image.depth.total() * 4), 0);
  EXPECT_EQ(cv::countNonZero(g.gt.instances[0].mask != rs.gt.instances[0].mask), 0);
  EXPECT_EQ(g.gt.instances[0].px_count_all, rs.gt.instances[0].px_count_all);
  EXPECT_EQ(g.gt.instances[0].px_count_visib, rs.gt.instances[0].px_count_visib);
  // Pan: the camera moves +dx along x during readout, so the box's left edge moves left
  // in the image by fx dx / z * t(row).
  CameraSpec cam1 = cam;
  const double dx = 0.06;
  cam1.world_from_cam.translation().x() = dx;
  p.band_rows = 1;
  const Frame pan = RenderRollingShutter(r, cam, cam1, p, RenderOptions{});
  const double z = 1.5 - 0.15;  // front face
  for (int v : {200, 240, 280}) {
    int left = -1;
    for (int u = 0; u < 640; ++u) {
      if (pan.image.depth.at<float>(v, u) > 0) {
        left = u;
        break;
      }
    }
    const double t = (v + 0.5) / 480.0;
    const double expected = cam.intrinsics.fx * (-0.15 - t * dx) / z + cam.intrinsics.cx;
    EXPECT_NEAR(left, expected, 1.0) << "row " << v;
  }
  // Fully visible: amodal and visible counts agree up to silhouette-edge rays (the
  // global-shutter render has the same slack).
  const int slack = g.gt.instances[0].px_count_all - g.gt.instances[0].px_count_visib;
  std::printf("global slack %d, rolling slack %d\n", slack,
              pan.gt.instances[0].px_count_all - pan.gt.instances[0].px_count_visib);
  EXPECT_LE(std::abs(pan.gt.instances[0].px_count_all - pan.gt.instances[0].px_count_visib),
            2 * slack);
  EXPECT_EQ(cv::countNonZero(pan.gt.instances[0].mask != pan.gt.instances[0].mask_visib), 0);
  EXPECT_GT(pan.gt.instances[0].px_count_visib, 10000);
}

}  // namespace
}  // namespace testbed
