// Contact forces of one DEM step: grain-grain pairs over the Verlet list (a half list adds the
// partner's share atomically; a full list computes each pair from both sides and writes only its
// own grain, so either is race-free on every backend) and grain-wall contacts with planes. Both
// reduce the largest overlap relative to the smaller diameter for the overlap guard.
#pragma once

#include "kernels/dem/contact_history.hpp"
#include "kernels/dem/contact_law.hpp"

namespace barchan::kernels::dem {

// A flat wall: points p with dot(p - point, normal) >= 0 are inside.
struct WallPlane {
  real point[3];
  real normal[3];  // unit, into the domain
};

// The walls of a run, few enough to travel by value into the kernel (registers, not memory).
struct WallSet {
  static constexpr int max_walls = 16;
  int count = 0;
  WallPlane planes[max_walls];
};

// Largest overlap / smaller diameter found, and the global id of a grain involved.
struct OverlapReport {
  real ratio = 0;
  std::int64_t grain_id = -1;
};

// A contact's springs in slot (i, slot) of a history: read, written back, and cleared when the
// contact has ended. The rolling spring is touched only when a rolling model is on.
template <class HistoryView>
KOKKOS_INLINE_FUNCTION void load_history(const HistoryView& shear_h, const HistoryView& roll_h,
                                         int i, int slot, RollingResistance rolling, Vec3& shear,
                                         Vec3& roll) {
  shear = Vec3(shear_h(i, slot, 0), shear_h(i, slot, 1), shear_h(i, slot, 2));
  if (rolling != RollingResistance::none)
    roll = Vec3(roll_h(i, slot, 0), roll_h(i, slot, 1), roll_h(i, slot, 2));
}

template <class HistoryView>
KOKKOS_INLINE_FUNCTION void store_history(const HistoryView& shear_h, const HistoryView& roll_h,
                                          int i, int slot, RollingResistance rolling,
                                          const Vec3& shear, const Vec3& roll) {
  for (int k = 0; k < 3; ++k) shear_h(i, slot, k) = shear[k];
  if (rolling != RollingResistance::none)
    for (int k = 0; k < 3; ++k) roll_h(i, slot, k) = roll[k];
}

// Not touching: a contact that has just ended loses its history (written only when non-zero).
template <class HistoryView>
KOKKOS_INLINE_FUNCTION void end_history(const HistoryView& shear_h, const HistoryView& roll_h,
                                        int i, int slot, RollingResistance rolling) {
  if (shear_h(i, slot, 0) != 0 || shear_h(i, slot, 1) != 0 || shear_h(i, slot, 2) != 0)
    for (int k = 0; k < 3; ++k) shear_h(i, slot, k) = 0;
  if (rolling != RollingResistance::none)
    for (int k = 0; k < 3; ++k) roll_h(i, slot, k) = 0;
}

// From a MaxLoc result (which holds the reducer's identity, not 0, when no grain touched).
inline OverlapReport make_overlap_report(real ratio, int index, const IdView& id) {
  OverlapReport report;
  if (!(ratio > 0) || index < 0 || index >= static_cast<int>(id.extent(0))) return report;
  report.ratio = ratio;
  Kokkos::deep_copy(report.grain_id, Kokkos::subview(id, index));
  return report;
}

template <RollingResistance Rolling, bool FullList>
OverlapReport pair_forces(const GrainViews& g, const Box& box, const NeighbourList& list,
                          const ContactHistory& history, const ContactModel& model, real dt) {
  const auto x = g.x, v = g.v, omega = g.omega, force = g.force, torque = g.torque;
  const auto radius = g.radius, inv_mass = g.inv_mass;
  const auto id = g.id;
  const auto partner = list.partner;
  const auto count = list.count;
  const int capacity = list.capacity;
  const auto shear_h = history.shear;
  const auto roll_h = history.roll;
  using Loc = Kokkos::MaxLoc<real, int>;
  typename Loc::value_type worst;
  worst.val = 0;
  worst.loc = -1;
  Kokkos::parallel_reduce(
      "dem::pair_forces", RangePolicy(0, g.count),
      KOKKOS_LAMBDA(const int i, typename Loc::value_type& most) {
        // nvcc refuses a lambda whose first capture of a variable is inside `if constexpr`.
        (void)force;
        (void)torque;
        const Vec3 xi = load3(x, i), vi = load3(v, i), wi = load3(omega, i);
        const real ri = radius(i), inv_mi = inv_mass(i);
        const int listed = count(i) < capacity ? count(i) : capacity;
        Vec3 f_i, t_i;
        for (int s = 0; s < listed; ++s) {
          const int j = partner(i, s);
          const Vec3 d = box.minimum_image(xi - load3(x, j));
          const real rj = radius(j);
          const real dist2 = dot(d, d);
          if (dist2 >= (ri + rj) * (ri + rj)) {
            end_history(shear_h, roll_h, i, s, Rolling);
          } else {
            Vec3 shear, roll;
            load_history(shear_h, roll_h, i, s, Rolling, shear, roll);
            const real dist = compat::math::sqrt(dist2);
            const real overlap = ri + rj - dist;
            const real inv_sum = inv_mi + inv_mass(j);
            ContactGeometry c;
            c.normal = d * (real(1) / dist);
            c.overlap = overlap;
            c.r_eff = ri * rj / (ri + rj);
            // m* = 1 / (1/mi + 1/mj): a fixed grain (1/m = 0) acts as a wall does, m* = m of
            // the other; two fixed grains get no damping (neither moves).
            c.m_eff = inv_sum > 0 ? real(1) / inv_sum : real(0);
            c.arm_i = ri - real(0.5) * overlap;
            c.arm_j = rj - real(0.5) * overlap;
            c.v_rel = vi - load3(v, j);
            c.omega_i = wi;
            c.omega_j = load3(omega, j);
            const ContactForces out = hertz_mindlin<Rolling>(model, c, dt, shear, roll);
            f_i += out.force_i;
            t_i += out.torque_i;
            if constexpr (!FullList) {
              atomic_add3(force, j, -out.force_i);
              atomic_add3(torque, j, out.torque_j);
            }
            const real ratio = overlap / (2 * (ri < rj ? ri : rj));
            if (ratio > most.val) {
              most.val = ratio;
              most.loc = i;
            }
            store_history(shear_h, roll_h, i, s, Rolling, shear, roll);
          }
        }
        if constexpr (FullList) {  // only this thread writes grain i
          store3(force, i, load3(force, i) + f_i);
          store3(torque, i, load3(torque, i) + t_i);
        } else {
          atomic_add3(force, i, f_i);
          atomic_add3(torque, i, t_i);
        }
      },
      Loc(worst));
  return make_overlap_report(worst.val, worst.loc, id);
}

// History of grain-wall contacts: (grain, wall) slots.
struct WallHistory {
  Kokkos::View<real** [3], MemSpace> shear;
  Kokkos::View<real** [3], MemSpace> roll;
};

template <RollingResistance Rolling>
OverlapReport wall_forces(const GrainViews& g, const WallSet& walls, const WallHistory& history,
                          const ContactModel& model, real dt) {
  const auto x = g.x, v = g.v, omega = g.omega, force = g.force, torque = g.torque;
  const auto radius = g.radius, mass = g.mass;
  const auto id = g.id;
  const int n_walls = walls.count;
  const auto shear_h = history.shear;
  const auto roll_h = history.roll;
  using Loc = Kokkos::MaxLoc<real, int>;
  typename Loc::value_type worst;
  worst.val = 0;
  worst.loc = -1;
  Kokkos::parallel_reduce(
      "dem::wall_forces", RangePolicy(0, g.count),
      KOKKOS_LAMBDA(const int i, typename Loc::value_type& most) {
        const Vec3 xi = load3(x, i);
        const real ri = radius(i);
        Vec3 f_i, t_i;
        for (int w = 0; w < n_walls; ++w) {
          const WallPlane& plane = walls.planes[w];
          const real gap = (xi.x - plane.point[0]) * plane.normal[0] +
                           (xi.y - plane.point[1]) * plane.normal[1] +
                           (xi.z - plane.point[2]) * plane.normal[2] - ri;
          if (gap >= ri) {
            // Far from this wall: a contact that ended was cleared while the grain was still
            // within one radius of it (a grain never moves a radius in one step).
          } else if (gap >= 0) {
            end_history(shear_h, roll_h, i, w, Rolling);
          } else {
            Vec3 shear, roll;
            load_history(shear_h, roll_h, i, w, Rolling, shear, roll);
            const real overlap = -gap;
            ContactGeometry c;
            c.normal = Vec3(plane.normal[0], plane.normal[1], plane.normal[2]);
            c.overlap = overlap;
            c.r_eff = ri;
            c.m_eff = mass(i);
            c.arm_i = ri - overlap;  // the contact point lies on the plane
            c.arm_j = 0;
            c.v_rel = load3(v, i);
            c.omega_i = load3(omega, i);
            c.omega_j = Vec3();
            const ContactForces out = hertz_mindlin<Rolling>(model, c, dt, shear, roll);
            f_i += out.force_i;
            t_i += out.torque_i;
            const real ratio = overlap / (2 * ri);
            if (ratio > most.val) {
              most.val = ratio;
              most.loc = i;
            }
            store_history(shear_h, roll_h, i, w, Rolling, shear, roll);
          }
        }
        store3(force, i, load3(force, i) + f_i);  // one thread per grain: no race
        store3(torque, i, load3(torque, i) + t_i);
      },
      Loc(worst));
  return make_overlap_report(worst.val, worst.loc, id);
}

}  // namespace barchan::kernels::dem
