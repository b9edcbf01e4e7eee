// Contact history (tangential spring and rolling torque) in per-grain slots aligned with the
// neighbour list: slot s of grain i belongs to the pair (i, partner(i, s)) and records the
// partner's global id. After every rebuild the new slots are re-matched to the old ones by partner
// id, so a rebuild or a reorder never loses a contact's history. The engine keeps two histories and
// swaps them at each rebuild, so a rebuild allocates only when the list's capacity grows.
#pragma once

#include "kernels/dem/neighbors.hpp"

namespace barchan::kernels::dem {

// The springs are stored as Spring: double, or float to halve their bytes
// (grains.history_precision; the arithmetic stays in real, docs/numerics.md "The DEM batch").
template <class Spring>
struct ContactHistory {
  Kokkos::View<std::int64_t**, MemSpace> partner_id;  // -1: slot unused
  Kokkos::View<Spring** [3], MemSpace> shear;         // tangential spring displacement [m]
  Kokkos::View<Spring** [3], MemSpace> roll;          // rolling spring torque         [N m]
  // With sleeping grains (sleep.hpp), the contact's force on i when it froze; else no columns.
  Kokkos::View<Spring** [3], MemSpace> frozen;  // [N]

  ContactHistory() = default;
  // Unset slots, for rematch_history to fill: it writes every slot.
  ContactHistory(int grains, int capacity, bool with_frozen)
      : partner_id(Kokkos::view_alloc(Kokkos::WithoutInitializing, "dem::history_partner"), grains,
                   capacity),
        shear(Kokkos::view_alloc(Kokkos::WithoutInitializing, "dem::history_shear"), grains,
              capacity),
        roll(Kokkos::view_alloc(Kokkos::WithoutInitializing, "dem::history_roll"), grains,
             capacity),
        frozen(Kokkos::view_alloc(Kokkos::WithoutInitializing, "dem::history_frozen"), grains,
               with_frozen ? capacity : 0) {}
  bool has_frozen() const { return frozen.extent(1) > 0; }
  int capacity() const { return static_cast<int>(partner_id.extent(1)); }
  int rows() const { return static_cast<int>(partner_id.extent(0)); }
};

// The arrays of a ContactHistory, named once (their rows are grains and move with them).
template <class Each, class... Histories>
void for_each_contact_history_field(Each&& each, Histories&... h) {
  each("partner_id", h.partner_id...);
  each("shear", h.shear...);
  each("roll", h.roll...);
  each("frozen", h.frozen...);
}

// History for the new list `list` (fresh, sized like it, every slot overwritten) taken from `old`
// by partner id (none when old has no rows: the first build), and the positions the list was built
// from recorded in x_at_build, in the same pass over the grains.
template <class Spring>
void rematch_history(const GrainViews& g, const NeighbourList& list,
                     const ContactHistory<Spring>& old, ContactHistory<Spring>& fresh,
                     const Vec3View& x_at_build) {
  const auto x = g.x;
  const auto id = g.id;
  const auto partner = list.partner;
  const auto count = list.count;
  const int old_capacity = old.capacity();
  const auto old_id = old.partner_id;
  const auto old_shear = old.shear;
  const auto old_roll = old.roll;
  const auto old_frozen = old.frozen;
  const auto new_id = fresh.partner_id;
  const auto new_shear = fresh.shear;
  const auto new_roll = fresh.roll;
  const auto new_frozen = fresh.frozen;
  const int new_capacity = fresh.capacity();
  const bool frozen = fresh.has_frozen(), old_has_frozen = old.has_frozen();
  Kokkos::parallel_for(
      "dem::rematch_history", RangePolicy(0, g.count), KOKKOS_LAMBDA(const int i) {
        for (int k = 0; k < 3; ++k) x_at_build(i, k) = x(i, k);
        const int listed = count(i) < new_capacity ? count(i) : new_capacity;
        for (int s = 0; s < new_capacity; ++s) {
          const std::int64_t pid = s < listed ? id(partner(i, s)) : -1;
          new_id(i, s) = pid;
          int from = -1;
          if (pid >= 0 && i < static_cast<int>(old_id.extent(0)))
            for (int o = 0; o < old_capacity; ++o)
              if (old_id(i, o) == pid) {
                from = o;
                break;
              }
          for (int k = 0; k < 3; ++k) {
            new_shear(i, s, k) = from >= 0 ? old_shear(i, from, k) : Spring(0);
            new_roll(i, s, k) = from >= 0 ? old_roll(i, from, k) : Spring(0);
            if (frozen)
              new_frozen(i, s, k) =
                  from >= 0 && old_has_frozen ? old_frozen(i, from, k) : Spring(0);
          }
        }
      });
}

}  // namespace barchan::kernels::dem
