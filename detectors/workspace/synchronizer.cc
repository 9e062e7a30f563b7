#include "detectors/workspace/synchronizer.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace testbed::sharework {

ApproximateTimeSync::ApproximateTimeSync(int streams, double max_age_s)
    : queues_(static_cast<std::size_t>(std::max(streams, 1))), max_age_s_(max_age_s) {}

void ApproximateTimeSync::Push(const StampedMessage& m) {
  if (m.stream < 0 || m.stream >= static_cast<int>(queues_.size()))
    throw std::invalid_argument("sync: stream " + std::to_string(m.stream) + " out of range");
  queues_[static_cast<std::size_t>(m.stream)].push_back(m);
  last_ = m;
  have_last_ = true;
}

std::optional<std::vector<StampedMessage>> ApproximateTimeSync::Pop() {
  for (const auto& q : queues_)
    if (q.empty()) return std::nullopt;
  // The pivot: the newest head-of-line candidate, i.e. the latest message among the
  // streams' oldest ones (the last arrival that completed the queues).
  std::size_t pivot_stream = 0;
  double pivot = -1e300;
  for (std::size_t s = 0; s < queues_.size(); ++s) {
    if (queues_[s].front().stamp_s > pivot) pivot = queues_[s].front().stamp_s, pivot_stream = s;
  }
  std::vector<StampedMessage> set(queues_.size());
  std::vector<std::size_t> chosen(queues_.size(), 0);
  for (std::size_t s = 0; s < queues_.size(); ++s) {
    const auto& q = queues_[s];
    std::size_t best = 0;
    for (std::size_t i = 1; i < q.size(); ++i)
      if (std::abs(q[i].stamp_s - pivot) < std::abs(q[best].stamp_s - pivot)) best = i;
    if (max_age_s_ > 0 && pivot - q[best].stamp_s > max_age_s_) {
      queues_[s].pop_front();  // too old to pair with anything newer
      return Pop();
    }
    chosen[s] = best;
    set[s] = q[best];
  }
  (void)pivot_stream;
  for (std::size_t s = 0; s < queues_.size(); ++s) {
    max_spread_s_ = std::max(max_spread_s_, std::abs(set[s].stamp_s - pivot));
    queues_[s].erase(queues_[s].begin(), queues_[s].begin() + static_cast<long>(chosen[s]) + 1);
  }
  return set;
}

}  // namespace testbed::sharework
