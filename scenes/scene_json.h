#pragma once
// PRIVATE to scenes/*.cc: the scene module's JSON forms (poses, supports, lights,
// intrinsics) on top of the core reader (core/json_reader.h).
#include <Eigen/Geometry>
#include <string>

#include "core/json_reader.h"
#include "scenes/scene.h"

namespace testbed {
namespace scenes_internal {

using testbed::Json;
using testbed::JsonCursor;
using testbed::JsonObject;
using testbed::ParseJsonText;
using testbed::PrettyDump;
using testbed::ReadableFloat;
using testbed::EscapePointerToken;

// A number with 17 significant digits (the preset reader's and generator's messages).
std::string PreciseNumberText(double v);

// Pose forms (see scene_io.h): {"R"|"rpy_deg"|"quat_wxyz", "t"}, a 16-number row-major
// matrix, and (allow_look_at) {"look_at": {"eye", "target", "up"}}.
Eigen::Isometry3d ParsePose(const JsonCursor& c, bool allow_look_at);
Json PoseToJson(const Eigen::Isometry3d& pose);

SupportPlane ParseSupport(const JsonCursor& c);
Json SupportToJson(const SupportPlane& s);
Light ParseLight(const JsonCursor& c);
Json LightToJson(const Light& l);
CameraIntrinsics ParseIntrinsics(const JsonCursor& c);
Json IntrinsicsToJson(const CameraIntrinsics& k);

}  // namespace scenes_internal
}  // namespace testbed
