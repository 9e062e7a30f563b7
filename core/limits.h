// Size limits on inputs, checked when a file or flag is parsed so that a small input can
// never ask for unbounded work or memory (a 1e9-frame rig, a 100000 x 100000 image).
// Each limit is far above any real use and is documented in assets/scenes/README.md and
// assets/sensors/README.md; an input beyond one is a one-line error naming the field.
#pragma once

namespace testbed::limits {

// Image width or height, pixels (16K; the largest real sensors are 8K).
constexpr int kMaxImageSide = 16384;
// Pixels of one image (width x height), e.g. 8192 x 8192.
constexpr long long kMaxImagePixels = 8192LL * 8192LL;
// Frames of one scene: rig frames, trajectory frames and keyframes, frames_per_scene.
constexpr int kMaxFramesPerScene = 10000;
// Views of one rig or training sphere: view sphere, turntable, quarter-sphere row, place.
constexpr int kMaxViews = 100000;
// Cameras of one multi-camera rig.
constexpr int kMaxCameras = 64;
// Physics settling steps per scene.
constexpr int kMaxPhysicsSteps = 1000000;
// Layout attempts per scene (occlusion targeting).
constexpr int kMaxLayoutAttempts = 10000;

// Elements (vertices, faces, ...) of one mesh file, and the length of one PLY list.
constexpr unsigned long long kMaxMeshElements = 200000000ULL;
constexpr unsigned kMaxMeshListLength = 65535;

}  // namespace testbed::limits
