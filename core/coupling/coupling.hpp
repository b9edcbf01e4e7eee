// Coupling: the momentum exchange between the water (FluidSolver) and the grains (DemEngine), in
// the paper's formulation (div u = 0, the grains' reaction as a momentum source) or the
// volume-averaged one (CFDEM model A: the fluid solves in the fluid fraction eps = 1 - the filtered
// solid fraction, fluid_solver.hpp, and receives the grains' drag and virtual mass only, its own
// -eps grad p and div(eps tau) standing for the rest). Per fluid step, in the order of the time
// loop of docs/design.md:
//   feed_fluid()    the forces the grains received during the last fluid step's DEM substeps,
//                   averaged over them and projected onto the faces: the fluid's momentum source;
//                   volume-averaged: the grains' solid fraction too, in the same pass;
//   (fluid step)
//   sample_fluid()  the frozen fluid at every grain: velocity, pressure gradient, viscous stress
//                   divergence and Du/Dt, and the volume fraction when the drag needs it;
//   (DEM substeps)  add_forces() each substep, the DEM's "fluid" force contribution (the
//                   pipeline appends it to the DemEngine): drag at the grain's current velocity
//                   plus the frozen part, summed per grain for the next feed_fluid().
// Projection: filter.hpp / projection.hpp; interpolation: interpolation.hpp; forces:
// fluid_forces.hpp. The forces a scene leaves off are not computed (template flags chosen once).
#pragma once

#include "core/dem/dem_engine.hpp"
#include "core/fluid/fluid_solver.hpp"
#include "core/system/phase_timer.hpp"
#include "kernels/coupling/fluid_forces.hpp"

#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <limits>
#include <vector>

namespace barchan {

class Archive;

enum class DragLaw { di_felice, schiller_naumann };

struct CouplingSettings {
  DragLaw drag = DragLaw::di_felice;
  bool voidage = true;           // Di Felice's eps^(2 - chi) with the projected volume fraction
  bool pressure_force = true;    // -V grad P (the mean driving gradient included)
  bool viscous_force = true;     // V div tau
  bool virtual_mass = true;      // C_vm rho_f V (Du_f/Dt - dv/dt), implicit
  bool buoyancy = true;          // -rho_f V g
  bool two_way = true;           // the fluid receives the grains' reaction (false: one-way)
  bool implicit_drag = false;    // the fluid's drag reaction semi-implicit (two-way only)
  bool volume_averaged = false;  // CFDEM model A (two-way: the FluidSolver must be built for it)
  double added_mass_coefficient = 0.5;  // C_vm
  double filter_half_width = 2.0;       // the filter's half width h in grain diameters
  // With explicit drag: the fluid step's cap, dt x the fluid's largest drag rate / (1 - c)
  // (stable_dt). The lagged exchange is stable below 2 (docs/numerics.md, "Stability and the
  // implicit drag").
  double drag_number = 0.5;
};

// The filter's view of a fluid grid (the v faces' control-volume edges included).
kernels::coupling::FilterGrid make_filter_grid(const FluidGrid& grid, double half_width);

class Coupling final : public GrainForceContribution {
 public:
  // Checks that the grains and the fluid share the box and that the filter fits (`dem` must
  // outlive it). Its forces reach the grains once it is appended to `dem`'s force contributions
  // (DemEngine::add_force_contribution). Throws InputError naming the setting.
  Coupling(const CouplingSettings& settings, FluidSolver& fluid, DemEngine& dem);
  ~Coupling() override { dem_.remove_force_contribution(*this); }  // no dangling entry
  Coupling(const Coupling&) = delete;
  Coupling& operator=(const Coupling&) = delete;

  void feed_fluid();                   // step 1 of the loop
  void sample_fluid(double dt_fluid);  // step 3: dt_fluid is the fluid step just taken

  // GrainForceContribution (called by the DEM)
  const char* name() const override { return "fluid"; }
  void add_forces(const DemForceState& dem) override;
  double speed_limit() const override { return largest_fluid_speed_; }
  // The fluid forces applied by the integration kernel (FluidForceOnGrain as its FinishForce).
  std::unique_ptr<GrainIntegrator> fused_integrator(const kernels::Vec3& gravity,
                                                    bool sleep) const override;
  // A removal flushes the sums first, so that the departing grains' reaction reaches the fluid.
  void before_layout_change(const kernels::dem::GrainViews& grains, LayoutChange change) override;
  // The per-grain samples and sums, which the DEM moves with the grains (to their new rank too).
  GrainColumns grain_columns() override;

  const CouplingSettings& settings() const { return settings_; }
  // Solid volume fraction at the cell centres (filled by sample_fluid when the voidage is used).
  const View3D<real>& solid_fraction() const { return solid_; }
  // The solid volume fraction of the grains where they are now (the same filter, with or without
  // the voidage), in a new field at the cell centres: what snapshots write.
  View3D<real> current_solid_fraction() const;
  // The momentum exchange of the last feed_fluid(): the mean force the grains received from the
  // fluid (N) and the force the fluid's source adds (rho_f sum of source x face volume, N); they
  // are equal and opposite to round-off.
  const std::array<double, 3>& grain_force() const { return grain_force_; }
  const std::array<double, 3>& fluid_force() const { return fluid_force_; }
  // Volume-averaged: the grains' pressure-gradient and viscous forces over the same substeps (N),
  // which the fluid carries itself and is not given (0 in the paper's formulation).
  const std::array<double, 3>& grain_unexchanged_force() const { return unexchanged_force_; }
  // Largest |grain + fluid| / |grain| over every feed so far.
  double worst_balance_error() const { return worst_balance_; }
  // With the implicit drag: the force its implicit part -B (u^{n+1} - u^n) added to the fluid in
  // the last step (N), beyond minus the grains' forces, and the largest ratio of its size to the
  // grains' force so far (0 without).
  const std::array<double, 3>& implicit_drag_force() const { return implicit_force_; }
  double worst_implicit_drag_ratio() const { return worst_implicit_ratio_; }
  // The shortest drag response time m_eff / (d|F_drag|/d|u|) seen at a sample (s): explicit drag
  // is stable while the DEM step is well below it.
  double shortest_drag_time() const { return shortest_drag_time_; }
  // The least fluid volume fraction a grain has seen at a sample (1 without the voidage function).
  double smallest_voidage() const { return smallest_voidage_; }
  // The largest fluid step the lagged exchange allows: drag_number (1 - c) / (the fluid's largest
  // drag rate; volume-averaged, divided by eps), with c the virtual mass's share
  // (sampling.hpp, DragTimeScales), at the last sample; infinite without grains, one-way or with
  // the implicit drag.
  double stable_dt() const;
  // That rate (1/s; 0 without grains) and c at the last sample.
  double fluid_drag_rate() const { return fluid_drag_rate_; }
  double added_mass_ratio() const { return added_mass_ratio_; }
  // Seconds per part: projection, interpolation, forces, balance.
  const PhaseTimer& timer() const { return timer_; }
  // summary.json's results.coupling: the settings, the exchange and its checks, and the cost
  // split of the coupled step between the DEM, the fluid and the coupling's parts.
  nlohmann::ordered_json report() const;

  // Checkpoint (archive.hpp): the per-grain sums and samples by grain id, the fields it keeps
  // between fluid steps (solid fraction, stress divergence, Du/Dt and the velocity it differences)
  // and the exchange's counters and extremes. Restore after the DemEngine's and the fluid's (it
  // takes the state of the grains the DEM holds). With a decomposed DEM, every rank first calls
  // gather_for_checkpoint(): every grain's state, and the sums the ranks hold apart, on the root.
  void serialize(Archive& a);
  // Collective when the DEM or the fluid is decomposed; a no-op otherwise. Before the fluid's own
  // gather_for_checkpoint(): the partial sums of its source go into the fluid's slabs.
  void gather_for_checkpoint();

 private:
  // Projects the per-grain sums into the fluid's fields (and the solid fraction when asked).
  void flush(const kernels::dem::GrainViews& grains, bool with_solid);
  void sample_grains(const kernels::dem::GrainViews& grains);
  void compute_stress_and_acceleration(double dt_fluid);
  // Decomposed DEM: each rank projected its own grains; summed over the ranks, every rank holds
  // the field of all of them. A no-op otherwise.
  void sum_over_ranks(const View3D<real>& field) const;
  // The grains' sums on the whole grid (source_whole_, coefficient_whole_) into the fluid's own
  // fields, summed over the ranks where the DEM is decomposed; on x slabs each rank adds its
  // planes to its slab and the whole-grid sums restart from zero.
  void give_sums_to_fluid();
  // On x slabs: the whole grid's velocity, pressure and subgrid viscosity, which the grains
  // sample, gathered from the slabs (collective), within `region` (sampled_region()). A no-op
  // otherwise (they are the fluid's own).
  void gather_fluid(const FluidSlabs::Region& region);
  // The highest grain top, the largest radius and the grains' extent along x, over every rank
  // (collective when decomposed; merge() widens one by another).
  struct GrainReach {
    double top = 0, radius = 0;
    double x_lo = std::numeric_limits<double>::infinity();
    double x_hi = -std::numeric_limits<double>::infinity();
    void merge(const GrainReach& other);
  };
  GrainReach grain_reach() const;
  GrainReach reduced(GrainReach mine) const;  // `mine` over the ranks when decomposed
  // The part of the whole grid within `above` of the grains' tops and `aside` of their x extent
  // (m), with the stencils' rows and planes to spare; every plane where that crosses the periodic
  // x seam (or no grain is left).
  FluidSlabs::Region region_near(const GrainReach& reach, double above, double aside) const;
  // What the grains' filtered fields can reach: the filter's half width around them.
  FluidSlabs::Region projected_region(const GrainReach& reach) const;
  // What the grains sample and the stress divergence reads until the next fluid step: ten
  // largest diameters around them (compute_stress_and_acceleration's rows; grains move far less
  // in one fluid step).
  FluidSlabs::Region sampled_region(const GrainReach& reach) const;

  // The per-grain state (state_'s Views), row by row with the grains' ids: what a checkpoint
  // holds.
  struct GrainStateRows {
    int width = 0;  // values per grain
    std::vector<std::int64_t> ids;
    std::vector<double> values;  // ids.size() x width
  };
  // each(label, view, kept) over state_'s Views; kept: these settings use it.
  template <class Each>
  void for_each_grain_state(Each&& each);
  void allocate_grain_state(int n);  // the Views the settings use, n rows
  int grain_state_width();           // their values per grain
  GrainStateRows grain_state_rows(const kernels::dem::GrainViews& grains);
  // state_ for `grains`' rows, each from the row of its id in `rows` (every one must be there).
  void restore_grain_state(const kernels::dem::GrainViews& grains, const GrainStateRows& rows);
  GrainStateRows all_ranks_rows(const GrainStateRows& mine) const;  // every rank's, by id
  // Decomposed DEM: what the ranks sum apart between two feeds (the source fields and the grains'
  // force sums, which a removal's flush adds to) held on the root alone, the other ranks' zeroed,
  // so that a checkpoint has all of it and the sum over ranks stays the same. sum_first false:
  // every rank holds the root's already (a loaded checkpoint). On x slabs the source fields are
  // the fluid's slabs' own (give_sums_to_fluid() at a save), and only the force sums move.
  void hold_partial_sums_on_root(bool sum_first);

  using ForceKernel = void (*)(const kernels::dem::GrainViews&,
                               const kernels::coupling::GrainFluidState&,
                               const kernels::coupling::FluidForceParameters&);

  CouplingSettings settings_;
  FluidSolver& fluid_;
  DemEngine& dem_;
  kernels::coupling::FilterGrid filter_;
  kernels::coupling::ProjectionScatters scatters_;  // kept across steps (no allocation per step)
  kernels::coupling::FluidForceParameters parameters_;
  kernels::coupling::GrainFluidState state_;
  ForceKernel force_kernel_ = nullptr;
  GrainStateRows gathered_;  // every grain's, for a decomposed checkpoint
  View3D<real> solid_;       // solid volume fraction (with the voidage)
  // The whole grid's fields the grains' forces go into and the fluid they sample: the fluid's
  // own where it is not cut into slabs, copies of the whole grid where it is.
  kernels::fluid::Velocity source_whole_, velocity_whole_;
  View3D<real> coefficient_whole_, pressure_whole_, viscosity_whole_;
  // On x slabs: the highest grain top and largest radius at the flushes since the last feed
  // (this rank's), which bound the rows the whole-grid sums hold.
  GrainReach flushed_;
  kernels::fluid::Velocity stress_;        // div(2 nu_eff S) on the faces (viscous or virtual mass)
  kernels::fluid::Velocity acceleration_;  // Du/Dt on the faces (virtual mass)
  kernels::fluid::Velocity scratch_, previous_velocity_;
  bool have_previous_velocity_ = false;
  bool solid_current_ = false;   // solid_ projected by this step's feed_fluid()
  bool feeds_fraction_ = false;  // volume-averaged and two-way: the fluid gets the solid fraction
  bool forces_fused_ = false;    // the last substep's fluid forces came from the DEM's integration
  int substeps_ = 0;             // DEM substeps since the last feed_fluid()
  int substeps_in_exchanged_ = 0;  // ... since state_.exchanged was last zeroed
  std::array<double, 3> pending_unexchanged_{0, 0, 0}, unexchanged_force_{0, 0, 0};
  std::array<double, 3> pending_grain_force_{0, 0, 0};  // sums flushed since the last feed
  std::array<double, 3> grain_force_{0, 0, 0}, fluid_force_{0, 0, 0};
  double worst_balance_ = 0;
  std::array<double, 3> implicit_force_{0, 0, 0};
  double worst_implicit_ratio_ = 0;
  double shortest_drag_time_ = 0;
  double largest_fluid_speed_ = 0;  // at the grains, at the last sampling [m/s]
  double fluid_drag_rate_ = 0;      // 1/s, at the last sample
  double added_mass_ratio_ = 0;     // c, at the last sample
  double smallest_voidage_ = 1;
  PhaseTimer timer_;
};

}  // namespace barchan
