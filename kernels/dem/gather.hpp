// Row gathers: a View's rows taken in a given order (out(k, ...) = in(order(k), ...)). The spatial
// reorder of grains and the removal of grains at the outlet both move every per-grain array, and
// the contact history with it, through this one kernel.
#pragma once

#include "base/types.hpp"

namespace barchan::kernels::dem {

// A View like `in` with `rows` rows (only the run-time extents are given to the constructor).
template <class ViewType>
ViewType allocate_like(const ViewType& in, int rows) {
  const auto alloc = Kokkos::view_alloc(Kokkos::WithoutInitializing, in.label());
  if constexpr (ViewType::rank_dynamic == 1)
    return ViewType(alloc, rows);
  else if constexpr (ViewType::rank_dynamic == 2)
    return ViewType(alloc, rows, in.extent(1));
  else
    return ViewType(alloc, rows, in.extent(1), in.extent(2));
}

// out(k, ...) = in(order(k), ...) for k < rows, into `out` (a spare the caller keeps), which is
// allocated like `in` only when its rows or columns differ: a reorder moves the rows without an
// allocation. `out` must not alias `in`.
template <class ViewType>
void gather_rows(const ViewType& in, const Kokkos::View<int*, MemSpace>& order, int rows,
                 ViewType& out) {
  constexpr int rank = static_cast<int>(ViewType::rank);
  static_assert(rank >= 1 && rank <= 3, "gather_rows handles Views of rank 1 to 3");
  bool fits = static_cast<int>(out.extent(0)) == rows && out.data() != nullptr;
  for (int r = 1; r < rank; ++r) fits = fits && out.extent(r) == in.extent(r);
  if (!fits) out = allocate_like(in, rows);
  if constexpr (rank == 1) {
    Kokkos::parallel_for(
        "dem::gather_rows1", RangePolicy(0, rows),
        KOKKOS_LAMBDA(const int k) { out(k) = in(order(k)); });
  } else if constexpr (rank == 2) {
    const int cols = static_cast<int>(in.extent(1));
    Kokkos::parallel_for(
        "dem::gather_rows2", RangePolicy(0, rows), KOKKOS_LAMBDA(const int k) {
          for (int c = 0; c < cols; ++c) out(k, c) = in(order(k), c);
        });
  } else {
    const int cols = static_cast<int>(in.extent(1));
    const int depth = static_cast<int>(in.extent(2));
    Kokkos::parallel_for(
        "dem::gather_rows3", RangePolicy(0, rows), KOKKOS_LAMBDA(const int k) {
          for (int c = 0; c < cols; ++c)
            for (int d = 0; d < depth; ++d) out(k, c, d) = in(order(k), c, d);
        });
  }
}

}  // namespace barchan::kernels::dem
