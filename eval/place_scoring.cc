#include "eval/place_scoring.h"

#include <algorithm>
#include <cmath>

#include "eval/pose_error.h"
#include "scenes/props.h"

namespace testbed {

namespace {

bool IsPlace(int obj_id) { return obj_id >= kFirstPosterPropId && obj_id < kFirstPosterPropId + kMaxPlaces; }

double MedianOf(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

PlaceImageOutcome AddPlaceImage(const BopImage& img, const std::vector<const PoseEstimate*>& estimates,
                                const PlaceOptions& o, PlaceTotals* t) {
  PlaceImageOutcome out;
  const BopGt* gt = nullptr;
  for (const BopGt& g : img.gts) {
    if (!IsPlace(g.obj_id) || (g.has_info && g.visib_fract < o.visib_min)) continue;
    if (!gt || g.px_count_visib > gt->px_count_visib) gt = &g;
  }
  const PoseEstimate* est = nullptr;
  for (const PoseEstimate* e : estimates)
    if (IsPlace(e->obj_id) && (!est || e->score > est->score)) est = e;
  if (!gt) {
    t->false_localisations += est != nullptr;
    return out;
  }
  out.has_place = true;
  PlaceGroupTotals& g = t->by_place[gt->obj_id];
  PlaceGroupTotals* const counts[] = {t, &g};
  double time_s = -1;
  for (const PoseEstimate* e : estimates) time_s = std::max(time_s, e->time_s);
  for (PlaceGroupTotals* c : counts) {
    ++c->images;
    if (time_s >= 0) {
      c->time_sum_s += time_s;
      ++c->timed;
    }
  }
  if (!est) return out;
  out.matched = true;
  for (PlaceGroupTotals* c : counts) ++c->estimated;
  if (est->obj_id != gt->obj_id) {
    ++t->wrong_place;
    return out;
  }
  const double e_t = (est->cam_from_obj.inverse().translation() - gt->cam_from_obj.inverse().translation()).norm();
  const double e_a = RotationError(est->cam_from_obj, gt->cam_from_obj) * 180 / M_PI;
  out.localised = e_t <= o.trans_m && e_a <= o.rot_deg;
  const bool precise = e_t <= o.precise_trans_m && e_a <= o.precise_rot_deg;
  for (PlaceGroupTotals* c : counts) {
    ++c->right_place;
    c->right_place_score_sum += est->score;
    c->right_place_trans_m.push_back(e_t);
    c->right_place_rot_deg.push_back(e_a);
    c->localised += out.localised;
    c->precise += precise;
  }
  return out;
}

namespace {

PlaceGroupScores GroupScores(const PlaceGroupTotals& g) {
  PlaceGroupScores r;
  r.images = g.images;
  r.estimated = g.estimated;
  r.localised = g.localised;
  r.matched_rate = double(g.estimated) / g.images;
  r.localisation_rate = double(g.localised) / g.images;
  r.precise_rate = double(g.precise) / g.images;
  if (!g.right_place_trans_m.empty()) {
    r.median_position_error_m = MedianOf(g.right_place_trans_m);
    r.median_angle_error_deg = MedianOf(g.right_place_rot_deg);
    r.mean_right_place_score = g.right_place_score_sum / g.right_place;
  }
  if (g.timed > 0) r.mean_time_s = g.time_sum_s / g.timed;
  return r;
}

}  // namespace

std::optional<PlaceScores> FinishPlaces(const PlaceTotals& t, const PlaceOptions& o) {
  if (t.images == 0) return std::nullopt;
  PlaceScores s;
  static_cast<PlaceGroupScores&>(s) = GroupScores(t);
  s.right_place = t.right_place;
  s.wrong_place = t.wrong_place;
  s.false_localisations = t.false_localisations;
  double st = 0, sa = 0;
  int n = 0;
  for (std::size_t i = 0; i < t.right_place_trans_m.size(); ++i) {
    if (t.right_place_trans_m[i] > o.trans_m || t.right_place_rot_deg[i] > o.rot_deg) continue;
    st += t.right_place_trans_m[i];
    sa += t.right_place_rot_deg[i];
    ++n;
  }
  if (n > 0) {
    s.mean_position_error_m = st / n;
    s.mean_angle_error_deg = sa / n;
  }
  for (const auto& [place, g] : t.by_place) s.by_place[place] = GroupScores(g);
  return s;
}

}  // namespace testbed
