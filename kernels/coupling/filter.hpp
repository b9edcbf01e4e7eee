// The grain-to-grid filter: a smooth, compactly supported kernel integrated exactly over each
// control volume, so that the weights of one grain sum to one on any grid (uniform or stretched)
// and a grain spreads over every cell its kernel covers, however small those cells are.
//
// The kernel is separable, a product of the 1D cosine bell K(s) = (1 + cos(pi s / h)) / (2 h) for
// |s| < h (C1, compact support [-h, h]). The weight of a control volume [a, b] along an axis is
// C(b - p) - C(a - p) with the closed-form integral C of K, so the weights along an axis telescope
// to C(+h) - C(-h) = 1: the projection conserves solid volume and momentum to round-off, with no
// sub-sampling error (CFDEM's "divided" model samples 29 points per grain; here the integral is
// exact). Periodic axes wrap the control volume indices. At the walls of the bounded wall-normal
// axis the kernel is mirrored (the method of images), which keeps the weights' sum at one and a
// uniform bed uniform up to the wall, where a truncated kernel would pile volume into the first
// cells. The filter half width h is a few grain diameters (coupling.kernel_width), so a bed of
// grains larger than the wall cells gives a smooth volume fraction that never exceeds the
// packing it averages.
#pragma once

#include "base/kokkos_compat.hpp"
#include "base/types.hpp"

namespace barchan::kernels::coupling {

// The most control volumes one grain's kernel may cover along an axis (checked on the host before
// any kernel runs, coupling.cpp).
inline constexpr int max_filter_span = 48;

// Integral of the cosine bell from -h to s: 0 below -h, 1 above h.
KOKKOS_INLINE_FUNCTION real bell_integral(real s, real h) {
  if (s <= -h) return 0;
  if (s >= h) return 1;
  return (s + h) / (2 * h) + compat::math::sin(real(M_PI) * s / h) / (2 * real(M_PI));
}

// The weights of one grain along one axis: control volumes first .. first + count - 1 (indices
// before wrapping on a periodic axis).
struct AxisWeights {
  int first = 0, count = 0;
  real w[max_filter_span];
};

// A uniform periodic axis of n control volumes of width d, volume m (1-based) spanning
// [offset + (m - 1) d, offset + m d]; indices are wrapped by wrap_index.
KOKKOS_INLINE_FUNCTION AxisWeights uniform_axis_weights(real p, real h, real d, real offset) {
  AxisWeights a;
  a.first = static_cast<int>(compat::math::floor((p - h - offset) / d)) + 1;
  const int last = static_cast<int>(compat::math::floor((p + h - offset) / d)) + 1;
  a.count = last - a.first + 1;
  if (a.count > max_filter_span) a.count = max_filter_span;  // prevented by the host check
  // Each edge's integral once: w[m] = C(upper edge) - C(lower edge).
  real below = bell_integral(offset + (a.first - 1) * d - p, h);
  for (int m = 0; m < a.count; ++m) {
    const real above = bell_integral(offset + (a.first + m) * d - p, h);
    a.w[m] = above - below;
    below = above;
  }
  return a;
}

// Index 1..n of a periodic axis for any integer index.
KOKKOS_INLINE_FUNCTION int wrap_index(int m, int n) {
  const int r = (m - 1) % n;
  return (r < 0 ? r + n : r) + 1;
}

// The first index e in [lo, hi] with edges(e) > y, by bisection (edges increasing); hi when none.
template <class Edges>
KOKKOS_INLINE_FUNCTION int upper_edge(const Edges& edges, int lo, int hi, real y) {
  while (lo < hi) {
    const int mid = (lo + hi) / 2;
    if (edges(mid) > y)
      hi = mid;
    else
      lo = mid + 1;
  }
  return lo;
}

// A bounded axis [0, length] with n control volumes, volume m spanning [edges(m - 1), edges(m)]
// (edges(0) = 0, edges(n) = length). The kernel is mirrored at both ends: images at -p and
// 2 length - p (h < length, checked on the host).
template <class Edges>
KOKKOS_INLINE_FUNCTION AxisWeights mirrored_axis_weights(real p, real h, const Edges& edges, int n,
                                                         real length) {
  AxisWeights a;
  const real lo = p - h > 0 ? p - h : real(0);
  const real hi = p + h < length ? p + h : length;
  a.first = upper_edge(edges, 1, n, lo);
  const int last = upper_edge(edges, a.first, n, hi);
  a.count = last - a.first + 1;
  if (a.count > max_filter_span) a.count = max_filter_span;  // prevented by the host check
  // The integral of the kernel and its two images below each edge, once per edge.
  auto below_edge = [&](real e) {
    return bell_integral(e - p, h) + bell_integral(e + p, h) + bell_integral(e - 2 * length + p, h);
  };
  real below = below_edge(edges(a.first - 1));
  for (int m = 0; m < a.count; ++m) {
    const real above = below_edge(edges(a.first + m));
    a.w[m] = above - below;
    below = above;
  }
  return a;
}

}  // namespace barchan::kernels::coupling
