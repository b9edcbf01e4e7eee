// Async-signal-safe recording of SIGINT/SIGTERM (see signals.hpp).
#include "core/system/signals.hpp"

#include <csignal>

namespace barchan::signals {

namespace {
volatile std::sig_atomic_t received = 0;
extern "C" void record_signal(int sig) {
  received = sig;
}
}  // namespace

void install_stop_handlers() {
  struct sigaction action {};
  action.sa_handler = record_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

int stop_signal() {
  return static_cast<int>(received);
}

}  // namespace barchan::signals
