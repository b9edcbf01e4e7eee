// The explicit momentum right-hand side on the staggered grid and its low-storage RK3 combination.
//
// Advection: the symmetry-preserving divergence form of Verstappen & Veldman (2003, J. Comput.
// Phys. 187, 343), which on a uniform grid is the divergence form of Harlow & Welch / Morinishi et
// al. (1998, J. Comput. Phys. 143, 90). Each face's control volume takes its advecting mass fluxes
// as the area-weighted sums of the neighbouring cells' face fluxes and the advected velocity as the
// plain mean of the two velocities either side. The discrete convective operator is then
// skew-symmetric in the volume-weighted inner product on any stretched grid, so advection conserves
// kinetic energy whenever the discrete divergence vanishes.
//
// Diffusion: div(2 nu_eff S) with nu_eff = nu + nu_sgs, nu_sgs at cell centres and averaged to the
// cell edges for the shear stresses. With implicit wall-normal diffusion the term d/dy(nu_eff
// du_i/dy) of every component is left out here and handled by implicit_diffusion.hpp.
//
// Volume-averaged form (CFDEM model A, Zhou et al. 2010, J. Fluid Mech. 661, 482; Weighted): the
// stage evaluates the right-hand side of d(eps u)/dt = -div(eps u u) + div(eps 2 nu_eff S) + eps G
// + source, with the fluid volume fraction eps at the cell centres and on the faces
// (core/fluid/fluid_solver.hpp): the advecting mass fluxes become eps u on the faces (the same
// area-weighted sums, so the operator keeps its skew-symmetric structure), each stress is weighted
// by eps where it lives (centres for the normal stresses, the mean of the four cells on an edge for
// the shear stresses, as nu_sgs), the body force by the face's eps; the source (the grains'
// reaction per unit volume) is not weighted. delta is then an increment of eps u.
//
// Low-storage RK3 (Spalart, Moser & Rogers 1991, J. Comput. Phys. 96, 297): substep s advances
//   u' - u_s = dt [gamma_s H(u_s) + zeta_s H(u_{s-1}) + alpha_s L u_s + beta_s L u'] -
//   (alpha_s+beta_s) dt grad(phi)
// with H the explicit terms, L the implicit wall-normal diffusion.
#pragma once

#include "kernels/fluid/grid.hpp"

namespace barchan::kernels::fluid {

struct RK3Coefficients {
  real gamma, zeta, alpha, beta;
};
inline constexpr RK3Coefficients rk3_substeps[3] = {
    {8.0 / 15.0, 0.0, 4.0 / 15.0, 4.0 / 15.0},
    {5.0 / 12.0, -17.0 / 60.0, 1.0 / 15.0, 1.0 / 15.0},
    {3.0 / 4.0, -5.0 / 12.0, 1.0 / 6.0, 1.0 / 6.0}};

// Uniform body force per unit mass (the mean pressure gradient of the forcing), m/s^2.
struct BodyForce {
  real x = 0, y = 0, z = 0;
};

// What one RK3 substep's explicit stage needs. The template flags keep switched-off terms out of
// the inner loop: ImplicitY (wall-normal diffusion left to the tridiagonal solve), Subgrid (read
// nu_sgs), Source (add the momentum source field, force per unit mass on the faces), Weighted (the
// volume-averaged form above).
template <bool ImplicitY, bool Subgrid, bool Source, bool Weighted = false>
struct MomentumStage {
  // The fields as raw storage (grid.hpp, FieldAccess), so that the host's k loop vectorises.
  GridViews g;
  VelocityAccess vel;       // u_s, ghosts filled
  FieldAccess nu_sgs;       // cell centres, ghosts filled (read only when Subgrid)
  VelocityAccess source;    // read only when Source
  VelocityAccess previous;  // in: H(u_{s-1}); out: H(u_s)
  VelocityAccess delta;     // out: dt [gamma H(u_s) + zeta H(u_{s-1}) + (alpha + beta) L u_s]
  real nu;
  BodyForce body;
  RK3Coefficients rk;
  real dt;
  FieldAccess eps;           // fluid volume fraction at the centres, ghosts filled (Weighted)
  VelocityAccess eps_faces;  // ... on the faces, ghosts filled (read when Weighted)

  KOKKOS_INLINE_FUNCTION real nus(int i, int j, int k) const {
    if constexpr (Subgrid)
      return nu_sgs(i, j, k);
    else
      return 0;
  }
  // Effective viscosity at a cell centre, times eps there when Weighted.
  KOKKOS_INLINE_FUNCTION real nuc(int i, int j, int k) const {
    if constexpr (Weighted)
      return (nu + nus(i, j, k)) * eps(i, j, k);
    else
      return nu + nus(i, j, k);
  }
  // The mean of a cell field over the four cells around an edge: (i, j, k), one cell further along
  // axis a, one along axis b, and one along both (axes 0 x, 1 y, 2 z).
  KOKKOS_INLINE_FUNCTION static real edge_mean(const FieldAccess& f, int i, int j, int k, int a,
                                               int b) {
    const int ai = a == 0, aj = a == 1, ak = a == 2, bi = b == 0, bj = b == 1, bk = b == 2;
    return real(0.25) * (f(i, j, k) + f(i + ai, j + aj, k + ak) + f(i + bi, j + bj, k + bk) +
                         f(i + ai + bi, j + aj + bj, k + ak + bk));
  }
  // Effective viscosity on the edge those four cells share (their mean nu_sgs), times their mean
  // eps when Weighted.
  KOKKOS_INLINE_FUNCTION real nu_edge(int i, int j, int k, int a, int b) const {
    real n = nu;
    if constexpr (Subgrid) n += edge_mean(nu_sgs, i, j, k, a, b);
    if constexpr (Weighted) n *= edge_mean(eps, i, j, k, a, b);
    return n;
  }
  KOKKOS_INLINE_FUNCTION real nu_xy(int i, int j, int k) const { return nu_edge(i, j, k, 0, 1); }
  KOKKOS_INLINE_FUNCTION real nu_xz(int i, int j, int k) const { return nu_edge(i, j, k, 0, 2); }
  KOKKOS_INLINE_FUNCTION real nu_yz(int i, int j, int k) const { return nu_edge(i, j, k, 1, 2); }
  // The advecting mass fluxes: the face velocities, times the face's eps when Weighted.
  KOKKOS_INLINE_FUNCTION real flux_u(int i, int j, int k) const {
    if constexpr (Weighted)
      return eps_faces.u(i, j, k) * vel.u(i, j, k);
    else
      return vel.u(i, j, k);
  }
  KOKKOS_INLINE_FUNCTION real flux_v(int i, int j, int k) const {
    if constexpr (Weighted)
      return eps_faces.v(i, j, k) * vel.v(i, j, k);
    else
      return vel.v(i, j, k);
  }
  KOKKOS_INLINE_FUNCTION real flux_w(int i, int j, int k) const {
    if constexpr (Weighted)
      return eps_faces.w(i, j, k) * vel.w(i, j, k);
    else
      return vel.w(i, j, k);
  }
  // The body force on a face (times the face's eps when Weighted).
  KOKKOS_INLINE_FUNCTION real body_on(const FieldAccess& face_eps, real force, int i, int j,
                                      int k) const {
    if constexpr (Weighted)
      return face_eps(i, j, k) * force;
    else
      return force;
  }

  KOKKOS_FORCEINLINE_FUNCTION void combine(const FieldAccess& prev, const FieldAccess& out, int i,
                                           int j, int k, real h, real implicit_part) const {
    const real d =
        dt * (rk.gamma * h + rk.zeta * prev(i, j, k) + (rk.alpha + rk.beta) * implicit_part);
    prev(i, j, k) = h;
    out(i, j, k) = d;
  }

  // Force-inlined so that the host row loop (grid.hpp for_each_cell) can vectorise over k.
  KOKKOS_FORCEINLINE_FUNCTION void operator()(const int i, const int j, const int k) const {
    const auto& u = vel.u;
    const auto& v = vel.v;
    const auto& w = vel.w;
    const real idx = g.inv_dx, idz = g.inv_dz;
    const real idy = g.inv_dy_cell(j);
    const real idyf_n = g.inv_dy_face(j), idyf_s = g.inv_dy_face(j - 1);

    // ---- u on face (i, j, k) -------------------------------------------------------------------
    {
      // Advecting fluxes (*_flux) and advected velocities at the control volume's faces.
      const real ue = real(0.5) * (u(i, j, k) + u(i + 1, j, k));
      const real uw = real(0.5) * (u(i - 1, j, k) + u(i, j, k));
      const real ue_flux = real(0.5) * (flux_u(i, j, k) + flux_u(i + 1, j, k));
      const real uw_flux = real(0.5) * (flux_u(i - 1, j, k) + flux_u(i, j, k));
      const real vn = real(0.5) * (flux_v(i, j, k) + flux_v(i + 1, j, k));
      const real vs = real(0.5) * (flux_v(i, j - 1, k) + flux_v(i + 1, j - 1, k));
      const real wt = real(0.5) * (flux_w(i, j, k) + flux_w(i + 1, j, k));
      const real wb = real(0.5) * (flux_w(i, j, k - 1) + flux_w(i + 1, j, k - 1));
      const real advection = (ue_flux * ue - uw_flux * uw) * idx +
                             (vn * real(0.5) * (u(i, j, k) + u(i, j + 1, k)) -
                              vs * real(0.5) * (u(i, j - 1, k) + u(i, j, k))) *
                                 idy +
                             (wt * real(0.5) * (u(i, j, k) + u(i, j, k + 1)) -
                              wb * real(0.5) * (u(i, j, k - 1) + u(i, j, k))) *
                                 idz;
      const real dudy_n = (u(i, j + 1, k) - u(i, j, k)) * idyf_n;
      const real dudy_s = (u(i, j, k) - u(i, j - 1, k)) * idyf_s;
      const real nu_n = nu_xy(i, j, k), nu_s = nu_xy(i, j - 1, k);
      const real xx = 2 *
                      (nuc(i + 1, j, k) * (u(i + 1, j, k) - u(i, j, k)) -
                       nuc(i, j, k) * (u(i, j, k) - u(i - 1, j, k))) *
                      idx * idx;
      const real tau_n =
          nu_n * ((ImplicitY ? real(0) : dudy_n) + (v(i + 1, j, k) - v(i, j, k)) * idx);
      const real tau_s =
          nu_s * ((ImplicitY ? real(0) : dudy_s) + (v(i + 1, j - 1, k) - v(i, j - 1, k)) * idx);
      const real tau_t = nu_xz(i, j, k) * ((u(i, j, k + 1) - u(i, j, k)) * idz +
                                           (w(i + 1, j, k) - w(i, j, k)) * idx);
      const real tau_b = nu_xz(i, j, k - 1) * ((u(i, j, k) - u(i, j, k - 1)) * idz +
                                               (w(i + 1, j, k - 1) - w(i, j, k - 1)) * idx);
      real h = -advection + xx + (tau_n - tau_s) * idy + (tau_t - tau_b) * idz +
               body_on(eps_faces.u, body.x, i, j, k);
      if constexpr (Source) h += source.u(i, j, k);
      const real implicit_part = ImplicitY ? (nu_n * dudy_n - nu_s * dudy_s) * idy : real(0);
      combine(previous.u, delta.u, i, j, k, h, implicit_part);
    }

    // ---- w on face (i, j, k) -------------------------------------------------------------------
    {
      const real wt = real(0.5) * (w(i, j, k) + w(i, j, k + 1));
      const real wb = real(0.5) * (w(i, j, k - 1) + w(i, j, k));
      const real wt_flux = real(0.5) * (flux_w(i, j, k) + flux_w(i, j, k + 1));
      const real wb_flux = real(0.5) * (flux_w(i, j, k - 1) + flux_w(i, j, k));
      const real ue = real(0.5) * (flux_u(i, j, k) + flux_u(i, j, k + 1));
      const real uw = real(0.5) * (flux_u(i - 1, j, k) + flux_u(i - 1, j, k + 1));
      const real vn = real(0.5) * (flux_v(i, j, k) + flux_v(i, j, k + 1));
      const real vs = real(0.5) * (flux_v(i, j - 1, k) + flux_v(i, j - 1, k + 1));
      const real advection = (wt_flux * wt - wb_flux * wb) * idz +
                             (ue * real(0.5) * (w(i, j, k) + w(i + 1, j, k)) -
                              uw * real(0.5) * (w(i - 1, j, k) + w(i, j, k))) *
                                 idx +
                             (vn * real(0.5) * (w(i, j, k) + w(i, j + 1, k)) -
                              vs * real(0.5) * (w(i, j - 1, k) + w(i, j, k))) *
                                 idy;
      const real dwdy_n = (w(i, j + 1, k) - w(i, j, k)) * idyf_n;
      const real dwdy_s = (w(i, j, k) - w(i, j - 1, k)) * idyf_s;
      const real nu_n = nu_yz(i, j, k), nu_s = nu_yz(i, j - 1, k);
      const real zz = 2 *
                      (nuc(i, j, k + 1) * (w(i, j, k + 1) - w(i, j, k)) -
                       nuc(i, j, k) * (w(i, j, k) - w(i, j, k - 1))) *
                      idz * idz;
      const real tau_e = nu_xz(i, j, k) * ((w(i + 1, j, k) - w(i, j, k)) * idx +
                                           (u(i, j, k + 1) - u(i, j, k)) * idz);
      const real tau_w = nu_xz(i - 1, j, k) * ((w(i, j, k) - w(i - 1, j, k)) * idx +
                                               (u(i - 1, j, k + 1) - u(i - 1, j, k)) * idz);
      const real tau_n =
          nu_n * ((ImplicitY ? real(0) : dwdy_n) + (v(i, j, k + 1) - v(i, j, k)) * idz);
      const real tau_s =
          nu_s * ((ImplicitY ? real(0) : dwdy_s) + (v(i, j - 1, k + 1) - v(i, j - 1, k)) * idz);
      real h = -advection + zz + (tau_e - tau_w) * idx + (tau_n - tau_s) * idy +
               body_on(eps_faces.w, body.z, i, j, k);
      if constexpr (Source) h += source.w(i, j, k);
      const real implicit_part = ImplicitY ? (nu_n * dwdy_n - nu_s * dwdy_s) * idy : real(0);
      combine(previous.w, delta.w, i, j, k, h, implicit_part);
    }

    // ---- v on face (i, j, k), the upper face of the cell. Face ny is the top wall: computed all
    // the same (its stencil stays inside the ghost layer) and masked to zero, so that the k loop
    // has no branch and vectorises.
    {
      const real on_face = j < g.ny ? real(1) : real(0);
      const real dy_lo = g.dy_cell(j), dy_hi = g.dy_cell(j + 1);
      const real idyf = idyf_n;
      // Mass fluxes through the v control volume's x and z faces: area-weighted over the two cells.
      const real ue = real(0.5) * (flux_u(i, j, k) * dy_lo + flux_u(i, j + 1, k) * dy_hi) * idyf;
      const real uw =
          real(0.5) * (flux_u(i - 1, j, k) * dy_lo + flux_u(i - 1, j + 1, k) * dy_hi) * idyf;
      const real wt = real(0.5) * (flux_w(i, j, k) * dy_lo + flux_w(i, j + 1, k) * dy_hi) * idyf;
      const real wb =
          real(0.5) * (flux_w(i, j, k - 1) * dy_lo + flux_w(i, j + 1, k - 1) * dy_hi) * idyf;
      const real vn = real(0.5) * (v(i, j, k) + v(i, j + 1, k));
      const real vs = real(0.5) * (v(i, j - 1, k) + v(i, j, k));
      const real vn_flux = real(0.5) * (flux_v(i, j, k) + flux_v(i, j + 1, k));
      const real vs_flux = real(0.5) * (flux_v(i, j - 1, k) + flux_v(i, j, k));
      const real advection = (ue * real(0.5) * (v(i, j, k) + v(i + 1, j, k)) -
                              uw * real(0.5) * (v(i - 1, j, k) + v(i, j, k))) *
                                 idx +
                             (vn_flux * vn - vs_flux * vs) * idyf +
                             (wt * real(0.5) * (v(i, j, k) + v(i, j, k + 1)) -
                              wb * real(0.5) * (v(i, j, k - 1) + v(i, j, k))) *
                                 idz;
      const real nu_hi = nuc(i, j + 1, k), nu_lo = nuc(i, j, k);
      const real dvdy_hi = (v(i, j + 1, k) - v(i, j, k)) * g.inv_dy_cell(j + 1);
      const real dvdy_lo = (v(i, j, k) - v(i, j - 1, k)) * idy;
      const real tau_e = nu_xy(i, j, k) * ((v(i + 1, j, k) - v(i, j, k)) * idx +
                                           (u(i, j + 1, k) - u(i, j, k)) * idyf);
      const real tau_w = nu_xy(i - 1, j, k) * ((v(i, j, k) - v(i - 1, j, k)) * idx +
                                               (u(i - 1, j + 1, k) - u(i - 1, j, k)) * idyf);
      const real tau_t = nu_yz(i, j, k) * ((v(i, j, k + 1) - v(i, j, k)) * idz +
                                           (w(i, j + 1, k) - w(i, j, k)) * idyf);
      const real tau_b = nu_yz(i, j, k - 1) * ((v(i, j, k) - v(i, j, k - 1)) * idz +
                                               (w(i, j + 1, k - 1) - w(i, j, k - 1)) * idyf);
      // The normal stress 2 nu dv/dy; with implicit diffusion one nu dv/dy of it is implicit.
      const real yy = (ImplicitY ? real(1) : real(2)) * (nu_hi * dvdy_hi - nu_lo * dvdy_lo) * idyf;
      real h = -advection + (tau_e - tau_w) * idx + yy + (tau_t - tau_b) * idz +
               body_on(eps_faces.v, body.y, i, j, k);
      if constexpr (Source) h += source.v(i, j, k);
      const real implicit_part = ImplicitY ? (nu_hi * dvdy_hi - nu_lo * dvdy_lo) * idyf : real(0);
      combine(previous.v, delta.v, i, j, k, on_face * h, on_face * implicit_part);
    }
  }
};

template <bool ImplicitY, bool Subgrid, bool Source, bool Weighted>
void run_momentum_stage(const MomentumStage<ImplicitY, Subgrid, Source, Weighted>& stage) {
  for_each_cell("fluid::momentum_rhs", stage.g, stage);
}

// u += delta on the interior unknowns (v: faces 1..ny-1); Weighted: delta is an increment of
// eps u, u += delta / eps_faces.
template <bool Weighted = false>
void add_increment(const Velocity& vel, const Velocity& delta, const GridViews& g,
                   const Velocity& eps_faces = {}) {
  const FieldAccess u = vel.u, v = vel.v, w = vel.w, du = delta.u, dv = delta.v, dw = delta.w;
  const FieldAccess eu = eps_faces.u, ev = eps_faces.v, ew = eps_faces.w;
  const int ny = g.ny;
  for_each_cell(
      "fluid::add_increment", g, KOKKOS_LAMBDA(const int i, const int j, const int k) {
        u(i, j, k) += Weighted ? du(i, j, k) / eu(i, j, k) : du(i, j, k);
        w(i, j, k) += Weighted ? dw(i, j, k) / ew(i, j, k) : dw(i, j, k);
        // Face ny is the wall: rewritten with its own value (a select, so that the k loop has no
        // branch and vectorises).
        const real v_new = v(i, j, k) + (Weighted ? dv(i, j, k) / ev(i, j, k) : dv(i, j, k));
        v(i, j, k) = j < ny ? v_new : v(i, j, k);
      });
}

// The coefficient B of a linear momentum source -B (u - u0) lives at the cell centres; each face
// takes the mean of the two cells it separates (x and z ghosts filled).
struct FaceCoefficients {
  FieldAccess b;
  KOKKOS_INLINE_FUNCTION real u(int i, int j, int k) const {
    return real(0.5) * (b(i, j, k) + b(i + 1, j, k));
  }
  KOKKOS_INLINE_FUNCTION real v(int i, int j, int k) const {
    return real(0.5) * (b(i, j, k) + b(i, j + 1, k));
  }
  KOKKOS_INLINE_FUNCTION real w(int i, int j, int k) const {
    return real(0.5) * (b(i, j, k) + b(i, j, k + 1));
  }
};

// The implicit part of that source (the grains' drag, semi-implicit): u = (u + c B u0) / (1 + c B)
// on the interior unknowns, c the substep's implicit time weight. Weighted (the source acts on
// eps u): eps u = eps u* - c B (u - u0), i.e. B / eps in place of B.
template <bool Weighted = false>
void apply_implicit_source(const Velocity& vel, const Velocity& start,
                           const View3D<real>& coefficient, const GridViews& g, real c,
                           const Velocity& eps_faces = {}) {
  const FieldAccess u = vel.u, v = vel.v, w = vel.w;
  const FieldAccess u0 = start.u, v0 = start.v, w0 = start.w;
  const FieldAccess eu = eps_faces.u, ev = eps_faces.v, ew = eps_faces.w;
  const FaceCoefficients b{coefficient};
  const int ny = g.ny;
  for_each_cell(
      "fluid::implicit_source", g, KOKKOS_LAMBDA(const int i, const int j, const int k) {
        const real bu = c * b.u(i, j, k) / (Weighted ? eu(i, j, k) : real(1));
        const real bw = c * b.w(i, j, k) / (Weighted ? ew(i, j, k) : real(1));
        u(i, j, k) = (u(i, j, k) + bu * u0(i, j, k)) / (1 + bu);
        w(i, j, k) = (w(i, j, k) + bw * w0(i, j, k)) / (1 + bw);
        const real bv = c * b.v(i, j, k) / (Weighted ? ev(i, j, k) : real(1));
        const real v_new = (v(i, j, k) + bv * v0(i, j, k)) / (1 + bv);
        v(i, j, k) = j < ny ? v_new : v(i, j, k);  // face ny, the wall, as in add_increment
      });
}

}  // namespace barchan::kernels::fluid
