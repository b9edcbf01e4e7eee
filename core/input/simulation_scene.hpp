// The input side of a run: everything a scene asks of the Simulation and of the outputs, read and
// checked once here so that the classes they build take settings structs, never a Scene.
#pragma once

#include "core/analysis/dune_morphology.hpp"
#include "core/analysis/exchange_tracks.hpp"
#include "core/analysis/grain_motion.hpp"
#include "core/analysis/window_averages.hpp"
#include "core/coupling/coupling.hpp"
#include "core/dem/dem_engine.hpp"
#include "core/fluid/fluid_solver.hpp"
#include "core/input/scene.hpp"

#include <memory>
#include <optional>
#include <string>

namespace barchan {

// The loop's clock and its stop criteria ([run], grains.settled_*).
struct RunTiming {
  double end_time = 0;      // s
  double dt = 0;            // the outer step (the largest fluid step) [s]
  long long max_steps = 0;  // 0: no limit
  // Every grain slower than this for settled_window ends the run (0: off) [m/s].
  double settled_speed = 0;
  double settled_window = 0;  // s
};

// The modules a scene enables, built with their initial state: the grains (with the DEM
// substeps per outer step), the water, and the coupling's settings (the Coupling itself binds the
// two and is built by the Simulation).
struct SimulationSetup {
  RunTiming timing;
  std::unique_ptr<DemEngine> dem;
  int dem_substeps = 0;
  std::unique_ptr<FluidSolver> fluid;
  std::optional<CouplingSettings> coupling;
};

// Throws InputError naming the scene key for an inconsistent or unsupported combination.
SimulationSetup simulation_setup_from_scene(const Scene& scene);

// What the outputs of a run read from [output], [fluid] and [dunes].
struct OutputSettings {
  long long timeseries_every = 1;        // steps
  double checkpoint_every_s = 0;         // wall s (0: off)
  long long checkpoint_every_steps = 0;  // steps (0: off)
  double snapshot_every = 0;             // simulated s (0: off)
  std::string snapshot_every_origin;     // where the scene sets it (for messages)
  double progress_interval_s = 0;        // wall s
  double statistics_from = 0;            // simulated s: channel statistics sampled from then on
  long long statistics_every = 1;        // steps
  bool dunes = false;                    // [dunes] enabled
  double dunes_every = 0;                // simulated s
  bool motion = false;                   // [motion] enabled (needs [dunes])
  bool windows = false;                  // [windows] enabled (needs [motion])
};
OutputSettings output_settings_from_scene(const Scene& scene);

// The motion threshold, debounce and track cadence of [motion]: motion.speed, else motion.threshold
// times motion.friction_velocity, else times `fluid`'s friction velocity now (null: no fluid).
// Throws InputError naming the key when there is no threshold to be had.
MotionSettings motion_settings_from_scene(const Scene& scene, const FluidSolver* fluid);

// How the exchange tracks of [motion] are kept (motion.track_points, track_max).
TrackSettings track_settings_from_scene(const Scene& scene);

// The windows of [windows] and its [[window]] tables. Throws InputError naming the table when a
// window ends before it starts or overlaps the one before, or when there is none.
WindowSettings window_settings_from_scene(const Scene& scene);

// The dune map of a scene ([dunes]): cell and height in mean diameters of the free grains of
// `dem`, the DEM's box. Throws InputError when the scene has no free grains.
DuneMapSettings dune_map_settings_from_scene(const Scene& scene, const DemEngine& dem);

}  // namespace barchan
