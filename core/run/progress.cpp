// Progress reporting (see progress.hpp).
#include "core/run/progress.hpp"

#include "core/system/parallel.hpp"

#include <fmt/format.h>

#include <unistd.h>
#include <cstdio>

namespace barchan {

namespace {
constexpr double terminal_refresh_s = 0.25;

std::string clock_text(double seconds) {
  if (!(seconds >= 0) || seconds > 1e8) return "--:--:--";
  const long long s = static_cast<long long>(seconds + 0.5);
  return fmt::format("{:02d}:{:02d}:{:02d}", s / 3600, s / 60 % 60, s % 60);
}
}  // namespace

Progress::Progress(double end_time, double interval_s, RunLog& log, long long start_step,
                   double start_time)
    : end_time_(end_time),
      interval_s_(interval_s),
      start_step_(start_step),
      start_time_(start_time),
      log_(log),
      terminal_(parallel::is_root() && isatty(fileno(stderr))),
      start_(std::chrono::steady_clock::now()),
      last_report_(start_) {}

std::string Progress::describe(long long step, double time, double wall_s) const {
  const double fraction = end_time_ > 0 ? time / end_time_ : 0;
  const double done = time - start_time_;  // simulated in this process
  const double eta = done > 0 ? wall_s * (end_time_ - time) / done : -1;
  return fmt::format("t = {:.4e} / {:.4e} s ({:5.1f} %), step {}, {:.3g} steps/s, ETA {}", time,
                     end_time_, 100 * fraction, step,
                     wall_s > 0 ? (step - start_step_) / wall_s : 0.0, clock_text(eta));
}

void Progress::update(long long step, double time) {
  if (!parallel::is_root()) return;
  const auto now = std::chrono::steady_clock::now();
  const double since_report = std::chrono::duration<double>(now - last_report_).count();
  const double wall_s = std::chrono::duration<double>(now - start_).count();
  if (terminal_) {
    if (since_report < terminal_refresh_s) return;
    std::fprintf(stderr, "\r%s\033[K", describe(step, time, wall_s).c_str());
    std::fflush(stderr);
    line_pending_ = true;
  } else {
    if (since_report < interval_s_) return;
    log_.line(describe(step, time, wall_s));
  }
  last_report_ = now;
}

void Progress::finish() {
  if (line_pending_) {
    std::fputs("\n", stderr);
    line_pending_ = false;
  }
}

}  // namespace barchan
