// The two kinds of failure a user sees. InputError: the scene, an option or a file named by them is
// wrong; nothing has run or been written, exit code 2. RunError: the run itself failed (a stability
// guard, an unwritable disk); what was written so far is kept, exit code 1.
#pragma once

#include <stdexcept>
#include <string>

namespace barchan {

struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct RunError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

inline constexpr int exit_input_error = 2;
inline constexpr int exit_run_error = 1;

}  // namespace barchan
