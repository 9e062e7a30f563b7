#pragma once
// Paper 004, section 3.2: approximate-time synchronisation of several sensor streams
// (each camera's image and, later, its point cloud from stereo matching). Arriving
// messages are held in one queue per stream; once every queue holds data, the last
// arrival is the pivot; from every other queue the message nearest in time to the pivot
// is chosen, the set is forwarded and everything up to the chosen messages is dropped.
//
//   ApproximateTimeSync sync(8);                  // 4 images + 4 clouds
//   sync.Push({stream, stamp_s, id});
//   while (auto set = sync.Pop()) Process(*set);   // one message per stream, stream order
#include <deque>
#include <optional>
#include <vector>

namespace testbed::sharework {

struct StampedMessage {
  int stream = 0;
  double stamp_s = 0;
  int id = 0;  // the caller's handle (frame index, ...)
};

class ApproximateTimeSync {
 public:
  // max_age_s: messages older than the pivot by more than this are never chosen (the set
  // waits for a newer one); <= 0: no limit.
  explicit ApproximateTimeSync(int streams, double max_age_s = 0);
  // Throws std::invalid_argument on a stream out of range.
  void Push(const StampedMessage& message);
  // The next synchronised set, or nothing while a queue is empty.
  std::optional<std::vector<StampedMessage>> Pop();
  // Largest |stamp - pivot stamp| of the sets popped so far.
  double MaxSpreadS() const { return max_spread_s_; }

 private:
  std::vector<std::deque<StampedMessage>> queues_;
  double max_age_s_ = 0;
  StampedMessage last_{};
  bool have_last_ = false;
  double max_spread_s_ = 0;
};

}  // namespace testbed::sharework
