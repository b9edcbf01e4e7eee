// RunLog: stdout + log.txt (see run_log.hpp).
#include "core/io/run_log.hpp"

#include "base/errors.hpp"
#include "core/system/parallel.hpp"

#include <fmt/format.h>

#include <cstdio>

namespace barchan {

void RunLog::open(const std::string& path, bool append) {
  if (!parallel::is_root()) return;
  file_.open(path, std::ios::out | (append ? std::ios::app : std::ios::trunc));
  if (!file_) throw RunError(fmt::format("cannot create log file '{}'", path));
}

double RunLog::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void RunLog::line(const std::string& text) {
  if (!parallel::is_root()) return;
  const std::string stamped = fmt::format("[{:9.2f} s] {}\n", elapsed_s(), text);
  std::fputs(stamped.c_str(), stdout);
  std::fflush(stdout);
  if (file_.is_open()) {
    file_ << stamped;
    file_.flush();
    if (!file_) throw RunError("cannot write log.txt (disk full or directory removed?)");
  }
}

}  // namespace barchan
