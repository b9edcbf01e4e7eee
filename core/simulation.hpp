// Simulation: the pipeline a scene asks for, built once. Each physics module (grains, fluid,
// coupling) is constructed only when its section is enabled; one step() advances them in the order
// of DESIGN.md's time loop. An option this build does not provide yet is refused at construction,
// never silently skipped.
#pragma once

#include "core/channel_statistics.hpp"
#include "core/coupling.hpp"
#include "core/dem_engine.hpp"
#include "core/dune_morphology.hpp"
#include "core/fluid_solver.hpp"
#include "core/phase_timer.hpp"
#include "core/scene.hpp"

#include <nlohmann/json.hpp>

#include <memory>
#include <string>
#include <vector>

namespace barchan {

class CheckpointWriter;
class CheckpointReader;

class Simulation {
 public:
  explicit Simulation(const Scene& scene);  // throws InputError

  // Advances one outer step (the fluid step in coupled scenes), charging phases to `timer`.
  void step(PhaseTimer& timer);

  bool finished() const;  // end time, max_steps, or the grains have settled
  // The time since which every grain has been slower than grains.settled_speed when that lasted
  // grains.settled_window (the run then ends early); negative otherwise.
  double settled_since() const { return settled_ ? slow_since_ : -1; }
  double time() const { return time_; }
  long long steps() const { return steps_; }
  double end_time() const { return end_time_; }

  // Diagnostics for timeseries.csv: column names, and the current row (same order).
  std::vector<std::string> timeseries_columns() const;
  std::vector<double> timeseries_row() const;

  long long particle_steps() const { return particle_steps_; }  // grains x DEM steps so far
  long long cell_steps() const { return cell_steps_; }  // fluid cells x fluid steps so far
  nlohmann::ordered_json results() const;  // the scene's key results for summary.json

  // The modules, for output: null where the scene does not enable them.
  const DemEngine* dem() const { return dem_.get(); }
  const FluidSolver* fluid() const { return fluid_.get(); }
  const Coupling* coupling() const { return coupling_.get(); }

  // The dunes (when [dunes] is enabled): dunes.csv rows of the dunes now when dunes.every has come
  // due since the last rows (and at the start and the end of the run), "" otherwise.
  bool tracks_dunes() const { return dunes_ != nullptr; }
  std::string dune_rows_due();

  // Checkpoint (checkpoint.hpp): the loop's time, step and counters and every module's state.
  // restore() applies one to a Simulation built from the same scene and continues bit for bit;
  // it throws InputError when the checkpoint's modules or shapes are not this scene's.
  void save(CheckpointWriter& out) const;
  void restore(CheckpointReader& in);

  // Files written at the end of a run into `dir`: grains_final.csv with grains; fluid_final.field
  // and fluid_statistics.csv (when it has samples) with the fluid.
  void write_final_state(const std::string& dir) const;

 private:
  double next_dt() const;  // the step to take now (adaptive with the fluid)
  std::string module_names() const;  // "grains,fluid,coupling", those built
  nlohmann::ordered_json coupling_results() const;

  std::unique_ptr<DemEngine> dem_;  // the grains, when [grains] is enabled
  int dem_substeps_ = 0;
  std::unique_ptr<FluidSolver> fluid_;  // the water, when [fluid] is enabled
  std::unique_ptr<ChannelStatistics> statistics_;
  std::unique_ptr<Coupling> coupling_;  // the momentum exchange, when [coupling] is enabled
  std::unique_ptr<DuneTracker> dunes_;  // the dune morphology, when [dunes] is enabled
  double dunes_every_ = 0;
  double dunes_next_ = 0;  // simulated time of the next dunes.csv rows
  std::vector<DuneMeasure> last_dunes_;
  double statistics_from_ = 0;
  long long statistics_every_ = 1;
  long long cell_steps_ = 0;
  long long particle_steps_ = 0;
  double end_time_;
  double dt_;
  long long max_steps_;
  double time_ = 0;
  double last_dt_ = 0;
  long long steps_ = 0;
  double settled_speed_ = 0, settled_window_ = 0;  // the settling criterion (speed 0: off)
  double slow_since_ = -1;                         // every grain slower since then (-1: not)
  bool settled_ = false;
};

}  // namespace barchan
