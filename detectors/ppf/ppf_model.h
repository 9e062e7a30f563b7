#pragma once
// Point-pair features (Drost et al. 2010, "Model globally, match locally") with the
// improvements of Vidal et al. 2018 ("A method for 6D pose estimation of free-form rigid
// objects using point pair features on range data"): the own implementation behind the
// `ppf` detector. Eigen only (no PCL, no OpenCV); ICP lives in ppf_detector.cc.
//
// Model: area-weighted dense samples of the mesh with interpolated normals, then
// normal-aware voxel subsampling (Vidal: within one voxel of edge d = sampling_rel x
// diameter, points whose normals differ by more than `normal_cluster_deg` stay apart).
// Every ordered pair within the diameter (optionally not the coplanar ones) gives F = (|d|, angle(n1, d), angle(n2, d),
// angle(n1, n2)), quantised with distance step distance_rel x diameter and angle step
// 2 pi / num_angles; the table maps the key to (reference point, alpha_m).
// Match: per scene reference point (every ref_step-th sampled scene point), every scene
// point within the diameter votes for (model point, alpha) in a 2D accumulator; keys
// are spread to the neighbouring bin on the nearer side in each dimension (Vidal), and
// one (key, alpha_s bin) votes only once per reference point (Vidal's 32-bit flags).
// Voting without atan2 for the feature angles (their bins from cosines against the half-
// bin boundaries, model and scene through one quantiser), spread keys by per-dimension
// offsets, empty keys skipped before their flags, offsets and flags in one per-worker
// table, a branch-free alpha wrap and integer votes: the same poses as the plain loop
// at half the CPU time (README).
// The peak of each accumulator is a hypothesis; hypotheses are clustered greedily in
// descending votes (translation < cluster_distance_rel x diameter, rotation < cluster_
// angle_deg), a cluster keeps its best member's pose (no quaternion averaging).
// Rescore (Vidal's view-dependent re-scoring and verification): the model's camera-
// facing points at a pose, projected into the depth image; inliers lie within tau of
// the observed depth, violations in front of it by more than tau (free space seen
// through the object); score = (inliers - violations) / facing points in the image,
// optionally times the silhouette check's fraction (a depth edge around the object).
//
//   PpfModel m = TrainPpfModel(obj_id, mesh, diameter_m, options);
//   std::vector<PpfHypothesis> h = MatchPpf(m, scene_points, scene_normals, match_options);
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/camera.h"
#include "models/mesh.h"

namespace testbed {
namespace ppf {

struct PpfTrainOptions {
  double sampling_rel = 0.05;       // voxel edge / diameter (Drost: tau_d = 0.05)
  double distance_rel = 0.05;       // feature distance step / diameter (Drost: 0.05)
  int num_angles = 30;              // angle bins over 2 pi (Drost: 30, 12 deg)
  double normal_cluster_deg = 30;   // Vidal's normal-aware sampling; >= 180 disables it
  // Leave out coplanar pairs (normals within one angle bin, both perpendicular to d
  // within half a bin): on box faces they are most of the table, carry only the
  // plane's orientation and make voting seconds per object. Not in Drost or Vidal.
  bool skip_coplanar = true;
};

struct PpfEntry {
  std::int32_t ref = 0;  // model reference point index
  float alpha = 0;       // radians, model half-plane angle of the pair
};

struct PpfModel {
  int obj_id = 0;
  double diameter_m = 0;
  PpfTrainOptions options;
  std::vector<Eigen::Vector3f> points, normals;  // object frame, normals outwards
  std::vector<std::uint32_t> key_offsets;        // NumKeys() + 1 (CSR over keys)
  std::vector<PpfEntry> entries;                 // pairs, grouped by key
  double SamplingM() const { return options.sampling_rel * diameter_m; }
  double DistanceStepM() const { return options.distance_rel * diameter_m; }
  int DistanceBins() const;
  int AngleBins() const;  // bins of a feature angle in [0, pi]
  std::size_t NumKeys() const;
};

// Normal-aware voxel subsampling (Vidal): order of the output is a pure function of the
// input. `normals` unit; clusters average positions and normals.
void NormalAwareSample(const std::vector<Eigen::Vector3f>& points, const std::vector<Eigen::Vector3f>& normals,
                       double voxel_m, double normal_cluster_deg, std::vector<Eigen::Vector3f>* out_points,
                       std::vector<Eigen::Vector3f>* out_normals);

// Dense area-weighted samples of `mesh` (about one per spacing_m^2), deterministic.
void SampleMeshSurface(const Mesh& mesh, double spacing_m, std::vector<Eigen::Vector3f>* points,
                       std::vector<Eigen::Vector3f>* normals);

PpfModel TrainPpfModel(int obj_id, const Mesh& mesh, double diameter_m, const PpfTrainOptions& options);

// Binary cache file; Load returns false on a missing, truncated or foreign file.
void SavePpfModel(const PpfModel& model, const std::filesystem::path& file);
bool LoadPpfModel(const std::filesystem::path& file, PpfModel* model);

struct PpfMatchOptions {
  int ref_step = 5;                   // every k-th scene point is a reference (Drost: 1/5)
  bool spread = true;                 // Vidal's neighbour spreading of the keys
  // A key with more entries votes with every k-th (k = ceil(entries / cap), offset
  // rotating with the scene pair), each vote weighted k: an unbiased thinning of the
  // planar-surface keys that dominate the cost. 0: all entries (Drost). Not in the papers.
  int max_key_entries = 256;
  double cluster_distance_rel = 0.1;  // pose clustering, x diameter (Drost: 1/10)
  double cluster_angle_deg = 12;      // pose clustering (Drost: the angle step)
  int max_clusters = 20;              // clusters returned, best first
  int threads = 1;
};

struct PpfHypothesis {
  Eigen::Isometry3d cam_from_obj = Eigen::Isometry3d::Identity();
  double votes = 0;  // cluster: sum of its members' peak votes
  int members = 0;
};

struct PpfMatchStats {
  double reference_points = 0, votes = 0, hypotheses = 0, clusters = 0;
  double time_vote_s = 0, time_cluster_s = 0;
};

// `points`, `normals`: the scene sampled at the model's SamplingM(), camera frame,
// normals towards the camera. Best cluster first.
std::vector<PpfHypothesis> MatchPpf(const PpfModel& model, const std::vector<Eigen::Vector3f>& points,
                                    const std::vector<Eigen::Vector3f>& normals, const PpfMatchOptions& options,
                                    PpfMatchStats* stats);

struct RescoreResult {
  double score = 0;  // (inliers - violations) / facing points in the image [x boundary_ok / (ok + bad)]
  int inliers = 0, violations = 0, facing = 0;
  int boundary_ok = 0, boundary_bad = 0;  // silhouette cells (boundary check only)
};

// `depth`: row-major width x height metres (0 invalid) of `intrinsics`; `normals` the
// same size (camera frame, towards the camera; NaN unknown) or empty. With normals an
// inlier's observed normal is within `max_normal_deg` of the model's. `height` (the
// same size, or empty): the pixels' world heights; pixels below min(support_m, tau / 2)
// are the support plane and give no inliers (a point matching them counts in `facing`
// only; one in front of them is still a violation): a face laid on the table anywhere
// is no evidence. (tau / 2: the top of a thin part lying flat is not the table.)
// `boundary` (not in Vidal 2018): the score is multiplied by the fraction of the
// silhouette's outside cells where the observed surface steps back by more than tau
// (occluders in front and pixels below support_m do not count): a flat face laid onto a
// larger surface fits the depth but has no depth edge around it.
RescoreResult Rescore(const PpfModel& model, const Eigen::Isometry3d& cam_from_obj, const std::vector<float>& depth,
                      const std::vector<Eigen::Vector3f>& normals, const CameraIntrinsics& intrinsics, double tau_m,
                      double max_normal_deg = 30, const std::vector<float>& height = {}, double support_m = 0,
                      bool boundary = false);

// The model's points whose normals face a camera at `cam_from_obj` (camera frame, with
// their normals), e.g. for ICP.
void FacingPoints(const PpfModel& model, const Eigen::Isometry3d& cam_from_obj, std::vector<Eigen::Vector3f>* points,
                  std::vector<Eigen::Vector3f>* normals);

double RotationAngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

}  // namespace ppf
}  // namespace testbed
