// Ghost layers of the staggered fields: periodic copies in x and z, and the wall conditions in y.
// No-slip: the ghost tangential velocity is the mirror image -u (2 U_wall - u for a moving wall),
// which makes the linear interpolation to the wall exact because the ghost cell mirrors the first
// cell. Free-slip: the ghost repeats the first cell (du/dy = 0). Normal velocity: v = 0 on the
// walls.
#pragma once

#include "kernels/fluid/grid.hpp"

namespace barchan::kernels::fluid {

// How a cell-centred or tangential field continues across a wall: ghost = sign * first + offset.
struct WallMirror {
  real sign = -1, offset = 0;
};

inline WallMirror tangential_mirror(WallType type, real wall_velocity) {
  return type == WallType::no_slip ? WallMirror{-1, 2 * wall_velocity} : WallMirror{1, 0};
}

// Periodic copies in x (over all j, k) then in z (over all i and j): afterwards every ghost but
// the y ones is filled. On a block of a cut grid (g.periodic_x or g.periodic_z false) the ghosts
// across a cut are the caller's, exchanged with the neighbouring blocks (fluid_slabs.hpp): the x
// ones before this call, the z ones after it.
inline void fill_periodic_ghosts(const View3D<real>& f, const GridViews& g) {
  const int nx = g.nx, ny = g.ny, nz = g.nz;
  using Policy2D = Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<2>>;
  if (g.periodic_x)
    Kokkos::parallel_for(
        "fluid::ghosts_x", Policy2D({0, 0}, {ny + 2, nz + 2}),
        KOKKOS_LAMBDA(const int j, const int k) {
          f(0, j, k) = f(nx, j, k);
          f(nx + 1, j, k) = f(1, j, k);
        });
  if (g.periodic_z)
    Kokkos::parallel_for(
        "fluid::ghosts_z", Policy2D({0, 0}, {nx + 2, ny + 2}),
        KOKKOS_LAMBDA(const int i, const int j) {
          f(i, j, 0) = f(i, j, nz);
          f(i, j, nz + 1) = f(i, j, 1);
        });
}

// y ghosts of a cell-centred or tangential field (u, w, the subgrid viscosity), over all i and k.
inline void fill_wall_ghosts(const View3D<real>& f, const GridViews& g, WallMirror bottom,
                             WallMirror top) {
  const int ny = g.ny;
  using Policy2D = Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<2>>;
  Kokkos::parallel_for(
      "fluid::ghosts_y", Policy2D({0, 0}, {g.nx + 2, g.nz + 2}),
      KOKKOS_LAMBDA(const int i, const int k) {
        f(i, 0, k) = bottom.sign * f(i, 1, k) + bottom.offset;
        f(i, ny + 1, k) = top.sign * f(i, ny, k) + top.offset;
      });
}

// Wall-normal velocity: zero on both walls, the ghost above the top mirrors v(ny - 1).
inline void fill_normal_wall_ghosts(const View3D<real>& v, const GridViews& g) {
  const int ny = g.ny;
  using Policy2D = Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<2>>;
  Kokkos::parallel_for(
      "fluid::ghosts_v", Policy2D({0, 0}, {g.nx + 2, g.nz + 2}),
      KOKKOS_LAMBDA(const int i, const int k) {
        v(i, 0, k) = 0;
        v(i, ny, k) = 0;
        v(i, ny + 1, k) = -v(i, ny - 1, k);
      });
}

// Every ghost of the velocity field. The y pass runs last, over the periodic ghosts too, so corner
// ghosts agree with both neighbours.
inline void fill_velocity_ghosts(const Velocity& vel, const GridViews& g) {
  fill_periodic_ghosts(vel.u, g);
  fill_periodic_ghosts(vel.v, g);
  fill_periodic_ghosts(vel.w, g);
  fill_wall_ghosts(vel.u, g, tangential_mirror(g.bottom, 0),
                   tangential_mirror(g.top, g.top_velocity));
  fill_wall_ghosts(vel.w, g, tangential_mirror(g.bottom, 0), tangential_mirror(g.top, 0));
  fill_normal_wall_ghosts(vel.v, g);
}

// Ghosts of a cell-centred scalar with zero normal gradient at the walls (pressure).
inline void fill_scalar_ghosts(const View3D<real>& p, const GridViews& g) {
  fill_periodic_ghosts(p, g);
  fill_wall_ghosts(p, g, WallMirror{1, 0}, WallMirror{1, 0});
}

// Ghosts of the subgrid viscosity: it vanishes on a no-slip wall (antisymmetric ghost) and has zero
// gradient under a free-slip one.
inline void fill_viscosity_ghosts(const View3D<real>& nu, const GridViews& g) {
  fill_periodic_ghosts(nu, g);
  fill_wall_ghosts(nu, g, tangential_mirror(g.bottom, 0), tangential_mirror(g.top, 0));
}

}  // namespace barchan::kernels::fluid
