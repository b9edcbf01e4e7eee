// Pressure projection on the staggered grid: the cell divergence of the face velocities, and the
// correction u -= c grad(phi) with the face-centred gradient. Divergence and gradient are adjoint
// in the volume-weighted inner product (sum over cells of p div u = - sum over faces of V_face u
// grad p), so the projection is orthogonal and removes no kinetic energy but the divergent part.
// The volume-averaged form (CFDEM model A) constrains div(eps u) + d eps/dt = 0 instead, eps the
// fluid volume fraction on the faces and its rate at the centres: flux_divergence below.
#pragma once

#include "kernels/fluid/grid.hpp"

namespace barchan::kernels::fluid {

// Vel: a Velocity, or a VelocityAccess (grid.hpp) in the kernels whose k loop vectorises.
template <class Vel>
KOKKOS_INLINE_FUNCTION real cell_divergence(const Vel& vel, const GridViews& g, int i, int j,
                                            int k) {
  return (vel.u(i, j, k) - vel.u(i - 1, j, k)) * g.inv_dx +
         (vel.v(i, j, k) - vel.v(i, j - 1, k)) * g.inv_dy_cell(j) +
         (vel.w(i, j, k) - vel.w(i, j, k - 1)) * g.inv_dz;
}

// out = scale * div(u) in every interior cell, 1/s times scale.
inline void divergence(const Velocity& velocity, const GridViews& g, real scale,
                       const View3D<real>& divergence_out) {
  const VelocityAccess vel = velocity;
  const FieldAccess out = divergence_out;
  for_each_cell(
      "fluid::divergence", g, KOKKOS_LAMBDA(const int i, const int j, const int k) {
        out(i, j, k) = scale * cell_divergence(vel, g, i, j, k);
      });
}

// max |div u| over the interior cells, 1/s.
inline real max_abs_divergence(const Velocity& vel, const GridViews& g) {
  real largest = 0;
  Kokkos::parallel_reduce(
      "fluid::max_divergence", interior_cells(g),
      KOKKOS_LAMBDA(const int i, const int j, const int k, real& most) {
        const real d = compat::math::fabs(cell_divergence(vel, g, i, j, k));
        if (d > most) most = d;
      },
      Kokkos::Max<real>(largest));
  return largest;
}

// The residual of the volume-averaged continuity, div(eps_f u) + rate, in one cell (1/s).
template <class Vel, class Field>
KOKKOS_INLINE_FUNCTION real cell_continuity(const Vel& vel, const Vel& eps_f, const Field& rate,
                                            const GridViews& g, int i, int j, int k) {
  return (eps_f.u(i, j, k) * vel.u(i, j, k) - eps_f.u(i - 1, j, k) * vel.u(i - 1, j, k)) *
             g.inv_dx +
         (eps_f.v(i, j, k) * vel.v(i, j, k) - eps_f.v(i, j - 1, k) * vel.v(i, j - 1, k)) *
             g.inv_dy_cell(j) +
         (eps_f.w(i, j, k) * vel.w(i, j, k) - eps_f.w(i, j, k - 1) * vel.w(i, j, k - 1)) *
             g.inv_dz +
         rate(i, j, k);
}

// out = scale * (div(eps_f u) + rate) in every interior cell (eps_f's x and z ghosts filled).
inline void flux_divergence(const Velocity& velocity, const Velocity& face_fraction,
                            const View3D<real>& fraction_rate, const GridViews& g, real scale,
                            const View3D<real>& continuity_out) {
  const VelocityAccess vel = velocity, eps_f = face_fraction;
  const FieldAccess rate = fraction_rate, out = continuity_out;
  for_each_cell(
      "fluid::flux_divergence", g, KOKKOS_LAMBDA(const int i, const int j, const int k) {
        out(i, j, k) = scale * cell_continuity(vel, eps_f, rate, g, i, j, k);
      });
}

// max |div(eps_f u) + rate| over the interior cells, 1/s.
inline real max_abs_continuity(const Velocity& vel, const Velocity& eps_f, const View3D<real>& rate,
                               const GridViews& g) {
  real largest = 0;
  Kokkos::parallel_reduce(
      "fluid::max_continuity", interior_cells(g),
      KOKKOS_LAMBDA(const int i, const int j, const int k, real& most) {
        const real d = compat::math::fabs(cell_continuity(vel, eps_f, rate, g, i, j, k));
        if (d > most) most = d;
      },
      Kokkos::Max<real>(largest));
  return largest;
}

// u -= factor grad(phi) on the interior unknowns, and u += u_shift (a uniform streamwise velocity,
// divergence free: the flow-rate forcing). phi's ghosts must be filled.
inline void subtract_gradient(const Velocity& vel, const View3D<real>& phi, const GridViews& g,
                              real factor, real u_shift) {
  const FieldAccess u = vel.u, v = vel.v, w = vel.w, potential = phi;
  const auto inv_dy_face = g.inv_dy_face;
  const real fx = factor * g.inv_dx, fz = factor * g.inv_dz;
  const int ny = g.ny;
  for_each_cell(
      "fluid::projection", g, KOKKOS_LAMBDA(const int i, const int j, const int k) {
        const real p = potential(i, j, k);
        u(i, j, k) += u_shift - fx * (potential(i + 1, j, k) - p);
        w(i, j, k) -= fz * (potential(i, j, k + 1) - p);
        // Face ny is the wall: v there stays 0 (masked, so that the k loop has no branch).
        const real fy = j < ny ? factor * inv_dy_face(j) : real(0);
        v(i, j, k) -= fy * (potential(i, j + 1, k) - p);
      });
}

}  // namespace barchan::kernels::fluid
