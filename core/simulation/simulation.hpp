// Simulation: the physics a scene asks for, built once, stepped by the run loop. Each module
// (grains, fluid, coupling) exists only when its section is enabled; one step() advances them in
// the order of the time loop of docs/design.md. Outputs (core/output/) read it; they never step it.
// An option this build does not provide is refused at construction, never silently skipped.
#pragma once

#include "core/coupling/coupling.hpp"
#include "core/dem/dem_engine.hpp"
#include "core/fluid/fluid_solver.hpp"
#include "core/input/scene.hpp"
#include "core/input/simulation_scene.hpp"
#include "core/system/phase_timer.hpp"

#include <nlohmann/json.hpp>

#include <memory>
#include <string>

namespace barchan {

class Archive;

class Simulation {
 public:
  explicit Simulation(SimulationSetup setup);
  // The modules of `scene` (simulation_scene.hpp); throws InputError.
  explicit Simulation(const Scene& scene) : Simulation(simulation_setup_from_scene(scene)) {}

  // Advances one outer step (the fluid step in coupled scenes), charging phases to `timer`.
  void step(PhaseTimer& timer);

  bool finished() const;  // end time, max_steps, or the grains have settled
  // The time since which every grain has been slower than grains.settled_speed when that lasted
  // grains.settled_window (the run then ends early); negative otherwise.
  double settled_since() const { return settled_ ? slow_since_ : -1; }
  double time() const { return time_; }
  long long steps() const { return steps_; }
  double end_time() const { return timing_.end_time; }
  double last_dt() const { return last_dt_; }  // the step just taken

  long long particle_steps() const { return particle_steps_; }  // grains x DEM steps so far
  long long cell_steps() const { return cell_steps_; }          // fluid cells x fluid steps so far
  // summary.json "results": each module's report, and "modules" (the outputs add their parts).
  nlohmann::ordered_json results() const;

  // The modules, for output: null where the scene does not enable them.
  const DemEngine* dem() const { return dem_.get(); }
  // Before a checkpoint is written: what every rank must do first (collective; the DEM's gather
  // when it is decomposed).
  void gather_for_checkpoint() {
    if (dem_) dem_->gather_for_checkpoint();
    if (coupling_) coupling_->gather_for_checkpoint();  // moves sums into the fluid's slabs
    if (fluid_) fluid_->gather_for_checkpoint();
  }
  const FluidSolver* fluid() const { return fluid_.get(); }
  const Coupling* coupling() const { return coupling_.get(); }

  // Checkpoint (archive.hpp): the loop's time, step and counters and every module's state.
  // Loaded into a Simulation built from the same scene, it continues bit for bit; loading throws
  // InputError when the checkpoint's modules or shapes are not this scene's.
  void serialize(Archive& a);

 private:
  double next_dt() const;            // the step to take now (adaptive with the fluid)
  std::string module_names() const;  // "grains,fluid,coupling", those built
  void update_settled();

  RunTiming timing_;
  std::unique_ptr<DemEngine> dem_;  // the grains, when [grains] is enabled
  int dem_substeps_ = 0;
  std::unique_ptr<FluidSolver> fluid_;  // the water, when [fluid] is enabled
  std::unique_ptr<Coupling> coupling_;  // the momentum exchange, when [coupling] is enabled
  long long cell_steps_ = 0;
  long long particle_steps_ = 0;
  double time_ = 0;
  double last_dt_ = 0;
  long long steps_ = 0;
  double slow_since_ = -1;  // every grain slower than timing_.settled_speed since then (-1: not)
  bool settled_ = false;
};

}  // namespace barchan
