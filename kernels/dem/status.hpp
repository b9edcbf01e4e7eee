// The DEM's guards on the device. The kernels of a batch of substeps write one small record with
// atomics: the largest overlap, the first grain found overlapping past the limit, the first
// non-finite grain, the first grain that moved more than half the skin since the Verlet list was
// built, the largest displacement and speed, the departures at open boundaries and the span of the
// positions. The host reads the record once per batch (DemEngine::advance), so no kernel of a
// substep returns a value to the host. Two slots alternate between batches: the last kernel of a
// batch clears the next batch's slot while the host reads its own.
#pragma once

#include "kernels/dem/grains.hpp"

namespace barchan::kernels::dem {

// A fault found by a kernel: the step it happened at (1-based, the step being made), the global id
// of the grain, and the offending value. The first one found in a batch is kept.
struct StatusFault {
  long long step = -1;  // -1: none
  std::int64_t grain = -1;
  real value = 0;
};

struct DemStatus {
  real worst_overlap = 0;      // largest overlap / smaller diameter of any contact in the batch
  real max_displacement2 = 0;  // largest squared displacement since the list was built [m^2]
  real max_speed2 = 0;         // largest squared speed at the end of the batch [m^2/s^2]
  int departures = 0;          // grains outside an open axis at the end of the batch
  real span_lo[3] = {0, 0, 0}, span_hi[3] = {0, 0, 0};  // positions' extent at the end [m]
  StatusFault overlap;     // overlap / smaller diameter above the limit
  StatusFault non_finite;  // a position or velocity that is inf or NaN
  StatusFault overrun;     // moved more than half the skin since the build: a contact may be missed

  // The cleared record a batch starts from (the spans at their reduction identity).
  KOKKOS_FORCEINLINE_FUNCTION static DemStatus cleared() {
    DemStatus s;
    for (int a = 0; a < 3; ++a) {
      s.span_lo[a] = Kokkos::reduction_identity<real>::min();
      s.span_hi[a] = Kokkos::reduction_identity<real>::max();
    }
    return s;
  }
};

using StatusView = Kokkos::View<DemStatus[2], MemSpace>;

// Where a kernel reports: the batch's slot and the step it computes.
struct StatusTarget {
  StatusView status;
  int slot = 0;
  long long step = 0;  // the step (1-based) whose forces, drift or kick this kernel computes
};

// Both slots cleared (at the start, and after a checkpoint is loaded).
inline void clear_status_slots(const StatusView& status) {
  Kokkos::parallel_for(
      "dem::status_clear", RangePolicy(0, 2),
      KOKKOS_LAMBDA(const int slot) { status(slot) = DemStatus::cleared(); });
}

// Keeps the first fault: the first thread to claim the slot writes the grain and the value (the
// host reads them only after the batch's last kernel).
KOKKOS_FORCEINLINE_FUNCTION void note_fault(StatusFault& fault, long long step, std::int64_t grain,
                                            real value) {
  if (Kokkos::atomic_compare_exchange(&fault.step, -1LL, step) == -1LL) {
    fault.grain = grain;
    fault.value = value;
  }
}

// Running maxima and minima shared by every thread: the plain read first spares the atomic (and
// its contention on one address) for every value that cannot raise the maximum.
KOKKOS_FORCEINLINE_FUNCTION void raise_to(real& target, real value) {
  if (value > target) Kokkos::atomic_fetch_max(&target, value);
}
KOKKOS_FORCEINLINE_FUNCTION void lower_to(real& target, real value) {
  if (value < target) Kokkos::atomic_fetch_min(&target, value);
}

}  // namespace barchan::kernels::dem
