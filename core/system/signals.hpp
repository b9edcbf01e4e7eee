// SIGINT/SIGTERM handling: the handler only records the signal; the time loop polls it between
// steps and ends the run cleanly (status "interrupted", exit 128 + signal).
#pragma once

namespace barchan::signals {

void install_stop_handlers();  // SIGINT and SIGTERM
int stop_signal();             // the signal received, 0 when none

}  // namespace barchan::signals
