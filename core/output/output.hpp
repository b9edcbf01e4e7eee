// Output: what a run writes besides stepping the physics (timeseries.csv, dunes.csv, snapshots,
// channel statistics, checkpoints, the final state). Each output says when it is due, writes,
// finishes at the end of the run, saves its own state into checkpoints and adds its part to
// summary.json. The run loop (run.cpp) owns the list: after every step it writes the outputs that
// are due, in the list's order, charging each to its timer phase.
#pragma once

#include "core/io/archive.hpp"
#include "core/output/cadence.hpp"

#include <nlohmann/json.hpp>

#include <string>

namespace barchan {

class RunLog;
class Simulation;

// Where a run starts, as the outputs need it to open their files.
struct OutputStart {
  std::string dir;              // the run directory
  RunLog* log = nullptr;        // the run's log.txt (lives as long as the run)
  bool resumed = false;         // from a checkpoint
  bool same_directory = false;  // resumed into the checkpoint's own directory (files continue)
  long long step = 0;           // the step it starts from
  double time = 0;              // and its simulated time
};

class Output {
 public:
  virtual ~Output() = default;
  // The PhaseTimer phase (summary.json "phases") its writes are charged to.
  virtual const char* phase() const = 0;
  // Opens its files (a resumed run in its own directory continues them). Called once, before the
  // first step, after any checkpoint was restored.
  virtual void start(const Simulation&, const OutputStart&) {}
  // Whether it writes after the step just taken (or at the start, before the first step).
  virtual bool due(const Simulation&, const RunMoment&) const { return false; }
  virtual void write(const Simulation&, const RunMoment&) {}
  // Whether it writes once more after the last step, finished or interrupted (`written_now`:
  // write() already ran at this step).
  virtual bool due_at_end(bool /*written_now*/) const { return false; }
  // The end of the run, after the last writes: flushes its files, writes its closing files.
  virtual void close(const Simulation&) {}
  // Puts what it has written so far on the disk (before a checkpoint).
  virtual void flush() {}
  // Its state in checkpoints (cadences, counters, series so far).
  virtual void serialize(Archive&) {}
  // Its part of summary.json's "results".
  virtual void report(nlohmann::ordered_json& /*results*/) const {}
};

}  // namespace barchan
