// FluidSolver: the incompressible LES of the channel on a FluidGrid. One step() is a low-storage
// RK3 step (momentum.hpp) with a pressure projection per substep (poisson_solver.hpp,
// projection.hpp), optional implicit wall-normal diffusion (implicit_diffusion.hpp), a subgrid
// model (subgrid.hpp), the mean-flow forcing and an optional momentum source field (the grains'
// reaction, per unit mass).
//
// With settings.volume_averaged the step solves CFDEM model A's volume-averaged equations
// (Zhou et al. 2010, J. Fluid Mech. 661, 482) in a fluid volume fraction eps set by the coupling
// (set_solid_fraction): d(eps)/dt + div(eps u) = 0 and d(eps u)/dt + div(eps u u) = -eps grad p +
// div(eps tau) + eps G + source. u stays the interstitial velocity; the momentum stage advances
// eps u (momentum.hpp, implicit_diffusion.hpp: eps is frozen over the step, so eps u -> u is a
// division by the face's eps) and the projection u -= c grad phi solves
// div(eps grad phi) = (div(eps u*) + d eps/dt) / c with the weighted solver (weighted_poisson.hpp).
// d eps/dt is the change of eps since the previous step over this step's dt: the grains move
// between fluid steps, and the changes the fluid is made to absorb add up to the change of eps
// exactly, whatever the steps.
#pragma once

#include "core/fluid/fluid_grid.hpp"
#include "core/fluid/fluid_slabs.hpp"
#include "core/fluid/poisson_solver.hpp"
#include "core/fluid/weighted_poisson.hpp"
#include "core/system/phase_timer.hpp"
#include "kernels/fluid/momentum.hpp"
#include "kernels/fluid/subgrid.hpp"

#include <nlohmann/json.hpp>

#include <memory>
#include <vector>

namespace barchan {

class Archive;

// How the mean flow is driven: a bulk velocity held fixed (the mean pressure gradient follows), a
// fixed mean pressure gradient, or nothing (decaying flows, tests).
enum class FluidForcing { none, flow_rate, pressure_gradient };

struct FluidSettings {
  FluidGridSpec grid;
  int fft_threads = 0;      // threads of FFTW's transforms (0: the host execution space's)
  double viscosity = 1e-6;  // nu, m^2/s
  double density = 1000;    // rho_f, kg/m^3 (converts the kinematic pressure to Pa)
  kernels::fluid::SubgridParameters subgrid;
  FluidForcing forcing = FluidForcing::flow_rate;
  double bulk_velocity = 0.28;       // target U_b of flow_rate forcing, m/s
  double pressure_gradient = 10.24;  // -dP/dx of pressure_gradient forcing, Pa/m
  double cfl = 0.5;                  // advective limit dt max(|u|/dx + |v|/dy + |w|/dz)
  double diffusion_number = 0.5;     // viscous limit dt nu_eff (sum of 1/dx^2 over explicit axes)
  bool implicit_diffusion = true;    // wall-normal diffusion implicit (Crank-Nicolson per substep)
  int divergence_every = 10;         // steps between divergence checks (0: never)
  double divergence_limit = 1e-8;    // largest dt max|div u| accepted after the projection
  bool momentum_source = false;      // allocate and apply the source field
  bool implicit_source = false;  // and its implicit part -B (u - u_step_start) (needs the above)
  bool volume_averaged = false;  // CFDEM model A in the fluid fraction of set_solid_fraction
  double pressure_tolerance = 1e-10;  // relative residual of the weighted pressure solve
  int pressure_max_iterations = 200;  // ... and its most iterations (RunError beyond)
  // Cut the grid over the MPI ranks (fluid_slabs.hpp): x slabs where it has a plane and a z mode
  // for each, pencils past that; otherwise every rank steps the whole grid. z_ranks: the ranks
  // across z (0: chosen, slabs first).
  bool decompose = false;
  int z_ranks = 0;
};

// The weighted pressure solves of the volume-averaged form so far.
struct PressureSolveStatistics {
  long long solves = 0, iterations = 0;
  int most_iterations = 0;
  double worst_residual = 0;  // the largest final relative residual
};

class FluidSolver {
 public:
  explicit FluidSolver(const FluidSettings& settings);

  const FluidSettings& settings() const { return settings_; }
  // The whole grid, and how it is cut: the fields below are this rank's slab
  // (slabs().local()), which is the whole grid when slabs().decomposed() is false.
  const FluidGrid& grid() const { return grid_; }
  const FluidSlabs& slabs() const { return slabs_; }
  const kernels::fluid::Velocity& velocity() const { return velocity_; }
  const View3D<real>& pressure() const { return phi_; }  // kinematic pressure P/rho at cell centres
  const View3D<real>& subgrid_viscosity() const { return nu_sgs_; }
  // The momentum source per unit mass on the faces (m/s^2); only with settings.momentum_source.
  const kernels::fluid::Velocity& source() const { return source_; }
  // The coefficient B (1/s) of the implicit source -B (u - u at the step's start), at the cell
  // centres (faces take the mean of their two cells); only with settings.implicit_source. The
  // velocity at the start of the last step.
  const View3D<real>& source_coefficient() const { return source_coefficient_; }
  const kernels::fluid::Velocity& step_start_velocity() const { return step_start_; }

  // A host copy of the whole velocity field, ghosts included, on every rank (collective).
  kernels::fluid::HostVelocity host_velocity() const;
  // The same of a cell field of this solver's slab (pressure(), subgrid_viscosity(), ...).
  FluidSlabs::HostField host_field(const View3D<real>& slab) const { return slabs_.gather(slab); }
  // Sets the velocity from the interior values of host arrays of the whole grid (as
  // host_velocity() gives them, the same on every rank), fills the ghosts and projects it onto
  // the divergence-free fields (collective).
  void set_velocity(const kernels::fluid::HostVelocity& host_velocity);
  // Laminar profile of settings.bulk_velocity plus divergence-free perturbations of relative
  // amplitude `amplitude` (streamwise rolls and random noise, seeded), projected. With a floor
  // (m) the profile's bottom wall is at that height (the top of a bed) and the fluid below rests.
  void set_laminar_perturbed(double amplitude, unsigned seed, double floor = 0);

  // Volume-averaged form: the fluid volume fraction is 1 - solid (solid at the cell centres of
  // the whole grid, interior, the same on every rank), from the next step on; RunError where it is
  // not positive. Fluid fraction at the centres and on the faces, its rate d eps/dt in the last
  // step (1/s), and the pressure solves so far.
  void set_solid_fraction(const View3D<real>& solid);
  const View3D<real>& fluid_fraction() const { return fraction_; }
  const kernels::fluid::Velocity& face_fraction() const { return face_fraction_; }
  const View3D<real>& fluid_fraction_rate() const { return fraction_rate_; }
  const PressureSolveStatistics& pressure_solves() const { return pressure_solves_; }

  // The largest stable step: min of the CFL and viscous limits (and `dt_max`).
  double stable_dt(double dt_max) const;
  void step(double dt);  // one RK3 step; throws RunError when a check fails

  // Checkpoint (archive.hpp): the fields a step reads (velocity, pressure, subgrid viscosity,
  // the RK3 term of the last substep, the momentum source and its implicit part) and the scalars
  // (time, steps, mean pressure gradient, last divergence). The work arrays a step overwrites
  // before reading (increment, Poisson right-hand side, Thomas scratch) are not saved.
  // The fields are those of the whole grid, whatever the ranks: saving a decomposed solver needs
  // gather_for_checkpoint() on every rank first (collective), and then runs on one rank.
  void serialize(Archive& a);  // loading throws InputError for another grid
  void gather_for_checkpoint();

  // summary.json's results.fluid: grid, steps, bulk velocity, forcing, wall units from the
  // instantaneous friction velocity (ChannelStatistics adds the time-averaged ones), phases.
  nlohmann::ordered_json report() const;
  // The channel half height delta: the whole height under a free surface, half of it when closed.
  double half_height() const {
    return settings_.grid.top == kernels::fluid::WallType::no_slip ? 0.5 * settings_.grid.ly
                                                                   : settings_.grid.ly;
  }

  double time() const { return time_; }
  long long steps() const { return steps_; }
  double bulk_velocity() const;   // volume-averaged form: the superficial mean of eps u
  double kinetic_energy() const;  // 1/2 integral of |u|^2, m^5/s^2
  double cfl(double dt) const;    // dt max(|u|/dx + |v|/dy + |w|/dz)
  // -dP/dx of the last step, Pa/m
  double mean_pressure_gradient() const { return mean_pressure_gradient_; }
  double friction_velocity() const;  // sqrt(nu |dU/dy|) at the bottom wall, m/s
  // dt max|div u| at the last check (-1: none yet)
  double last_divergence() const { return last_divergence_; }
  // max|div u| now (volume-averaged: |div(eps u) + d eps/dt|), 1/s
  double max_divergence_now() const;
  const std::string& poisson_name() const { return poisson_name_; }
  // Seconds per part of the step: subgrid, momentum, implicit_diffusion, forcing, poisson,
  // projection.
  const PhaseTimer& timer() const { return timer_; }

 private:
  void project(double factor, double u_shift);
  // One saved field: this slab's part of the whole field in the checkpoint.
  void serialize_field(Archive& a, const std::string& name, const View3D<real>& slab);
  template <class Each>
  void each_saved_field(bool fractions, Each&& each);
  void update_subgrid_viscosity();
  template <bool ImplicitY, bool Subgrid, bool Source, bool Weighted>
  void substep(const kernels::fluid::RK3Coefficients& rk, double dt);

  FluidSettings settings_;
  FluidGrid grid_;
  FluidSlabs slabs_;
  std::unique_ptr<PoissonSolver> poisson_;
  std::string poisson_name_;
  kernels::fluid::Velocity velocity_, previous_, delta_, source_, step_start_;
  View3D<real> source_coefficient_;
  View3D<real> phi_, rhs_, nu_sgs_, scratch_;
  View1D<real> subgrid_length2_;
  // Volume-averaged form: eps at the centres (now and at the previous step) and on the faces,
  // d eps/dt, the weighted solver and the mean eps of the u faces (flow-rate forcing).
  View3D<real> fraction_, previous_fraction_, fraction_rate_;
  kernels::fluid::Velocity face_fraction_;
  std::unique_ptr<WeightedPoissonSolver> weighted_poisson_;
  bool have_previous_fraction_ = false;
  double mean_u_face_fraction_ = 1;
  PressureSolveStatistics pressure_solves_;
  double time_ = 0;
  long long steps_ = 0;
  double mean_pressure_gradient_ = 0;
  double step_shift_ = 0;  // sum of the flow-rate corrections within the current step, m/s
  double last_divergence_ = -1;
  PhaseTimer timer_;
  View3D<real> solid_slab_;  // set_solid_fraction's slab of the whole grid's solid fraction
  std::vector<FluidSlabs::HostField> gathered_;  // gather_for_checkpoint(), in serialize order
  std::size_t next_gathered_ = 0;
};

}  // namespace barchan
