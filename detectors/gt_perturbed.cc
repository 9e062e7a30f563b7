#include "detectors/gt_perturbed.h"

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "core/random.h"

namespace testbed {

const std::vector<ParamSpec>& GtPerturbedParamSpecs() {
  static const std::vector<ParamSpec> specs = {
      ParamSpec::Number("rot_noise_deg", 0, "rotation noise: std of each rotation-vector component, degrees", 0, 180),
      ParamSpec::Number("trans_noise_m", 0, "translation noise: std per camera axis, metres", 0, 10),
      ParamSpec::Number("miss_rate", 0, "probability that a GT instance is not reported", 0, 1),
      ParamSpec::Number("false_positives_per_image", 0, "mean number of false positives per image", 0, 1000),
      ParamSpec::Number("score_noise", 0, "std of Gaussian noise added to scores", 0, 100),
      ParamSpec::Number("min_visib_fract", 0, "report only instances at least this visible", 0, 1),
      ParamSpec::Int("seed", 0, "random seed of the perturbations", 0, 9.0e15),
  };
  return specs;
}

GtPerturbedDetector::GtPerturbedDetector(DetectorParams params,
                                         std::shared_ptr<const GroundTruthOracle> oracle)
    : params_(std::move(params)), oracle_(std::move(oracle)) {
  if (!oracle_) throw std::invalid_argument("detector 'gt-perturbed': needs a ground-truth oracle");
  object_ids_ = oracle_->ObjectIds();
}

void GtPerturbedDetector::Train(const ModelLibrary& library, const TrainingRenderer&) {
  const std::vector<int> ids = library.Ids();
  if (!ids.empty()) object_ids_ = ids;
}

std::string GtPerturbedDetector::Description() const {
  return std::string("ground truth perturbed by known noise (") + kReferenceNote +
         "): calibrates the scoring";
}

namespace {

enum Stream : std::uint64_t { kMiss = 1, kTrans, kRot, kScore, kFpCount, kFp };

Eigen::Matrix3d ExpSo3(const Eigen::Vector3d& w) {
  const double a = w.norm();
  if (a < 1e-15) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

}  // namespace

Detections GtPerturbedDetector::Detect(const Capture& capture) const {
  const auto t0 = std::chrono::steady_clock::now();
  Detections out;
  const std::vector<OracleInstance>* gts = oracle_->Find(capture.SceneId(), capture.ImId());
  if (!gts) return out;
  const SensorImage& im = capture.Image(0);
  const double rot_sigma = params_.Number("rot_noise_deg") * M_PI / 180.0;
  const double t_sigma = params_.Number("trans_noise_m");
  const double miss = params_.Number("miss_rate");
  const double fp_rate = params_.Number("false_positives_per_image");
  const double s_sigma = params_.Number("score_noise");
  const double min_visib = params_.Number("min_visib_fract");
  const auto seed = static_cast<std::uint64_t>(params_.Int("seed"));
  const auto sc = static_cast<std::uint64_t>(capture.SceneId());
  const auto ic = static_cast<std::uint64_t>(capture.ImId());
  auto key = [&](std::uint64_t gt, std::uint64_t stream, std::uint64_t k) {
    return HashKey({seed, sc, ic, gt, stream, k});
  };
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };

  for (const OracleInstance& g : *gts) {
    if (g.visib_fract <= 0 || g.visib_fract < min_visib) continue;
    const auto gid = static_cast<std::uint64_t>(g.gt_id);
    if (miss > 0 && UniformFromKey(key(gid, kMiss, 0)) < miss) continue;
    Eigen::Vector3d nt(NormalFromKey(key(gid, kTrans, 0)), NormalFromKey(key(gid, kTrans, 1)),
                       NormalFromKey(key(gid, kTrans, 2)));
    Eigen::Vector3d nr(NormalFromKey(key(gid, kRot, 0)), NormalFromKey(key(gid, kRot, 1)),
                       NormalFromKey(key(gid, kRot, 2)));
    nt *= t_sigma;
    nr *= rot_sigma;
    Eigen::Isometry3d est = Eigen::Isometry3d::Identity();
    est.linear() = ExpSo3(nr) * g.cam_from_obj.linear();
    est.translation() = g.cam_from_obj.translation() + nt;
    Detection d;
    d.obj_id = g.obj_id;
    d.score = 0.5 + 0.5 * g.visib_fract + s_sigma * NormalFromKey(key(gid, kScore, 0));
    d.cam_from_obj = est;
    if (g.bbox_visib[2] >= 0 && g.bbox_visib[3] >= 0) {
      const Eigen::Vector3d t = g.cam_from_obj.translation();
      double du = 0, dv = 0;
      if (t.z() > 1e-6 && est.translation().z() > 1e-6) {
        const Eigen::Vector3d te = est.translation();
        du = im.intrinsics.fx * (te.x() / te.z() - t.x() / t.z());
        dv = im.intrinsics.fy * (te.y() / te.z() - t.y() / t.z());
      }
      d.box = std::array<double, 4>{g.bbox_visib[0] + du, g.bbox_visib[1] + dv,
                                    g.bbox_visib[2] + 1.0, g.bbox_visib[3] + 1.0};
    }
    d.world_position = im.world_from_cam * est.translation();
    d.sensor = im.camera;
    out.detections.push_back(std::move(d));
  }

  if (fp_rate > 0 && !object_ids_.empty()) {
    const std::uint64_t fp_key = ~0ull;  // "gt id" of the false-positive draws
    int n = static_cast<int>(std::floor(fp_rate));
    if (UniformFromKey(key(fp_key, kFpCount, 0)) < fp_rate - n) ++n;
    for (int i = 0; i < n; ++i) {
      auto u = [&](std::uint64_t k) { return UniformFromKey(key(fp_key, kFp, 16 * i + k)); };
      Detection d;
      d.obj_id = object_ids_[std::min(object_ids_.size() - 1,
                                      static_cast<std::size_t>(u(0) * object_ids_.size()))];
      const double z = 0.5 + u(1);
      const double px = u(2) * im.intrinsics.width, py = u(3) * im.intrinsics.height;
      Eigen::Isometry3d est = Eigen::Isometry3d::Identity();
      est.translation() = im.intrinsics.Unproject(Eigen::Vector2d(px, py), z);
      Eigen::Vector3d axis(u(4) - 0.5, u(5) - 0.5, u(6) - 0.5);
      if (axis.norm() < 1e-9) axis = Eigen::Vector3d::UnitZ();
      est.linear() = Eigen::AngleAxisd(2 * M_PI * u(7), axis.normalized()).toRotationMatrix();
      d.cam_from_obj = est;
      d.score = 0.5 * u(8) + s_sigma * NormalFromKey(key(fp_key, kScore, i));
      const double w = 40 + 80 * u(9), h = 40 + 80 * u(10);
      d.box = std::array<double, 4>{px - w / 2, py - h / 2, w, h};
      d.world_position = im.world_from_cam * est.translation();
      d.sensor = im.camera;
      out.detections.push_back(std::move(d));
    }
  }
  const double t = elapsed();
  for (Detection& d : out.detections) d.time_s = t;
  return out;
}

}  // namespace testbed
