// Progress of a long run: on a terminal one updating line (simulated time, steps/s, ETA) on stderr;
// otherwise a plain log line every `interval_s` of wall time.
#pragma once

#include "core/io/run_log.hpp"

#include <chrono>

namespace barchan {

class Progress {
 public:
  // A resumed run starts at (start_step, start_time): rates and the ETA count from there.
  Progress(double end_time, double interval_s, RunLog& log, long long start_step = 0,
           double start_time = 0);
  void update(long long step, double time);
  void finish();  // ends the terminal line

 private:
  std::string describe(long long step, double time, double wall_s) const;

  double end_time_;
  double interval_s_;
  long long start_step_;
  double start_time_;
  RunLog& log_;
  bool terminal_;
  bool line_pending_ = false;
  std::chrono::steady_clock::time_point start_, last_report_;
};

}  // namespace barchan
