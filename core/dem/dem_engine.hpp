// DemEngine: the grain half of barchan. Owns the grains, the Verlet list with its contact history,
// the walls and the boundaries, and advances them in batches of DEM steps (velocity Verlet with
// Hertz-Mindlin contacts). A substep launches the integration kernel (which also sets the body
// forces) and each force contribution (grain_forces.hpp): the contacts, then those appended from
// outside (the coupling's fluid forces). The rolling-resistance model is chosen once at
// construction; the inner loops never test it. Stability guards: the time step against the
// Rayleigh time at start; the overlap, the finiteness and the Verlet list's validity of every
// substep, which the kernels record in a device status that the host reads once per batch
// (docs/numerics.md, "The DEM batch"). Optionally, grains at rest are put to sleep and cost
// nothing until something disturbs them (kernels/dem/sleep.hpp, docs/numerics.md "Sleeping
// grains"). Under MPI it may own only the grains of one sub-domain, with ghosts of its neighbours'
// (GrainDistribution::spatial; docs/numerics.md, "Spatial decomposition of the DEM").
#pragma once

#include "core/dem/contact_model.hpp"
#include "core/dem/grain_decomposition.hpp"
#include "core/dem/grain_forces.hpp"
#include "core/dem/grain_set.hpp"
#include "core/system/phase_timer.hpp"

#include <nlohmann/json.hpp>

#include <array>
#include <memory>
#include <string>
#include <vector>

namespace barchan {

class Archive;

enum class GrainBoundary { periodic, wall, open };
// Half or full Verlet list; automatic: half on host backends, full on devices.
enum class NeighbourListKind { automatic, half, full };

// How the grains are shared between MPI ranks: every rank integrating every grain (replicated, the
// default), or each owning those of its sub-domain with ghosts of its neighbours'
// (grain_decomposition.hpp; docs/numerics.md, "Spatial decomposition of the DEM").
enum class GrainDistribution { replicated, spatial };

// Sleeping grains (kernels/dem/sleep.hpp): off by default.
struct SleepSettings {
  bool enabled = false;
  double quiet_speed = 1e-4;  // |v| and |omega| r below it count as quiet [m/s]
  double quiet_time = 1e-3;   // quiet this long in a row before falling asleep [s]
  double wake_force = 0.5;    // wakes past this fraction of a frozen force plus of the weight
};

struct DemSettings {
  GrainMaterial material{5e6, 0.45, 2500};
  double restitution = 0.1;
  double friction = 0.6;
  double rolling_friction = 0;
  kernels::dem::RollingResistance rolling = kernels::dem::RollingResistance::none;
  double dt = 1e-6;                                        // [s]
  double skin = 5e-5;                                      // Verlet skin [m]
  std::array<double, 3> gravity{0, -9.81, 0};              // [m/s^2]
  std::array<double, 3> box_lo{0, 0, 0}, box_hi{1, 1, 1};  // [m]
  // Per axis: periodic, wall (planes at both ends), or open (grains leaving are removed).
  std::array<GrainBoundary, 3> boundary{GrainBoundary::open, GrainBoundary::wall,
                                        GrainBoundary::periodic};
  bool top_wall = true;  // with boundary[1] == wall: the plane at box_hi[1]
  std::vector<kernels::dem::WallPlane> extra_walls;   // further planes
  StillWaterDrag still_water = StillWaterDrag::none;  // buoyancy and drag of water at rest
  kernels::dem::StillWater water;                     // its density and viscosity
  double overlap_limit = 0.05;  // largest overlap / smaller diameter before the run stops
  double max_dt_over_rayleigh = 0.3;
  bool allow_large_dt = false;  // accept dt above max_dt_over_rayleigh x t_R
  NeighbourListKind list_kind = NeighbourListKind::automatic;
  int reorder_every = 20;      // spatial reorder every this many rebuilds (0: never)
  int initial_capacity = 12;   // neighbour slots per grain to start with (grows on demand)
  bool float_history = false;  // the pairs' springs stored in float (arithmetic in real)
  SleepSettings sleep;
  GrainDistribution distribution = GrainDistribution::replicated;
  // Spatial: new cuts at a rebuild when the most grains on a rank would exceed the mean by this.
  double rebalance_imbalance = 1.1;
};

class DemEngine {
 public:
  // Throws InputError when the settings are inconsistent (dt guard, box too small, ...).
  DemEngine(const DemSettings& settings, const HostGrains& grains);

  void step() { advance(1); }  // one DEM step of settings.dt
  // `substeps` DEM steps: one batch when the Verlet list is sure to last them (the status read once
  // at its end), else several. A guard's fault stops it with RunError naming the step and grain.
  void advance(int substeps);
  // Appends a force contribution from outside the DEM (the coupling's fluid forces) after the
  // DEM's own, from the next force evaluation on; the first one that offers a fused integrator is
  // applied by the integration kernel (GrainForceContribution::fused_integrator). Not owned: it
  // must outlive the engine's steps.
  void add_force_contribution(GrainForceContribution& contribution);  // once (logic_error else)
  // Takes an appended contribution out again (its owner is going away); no-op when absent.
  void remove_force_contribution(const GrainForceContribution& contribution);
  // The contributions' names in the order every force evaluation adds them to the body forces:
  // "contacts" (grains and walls), then those appended.
  std::vector<std::string> force_contribution_names() const;
  // Translational inertia m + coefficient rho_f V for every moving grain (virtual mass integrated
  // implicitly); fixed grains stay fixed. Gravity and contacts keep the grain's own mass.
  void set_added_mass(double coefficient, double fluid_density);
  // Neighbour list now (and a reorder), history kept; decomposed, collective (grains move first).
  void rebuild(bool reorder);

  // Checkpoint (archive.hpp): every piece of state a step reads, saved whole: the grains in
  // their current order, the Verlet list and the positions it was built from, the contact and wall
  // history slots, the counters. A restored engine steps bit for bit as the saved one would.
  // Decomposed, the file is that of one rank (every grain in id order, both sides of every
  // pair's springs, a rebuild due), written by the rank that calls serialize() after every rank
  // called gather_for_checkpoint(); loading on any rank count keeps each rank's own grains.
  void serialize(Archive& a);    // loading throws InputError when it does not fit
  void gather_for_checkpoint();  // collective when decomposed; a no-op otherwise

  // This rank's grains: all of them unless spatially decomposed (then the owned rows, and the
  // ghosts after them).
  const kernels::dem::GrainViews& grains() const { return grains_; }
  // Every grain (sleepers are not fixed grains there); spatially decomposed, every rank's owned
  // grains on every rank, in id order (collective).
  HostGrains host_grains() const;
  // Every grain's fields as the kernels hold them: grains() itself when replicated; decomposed,
  // every rank's owned rows gathered on every rank, in id order (collective).
  kernels::dem::GrainViews all_grains() const;
  // Over every rank's grains (collective when decomposed): their count, kinetic energy [J],
  // largest speed [m/s] and streamwise volume flux sum V v_x [m^4/s].
  long long total_grains() const;
  double kinetic_energy() const;
  double max_speed() const;
  double volume_flux_x() const;
  bool decomposed() const { return decomposed_; }
  const GrainDecomposition& decomposition() const { return decomposition_; }
  double imbalance() const { return imbalance_; }  // at the last rebuild (1 when replicated)
  long long rebalances() const { return rebalances_; }
  // Rebuilds whose grains moved between neighbouring sub-domains only (point to point with the
  // neighbours), and those that sent them through every rank (new cuts, a loaded checkpoint).
  long long migrations_among_neighbours() const { return migrations_among_neighbours_; }
  long long migrations_among_all() const { return migrations_among_all_; }
  int sleeping_grains() const;  // 0 without sleeping grains
  // Per grain in host_grains()' order: 1 while asleep (all 0 without sleeping grains).
  std::vector<char> sleeping_flags() const;
  const DemSettings& settings() const { return settings_; }
  long long steps() const { return steps_; }
  long long rebuilds() const { return rebuilds_; }
  long long removed_grains() const { return removed_grains_; }
  double removed_mass() const { return removed_mass_; }
  int neighbour_capacity() const { return list_.capacity; }
  bool full_list() const { return list_.full; }
  double max_overlap_ratio() const { return last_overlap_ratio_; }
  // Time per phase of step(): integrate, boundaries, neighbours, contacts, checks.
  const PhaseTimer& timer() const { return timer_; }
  long long status_reads() const { return status_reads_; }  // host reads of the device status
  // summary.json's results.grains: counts, removals, steps, energy, rebuilds, phase seconds.
  nlohmann::ordered_json report() const;
  // Device memory held per grain: grain arrays, neighbour slots, contact and wall history [bytes].
  double bytes_per_grain() const;

  // Listed pairs (id of i, id of its partner) within reach r_i + r_j + skin, for tests: each pair
  // once (smaller id first) in a half list, in both orders in a full list.
  std::vector<std::pair<std::int64_t, std::int64_t>> listed_pairs_by_id() const;

 private:
  void compute_forces(long long step);
  void run_batch(int substeps, bool rebuild_first);
  void read_status(int slot);
  void clear_status();
  void rebuild_from(const kernels::dem::GrainSpan& span, bool reorder);
  void remove_outside_open_axes();
  void permute(const kernels::dem::IntView& order, int rows, LayoutChange change);
  GrainColumns contribution_columns();  // every contribution's grain_columns(), in order
  // Spatial decomposition: keeps only this rank's grains (at construction); at every rebuild,
  // drops the ghosts, moves grains whose owner changed (rebalancing when due) with their contact
  // and wall history, sorts the owned rows by cell on a reorder, and appends fresh ghosts
  // (collective); before every force evaluation, refreshes the ghosts' motion from their owners.
  void keep_owned_grains();
  // Every pair's springs in both grains' rows (the mirror image added where one is missing),
  // over all the rows a loaded checkpoint holds.
  void complete_both_sides();
  void swap_gathered();  // exchanges the engine's state with gathered_'s (to write it)
  void redistribute(bool reorder);
  void refresh_ghosts();
  // The span of every rank's grains (the grid of the bins must hold the ghosts too).
  kernels::dem::GrainSpan global_span(const kernels::dem::GrainSpan& mine) const;

  DemSettings settings_;
  kernels::dem::Box box_;
  kernels::dem::GrainViews grains_;
  kernels::dem::GrainViews spare_grains_;  // the target of reorders and removals, then swapped
  kernels::dem::CellBins bins_;
  double reach_ = 0;  // largest contact distance plus skin: the smallest cell
  kernels::dem::NeighbourList list_;
  // The contact history and its spare, swapped at every rebuild, in the precision of
  // settings_.float_history; the pair of the other precision stays empty.
  template <class Spring>
  struct HistoryPair {
    kernels::dem::ContactHistory<Spring> current, spare;
  };
  HistoryPair<double> history_;
  HistoryPair<float> float_history_;
  // each(pair) on the pair in use (const or not as the engine is).
  template <class Each>
  void with_history(Each&& each) {
    with_history_of(*this, each);
  }
  template <class Each>
  void with_history(Each&& each) const {
    with_history_of(*this, each);
  }
  template <class Engine, class Each>
  static void with_history_of(Engine& engine, Each& each) {
    if (engine.settings_.float_history)
      each(engine.float_history_);
    else
      each(engine.history_);
  }
  kernels::dem::WallHistory wall_history_, spare_wall_history_;
  kernels::dem::SleepState sleep_, spare_sleep_;  // with settings_.sleep.enabled
  kernels::dem::SleepRule sleep_rule_;
  kernels::dem::WallSet walls_;
  kernels::dem::Vec3View x_at_build_;
  std::unique_ptr<GrainIntegrator> integrator_;  // with the body forces
  // A contribution the integration kernel applies (GrainForceContribution::fused_integrator),
  // and that integrator, which then replaces integrator_ in the batches.
  const GrainForceContribution* fused_ = nullptr;
  std::unique_ptr<GrainIntegrator> fused_integrator_;
  const GrainIntegrator& integrator() const;                         // the one the batches use
  std::vector<std::unique_ptr<GrainForceContribution>> own_forces_;  // the DEM's own
  std::vector<GrainForceContribution*> forces_;  // what compute_forces() adds, in order
  bool any_open_ = false;
  kernels::dem::OpenAxes open_;
  kernels::dem::StatusView status_;                   // two slots, alternating by batch
  kernels::dem::StatusView::HostMirror status_host_;  // a separate copy on every backend
  long long steps_ = 0, rebuilds_ = 0, removed_grains_ = 0, batches_ = 0, status_reads_ = 0;
  double removed_mass_ = 0;
  double last_overlap_ratio_ = 0;
  // From the last status read: the largest displacement since the build and the largest speed,
  // which size the next batch; the positions' span for the next grid; a rebuild owed (removals).
  double displacement_ = 0, max_speed_ = 0;
  kernels::dem::GrainSpan span_{};
  bool pending_rebuild_ = false;
  // Spatial decomposition: the cuts; per rank r, the owned rows sent to r as its ghosts and the
  // number of ghosts received from r (appended in rank order); the imbalance at the last rebuild.
  bool decomposed_ = false;
  GrainDecomposition decomposition_;
  std::vector<std::vector<int>> ghost_rows_sent_;
  std::vector<int> ghosts_received_;
  double imbalance_ = 1;
  long long rebalances_ = 0;
  long long migrations_among_neighbours_ = 0, migrations_among_all_ = 0;
  // What gather_for_checkpoint() collected: the state of one rank holding every grain.
  struct GatheredState;
  std::shared_ptr<GatheredState> gathered_;
  PhaseTimer timer_;
};

}  // namespace barchan
