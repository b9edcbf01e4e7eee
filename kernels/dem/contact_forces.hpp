// Contact forces of one DEM step for a contact law Law (contact_law.hpp), in one kernel per grain:
// grain-grain pairs over the Verlet list, then grain-wall contacts with the planes the list found
// near the grain (walls.hpp). A half list adds
// the partner's share atomically (and so its own sum too); a full list computes each pair from both
// sides and writes only its own grain, so either is race-free on every backend. Both kinds of
// contact set up their geometry through contact_geometry() (the partner a GrainPartner or a
// WallPartner) and their springs through resolve_contact(). The overlap guard and the open
// boundaries' rule that a departed grain touches nothing are folded in (status.hpp), and with
// Sleep the rule of sleeping grains (sleep.hpp): which pairs are skipped, frozen or watched.
#pragma once

#include "kernels/dem/contact_history.hpp"
#include "kernels/dem/contact_law.hpp"
#include "kernels/dem/open_boundaries.hpp"
#include "kernels/dem/sleep.hpp"
#include "kernels/dem/status.hpp"
#include "kernels/dem/walls.hpp"

namespace barchan::kernels::dem {

// A contact's springs in slot (i, slot) of a history: read, written back, and cleared when the
// contact has ended. The rolling spring is touched only by a Law that keeps one.
template <class Law, class HistoryView>
KOKKOS_FORCEINLINE_FUNCTION ContactSprings load_springs(const HistoryView& shear_h,
                                                        const HistoryView& roll_h, int i,
                                                        int slot) {
  ContactSprings springs;
  springs.shear = Vec3(shear_h(i, slot, 0), shear_h(i, slot, 1), shear_h(i, slot, 2));
  if constexpr (Law::rolling_spring)
    springs.roll = Vec3(roll_h(i, slot, 0), roll_h(i, slot, 1), roll_h(i, slot, 2));
  return springs;
}

template <class Law, class HistoryView>
KOKKOS_FORCEINLINE_FUNCTION void store_springs(const HistoryView& shear_h,
                                               const HistoryView& roll_h, int i, int slot,
                                               const ContactSprings& springs) {
  using Spring = typename HistoryView::value_type;  // double, or float (grains.history_precision)
  for (int k = 0; k < 3; ++k) shear_h(i, slot, k) = static_cast<Spring>(springs.shear[k]);
  if constexpr (Law::rolling_spring)
    for (int k = 0; k < 3; ++k) roll_h(i, slot, k) = static_cast<Spring>(springs.roll[k]);
}

// Not touching: a contact that has just ended loses its springs (written only when non-zero).
template <class Law, class HistoryView>
KOKKOS_FORCEINLINE_FUNCTION void end_springs(const HistoryView& shear_h, const HistoryView& roll_h,
                                             int i, int slot) {
  if (shear_h(i, slot, 0) != 0 || shear_h(i, slot, 1) != 0 || shear_h(i, slot, 2) != 0)
    for (int k = 0; k < 3; ++k) shear_h(i, slot, k) = 0;
  if constexpr (Law::rolling_spring)
    for (int k = 0; k < 3; ++k) roll_h(i, slot, k) = 0;
}

// Grain i of a contact, as both kernels read it.
struct ContactGrain {
  Vec3 v, omega;
  real radius;
  real mass, inv_mass;  // the mass as contacts use it, and the integrator's inverse (added mass)
};

// The partner of grain i: another grain j. Its contact point lies halfway through the overlap.
struct GrainPartner {
  Vec3 v, omega;
  real radius, inv_mass;

  KOKKOS_FORCEINLINE_FUNCTION Vec3 relative_velocity(const ContactGrain& i) const {
    return i.v - v;
  }
  KOKKOS_FORCEINLINE_FUNCTION real effective_radius(const ContactGrain& i) const {
    return i.radius * radius / (i.radius + radius);
  }
  // m* = 1 / (1/mi + 1/mj): a fixed grain (1/m = 0) acts as a wall does, m* = m of the other;
  // two fixed grains get no damping (neither moves).
  KOKKOS_FORCEINLINE_FUNCTION real effective_mass(const ContactGrain& i) const {
    const real inv_sum = i.inv_mass + inv_mass;
    return inv_sum > 0 ? real(1) / inv_sum : real(0);
  }
  KOKKOS_FORCEINLINE_FUNCTION real arm_of(const ContactGrain& i, real overlap) const {
    return i.radius - real(0.5) * overlap;
  }
  KOKKOS_FORCEINLINE_FUNCTION real own_arm(real overlap) const {
    return radius - real(0.5) * overlap;
  }
  KOKKOS_FORCEINLINE_FUNCTION Vec3 own_spin() const { return omega; }
  KOKKOS_FORCEINLINE_FUNCTION real smaller_radius(const ContactGrain& i) const {
    return i.radius < radius ? i.radius : radius;
  }
};

// The partner of grain i: a wall, at rest and immovable (R* = Ri, m* = mi). The contact point
// lies on the plane.
struct WallPartner {
  KOKKOS_FORCEINLINE_FUNCTION Vec3 relative_velocity(const ContactGrain& i) const { return i.v; }
  KOKKOS_FORCEINLINE_FUNCTION real effective_radius(const ContactGrain& i) const {
    return i.radius;
  }
  KOKKOS_FORCEINLINE_FUNCTION real effective_mass(const ContactGrain& i) const { return i.mass; }
  KOKKOS_FORCEINLINE_FUNCTION real arm_of(const ContactGrain& i, real overlap) const {
    return i.radius - overlap;
  }
  KOKKOS_FORCEINLINE_FUNCTION real own_arm(real) const { return 0; }
  KOKKOS_FORCEINLINE_FUNCTION Vec3 own_spin() const { return Vec3(); }
  KOKKOS_FORCEINLINE_FUNCTION real smaller_radius(const ContactGrain& i) const { return i.radius; }
};

// The largest overlap / smaller diameter among one grain's contacts, kept as the fraction itself
// (compared by cross-multiplying, diameters > 0) so that the guard divides once per grain, not
// once per contact.
struct WorstOverlap {
  real overlap = 0, diameter = 1;
  KOKKOS_FORCEINLINE_FUNCTION void raise(real contact_overlap, real smaller_diameter) {
    if (contact_overlap * diameter > overlap * smaller_diameter) {
      overlap = contact_overlap;
      diameter = smaller_diameter;
    }
  }
  KOKKOS_FORCEINLINE_FUNCTION real ratio() const { return overlap / diameter; }
};

// The one contact-geometry setup of both kernels: grain i touching `partner` with unit normal
// `normal` (partner -> i) and overlap `overlap` > 0.
template <class Partner>
KOKKOS_FORCEINLINE_FUNCTION ContactGeometry contact_geometry(const Vec3& normal, real overlap,
                                                             const ContactGrain& i,
                                                             const Partner& partner) {
  ContactGeometry c;
  c.normal = normal;
  c.overlap = overlap;
  c.r_eff = partner.effective_radius(i);
  c.m_eff = partner.effective_mass(i);
  c.arm_i = partner.arm_of(i, overlap);
  c.arm_j = partner.own_arm(overlap);
  c.v_rel = partner.relative_velocity(i);
  c.omega_i = i.omega;
  c.omega_j = partner.own_spin();
  return c;
}

// A touching contact in history slot (i, slot): its springs, the law's forces, the springs back.
template <class Law, class HistoryView>
KOKKOS_FORCEINLINE_FUNCTION ContactForces resolve_contact(const typename Law::Parameters& law,
                                                          const ContactGeometry& c, real dt,
                                                          const HistoryView& shear_h,
                                                          const HistoryView& roll_h, int i,
                                                          int slot) {
  ContactSprings springs = load_springs<Law>(shear_h, roll_h, i, slot);
  const ContactForces out = Law::forces(law, c, dt, springs);
  store_springs<Law>(shear_h, roll_h, i, slot, springs);
  return out;
}

// History of grain-wall contacts: (grain, wall) slots.
struct WallHistory {
  Kokkos::View<real** [3], MemSpace> shear;
  Kokkos::View<real** [3], MemSpace> roll;
};

// The arrays of a WallHistory, named once (their rows are grains and move with them).
template <class Each, class... Histories>
void for_each_wall_history_field(Each&& each, Histories&... h) {
  each("shear", h.shear...);
  each("roll", h.roll...);
}

// What the contact kernel guards: overlaps past `overlap_limit` (overlap / smaller diameter) are
// reported to `target`, and with open axes (the kernel's AnyOpen) a grain outside them (departed,
// removed at the end of the batch) touches nothing.
struct ContactGuard {
  StatusTarget target;
  real overlap_limit = 0.05;
  OpenAxes open;
};

// What the contact kernel reads of the sleeping grains (with its Sleep flag).
struct SleepContacts {
  IntView state, wake;                            // SleepState's
  real wake_fraction = 0, wake_acceleration = 0;  // SleepRule's
};

// The sleeping rule on a frozen or watched pair (below): freezing records its force on i in slot
// (i, slot); watching asks the sleeper to wake when that force has left the frozen one F0 by more
// than wake_fraction |F0| + wake_acceleration x the sleeper's mass.
template <class FrozenView>
KOKKOS_FORCEINLINE_FUNCTION void apply_sleep_rule(bool freeze, const FrozenView& frozen, int i,
                                                  int slot, const Vec3& force_on_i,
                                                  const SleepContacts& sleep, const IntView& wake,
                                                  int sleeper, real sleeper_mass) {
  using Spring = typename FrozenView::value_type;
  if (freeze) {
    for (int k = 0; k < 3; ++k) frozen(i, slot, k) = static_cast<Spring>(force_on_i[k]);
    return;
  }
  const Vec3 was(frozen(i, slot, 0), frozen(i, slot, 1), frozen(i, slot, 2));
  const Vec3 change = force_on_i - was;
  const real tolerance = sleep.wake_fraction * compat::math::sqrt(dot(was, was)) +
                         sleep.wake_acceleration * sleeper_mass;
  if (dot(change, change) > tolerance * tolerance) Kokkos::atomic_exchange(&wake(sleeper), 1);
}

// With Sleep, for the pair (i, j) in row i (i and j each awake, just asleep or fast asleep):
//  - a grain just asleep freezes its contacts: the pair is evaluated and its force on i recorded
//    in history.frozen (0 when not touching);
//  - two grains fast asleep are skipped (springs kept: neither moves);
//  - one fast asleep, the other awake, is watched: evaluated for the awake grain, and a force
//    that differs from the frozen one F0 by more than wake_fraction |F0| + wake_acceleration x
//    the sleeper's mass wakes the sleeper. In a full list the awake grain's row does it; the
//    sleeper's row skips the pair.
// A sleeper's row touches no wall, and no sleeper receives a contact force (it does not move).
template <class Law, bool FullList, bool AnyOpen, bool Sleep, class Spring>
void contact_forces(const GrainViews& g, const Box& box, const NeighbourList& list,
                    const ContactHistory<Spring>& history, const WallSet& walls,
                    const WallHistory& wall_history, const typename Law::Parameters& law, real dt,
                    const ContactGuard& guard, const SleepContacts& sleep) {
  const auto x = g.x, v = g.v, omega = g.omega, force = g.force, torque = g.torque;
  const auto radius = g.radius, mass = g.mass, inv_mass = g.inv_mass;
  const auto id = g.id;
  const auto partner = list.partner;
  const auto count = list.count;
  const int capacity = list.capacity;
  const auto shear_h = history.shear, roll_h = history.roll;
  const auto wall_shear = wall_history.shear, wall_roll = wall_history.roll;
  const auto near_wall_bits = list.near_walls;
  const auto frozen_h = history.frozen;
  const auto sleep_state = sleep.state, wake = sleep.wake;
  const auto status = guard.target.status;
  const int slot = guard.target.slot;
  Kokkos::parallel_for(
      "dem::contact_forces", RangePolicy(0, g.count), KOKKOS_LAMBDA(const int i) {
        // nvcc refuses a lambda whose first capture of a variable is inside `if constexpr`.
        (void)force;
        (void)torque;
        (void)frozen_h;
        (void)sleep_state;
        (void)wake;
        const Vec3 xi = load3(x, i);
        // Plain `if` on the template flags: they fold away (see the captures above).
        const bool departed = AnyOpen && guard.open.outside(box, xi.x, xi.y, xi.z);
        const int state_i = Sleep ? sleep_state(i) : 0;
        const bool i_sleeps = Sleep && is_sleeping(state_i);
        const ContactGrain grain{load3(v, i), load3(omega, i), radius(i), mass(i), inv_mass(i)};
        const real ri = grain.radius;
        const int listed = departed ? 0 : (count(i) < capacity ? count(i) : capacity);
        Vec3 f_i, t_i;
        WorstOverlap worst;  // of grain i's contacts
        for (int s = 0; s < listed; ++s) {
          const int j = partner(i, s);
          bool j_sleeps = false, freeze = false, watch = false;
          if (Sleep) {
            const int state_j = sleep_state(j);
            j_sleeps = is_sleeping(state_j);
            freeze = state_i == just_asleep || state_j == just_asleep;
            if (!freeze) {
              if (i_sleeps && (j_sleeps || FullList)) continue;
              watch = i_sleeps || j_sleeps;
            }
          }
          const Vec3 xj = load3(x, j);
          const Vec3 d = box.minimum_image(xi - xj);
          const real rj = radius(j);
          const real dist2 = dot(d, d);
          const int sleeper = i_sleeps ? i : j;  // of a watched pair
          if (dist2 >= (ri + rj) * (ri + rj) ||
              (AnyOpen && guard.open.outside(box, xj.x, xj.y, xj.z))) {
            end_springs<Law>(shear_h, roll_h, i, s);
            if (freeze || watch)
              apply_sleep_rule(freeze, frozen_h, i, s, Vec3(), sleep, wake, sleeper, mass(sleeper));
            continue;
          }
          const real dist = compat::math::sqrt(dist2);
          const real overlap = ri + rj - dist;
          const GrainPartner other{load3(v, j), load3(omega, j), rj, inv_mass(j)};
          const ContactGeometry c = contact_geometry(d * (real(1) / dist), overlap, grain, other);
          const ContactForces out = resolve_contact<Law>(law, c, dt, shear_h, roll_h, i, s);
          if (freeze || watch)
            apply_sleep_rule(freeze, frozen_h, i, s, out.force_i, sleep, wake, sleeper,
                             mass(sleeper));
          if (!i_sleeps) {
            f_i += out.force_i;
            t_i += out.torque_i;
          }
          if (!FullList && !j_sleeps) {
            atomic_add3(force, j, -out.force_i);
            atomic_add3(torque, j, out.torque_j);
          }
          worst.raise(overlap, 2 * other.smaller_radius(grain));
        }
        // Only the walls near grain i at the list's build (the bulk of a bed has none); a
        // contact with one ends while the wall is still near, so its springs are cleared then.
        const std::uint32_t near = departed || i_sleeps ? 0 : near_wall_bits(i);
        for (int w = 0; (near >> w) != 0; ++w) {
          if (((near >> w) & 1u) == 0) continue;
          const WallPlane& plane = walls.planes[w];
          const real gap = surface_gap(plane, xi, ri);
          if (gap >= 0) {
            end_springs<Law>(wall_shear, wall_roll, i, w);
            continue;
          }
          const real overlap = -gap;
          const WallPartner wall{};
          const Vec3 normal(plane.normal[0], plane.normal[1], plane.normal[2]);
          const ContactGeometry c = contact_geometry(normal, overlap, grain, wall);
          const ContactForces out = resolve_contact<Law>(law, c, dt, wall_shear, wall_roll, i, w);
          f_i += out.force_i;
          t_i += out.torque_i;
          worst.raise(overlap, 2 * wall.smaller_radius(grain));
        }
        if (i_sleeps) {
          // nothing to add
        } else if constexpr (FullList) {  // only this thread writes grain i
          store3(force, i, load3(force, i) + f_i);
          store3(torque, i, load3(torque, i) + t_i);
        } else {
          atomic_add3(force, i, f_i);
          atomic_add3(torque, i, t_i);
        }
        const real worst_ratio = worst.ratio();
        DemStatus& st = status(slot);
        raise_to(st.worst_overlap, worst_ratio);
        if (worst_ratio > guard.overlap_limit)
          note_fault(st.overlap, guard.target.step, id(i), worst_ratio);
      });
}

}  // namespace barchan::kernels::dem
