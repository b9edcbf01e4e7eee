// The variable-coefficient pressure operator div(b grad phi) on the staggered grid, b given on the
// faces (the fluid volume fraction of the volume-averaged equations, CFDEM's model A), with the
// pieces of its preconditioned conjugate-gradient solve (core/fluid/weighted_poisson.hpp): periodic
// in x and z, no flux through the walls, as the constant-coefficient operator of
// poisson_solver.hpp.
#pragma once

#include "kernels/fluid/grid.hpp"

namespace barchan::kernels::fluid {

// out = -V div(b grad phi) on the interior cells (V the cell volume; the sign and the volume make
// the operator symmetric and positive semi-definite). phi's and b's x and z ghosts must be filled.
inline void apply_weighted_laplacian(const View3D<real>& phi, const Velocity& b, const GridViews& g,
                                     const View3D<real>& out) {
  const auto bu = b.u, bv = b.v, bw = b.w;
  const int ny = g.ny;
  const real idx = g.inv_dx, idz = g.inv_dz, area = g.dx * g.dz;
  const auto inv_dy_face = g.inv_dy_face, dy_cell = g.dy_cell;
  for_each_cell(
      "fluid::weighted_laplacian", g, KOKKOS_LAMBDA(const int i, const int j, const int k) {
        const real p = phi(i, j, k);
        const real east = bu(i, j, k) * (phi(i + 1, j, k) - p) * idx;
        const real west = bu(i - 1, j, k) * (p - phi(i - 1, j, k)) * idx;
        const real top = bw(i, j, k) * (phi(i, j, k + 1) - p) * idz;
        const real bottom = bw(i, j, k - 1) * (p - phi(i, j, k - 1)) * idz;
        const real north = j < ny ? bv(i, j, k) * (phi(i, j + 1, k) - p) * inv_dy_face(j) : real(0);
        const real south =
            j > 1 ? bv(i, j - 1, k) * (p - phi(i, j - 1, k)) * inv_dy_face(j - 1) : real(0);
        // V div(flux) = dy (dz (east - west) + dx (top - bottom)) + dx dz (north - south)
        out(i, j, k) =
            -(dy_cell(j) * (g.dz * (east - west) + g.dx * (top - bottom)) + area * (north - south));
      });
}

// The mean of a face or cell field over each row j = 1..ny (the x-z plane), into out(j) (out(0)
// untouched). One work item per row.
inline void plane_means(const View3D<real>& f, const GridViews& g, const View1D<real>& out) {
  const int nx = g.nx, nz = g.nz;
  const real inv_count = real(1) / (static_cast<real>(nx) * nz);
  Kokkos::parallel_for(
      "fluid::plane_means", RangePolicy(1, g.ny + 1), KOKKOS_LAMBDA(const int j) {
        real sum = 0;
        for (int i = 1; i <= nx; ++i)
          for (int k = 1; k <= nz; ++k) sum += f(i, j, k);
        out(j) = sum * inv_count;
      });
}

// sum over the interior cells of a b.
inline real interior_dot(const View3D<real>& a, const View3D<real>& b, const GridViews& g) {
  real sum = 0;
  Kokkos::parallel_reduce(
      "fluid::interior_dot", interior_cells(g),
      KOKKOS_LAMBDA(const int i, const int j, const int k, real& s) {
        s += a(i, j, k) * b(i, j, k);
      },
      sum);
  return sum;
}

// y += alpha x on the interior cells.
inline void interior_axpy(real alpha, const View3D<real>& x, const View3D<real>& y,
                          const GridViews& g) {
  for_each_cell(
      "fluid::interior_axpy", g,
      KOKKOS_LAMBDA(const int i, const int j, const int k) { y(i, j, k) += alpha * x(i, j, k); });
}

// p = z + beta p on the interior cells.
inline void interior_xpby(const View3D<real>& z, real beta, const View3D<real>& p,
                          const GridViews& g) {
  for_each_cell(
      "fluid::interior_xpby", g, KOKKOS_LAMBDA(const int i, const int j, const int k) {
        p(i, j, k) = z(i, j, k) + beta * p(i, j, k);
      });
}

// out = scale * (f + shift) V on the interior cells (V the cell volume).
inline void times_volume(const View3D<real>& f, real shift, real scale, const GridViews& g,
                         const View3D<real>& out) {
  const auto dy_cell = g.dy_cell;
  const real area = g.dx * g.dz;
  for_each_cell(
      "fluid::times_volume", g, KOKKOS_LAMBDA(const int i, const int j, const int k) {
        out(i, j, k) = scale * (f(i, j, k) + shift) * area * dy_cell(j);
      });
}

// f += c on the interior cells.
inline void add_constant(const View3D<real>& f, real c, const GridViews& g) {
  for_each_cell(
      "fluid::add_constant", g,
      KOKKOS_LAMBDA(const int i, const int j, const int k) { f(i, j, k) += c; });
}

// out = scale * f / V on the interior cells (V the cell volume).
inline void divide_by_volume(const View3D<real>& f, real scale, const GridViews& g,
                             const View3D<real>& out) {
  const auto inv_dy_cell = g.inv_dy_cell;
  const real inv_area = g.inv_dx * g.inv_dz;
  for_each_cell(
      "fluid::divide_by_volume", g, KOKKOS_LAMBDA(const int i, const int j, const int k) {
        out(i, j, k) = scale * f(i, j, k) * inv_area * inv_dy_cell(j);
      });
}

}  // namespace barchan::kernels::fluid
