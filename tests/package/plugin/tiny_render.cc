// A program linking testbed::sim from the installed package (tests/package/): renders scene 0
// of a preset and prints its size and the pixels that hit an object.
#include <cstdio>

#include <opencv2/core.hpp>

#include "core/random.h"
#include "scenes/generators.h"
#include "sim/renderer.h"

int main(int argc, char** argv) {
  const testbed::ScenePreset preset = testbed::FindPreset(argc > 1 ? argv[1] : "tiny_test");
  const testbed::ModelLibrary lib = testbed::ModelLibrary::Default();
  const testbed::Scene scene = testbed::GenerateScene(preset, lib, testbed::SceneSeed(1, 0));
  testbed::Renderer renderer(lib);
  renderer.SetScene(scene);
  const testbed::Frame f = renderer.Render(scene.cameras.at(0), testbed::RenderOptions{});
  std::printf("%d x %d, %d object pixels\n", f.image.depth.cols, f.image.depth.rows,
              cv::countNonZero(f.gt.instance_ids));
  return cv::countNonZero(f.gt.instance_ids) > 0 ? 0 : 1;
}
