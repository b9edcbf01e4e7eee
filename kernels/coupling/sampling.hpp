// The frozen fluid at every grain, once per fluid step (coupling.hpp): velocity, and the forces
// that do not depend on the grain's motion (-V grad P, V div tau, C_vm rho_f V Du_f/Dt), each from
// where it lives on the staggered grid (interpolation.hpp). Also the face fields behind them and
// the helpers that scale and clear the momentum source.
#pragma once

#include "kernels/coupling/drag_laws.hpp"
#include "kernels/coupling/fluid_forces.hpp"
#include "kernels/coupling/interpolation.hpp"

namespace barchan::kernels::coupling {

// The fluid fields the grain forces read (Views empty where their force is off).
struct FrozenFluid {
  fluid::GridViews g;
  fluid::Velocity velocity;      // ghosts filled
  fluid::Velocity stress;        // div(2 nu_eff S) per unit mass, on the faces
  fluid::Velocity acceleration;  // Du/Dt, on the faces
  View3D<real> pressure;         // kinematic P / rho_f at the centres, ghosts filled
  View3D<real> solid;            // solid volume fraction at the centres
  real drive = 0;                // mean driving gradient -dP/dx / rho_f (m/s^2), along x
};

struct ForceSwitches {
  bool di_felice = true, voidage = true, pressure = true, viscous = true, virtual_mass = true;
};

// Fills state (u_fluid, fixed; with the voidage function eps and the drag's parts; unexchanged
// when allocated; exchanged zeroed) for every grain.
inline void sample_frozen_fluid(const dem::GrainViews& grains, const FrozenFluid& f,
                                const ForceSwitches& on, const FluidForceParameters& fp,
                                const GrainFluidState& s) {
  const auto x = grains.x, v = grains.v;
  const auto radius = grains.radius;
  const bool keep_unexchanged = s.unexchanged.extent(0) > 0;
  Kokkos::parallel_for(
      "coupling::sample_frozen_fluid", RangePolicy(0, grains.count), KOKKOS_LAMBDA(const int p) {
        const PointBrackets b = brackets_at(f.g, load3(x, p));  // once for every field
        const real fluid_mass = fp.density * grain_volume(radius(p));
        Vec3 fixed;
        if (on.pressure) {
          const Vec3 grad = sample_gradient(f.pressure, f.g, b);
          fixed = fixed - Vec3(grad.x - f.drive, grad.y, grad.z) * fluid_mass;
        }
        if (on.viscous) fixed = fixed + sample_vector(f.stress, b, false) * fluid_mass;
        if (keep_unexchanged) store3(s.unexchanged, p, fixed);
        if (on.virtual_mass)
          fixed = fixed + sample_vector(f.acceleration, b, false) * (fp.added_mass * fluid_mass);
        const Vec3 u = sample_vector(f.velocity, b, true);
        if (on.voidage) {
          real eps = 1 - sample(f.solid, at_centres, b, false);
          eps = eps > real(1e-3) ? eps : real(1e-3);  // guards pow(); the filter keeps eps physical
          s.voidage(p) = eps;
          const real d = 2 * radius(p);
          const real re = eps * d * norm(u - load3(v, p)) / fp.viscosity;
          s.drag_root(p) = DiFeliceDrag::viscous_root(d, fp.viscosity, eps);
          s.drag_scale(p) =
              DiFeliceDrag::scale(d, fp.density, DiFeliceDrag::voidage_factor(eps, re));
        }
        store3(s.u_fluid, p, u);
        store3(s.fixed, p, fixed);
        store3(s.exchanged, p, Vec3());
      });
}

// The time scales of the drag at the sampled slip (secant |F_d(slip)| / |slip|, slip at least
// 1 um/s): the grains' shortest response time m_eff / beta (explicit drag in the DEM is stable
// while its step stays well below it; 0 when no grain moves) and the fluid's largest drag rate
// phi beta / (rho_f V) (the rate at which a bed of solid fraction phi damps the fluid; the
// exchange lags one fluid step, so dt times it must stay below one). Without a projected volume
// fraction phi is bounded by random close packing, 0.64. In the volume-averaged form the drag acts
// on eps u, so it damps u at that rate divided by eps (`per_fluid_fraction`).
struct DragTimeScales {
  real shortest_response = 0, largest_fluid_rate = 0;
  real smallest_voidage = 1;  // the least fluid volume fraction at a grain
  // With the virtual mass: its share c = C_vm phi (volume-averaged: over eps) at the densest grain.
  // The fluid receives -C_vm rho_f V Du_f/Dt with Du_f/Dt differenced over the last step, so in a
  // bed that holds its grains each step changes u by -c (u^n - u^{n-1}) besides the drag: explicit
  // drag is stable while dt times the drag rate stays below 2 (1 - c), and no step is stable once
  // c reaches 1 (docs/numerics.md, "Stability and the implicit drag").
  real largest_added_mass_ratio = 0;
  // The largest fluid speed at a grain: the drag pulls a grain towards the fluid's velocity, so
  // it bounds the speed the fluid can give a grain within the step (the DEM's batch length).
  real largest_fluid_speed = 0;
};

inline DragTimeScales drag_time_scales(const dem::GrainViews& grains, const GrainFluidState& s,
                                       const ForceSwitches& on, const FluidForceParameters& fp,
                                       bool per_fluid_fraction = false) {
  const auto v = grains.v;
  const auto radius = grains.radius, inv_mass = grains.inv_mass;
  auto beta = KOKKOS_LAMBDA(const int p, real& eps) {
    eps = on.voidage ? s.voidage(p) : real(1);
    const real speed = norm(load3(s.u_fluid, p) - load3(v, p));
    const Vec3 probe(speed > real(1e-6) ? speed : real(1e-6), 0, 0);
    const real d = 2 * radius(p);
    const real drag = on.di_felice
                          ? DiFeliceDrag::force(probe, d, fp.density, fp.viscosity, eps).x
                          : SchillerNaumannDrag::force(probe, d, fp.density, fp.viscosity, eps).x;
    return drag / probe.x;
  };
  DragTimeScales t;
  real shortest = 0, largest = 0;
  Kokkos::parallel_reduce(
      "coupling::drag_response", RangePolicy(0, grains.count),
      KOKKOS_LAMBDA(const int p, real& least) {
        real eps;
        const real tau = 1 / (beta(p, eps) * inv_mass(p));  // inf for fixed grains (inv_mass 0)
        if (inv_mass(p) > 0 && tau < least) least = tau;
      },
      Kokkos::Min<real>(shortest));
  Kokkos::parallel_reduce(
      "coupling::fluid_drag_rate", RangePolicy(0, grains.count),
      KOKKOS_LAMBDA(const int p, real& most) {
        real eps;
        const real b = beta(p, eps);
        const real phi = on.voidage ? 1 - eps : real(0.64);
        const real rate = phi * b / (fp.density * grain_volume(radius(p))) /
                          (per_fluid_fraction ? 1 - phi : real(1));
        if (rate > most) most = rate;
      },
      Kokkos::Max<real>(largest));
  if (on.voidage) {
    real least_eps = 1;
    const auto voidage = s.voidage;
    Kokkos::parallel_reduce(
        "coupling::smallest_voidage", RangePolicy(0, grains.count),
        KOKKOS_LAMBDA(const int p, real& least) {
          if (voidage(p) < least) least = voidage(p);
        },
        Kokkos::Min<real>(least_eps));
    t.smallest_voidage = least_eps < 1 ? least_eps : real(1);
  }
  real fastest2 = 0;
  const auto u_fluid = s.u_fluid;
  Kokkos::parallel_reduce(
      "coupling::largest_fluid_speed", RangePolicy(0, grains.count),
      KOKKOS_LAMBDA(const int p, real& most) {
        const Vec3 u = load3(u_fluid, p);
        if (dot(u, u) > most) most = dot(u, u);
      },
      Kokkos::Max<real>(fastest2));
  t.largest_fluid_speed = fastest2 > 0 ? std::sqrt(fastest2) : real(0);
  t.shortest_response = grains.count > 0 && shortest < real(1e300) ? shortest : 0;
  t.largest_fluid_rate = grains.count > 0 ? largest : 0;
  if (on.virtual_mass && grains.count > 0) {
    const real phi = on.voidage ? 1 - t.smallest_voidage : real(0.64);
    t.largest_added_mass_ratio = fp.added_mass * phi / (per_fluid_fraction ? 1 - phi : real(1));
  }
  return t;
}

// From the two momentum-stage evaluations (adv = -advection; stress = -advection + viscous):
// stress -= adv leaves div(2 nu_eff S); with the virtual mass, acceleration = (u - previous) inv_dt
// + advection. Interior unknowns of the rows 1..g.ny only.
inline void finish_stress_and_acceleration(const fluid::GridViews& g, const fluid::Velocity& vel,
                                           const fluid::Velocity& adv,
                                           const fluid::Velocity& stress,
                                           const fluid::Velocity& acc,
                                           const fluid::Velocity& previous, real inv_dt,
                                           bool virtual_mass) {
  fluid::for_each_cell(
      "coupling::stress_and_acceleration", g, KOKKOS_LAMBDA(const int i, const int j, const int k) {
        stress.u(i, j, k) -= adv.u(i, j, k);
        stress.v(i, j, k) -= adv.v(i, j, k);
        stress.w(i, j, k) -= adv.w(i, j, k);
        if (virtual_mass) {
          acc.u(i, j, k) = (vel.u(i, j, k) - previous.u(i, j, k)) * inv_dt - adv.u(i, j, k);
          acc.v(i, j, k) = (vel.v(i, j, k) - previous.v(i, j, k)) * inv_dt - adv.v(i, j, k);
          acc.w(i, j, k) = (vel.w(i, j, k) - previous.w(i, j, k)) * inv_dt - adv.w(i, j, k);
        }
      });
}

// The highest point of any grain, max(y + r) (0 for no grains), and the largest radius.
inline real highest_grain_top(const dem::GrainViews& grains) {
  const auto x = grains.x;
  const auto radius = grains.radius;
  real top = 0;
  Kokkos::parallel_reduce(
      "coupling::highest_grain", RangePolicy(0, grains.count),
      KOKKOS_LAMBDA(const int p, real& most) {
        const real t = x(p, 1) + radius(p);
        if (t > most) most = t;
      },
      Kokkos::Max<real>(top));
  return grains.count > 0 ? top : real(0);
}

// The extent of the grains along x, [min(x - r), max(x + r)] ([+inf, -inf] for no grains).
struct GrainSpan {
  real lo, hi;
};
inline GrainSpan grain_x_span(const dem::GrainViews& grains) {
  const auto x = grains.x;
  const auto radius = grains.radius;
  GrainSpan span{Kokkos::reduction_identity<real>::min(), Kokkos::reduction_identity<real>::max()};
  Kokkos::parallel_reduce(
      "coupling::grain_x_lo", RangePolicy(0, grains.count),
      KOKKOS_LAMBDA(const int p, real& least) {
        if (x(p, 0) - radius(p) < least) least = x(p, 0) - radius(p);
      },
      Kokkos::Min<real>(span.lo));
  Kokkos::parallel_reduce(
      "coupling::grain_x_hi", RangePolicy(0, grains.count),
      KOKKOS_LAMBDA(const int p, real& most) {
        if (x(p, 0) + radius(p) > most) most = x(p, 0) + radius(p);
      },
      Kokkos::Max<real>(span.hi));
  return span;
}

inline real largest_radius(const dem::GrainViews& grains) {
  const auto radius = grains.radius;
  real largest = 0;
  Kokkos::parallel_reduce(
      "coupling::largest_radius", RangePolicy(0, grains.count),
      KOKKOS_LAMBDA(const int p, real& most) {
        if (radius(p) > most) most = radius(p);
      },
      Kokkos::Max<real>(largest));
  return grains.count > 0 ? largest : real(0);
}

// f *= factor over every stored value, ghosts included.
inline void scale_field(const View3D<real>& f, real factor) {
  real* data = f.data();
  Kokkos::parallel_for(
      "coupling::scale", RangePolicy(0, static_cast<int>(f.span())),
      KOKKOS_LAMBDA(const int n) { data[n] *= factor; });
}

inline void scale_fields(const fluid::Velocity& f, real factor) {
  for (const View3D<real>* view : {&f.u, &f.v, &f.w}) scale_field(*view, factor);
}

inline void zero_fields(const fluid::Velocity& f) {
  Kokkos::deep_copy(f.u, real(0));
  Kokkos::deep_copy(f.v, real(0));
  Kokkos::deep_copy(f.w, real(0));
}

}  // namespace barchan::kernels::coupling
