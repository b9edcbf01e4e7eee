// Whole-array kernels on 1-D Views: the STREAM triad (memory-bandwidth reference of every roofline
// figure), and the global sum and max-abs reductions that diagnostics are built from.
#pragma once

#include "base/kokkos_compat.hpp"
#include "base/types.hpp"

namespace barchan::kernels {

// STREAM triad (McCalpin): a(i) = b(i) + scalar * c(i). Moves 3 * sizeof(real) bytes per entry
// (two loads, one store; write-allocate traffic not counted, as STREAM reports it).
inline void stream_triad(const View1D<real>& a, const View1D<const real>& b,
                         const View1D<const real>& c, real scalar) {
  Kokkos::parallel_for(
      "common::stream_triad", RangePolicy(0, a.extent(0)),
      KOKKOS_LAMBDA(const std::size_t i) { a(i) = b(i) + scalar * c(i); });
}

inline real sum(const View1D<const real>& x) {
  real total = 0;
  Kokkos::parallel_reduce(
      "common::sum", RangePolicy(0, x.extent(0)),
      KOKKOS_LAMBDA(const std::size_t i, real& partial) { partial += x(i); }, total);
  return total;
}

inline real max_abs(const View1D<const real>& x) {
  real largest = 0;
  Kokkos::parallel_reduce(
      "common::max_abs", RangePolicy(0, x.extent(0)),
      KOKKOS_LAMBDA(const std::size_t i, real& partial) {
        const real magnitude = compat::math::fabs(x(i));
        if (magnitude > partial) partial = magnitude;
      },
      Kokkos::Max<real>(largest));
  return largest;
}

}  // namespace barchan::kernels
