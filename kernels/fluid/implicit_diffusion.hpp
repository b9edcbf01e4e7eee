// Implicit (Crank-Nicolson within each RK3 substep) wall-normal diffusion: solves
// (I - beta dt L) delta = rhs column by column, L = d/dy(nu_eff d/dy) discretised as in
// momentum.hpp, with the Thomas algorithm. The increment delta obeys the homogeneous form of the
// wall conditions (the wall velocities do not change within a step). Each (i, k) column is
// independent. Weighted (the volume-averaged form, momentum.hpp): the rows solve (eps I - beta dt
// L_eps) delta = rhs, rhs an increment of eps u, L_eps = d/dy(eps nu_eff d/dy) with eps weighted as
// in the momentum stage, so that delta comes out as the increment of u itself.
#pragma once

#include "kernels/fluid/boundaries.hpp"
#include "kernels/fluid/grid.hpp"

namespace barchan::kernels::fluid {

template <bool Subgrid, bool Weighted = false>
struct ImplicitDiffusion {
  // The fields as raw storage (grid.hpp, FieldAccess), so that the host's k loops vectorise.
  GridViews g;
  FieldAccess nu_sgs;
  VelocityAccess delta;  // in: right-hand sides; out: solutions
  FieldAccess scratch;   // the Thomas algorithm's modified upper diagonal
  real nu, beta_dt;
  real bottom_sign, top_sign;  // ghost increment = sign * first interior increment
  FieldAccess eps;             // fluid volume fraction at the centres, ghosts filled (Weighted)
  VelocityAccess eps_faces;    // ... on the faces (read when Weighted)

  KOKKOS_INLINE_FUNCTION real nus(int i, int j, int k) const {
    if constexpr (Subgrid)
      return nu_sgs(i, j, k);
    else
      return 0;
  }
  // eps at a centre or a face (1 unless Weighted).
  KOKKOS_INLINE_FUNCTION real at(const FieldAccess& f, int i, int j, int k) const {
    if constexpr (Weighted)
      return f(i, j, k);
    else
      return 1;
  }

  // The wall-normal metrics of row j, read once per row, so that the host's k loop holds no
  // loop-invariant load (which keeps it from vectorising).
  struct RowMetrics {
    real inv_dy_face_below, inv_dy_face, inv_dy_cell, inv_dy_cell_above;
  };
  KOKKOS_INLINE_FUNCTION RowMetrics row_metrics(int j) const {
    return {g.inv_dy_face(j - 1), g.inv_dy_face(j), g.inv_dy_cell(j), g.inv_dy_cell(j + 1)};
  }

  // Coefficients of row j of (I - beta dt L): a x(j-1) + b x(j) + c x(j+1) for each component at
  // (i, k), the wall conditions folded into the first and last rows.
  struct UCoefficients {};
  struct VCoefficients {};
  struct WCoefficients {};
  KOKKOS_INLINE_FUNCTION void coefficients(UCoefficients, int i, int j, int k, const RowMetrics& m,
                                           real& a, real& b, real& c) const {
    real nu_s = nu + real(0.25) * (nus(i, j - 1, k) + nus(i + 1, j - 1, k) + nus(i, j, k) +
                                   nus(i + 1, j, k));
    real nu_n = nu + real(0.25) * (nus(i, j, k) + nus(i + 1, j, k) + nus(i, j + 1, k) +
                                   nus(i + 1, j + 1, k));
    if constexpr (Weighted) {
      nu_s *=
          real(0.25) * (eps(i, j - 1, k) + eps(i + 1, j - 1, k) + eps(i, j, k) + eps(i + 1, j, k));
      nu_n *=
          real(0.25) * (eps(i, j, k) + eps(i + 1, j, k) + eps(i, j + 1, k) + eps(i + 1, j + 1, k));
    }
    tangential(j, m, at(eps_faces.u, i, j, k), nu_s, nu_n, a, b, c);
  }
  KOKKOS_INLINE_FUNCTION void coefficients(WCoefficients, int i, int j, int k, const RowMetrics& m,
                                           real& a, real& b, real& c) const {
    real nu_s = nu + real(0.25) * (nus(i, j - 1, k) + nus(i, j - 1, k + 1) + nus(i, j, k) +
                                   nus(i, j, k + 1));
    real nu_n = nu + real(0.25) * (nus(i, j, k) + nus(i, j, k + 1) + nus(i, j + 1, k) +
                                   nus(i, j + 1, k + 1));
    if constexpr (Weighted) {
      nu_s *=
          real(0.25) * (eps(i, j - 1, k) + eps(i, j - 1, k + 1) + eps(i, j, k) + eps(i, j, k + 1));
      nu_n *=
          real(0.25) * (eps(i, j, k) + eps(i, j, k + 1) + eps(i, j + 1, k) + eps(i, j + 1, k + 1));
    }
    tangential(j, m, at(eps_faces.w, i, j, k), nu_s, nu_n, a, b, c);
  }
  // v: faces 1..ny-1, v = 0 on the walls (faces 0 and ny).
  KOKKOS_INLINE_FUNCTION void coefficients(VCoefficients, int i, int j, int k, const RowMetrics& m,
                                           real& a, real& b, real& c) const {
    const real lower =
        -beta_dt * (nu + nus(i, j, k)) * at(eps, i, j, k) * m.inv_dy_cell * m.inv_dy_face;
    const real upper = -beta_dt * (nu + nus(i, j + 1, k)) * at(eps, i, j + 1, k) *
                       m.inv_dy_cell_above * m.inv_dy_face;
    b = at(eps_faces.v, i, j, k) - lower - upper;
    a = (j == 1 ? real(0) : real(1)) * lower;
    c = (j == g.ny - 1 ? real(0) : real(1)) * upper;
  }
  // diagonal: 1, or the face's eps when Weighted. The wall rows' corrections are multiplied by 0
  // or 1 instead of branched on, so that the host's k loop vectorises (the same values: x + 0 = x,
  // 1 x = x).
  KOKKOS_INLINE_FUNCTION void tangential(int j, const RowMetrics& m, real diagonal, real nu_s,
                                         real nu_n, real& a, real& b, real& c) const {
    a = -beta_dt * nu_s * m.inv_dy_face_below * m.inv_dy_cell;
    c = -beta_dt * nu_n * m.inv_dy_face * m.inv_dy_cell;
    b = diagonal - a - c;
    const real bottom = j == 1 ? real(1) : real(0), top = j == g.ny ? real(1) : real(0);
    b += bottom * (a * bottom_sign);
    b += top * (c * top_sign);
    a *= 1 - bottom;
    c *= 1 - top;
  }

  // One row j of the Thomas forward sweep at (i, k) (first row: no previous).
  template <class Component>
  KOKKOS_INLINE_FUNCTION void forward(Component which, const FieldAccess& x, int i, int j, int k,
                                      const RowMetrics& m, bool first) const {
    real a, b, c;
    coefficients(which, i, j, k, m, a, b, c);
    // Row j - 1 is read on the first row too (the ghost row, where a = 0), so that the host's k
    // loop has no branch and vectorises.
    const real later = first ? real(0) : real(1);
    const real inv = 1 / (b - later * (a * scratch(i, j - 1, k)));
    scratch(i, j, k) = c * inv;
    x(i, j, k) = (x(i, j, k) - later * (a * x(i, j - 1, k))) * inv;
  }

  // Device: one thread per (i, k) column.
  template <class Component>
  KOKKOS_INLINE_FUNCTION void column(Component which, const FieldAccess& x, int i, int k,
                                     int last) const {
    for (int j = 1; j <= last; ++j) forward(which, x, i, j, k, row_metrics(j), j == 1);
    for (int j = last - 1; j >= 1; --j) x(i, j, k) -= scratch(i, j, k) * x(i, j + 1, k);
  }
  KOKKOS_INLINE_FUNCTION void operator()(const int i, const int k) const {
    column(UCoefficients{}, delta.u, i, k, g.ny);
    column(WCoefficients{}, delta.w, i, k, g.ny);
    if (g.ny > 1) column(VCoefficients{}, delta.v, i, k, g.ny - 1);
  }

  // Host: one work item per x plane, the sweeps row by row with the independent k columns in the
  // inner, vectorised loop.
  template <class Component>
  void plane(Component which, const FieldAccess& x, int i, int last) const {
    const int nz = g.nz;
    for (int j = 1; j <= last; ++j) {
      const RowMetrics m = row_metrics(j);
      BARCHAN_INDEPENDENT_ITERATIONS
      for (int k = 1; k <= nz; ++k) forward(which, x, i, j, k, m, j == 1);
    }
    for (int j = last - 1; j >= 1; --j) {
      BARCHAN_INDEPENDENT_ITERATIONS
      for (int k = 1; k <= nz; ++k) x(i, j, k) -= scratch(i, j, k) * x(i, j + 1, k);
    }
  }
  void operator()(const int i) const {
    const ImplicitDiffusion local = *this;  // members in registers (for_each_cell in grid.hpp)
    local.plane(UCoefficients{}, local.delta.u, i, g.ny);
    local.plane(WCoefficients{}, local.delta.w, i, g.ny);
    if (g.ny > 1) local.plane(VCoefficients{}, local.delta.v, i, g.ny - 1);
  }
};

template <bool Subgrid, bool Weighted>
void run_implicit_diffusion(const ImplicitDiffusion<Subgrid, Weighted>& solve) {
  if constexpr (Kokkos::SpaceAccessibility<HostSpace, MemSpace>::accessible) {
    Kokkos::parallel_for("fluid::implicit_diffusion_y", RangePolicy(1, solve.g.nx + 1), solve);
  } else {
    using Policy2D = Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<2>>;
    Kokkos::parallel_for("fluid::implicit_diffusion_y",
                         Policy2D({1, 1}, {solve.g.nx + 1, solve.g.nz + 1}), solve);
  }
}

}  // namespace barchan::kernels::fluid
