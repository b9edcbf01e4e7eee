// Simulation: the pipeline a scene asks for, built once. Each physics module (grains, fluid,
// coupling) is constructed only when its section is enabled; one step() advances them in the order
// of DESIGN.md's time loop. A module this build does not provide yet is refused at construction,
// never silently skipped.
#pragma once

#include "core/phase_timer.hpp"
#include "core/scene.hpp"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace barchan {

class Simulation {
 public:
  explicit Simulation(const Scene& scene);  // throws InputError

  // Advances one outer step (the fluid step in coupled scenes), charging phases to `timer`.
  void step(PhaseTimer& timer);

  bool finished() const;
  double time() const { return time_; }
  long long steps() const { return steps_; }
  double end_time() const { return end_time_; }

  // Diagnostics for timeseries.csv: column names, and the current row (same order).
  std::vector<std::string> timeseries_columns() const;
  std::vector<double> timeseries_row() const;

  long long grain_count() const { return 0; }
  long long cell_count() const { return 0; }
  nlohmann::ordered_json results() const;  // the scene's key results for summary.json

 private:
  double end_time_;
  double dt_;
  long long max_steps_;
  double time_ = 0;
  double last_dt_ = 0;
  long long steps_ = 0;
};

}  // namespace barchan
