// Open grain boundaries: grains outside [lo, hi) along an open axis have left the domain (the
// paper's outlet at x = Lx; no influx). Counting them and listing the grains that stay.
#pragma once

#include "kernels/dem/grains.hpp"

namespace barchan::kernels::dem {

struct OpenAxes {
  bool open[3] = {false, false, false};

  KOKKOS_FORCEINLINE_FUNCTION bool outside(const Box& box, real x, real y, real z) const {
    const real p[3] = {x, y, z};
    for (int a = 0; a < 3; ++a)
      if (open[a] && (p[a] < box.lo[a] || p[a] >= box.hi[a])) return true;
    return false;
  }
};

struct Departures {
  int count = 0;
  real mass = 0;  // [kg]
};

inline Departures count_departures(const GrainViews& g, const Box& box, const OpenAxes& axes) {
  const auto x = g.x;
  const auto mass = g.mass;
  Departures d;
  Kokkos::parallel_reduce(
      "dem::count_departures", RangePolicy(0, g.count),
      KOKKOS_LAMBDA(const int i, int& count, real& m) {
        if (axes.outside(box, x(i, 0), x(i, 1), x(i, 2))) {
          ++count;
          m += mass(i);
        }
      },
      d.count, d.mass);
  return d;
}

// Indices of the grains that stay, in their current order (`kept` of them).
inline IntView staying_grains(const GrainViews& g, const Box& box, const OpenAxes& axes, int kept) {
  const auto x = g.x;
  IntView order("dem::staying", kept);
  Kokkos::parallel_scan(
      "dem::staying_scan", RangePolicy(0, g.count),
      KOKKOS_LAMBDA(const int i, int& running, const bool final) {
        if (axes.outside(box, x(i, 0), x(i, 1), x(i, 2))) return;
        if (final) order(running) = i;
        ++running;
      });
  return order;
}

}  // namespace barchan::kernels::dem
