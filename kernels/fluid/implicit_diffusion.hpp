// Implicit (Crank-Nicolson within each RK3 substep) wall-normal diffusion: solves
// (I - beta dt L) delta = rhs column by column, L = d/dy(nu_eff d/dy) discretised as in momentum.hpp,
// with the Thomas algorithm. The increment delta obeys the homogeneous form of the wall conditions
// (the wall velocities do not change within a step). Each (i, k) column is independent.
#pragma once

#include "kernels/fluid/boundaries.hpp"
#include "kernels/fluid/grid.hpp"

namespace barchan::kernels::fluid {

template <bool Subgrid>
struct ImplicitDiffusion {
  GridViews g;
  View3D<real> nu_sgs;
  Velocity delta;         // in: right-hand sides; out: solutions
  View3D<real> scratch;   // the Thomas algorithm's modified upper diagonal
  real nu, beta_dt;
  real bottom_sign, top_sign;  // ghost increment = sign * first interior increment

  KOKKOS_INLINE_FUNCTION real nus(int i, int j, int k) const {
    if constexpr (Subgrid) return nu_sgs(i, j, k);
    else return 0;
  }

  // Solves one column of a tridiagonal system a x(j-1) + b x(j) + c x(j+1) = r(j), j = first..last,
  // in place in `x`, given the coefficient functor coef(j, a, b, c).
  template <class Coefficients>
  KOKKOS_INLINE_FUNCTION void thomas(const View3D<real>& x, int i, int k, int first, int last,
                                     const Coefficients& coef) const {
    real a, b, c;
    coef(first, a, b, c);
    real inv = 1 / b;
    scratch(i, first, k) = c * inv;
    x(i, first, k) *= inv;
    for (int j = first + 1; j <= last; ++j) {
      coef(j, a, b, c);
      inv = 1 / (b - a * scratch(i, j - 1, k));
      scratch(i, j, k) = c * inv;
      x(i, j, k) = (x(i, j, k) - a * x(i, j - 1, k)) * inv;
    }
    for (int j = last - 1; j >= first; --j) x(i, j, k) -= scratch(i, j, k) * x(i, j + 1, k);
  }

  KOKKOS_INLINE_FUNCTION void operator()(const int i, const int k) const {
    const int ny = g.ny;
    const real bd = beta_dt;
    // u: edges (i, j) between cells i, i+1 and j, j+1.
    auto u_coef = [&](int j, real& a, real& b, real& c) {
      const real nu_s = nu + real(0.25) * (nus(i, j - 1, k) + nus(i + 1, j - 1, k) + nus(i, j, k) + nus(i + 1, j, k));
      const real nu_n = nu + real(0.25) * (nus(i, j, k) + nus(i + 1, j, k) + nus(i, j + 1, k) + nus(i + 1, j + 1, k));
      a = -bd * nu_s * g.inv_dy_face(j - 1) * g.inv_dy_cell(j);
      c = -bd * nu_n * g.inv_dy_face(j) * g.inv_dy_cell(j);
      b = 1 - a - c;
      if (j == 1) { b += a * bottom_sign; a = 0; }
      if (j == ny) { b += c * top_sign; c = 0; }
    };
    auto w_coef = [&](int j, real& a, real& b, real& c) {
      const real nu_s = nu + real(0.25) * (nus(i, j - 1, k) + nus(i, j - 1, k + 1) + nus(i, j, k) + nus(i, j, k + 1));
      const real nu_n = nu + real(0.25) * (nus(i, j, k) + nus(i, j, k + 1) + nus(i, j + 1, k) + nus(i, j + 1, k + 1));
      a = -bd * nu_s * g.inv_dy_face(j - 1) * g.inv_dy_cell(j);
      c = -bd * nu_n * g.inv_dy_face(j) * g.inv_dy_cell(j);
      b = 1 - a - c;
      if (j == 1) { b += a * bottom_sign; a = 0; }
      if (j == ny) { b += c * top_sign; c = 0; }
    };
    // v: faces 1..ny-1, v = 0 on the walls (faces 0 and ny).
    auto v_coef = [&](int j, real& a, real& b, real& c) {
      a = -bd * (nu + nus(i, j, k)) * g.inv_dy_cell(j) * g.inv_dy_face(j);
      c = -bd * (nu + nus(i, j + 1, k)) * g.inv_dy_cell(j + 1) * g.inv_dy_face(j);
      b = 1 - a - c;
      if (j == 1) a = 0;
      if (j == ny - 1) c = 0;
    };
    thomas(delta.u, i, k, 1, ny, u_coef);
    thomas(delta.w, i, k, 1, ny, w_coef);
    if (ny > 1) thomas(delta.v, i, k, 1, ny - 1, v_coef);
  }
};

template <bool Subgrid>
void run_implicit_diffusion(const ImplicitDiffusion<Subgrid>& solve) {
  using Policy2D = Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<2>>;
  Kokkos::parallel_for("fluid::implicit_diffusion_y",
                       Policy2D({1, 1}, {solve.g.nx + 1, solve.g.nz + 1}), solve);
}

}  // namespace barchan::kernels::fluid
