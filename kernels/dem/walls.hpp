// The flat walls grains touch: planes small enough in number to travel by value into the kernels,
// the gap between a grain's surface and a plane, and the walls near each grain, which the
// neighbour list records at each build (neighbors.hpp) so that the contact kernel visits only
// those.
#pragma once

#include "base/types.hpp"
#include "base/vec3.hpp"

#include <cstdint>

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
// A grain's near walls are bits of one word.
static_assert(WallSet::max_walls <= 32, "the near walls of a grain are the bits of a uint32");

// Distance from the surface of a sphere (centre x, radius r) to the plane; < 0: overlap.
KOKKOS_FORCEINLINE_FUNCTION real surface_gap(const WallPlane& plane, const Vec3& x, real r) {
  return (x.x - plane.point[0]) * plane.normal[0] + (x.y - plane.point[1]) * plane.normal[1] +
         (x.z - plane.point[2]) * plane.normal[2] - r;
}

// The walls within `skin` of a sphere's surface: bit w for wall w. While the list lasts no grain
// moves more than skin / 2 (docs/numerics.md, "The DEM batch"), so a wall left out cannot be
// touched before the next build.
KOKKOS_FORCEINLINE_FUNCTION std::uint32_t near_walls(const WallSet& walls, const Vec3& x, real r,
                                                     real skin) {
  std::uint32_t near = 0;
  for (int w = 0; w < walls.count; ++w)
    if (surface_gap(walls.planes[w], x, r) < skin) near |= std::uint32_t(1) << w;
  return near;
}

}  // namespace barchan::kernels::dem
