// Copies of boxes of values between two arrays, each addressed by an affine map: the transfers of
// a decomposed fluid (core/fluid/fluid_slabs.cpp's boxes of a field, the decomposed Poisson
// solve's transposes in core/fluid/poisson_solver.cpp) between a field or a stage's lines and a
// packed buffer.
#pragma once

#include "base/kokkos_compat.hpp"

#include <cstddef>

namespace barchan::kernels::fluid {

// Where element (a, b, c) of a box lies in an array: base + a sa + b sb + c sc, counted in
// values (a complex value is one).
struct AffineMap {
  std::ptrdiff_t base = 0, sa = 0, sb = 0, sc = 0;
  KOKKOS_INLINE_FUNCTION std::ptrdiff_t operator()(int a, int b, int c) const {
    return base + a * sa + b * sb + c * sc;
  }
};
// A box of n0 x n1 x n2 values packed row-major.
inline AffineMap packed_box(int n1, int n2) {
  return {0, static_cast<std::ptrdiff_t>(n1) * n2, n2, 1};
}
// Cells (i0 + a, b, k0 + c) of a LayoutRight (i, j, k) field.
template <class Field>
AffineMap field_box(const Field& f, int i0, int k0) {
  const auto s0 = static_cast<std::ptrdiff_t>(f.stride_0());
  return {i0 * s0 + k0, s0, static_cast<std::ptrdiff_t>(f.stride_1()), 1};
}

// to[to_at(a, b, c)] = scale from[from_at(a, b, c)] (with Add, to[...] += scale from[...]) for
// the box n0 x n1 x n2, Values doubles a value (1 real, 2 complex), in the execution space Exec.
// On host backends a work item is a run along c, a plain strided loop (a 3D MDRange's tiles cost
// 4x the instructions there); on devices every value has its thread.
template <class Exec, int Values, bool Add = false>
void copy_box(double* to, AffineMap to_at, const double* from, AffineMap from_at, int n0, int n1,
              int n2, double scale = 1) {
  if (n0 <= 0 || n1 <= 0 || n2 <= 0) return;
  if constexpr (Kokkos::SpaceAccessibility<HostSpace, typename Exec::memory_space>::accessible) {
    Kokkos::parallel_for(
        "fluid::box_copy", Kokkos::RangePolicy<Exec>(0, n0 * n1), KOKKOS_LAMBDA(const int run) {
          const int a = run / n1, b = run % n1;
          double* t = to + to_at(a, b, 0) * Values;
          const double* f = from + from_at(a, b, 0) * Values;
          const std::ptrdiff_t ts = to_at.sc * Values, fs = from_at.sc * Values;
          for (int c = 0; c < n2; ++c)
            for (int v = 0; v < Values; ++v)
              t[c * ts + v] = Add ? t[c * ts + v] + scale * f[c * fs + v] : scale * f[c * fs + v];
        });
  } else {
    Kokkos::parallel_for(
        "fluid::box_copy", Kokkos::MDRangePolicy<Exec, Kokkos::Rank<3>>({0, 0, 0}, {n0, n1, n2}),
        KOKKOS_LAMBDA(const int a, const int b, const int c) {
          const std::ptrdiff_t t = to_at(a, b, c) * Values, f = from_at(a, b, c) * Values;
          for (int v = 0; v < Values; ++v)
            to[t + v] = Add ? to[t + v] + scale * from[f + v] : scale * from[f + v];
        });
  }
}

}  // namespace barchan::kernels::fluid
