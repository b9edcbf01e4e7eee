// The forces on a grain that need no partner: its weight m g and, for settling piles without a
// fluid solver (one-way), the water at rest around it: buoyancy -rho_f V g (docs/physics.md
// section 3.1: added explicitly to the grains) and the drag of the chosen law at slip velocity -v.
// Virtual mass is neglected there (it slows the first milliseconds of a fall, not the settled
// state); fixed grains get the forces too and never move. Each is a functor the integration
// kernel (integrate.hpp) evaluates at the drifted velocity, so the body forces cost no launch.
#pragma once

#include "kernels/coupling/drag_laws.hpp"
#include "kernels/dem/grains.hpp"

namespace barchan::kernels::dem {

struct StillWater {
  real density = 1000;      // rho_f [kg/m^3]
  real viscosity = 1.0e-6;  // nu [m^2/s]
};

// F = m g.
struct Weight {
  Vec3 gravity;
  KOKKOS_FORCEINLINE_FUNCTION Vec3 force(real mass, real, const Vec3&) const {
    return gravity * mass;
  }
};

// F = m g - rho_f V g + F_drag(-v) in water at rest.
template <class DragLaw>
struct WeightInStillWater {
  Vec3 gravity;
  StillWater water;
  KOKKOS_FORCEINLINE_FUNCTION Vec3 force(real mass, real r, const Vec3& v) const {
    const real volume = real(4) / 3 * real(M_PI) * r * r * r;
    const Vec3 drag = DragLaw::force(-v, 2 * r, water.density, water.viscosity, 1);
    return gravity * mass + drag - gravity * (water.density * volume);
  }
};

// force = body force, torque = 0 for every grain: the start of a force evaluation outside the
// substep loop (at t = 0; the loop does it in the integration kernel).
template <class Body>
void set_body_forces(const GrainViews& g, const Body& body) {
  const auto force = g.force, torque = g.torque, v = g.v;
  const auto mass = g.mass, radius = g.radius;
  Kokkos::parallel_for(
      "dem::body_forces", RangePolicy(0, g.count), KOKKOS_LAMBDA(const int i) {
        store3(force, i, body.force(mass(i), radius(i), load3(v, i)));
        store3(torque, i, Vec3());
      });
}

}  // namespace barchan::kernels::dem
