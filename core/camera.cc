#include "core/camera.h"

#include <cmath>
#include <sstream>

namespace testbed {

Eigen::Matrix3d CameraIntrinsics::K() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

bool CameraIntrinsics::IsValid(std::string* error) const {
  auto finite = [](double v) { return std::isfinite(v); };
  std::ostringstream os;
  if (width <= 0) {
    os << "width: must be > 0, got " << width;
  } else if (height <= 0) {
    os << "height: must be > 0, got " << height;
  } else if (!finite(fx) || fx <= 0) {
    os << "fx: must be finite and > 0, got " << fx;
  } else if (!finite(fy) || fy <= 0) {
    os << "fy: must be finite and > 0, got " << fy;
  } else if (!finite(cx)) {
    os << "cx: must be finite, got " << cx;
  } else if (!finite(cy)) {
    os << "cy: must be finite, got " << cy;
  } else {
    return true;
  }
  if (error) *error = os.str();
  return false;
}

bool operator==(const CameraIntrinsics& a, const CameraIntrinsics& b) {
  return a.width == b.width && a.height == b.height && a.fx == b.fx && a.fy == b.fy &&
         a.cx == b.cx && a.cy == b.cy;
}

}  // namespace testbed
