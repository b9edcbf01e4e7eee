// Cadence: when a recurring output is due, the one rule every output uses. Three kinds:
//   simulated_time(every)  at t = 0, every, 2 every, ...: at the first step at or past each mark
//                          (one write when a step passes several); its next mark is saved in
//                          checkpoints, so a resumed run keeps the grid;
//   steps(every)           at steps every, 2 every, ... (never at step 0);
//   wall_time(every_s)     every_s of wall time after the last write (counted per process).
// An interval of 0 (or less) is never due.
#pragma once

#include "core/io/archive.hpp"

#include <string>

namespace barchan {

// Where the run is now, as the cadences read it.
struct RunMoment {
  double time = 0;     // simulated s
  long long step = 0;  // outer steps
  double wall_s = 0;   // wall s since this process began the run
};

class Cadence {
 public:
  enum class Kind { simulated_time, steps, wall_time };

  static Cadence simulated_time(double every) { return Cadence(Kind::simulated_time, every); }
  static Cadence steps(long long every) { return Cadence(Kind::steps, static_cast<double>(every)); }
  static Cadence wall_time(double every_s) { return Cadence(Kind::wall_time, every_s); }

  bool enabled() const { return every_ > 0; }
  bool due(const RunMoment& now) const;
  void passed(const RunMoment& now);  // written now: the next mark is the next one after now
  // The next mark of a simulated-time cadence (nothing for the others: steps are a fixed grid,
  // wall time restarts with each process).
  void serialize(Archive& a, const std::string& name);

 private:
  Cadence(Kind kind, double every) : kind_(kind), every_(every) {}

  Kind kind_;
  double every_;
  long long next_mark_ = 0;  // simulated_time: the index of the next multiple of every_ due
  double last_wall_s_ = 0;   // wall_time: when it was last written
};

}  // namespace barchan
