// The fluid forces on every grain in one DEM substep (docs/physics.md section 4.1):
//   F_fp = F_drag + F_pressure + F_viscous + F_virtual-mass, plus buoyancy -rho_f V g.
// The fluid is frozen over the fluid step, so everything that does not depend on the grain's own
// velocity or acceleration (the pressure-gradient and viscous forces, and the fluid-acceleration
// part of the virtual mass) is interpolated once per fluid step into `fixed`; each substep adds the
// drag at the grain's current velocity.
//
// With Di Felice's voidage function the exponent chi(Re) is evaluated once per fluid step at the
// sampled slip (sampling.hpp): it varies by at most 0.4 per decade of Re, so a slip that changes
// by a few per cent within the step moves eps^(2 - chi) by well under 1 % in a dense bed, and the
// substep saves the pow, exp and log10 that would double the kernel's cost; the other
// speed-independent parts of beta are kept per grain too (GrainFluidState::drag_root,
// drag_scale). The drag's magnitude Cd(Re) |u| u follows the current slip every substep.
//
// Virtual mass C_vm rho_f V (Du_f/Dt - dv/dt) is implicit in the grain's acceleration: the DEM
// integrates with the inverse of m + C_vm rho_f V (DemEngine::set_added_mass), the force carries
// C_vm rho_f V Du_f/Dt, and the fluid receives the full F_vm with dv/dt = (total force) / (m +
// m_a). Implicit, it is stable at any density ratio (the explicit, lagged form diverges once C_vm
// rho_f > rho_p).
//
// Buoyancy is the force of the hydrostatic pressure, which the fluid's own weight balances (the
// solver works with P minus hydrostatic), so it is not fed back to the fluid; every other force is,
// summed into `exchanged` for the substep average.
#pragma once

#include "kernels/coupling/drag_laws.hpp"
#include "kernels/coupling/projection.hpp"
#include "kernels/dem/grains.hpp"

namespace barchan::kernels::coupling {

// What the grains see of the fluid during one fluid step, one row per grain (rows follow the DEM's
// grain order; coupling.cpp refreshes them when the DEM reorders or removes grains).
struct GrainFluidState {
  dem::Vec3View u_fluid;  // fluid velocity at the grain, m/s
  dem::Vec3View fixed;    // forces independent of the grain's motion, N
  dem::RealView voidage;  // fluid volume fraction eps at the grain (with the voidage function)
  // Di Felice with its voidage function, the speed-independent parts of beta at the sampled eps
  // and slip (DiFeliceDrag::coefficient_from_parts).
  dem::RealView drag_root, drag_scale;
  // The pressure-gradient and viscous forces within `fixed` (N), kept apart only for the
  // volume-averaged form, whose fluid carries them itself (-eps grad p, div(eps tau)): they are
  // taken out of `exchanged` when it is flushed (remove_unexchanged), not in every substep.
  dem::Vec3View unexchanged;
  dem::Vec3View exchanged;  // sum over the substeps of the forces fed back to the fluid, N
  dem::RealView drag_coefficient_sum;  // sum over the substeps of beta (F_drag = beta slip), kg/s
};

struct FluidForceParameters {
  real density = 1000;    // rho_f, kg/m^3
  real viscosity = 1e-6;  // nu, m^2/s
  real added_mass = 0;    // C_vm (used when VirtualMass)
  Vec3 gravity{0, -9.81, 0};
};

// The fluid force on one grain in one substep, given the grain's force so far, which must already
// hold every other force (gravity, contacts, walls): the virtual mass needs the total. It returns
// the new total and adds what the fluid receives to `exchanged`; ImplicitDrag: also sums the
// grain's drag coefficient for the fluid's semi-implicit drag. Applied either by its own kernel
// (add_fluid_forces) or by the DEM's integration kernel as the first thing of a step's finish
// (kernels/dem/integrate.hpp, FinishForce), which saves a launch per substep.
template <class DragLaw, bool Voidage, bool VirtualMass, bool Buoyancy, bool ImplicitDrag>
struct FluidForceOnGrain {
  dem::RealView radius, inv_mass;
  GrainFluidState state;
  FluidForceParameters fp;

  static constexpr bool applies = true;  // FinishForce: a force to add

  FluidForceOnGrain(const dem::GrainViews& grains, const GrainFluidState& fluid_state,
                    const FluidForceParameters& parameters)
      : radius(grains.radius), inv_mass(grains.inv_mass), state(fluid_state), fp(parameters) {}

  // Grain p at `velocity` with `force_so_far` on it.
  KOKKOS_FORCEINLINE_FUNCTION Vec3 operator()(const int p, const Vec3& force_so_far,
                                              const Vec3& velocity) const {
    const real r = radius(p), volume = grain_volume(r);
    const Vec3 slip = load3(state.u_fluid, p) - velocity;
    const real speed = norm(slip);
    const real beta =
        Voidage  // Di Felice only (coupling.cpp)
            ? DiFeliceDrag::coefficient_from_parts(speed, state.drag_root(p), state.drag_scale(p))
            : DragLaw::coefficient(speed, 2 * r, fp.density, fp.viscosity, 1);
    if constexpr (ImplicitDrag) state.drag_coefficient_sum(p) += beta;
    Vec3 fluid = load3(state.fixed, p) + slip * beta;
    Vec3 total = force_so_far + fluid;
    if constexpr (Buoyancy) total = total - fp.gravity * (fp.density * volume);
    if constexpr (VirtualMass) {
      // dv/dt of this substep with the added mass in inv_mass; its reaction -m_a dv/dt.
      const real added = fp.added_mass * fp.density * volume;
      fluid = fluid - total * (added * inv_mass(p));
    }
    store3(state.exchanged, p, load3(state.exchanged, p) + fluid);
    return total;
  }
};

// Adds the fluid forces to grains.force in a kernel of their own (OnGrain a FluidForceOnGrain).
template <class OnGrain>
void add_fluid_forces(const dem::GrainViews& grains, const GrainFluidState& state,
                      const FluidForceParameters& fp) {
  const OnGrain on_grain(grains, state, fp);
  const auto force = grains.force, v = grains.v;
  Kokkos::parallel_for(
      "coupling::fluid_forces", RangePolicy(0, grains.count),
      KOKKOS_LAMBDA(const int p) { store3(force, p, on_grain(p, load3(force, p), load3(v, p))); });
}

// exchanged -= substeps * unexchanged for every grain (the volume-averaged form's exchange: drag
// and virtual mass only); returns the sum over the grains of what was taken out, N.
inline Vec3 remove_unexchanged(const GrainFluidState& state, int substeps, int count) {
  const auto exchanged = state.exchanged, unexchanged = state.unexchanged;
  const real n = substeps;
  real sum[3] = {0, 0, 0};
  for (int a = 0; a < 3; ++a)
    Kokkos::parallel_reduce(
        "coupling::remove_unexchanged", RangePolicy(0, count),
        KOKKOS_LAMBDA(const int p, real& s) {
          const real part = n * unexchanged(p, a);
          exchanged(p, a) -= part;
          s += part;
        },
        sum[a]);
  return {sum[0], sum[1], sum[2]};
}

}  // namespace barchan::kernels::coupling
