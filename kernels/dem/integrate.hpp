// Time integration of the grains: velocity Verlet for translation and rotation (spheres, isotropic
// inertia, so no gyroscopic term), as LIGGGHTS' nve/sphere: half kick, drift, forces, half kick.
// The checks of the stability guards ride along (status.hpp), and with sleeping grains the rule
// that puts grains to sleep and wakes them (sleep.hpp).
#pragma once

#include "kernels/dem/grains.hpp"
#include "kernels/dem/open_boundaries.hpp"
#include "kernels/dem/sleep.hpp"
#include "kernels/dem/status.hpp"

#include <cmath>

namespace barchan::kernels::dem {

// What one integration kernel does. A substep of velocity Verlet is half kick, drift, forces,
// half kick; inside a batch the second half kick of step n and the first half kick and drift of
// step n + 1 run in one kernel, so a batch of k substeps launches k + 1 of them.
struct IntegrationPart {
  bool finish = false;  // v += dt/2 F/m, omega += dt/2 T/I with the forces of the finished step
  bool start = false;   // then v += dt/2 F/m, omega += dt/2 T/I, x += dt v, F = body force, T = 0
};

// The checks folded into the integration kernel, reported to `target` (status.hpp):
//  - after finishing a step (target.step - 1 when also starting, else target.step): a non-finite
//    position or velocity; at the batch's end also the largest speed, the departures and the
//    positions' span, and the next batch's slot is cleared;
//  - after the drift of target.step: the displacement since the list was built, and an overrun
//    past half the skin (unless the list is about to be rebuilt).
struct IntegrationChecks {
  StatusTarget target;
  Vec3View x_at_build;
  real half_skin2 = 0;  // (skin / 2)^2
  bool overrun = true;  // report an overrun (false: the list is rebuilt before the forces)
  bool batch_end = false;
  OpenAxes open;
};

// Sleeping grains in the integration kernel (with its Sleep flag), after each finished step:
//  - an awake mobile grain that is quiet (|v| and |omega| r below the quiet speed) for
//    quiet_steps steps in a row falls asleep: v = omega = 0 and inverse masses 0, so it stays
//    where it is;
//  - a grain that fell asleep records its body and fluid forces (no contact force reaches a
//    sleeper), and wakes when they change past the tolerance or a contact asked (wake = 1): its
//    inverse masses come back, it starts from rest, and moves from the next step on, when its
//    contacts are evaluated again. Fixed grains (inverse mass 0 while awake) never sleep.
struct SleepIntegration {
  SleepState state;
  SleepRule rule;
};

// A per-grain force the kernel adds first thing when it finishes a step, to the forces every
// force contribution left (the coupling's fluid force, which needs them all: one launch per substep
// fewer than a kernel of its own). A FinishForce has `static constexpr bool applies` and, when it
// applies, `Vec3 operator()(int grain, const Vec3& force_so_far, const Vec3& velocity) const`
// returning the new total (velocity: the grain's before the kick). This one adds nothing.
struct NoFinishForce {
  static constexpr bool applies = false;
};

// One integration kernel over every grain (wrapping positions on periodic axes). With a
// FinishForce that applies, a finishing call also writes the total force back, so that grains'
// forces hold it after the batch as they would after the force's own kernel.
template <bool Sleep, class Body, class FinishForce = NoFinishForce>
void integrate(const GrainViews& g, const Box& box, real dt, IntegrationPart part, const Body& body,
               const IntegrationChecks& checks, const SleepIntegration& sleep,
               const FinishForce& finish_force = {}) {
  const auto x = g.x, v = g.v, omega = g.omega, force = g.force, torque = g.torque;
  const auto inv_mass = g.inv_mass, inv_inertia = g.inv_inertia, mass = g.mass;
  const auto radius = g.radius;
  const auto id = g.id;
  const auto x_at_build = checks.x_at_build;
  const auto status = checks.target.status;
  const int slot = checks.target.slot;
  const long long step = checks.target.step;
  const long long finished = part.start ? step - 1 : step;
  const real half = real(0.5) * dt;
  const auto sleep_state = sleep.state.state, wake = sleep.state.wake;
  const auto rest_force = sleep.state.rest_force;
  const SleepRule rule = sleep.rule;
  Kokkos::parallel_for(
      "dem::integrate", RangePolicy(0, g.count), KOKKOS_LAMBDA(const int i) {
        // nvcc refuses a lambda whose first capture of a variable is inside `if constexpr`.
        (void)sleep_state;
        (void)wake;
        (void)rest_force;
        (void)finish_force;
        DemStatus& s = status(slot);
        Vec3 vi = load3(v, i), wi = load3(omega, i), xi = load3(x, i);
        real im = inv_mass(i), ii = inv_inertia(i);
        if (part.finish) {
          const Vec3 ti = load3(torque, i);
          Vec3 fi = load3(force, i);
          if constexpr (FinishForce::applies) {
            fi = finish_force(i, fi, vi);
            if (!part.start) store3(force, i, fi);  // else the body force replaces it below
          }
          vi = vi + fi * (half * im);
          wi = wi + ti * (half * ii);
          const real sum = xi.x + xi.y + xi.z + vi.x + vi.y + vi.z;
          if (!(sum - sum == 0)) note_fault(s.non_finite, finished, id(i), 0);  // inf or NaN
          // Plain `if` on the template flag: it folds away (see the captures above).
          if (Sleep) {
            const int state = sleep_state(i);
            if (state == just_asleep) {  // fi: body and fluid forces only
              store3(rest_force, i, fi);
              sleep_state(i) = fast_asleep;
            } else if (state == fast_asleep) {
              const Vec3 change = fi - load3(rest_force, i);
              const real tolerance = rule.wake_acceleration * mass(i);
              if (wake(i) != 0 || dot(change, change) > tolerance * tolerance) {
                wake(i) = 0;
                sleep_state(i) = 0;
                inv_mass(i) =
                    inverse_mass_with_added(mass(i), radius(i), rule.added_mass_per_volume);
                inv_inertia(i) = inverse_inertia(mass(i), radius(i));
              }  // im and ii stay 0 for this call: it starts from rest
            } else if (im > 0) {
              const real r = radius(i);
              const bool quiet =
                  dot(vi, vi) < rule.quiet_speed2 && dot(wi, wi) * r * r < rule.quiet_speed2;
              const int quiet_for = quiet ? state + 1 : 0;
              if (quiet_for >= rule.quiet_steps) {  // falls asleep, held where it is
                sleep_state(i) = just_asleep;
                vi = wi = Vec3();
                im = ii = 0;
                inv_mass(i) = 0;
                inv_inertia(i) = 0;
              } else if (quiet_for != state) {  // a moving grain's 0 is not rewritten
                sleep_state(i) = quiet_for;
              }
            }
          }
          if (part.start) {
            vi = vi + fi * (half * im);
            wi = wi + ti * (half * ii);
          }
        } else if (part.start) {
          vi = vi + load3(force, i) * (half * im);
          wi = wi + load3(torque, i) * (half * ii);
        }
        if (part.start) {
          xi = box.wrap(xi + vi * dt);
          store3(x, i, xi);
          store3(force, i, body.force(mass(i), radius(i), vi));
          store3(torque, i, Vec3());
          if (checks.overrun) {  // else the list is rebuilt from these positions
            const Vec3 d = box.minimum_image(xi - load3(x_at_build, i));
            const real d2 = dot(d, d);
            raise_to(s.max_displacement2, d2);
            if (d2 > checks.half_skin2) note_fault(s.overrun, step, id(i), compat::math::sqrt(d2));
          }
        }
        store3(v, i, vi);
        store3(omega, i, wi);
        if (checks.batch_end) {
          if (i == 0) status(1 - slot) = DemStatus::cleared();
          raise_to(s.max_speed2, dot(vi, vi));
          if (checks.open.outside(box, xi.x, xi.y, xi.z))
            Kokkos::atomic_fetch_add(&s.departures, 1);
          const real p[3] = {xi.x, xi.y, xi.z};
          for (int a = 0; a < 3; ++a) {
            lower_to(s.span_lo[a], p[a]);
            raise_to(s.span_hi[a], p[a]);
          }
        }
      });
}

// Kinetic energy of translation and rotation, sum of m v^2 / 2 + I w^2 / 2 [J].
inline real kinetic_energy(const GrainViews& g) {
  const auto v = g.v, omega = g.omega;
  const auto mass = g.mass, radius = g.radius;
  real total = 0;
  Kokkos::parallel_reduce(
      "dem::kinetic_energy", RangePolicy(0, g.count),
      KOKKOS_LAMBDA(const int i, real& sum) {
        const Vec3 vi = load3(v, i), wi = load3(omega, i);
        const real inertia = real(0.4) * mass(i) * radius(i) * radius(i);  // I = 2/5 m r^2
        sum += real(0.5) * (mass(i) * dot(vi, vi) + inertia * dot(wi, wi));
      },
      total);
  return total;
}

// Streamwise volume flux of the grains, sum of V v_x [m^4/s]; divided by the bed area Lx Lz it is
// the sediment flux per unit width q [m^2/s].
inline real volume_flux_x(const GrainViews& g) {
  const auto v = g.v;
  const auto radius = g.radius;
  real total = 0;
  Kokkos::parallel_reduce(
      "dem::volume_flux_x", RangePolicy(0, g.count),
      KOKKOS_LAMBDA(const int i, real& sum) {
        const real r = radius(i);
        sum += real(4) / 3 * real(M_PI) * r * r * r * v(i, 0);
      },
      total);
  return total;
}

// Largest grain speed |v| [m/s] (0 for no grains): the settling criterion.
inline real max_speed(const GrainViews& g) {
  const auto v = g.v;
  real largest = 0;
  Kokkos::parallel_reduce(
      "dem::max_speed", RangePolicy(0, g.count),
      KOKKOS_LAMBDA(const int i, real& most) {
        const Vec3 vi = load3(v, i);
        const real s2 = dot(vi, vi);
        if (s2 > most) most = s2;
      },
      Kokkos::Max<real>(largest));
  return largest > 0 ? std::sqrt(largest) : real(0);  // on the host
}

}  // namespace barchan::kernels::dem
