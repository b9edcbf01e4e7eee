// Subgrid-scale eddy viscosity at cell centres from the resolved velocity gradient g_ij = du_i/dx_j
// (second-order differences of the staggered field, ghosts filled).
//   WALE (Nicoud & Ducros 1999, Flow Turb. Combust. 62, 183):
//     nu_sgs = (C_w D)^2 (Sd:Sd)^(3/2) / ((S:S)^(5/2) + (Sd:Sd)^(5/4)),
//     Sd_ij = (g_ik g_kj + g_jk g_ki)/2 - delta_ij g_kl g_lk / 3.
//   Smagorinsky (1963) with van Driest (1956) damping:
//     nu_sgs = (C_s D (1 - exp(-y+/A+)))^2 sqrt(2 S:S), y+ = distance to the nearest no-slip wall
//     times u_tau / nu.
// D = (dx dy dz)^(1/3), the cube root of the cell volume.
#pragma once

#include "kernels/fluid/grid.hpp"

namespace barchan::kernels::fluid {

enum class SubgridModel { none, wale, smagorinsky };

struct SubgridParameters {
  SubgridModel model = SubgridModel::wale;
  real wale_constant = 0.325;
  real smagorinsky_constant = 0.1;
  real van_driest_a_plus = 26;
  real nu = 1e-6;  // molecular viscosity, for y+
  real u_tau = 0;  // friction velocity for the van Driest damping, m/s
};

// The 3x3 velocity gradient at the centre of cell (i, j, k): g[a][b] = du_a/dx_b (Vel: a
// Velocity or a VelocityAccess, grid.hpp).
template <class Vel>
KOKKOS_FORCEINLINE_FUNCTION void cell_velocity_gradient(const Vel& vel, const GridViews& g, int i,
                                                        int j, int k, real (&grad)[3][3]) {
  const auto& u = vel.u;
  const auto& v = vel.v;
  const auto& w = vel.w;
  const real idx = g.inv_dx, idz = g.inv_dz;
  const real idy_centres = g.inv_dy_centres(j);
  grad[0][0] = (u(i, j, k) - u(i - 1, j, k)) * idx;
  grad[0][1] = real(0.5) *
               ((u(i, j + 1, k) + u(i - 1, j + 1, k)) - (u(i, j - 1, k) + u(i - 1, j - 1, k))) *
               idy_centres;
  grad[0][2] = real(0.25) *
               ((u(i, j, k + 1) + u(i - 1, j, k + 1)) - (u(i, j, k - 1) + u(i - 1, j, k - 1))) *
               idz;
  grad[1][0] = real(0.25) *
               ((v(i + 1, j, k) + v(i + 1, j - 1, k)) - (v(i - 1, j, k) + v(i - 1, j - 1, k))) *
               idx;
  grad[1][1] = (v(i, j, k) - v(i, j - 1, k)) * g.inv_dy_cell(j);
  grad[1][2] = real(0.25) *
               ((v(i, j, k + 1) + v(i, j - 1, k + 1)) - (v(i, j, k - 1) + v(i, j - 1, k - 1))) *
               idz;
  grad[2][0] = real(0.25) *
               ((w(i + 1, j, k) + w(i + 1, j, k - 1)) - (w(i - 1, j, k) + w(i - 1, j, k - 1))) *
               idx;
  grad[2][1] = real(0.5) *
               ((w(i, j + 1, k) + w(i, j + 1, k - 1)) - (w(i, j - 1, k) + w(i, j - 1, k - 1))) *
               idy_centres;
  grad[2][2] = (w(i, j, k) - w(i, j, k - 1)) * idz;
}

// nu_sgs = length2(j) times the model's invariant of the cell's velocity gradient; the model is a
// template parameter so that the cell loop does not test it. A functor with a force-inlined body
// (a lambda this size is not inlined into the host's k loop, which then does not vectorise).
template <SubgridModel Model>
struct SubgridCells {
  GridViews g;
  VelocityAccess vel;
  View1D<real> length2;
  FieldAccess nu_sgs;

  KOKKOS_FORCEINLINE_FUNCTION void operator()(const int i, const int j, const int k) const {
    real grad[3][3];
    cell_velocity_gradient(vel, g, i, j, k, grad);
    real ss = 0;  // S:S
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) {
        const real s = real(0.5) * (grad[a][b] + grad[b][a]);
        ss += s * s;
      }
    real result = 0;
    if constexpr (Model == SubgridModel::wale) {
      real g2[3][3];
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) {
          g2[a][b] = 0;
          for (int c = 0; c < 3; ++c) g2[a][b] += grad[a][c] * grad[c][b];
        }
      const real trace = (g2[0][0] + g2[1][1] + g2[2][2]) / 3;
      real sdsd = 0;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) {
          const real sd = real(0.5) * (g2[a][b] + g2[b][a]) - (a == b ? trace : real(0));
          sdsd += sd * sd;
        }
      // The fractional powers from square roots: x^(3/2) = x sqrt(x), x^(5/2) = x^2 sqrt(x),
      // x^(5/4) = x sqrt(sqrt(x)) (pow costs several times as much).
      const real root_ss = compat::math::sqrt(ss), root_sdsd = compat::math::sqrt(sdsd);
      const real denominator = ss * ss * root_ss + sdsd * compat::math::sqrt(root_sdsd);
      // The denominator vanishes only with the whole gradient (ss = sdsd = 0), where the numerator
      // does too: dividing by 1 there gives the 0 of a vanishing gradient without a branch, so
      // that the host's k loop vectorises.
      const real safe = denominator > 0 ? denominator : real(1);
      result = length2(j) * sdsd * root_sdsd / safe;
    } else {
      result = length2(j) * compat::math::sqrt(2 * ss);
    }
    nu_sgs(i, j, k) = result;
  }
};

template <SubgridModel Model>
void subgrid_viscosity_cells(const Velocity& vel, const GridViews& g, const View1D<real>& length2,
                             const View3D<real>& nu_sgs) {
  for_each_cell("fluid::subgrid_viscosity", g, SubgridCells<Model>{g, vel, length2, nu_sgs});
}

// Fills nu_sgs on the interior cells (ghosts are the caller's: fill_viscosity_ghosts). `length2`
// (ny + 2 values) is scratch for the squared model length (C D f)^2 of each y row.
inline void subgrid_viscosity(const Velocity& vel, const GridViews& g, const SubgridParameters& p,
                              const View1D<real>& length2, const View3D<real>& nu_sgs) {
  const real dx = g.dx, dz = g.dz, ly = g.ly;
  const auto dy_cell = g.dy_cell, y_centre = g.y_centre;
  const bool top_wall = g.top == WallType::no_slip, bottom_wall = g.bottom == WallType::no_slip;
  Kokkos::parallel_for(
      "fluid::subgrid_length", RangePolicy(1, g.ny + 1), KOKKOS_LAMBDA(const int j) {
        const real delta = compat::math::cbrt(dx * dy_cell(j) * dz);
        real length = 0;
        if (p.model == SubgridModel::wale) {
          length = p.wale_constant * delta;
        } else if (p.model == SubgridModel::smagorinsky) {
          real wall_distance = ly;  // no wall at all: no damping
          if (bottom_wall) wall_distance = y_centre(j);
          if (top_wall) wall_distance = compat::math::fmin(wall_distance, ly - y_centre(j));
          const real y_plus = wall_distance * p.u_tau / p.nu;
          const real damping = (bottom_wall || top_wall)
                                   ? 1 - compat::math::exp(-y_plus / p.van_driest_a_plus)
                                   : real(1);
          length = p.smagorinsky_constant * delta * damping;
        }
        length2(j) = length * length;
      });
  if (p.model == SubgridModel::wale)
    subgrid_viscosity_cells<SubgridModel::wale>(vel, g, length2, nu_sgs);
  else if (p.model == SubgridModel::smagorinsky)
    subgrid_viscosity_cells<SubgridModel::smagorinsky>(vel, g, length2, nu_sgs);
}

}  // namespace barchan::kernels::fluid
