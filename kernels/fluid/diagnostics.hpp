// Reductions over the fluid field: bulk velocity, kinetic energy, the advective and viscous
// time-step limits, the wall shear, and the plane averages the channel statistics accumulate.
#pragma once

#include "kernels/fluid/grid.hpp"

namespace barchan::kernels::fluid {

// Volume-weighted mean over the domain of a field on the interior cells (or on the u or w faces,
// whose control volumes have the cells' heights).
inline real volume_mean(const View3D<real>& f, const GridViews& g) {
  const auto dy = g.dy_cell;
  real sum = 0;
  Kokkos::parallel_reduce(
      "fluid::volume_mean", interior_cells(g),
      KOKKOS_LAMBDA(const int i, const int j, const int k, real& s) { s += f(i, j, k) * dy(j); },
      sum);
  return sum / (static_cast<real>(g.nx) * g.nz * g.ly);
}

// The bulk velocity U_b, the volume-weighted mean of u, m/s.
inline real bulk_velocity(const Velocity& vel, const GridViews& g) {
  return volume_mean(vel.u, g);
}

// The superficial bulk velocity of the volume-averaged form, the volume-weighted mean of eps u on
// the u faces (the flow rate per unit area), m/s.
inline real superficial_bulk_velocity(const Velocity& vel, const Velocity& eps_faces,
                                      const GridViews& g) {
  const auto u = vel.u, eu = eps_faces.u;
  const auto dy = g.dy_cell;
  real sum = 0;
  Kokkos::parallel_reduce(
      "fluid::superficial_bulk", interior_cells(g),
      KOKKOS_LAMBDA(const int i, const int j, const int k, real& s) {
        s += eu(i, j, k) * u(i, j, k) * dy(j);
      },
      sum);
  return sum / (static_cast<real>(g.nx) * g.nz * g.ly);
}

// Kinetic energy per unit mass integrated over the domain, 1/2 sum V_face u^2, m^5/s^2.
inline real kinetic_energy(const Velocity& vel, const GridViews& g) {
  const auto u = vel.u, v = vel.v, w = vel.w;
  const auto dy = g.dy_cell, dyf = g.dy_face;
  const int ny = g.ny;
  real sum = 0;
  Kokkos::parallel_reduce(
      "fluid::kinetic_energy", interior_cells(g),
      KOKKOS_LAMBDA(const int i, const int j, const int k, real& s) {
        s += dy(j) * (u(i, j, k) * u(i, j, k) + w(i, j, k) * w(i, j, k));
        if (j < ny) s += dyf(j) * v(i, j, k) * v(i, j, k);
      },
      sum);
  return real(0.5) * sum * g.dx * g.dz;
}

// max over cells of |u|/dx + |v|/dy + |w|/dz (face values), 1/s: CFL = dt times this.
inline real advective_rate(const Velocity& vel, const GridViews& g) {
  const auto u = vel.u, v = vel.v, w = vel.w;
  const auto inv_dy = g.inv_dy_cell;
  const real idx = g.inv_dx, idz = g.inv_dz;
  real largest = 0;
  Kokkos::parallel_reduce(
      "fluid::advective_rate", interior_cells(g),
      KOKKOS_LAMBDA(const int i, const int j, const int k, real& most) {
        const real r =
            compat::math::fmax(compat::math::fabs(u(i, j, k)), compat::math::fabs(u(i - 1, j, k))) *
                idx +
            compat::math::fmax(compat::math::fabs(v(i, j, k)), compat::math::fabs(v(i, j - 1, k))) *
                inv_dy(j) +
            compat::math::fmax(compat::math::fabs(w(i, j, k)), compat::math::fabs(w(i, j, k - 1))) *
                idz;
        if (r > most) most = r;
      },
      Kokkos::Max<real>(largest));
  return largest;
}

// Largest value of a cell field over the interior (the subgrid viscosity), 0 for an empty grid.
inline real max_interior(const View3D<real>& f, const GridViews& g) {
  real largest = 0;
  Kokkos::parallel_reduce(
      "fluid::max_interior", interior_cells(g),
      KOKKOS_LAMBDA(const int i, const int j, const int k, real& most) {
        if (f(i, j, k) > most) most = f(i, j, k);
      },
      Kokkos::Max<real>(largest));
  return largest;
}

// Plane mean of du/dy at the bottom wall and (for a no-slip top) minus it at the top, 1/s, from the
// first cell's u over its centre height (exact for the linear sublayer and the mirror ghost).
struct WallGradients {
  real bottom = 0, top = 0;
};
inline WallGradients mean_wall_gradients(const Velocity& vel, const GridViews& g) {
  const auto u = vel.u;
  const int ny = g.ny;
  const real u_top = g.top_velocity;
  real bottom = 0, top = 0;
  using Policy2D = Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<2>>;
  Kokkos::parallel_reduce(
      "fluid::wall_gradient_bottom", Policy2D({1, 1}, {g.nx + 1, g.nz + 1}),
      KOKKOS_LAMBDA(const int i, const int k, real& s) { s += u(i, 1, k); }, bottom);
  Kokkos::parallel_reduce(
      "fluid::wall_gradient_top", Policy2D({1, 1}, {g.nx + 1, g.nz + 1}),
      KOKKOS_LAMBDA(const int i, const int k, real& s) { s += u(i, ny, k) - u_top; }, top);
  const real n = static_cast<real>(g.nx) * g.nz;
  return {bottom / n / g.first_centre_height,
          g.top == WallType::no_slip ? top / n / g.last_centre_depth : real(0)};
}

// Per-plane sums over (i, k) of the cell-centred u, v, w, u^2, v^2, w^2 and u v, added to
// sums(j, 0..6) for j = 1..ny. One thread per plane: statistics are sampled every few steps.
inline constexpr int plane_moment_count = 7;
inline void add_plane_moments(const Velocity& vel, const GridViews& g, const View2D<real>& sums) {
  const auto u = vel.u, v = vel.v, w = vel.w;
  const int nx = g.nx, nz = g.nz;
  Kokkos::parallel_for(
      "fluid::plane_moments", RangePolicy(1, g.ny + 1), KOKKOS_LAMBDA(const int j) {
        real m[plane_moment_count] = {0, 0, 0, 0, 0, 0, 0};
        for (int i = 1; i <= nx; ++i)
          for (int k = 1; k <= nz; ++k) {
            const real uc = real(0.5) * (u(i, j, k) + u(i - 1, j, k));
            const real vc = real(0.5) * (v(i, j, k) + v(i, j - 1, k));
            const real wc = real(0.5) * (w(i, j, k) + w(i, j, k - 1));
            m[0] += uc;
            m[1] += vc;
            m[2] += wc;
            m[3] += uc * uc;
            m[4] += vc * vc;
            m[5] += wc * wc;
            m[6] += uc * vc;
          }
        for (int c = 0; c < plane_moment_count; ++c) sums(j, c) += m[c];
      });
}

// Per-cell sums of the same seven moments at the cell centres, added to sums(i-1, j-1, k-1, 0..6)
// (the window averages of docs/analyses.md, "Local flow statistics").
using CellMomentView = Kokkos::View<real****, Kokkos::LayoutRight, MemSpace>;
inline void add_cell_moments(const Velocity& vel, const GridViews& g, const CellMomentView& sums) {
  const auto u = vel.u, v = vel.v, w = vel.w;
  for_each_cell(
      "fluid::cell_moments", g, KOKKOS_LAMBDA(const int i, const int j, const int k) {
        const real uc = real(0.5) * (u(i, j, k) + u(i - 1, j, k));
        const real vc = real(0.5) * (v(i, j, k) + v(i, j - 1, k));
        const real wc = real(0.5) * (w(i, j, k) + w(i, j, k - 1));
        const real m[plane_moment_count] = {uc, vc, wc, uc * uc, vc * vc, wc * wc, uc * vc};
        for (int c = 0; c < plane_moment_count; ++c) sums(i - 1, j - 1, k - 1, c) += m[c];
      });
}

}  // namespace barchan::kernels::fluid
