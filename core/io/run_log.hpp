// The run's log: each line goes to stdout and to DIR/log.txt, stamped with the wall time since the
// run began. Only rank 0 writes. The progress line (progress.hpp) is separate: it never enters
// log.txt.
#pragma once

#include <chrono>
#include <fstream>
#include <string>

namespace barchan {

class RunLog {
 public:
  RunLog() = default;
  // Starts `path` afresh, or continues it with `append` (a resumed run). Throws RunError when the
  // file cannot be created.
  void open(const std::string& path, bool append = false);
  void line(const std::string& text);
  double elapsed_s() const;

 private:
  std::ofstream file_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

}  // namespace barchan
