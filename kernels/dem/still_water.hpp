// The forces of water at rest on every grain, for settling piles without a fluid solver (one-way):
// buoyancy -rho_f V g (docs/physics.md section 3.1: added explicitly to the grains) and the drag of
// the chosen law at slip velocity -v. Virtual mass is neglected (it slows the first milliseconds of
// a fall, not the settled state). Fixed grains get the forces too; they never move.
#pragma once

#include "kernels/coupling/drag_laws.hpp"
#include "kernels/dem/grains.hpp"

namespace barchan::kernels::dem {

struct StillWater {
  real density = 1000;      // rho_f [kg/m^3]
  real viscosity = 1.0e-6;  // nu [m^2/s]
};

template <class DragLaw>
void add_still_water_forces(const GrainViews& g, const StillWater& water, const Vec3& gravity) {
  const auto v = g.v, force = g.force;
  const auto radius = g.radius;
  Kokkos::parallel_for(
      "dem::still_water", RangePolicy(0, g.count), KOKKOS_LAMBDA(const int i) {
        const real r = radius(i);
        const real volume = real(4) / 3 * real(M_PI) * r * r * r;
        const Vec3 drag = DragLaw::force(-load3(v, i), 2 * r, water.density, water.viscosity, 1);
        store3(force, i, load3(force, i) + drag - gravity * (water.density * volume));
      });
}

}  // namespace barchan::kernels::dem
