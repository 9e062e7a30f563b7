// Photoreal figures for sim/README_photoreal.md (not part of the build; the README gives
// the command that compiles it against build/): renders a scene file's first camera in
// fast mode (with and without mip-maps) and in photoreal mode at 1, 2, 4 spp with
// denoising (median of 3 wall times, 2 threads, and the RawDepth time right after), and
// with a third argument N the PSNR of 1/2/4 spp raw and denoised against an N-spp
// reference.
//   photoreal_eval SCENE.json OUT_DIR [REFERENCE_SPP]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <algorithm>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/core.hpp>
#include "models/model_library.h"
#include "scenes/scene_io.h"
#include "sim/renderer.h"
using namespace testbed;
double Ms(std::chrono::steady_clock::time_point t0) { return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count(); }
int main(int argc, char** argv) {
  ModelLibrary lib = ModelLibrary::Default();
  Scene s = LoadScene(argv[1], lib);
  const std::string out = argv[2];
  Renderer r(lib);
  r.SetScene(s);
  const CameraSpec& cam = s.cameras[0];
  RenderOptions fast; fast.threads = 2;
  cv::imwrite(out + "/fast.png", r.Render(cam, fast).image.color);
  RenderOptions nomip = fast; nomip.mipmaps = false;
  cv::imwrite(out + "/fast_nomip.png", r.Render(cam, nomip).image.color);
  auto pr = [&](int spp, bool den, std::uint64_t seed) { RenderOptions o = fast; o.color_mode = RenderOptions::ColorMode::kPhotoreal; o.photoreal.spp = spp; o.photoreal.denoise = den; o.photoreal.seed = seed; return o; };
  for (int spp : {1, 2, 4}) {
    std::vector<double> t;
    cv::Mat img;
    for (int k = 0; k < 3; ++k) { auto t0 = std::chrono::steady_clock::now(); img = r.Render(cam, pr(spp, true, 1)).image.color; t.push_back(Ms(t0)); }
    std::sort(t.begin(), t.end());
    auto t0 = std::chrono::steady_clock::now(); r.RawDepth(cam, 2); double raw = Ms(t0);
    std::printf("spp %d denoised: median %.0f ms (raw depth %.0f ms, ratio %.1f)\n", spp, t[1], raw, t[1] / raw);
    cv::imwrite(out + "/photoreal_spp" + std::to_string(spp) + "_denoised.png", img);
  }
  if (argc > 3) {
    const cv::Mat ref = r.Render(cam, pr(std::atoi(argv[3]), false, 99)).image.color;
    cv::imwrite(out + "/photoreal_reference.png", ref);
    for (int spp : {1, 2, 4}) {
      const cv::Mat raw = r.Render(cam, pr(spp, false, 1)).image.color, den = r.Render(cam, pr(spp, true, 1)).image.color;
      if (spp == 4) cv::imwrite(out + "/photoreal_spp4_raw.png", raw);
      std::printf("spp %d: PSNR raw %.2f dB, denoised %.2f dB (vs the reference)\n", spp, cv::PSNR(raw, ref), cv::PSNR(den, ref));
    }
  }
}
