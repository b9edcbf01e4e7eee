// The grain arrays as the DEM kernels see them: a plain struct of Views (one per field, struct of
// arrays), the periodic box, and the minimum-image convention. core/grain_set.hpp owns them.
#pragma once

#include "core/types.hpp"
#include "kernels/common/vec3.hpp"

#include <cstdint>

namespace barchan::kernels::dem {

using Vec3View = Kokkos::View<real* [3], MemSpace>;
using RealView = Kokkos::View<real*, MemSpace>;
using IdView = Kokkos::View<std::int64_t*, MemSpace>;
using IntView = Kokkos::View<int*, MemSpace>;

struct GrainViews {
  Vec3View x, v, omega, force, torque;
  RealView radius, mass, inv_mass, inv_inertia;
  IdView id;    // global id, never reused
  IntView tag;  // origin tag (which pile a grain came from)
  int count = 0;
};

// The box the grains live in; periodic axes wrap, the others are bounded by walls or open.
struct Box {
  real lo[3] = {0, 0, 0};
  real hi[3] = {1, 1, 1};
  bool periodic[3] = {false, false, false};

  KOKKOS_INLINE_FUNCTION real length(int axis) const { return hi[axis] - lo[axis]; }

  // The shortest separation vector between two points under the periodic axes.
  KOKKOS_INLINE_FUNCTION Vec3 minimum_image(Vec3 d) const {
    real c[3] = {d.x, d.y, d.z};
    for (int a = 0; a < 3; ++a) {
      if (!periodic[a]) continue;
      const real l = hi[a] - lo[a];
      if (c[a] > real(0.5) * l) c[a] -= l;
      if (c[a] < real(-0.5) * l) c[a] += l;
    }
    return {c[0], c[1], c[2]};
  }

  // Wraps a position into [lo, hi) along the periodic axes.
  KOKKOS_INLINE_FUNCTION Vec3 wrap(Vec3 p) const {
    real c[3] = {p.x, p.y, p.z};
    for (int a = 0; a < 3; ++a) {
      if (!periodic[a]) continue;
      const real l = hi[a] - lo[a];
      if (c[a] >= hi[a]) c[a] -= l;
      if (c[a] < lo[a]) c[a] += l;
    }
    return {c[0], c[1], c[2]};
  }
};

}  // namespace barchan::kernels::dem
