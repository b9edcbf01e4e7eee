// The fluid volume fraction eps of the volume-averaged form (CFDEM model A): from the grains'
// filtered solid fraction at the cell centres to eps at the centres and on the faces, and its
// rate of change between two fluid steps.
//
// A face takes the mean of the two cells it separates, as CFDEM interpolates its voidfraction to
// the faces (OpenFOAM's linear fvc::interpolate on a uniform grid) and as the implicit drag's B
// (momentum.hpp FaceCoefficients): eps is then 1 exactly on every face of clear cells, and one cell
// field feeds both the pressure operator's coefficient and the momentum's weights.
#pragma once

#include "kernels/fluid/boundaries.hpp"
#include "kernels/fluid/grid.hpp"

namespace barchan::kernels::fluid {

// eps = 1 - solid at the interior centres (its ghosts are the caller's: fill_scalar_ghosts, zero
// normal gradient at the walls, where the face means are never used as fluxes: v = 0 there).
inline void fluid_fraction_at_centres(const View3D<real>& solid, const GridViews& g,
                                      const View3D<real>& eps) {
  for_each_cell(
      "fluid::fluid_fraction", g,
      KOKKOS_LAMBDA(const int i, const int j, const int k) { eps(i, j, k) = 1 - solid(i, j, k); });
}

// eps on the interior faces from eps at the centres, ghosts filled (the faces' ghosts are the
// caller's, as the centres').
inline void face_fractions(const View3D<real>& eps, const GridViews& g, const Velocity& eps_faces) {
  const auto eu = eps_faces.u, ev = eps_faces.v, ew = eps_faces.w;
  for_each_cell(
      "fluid::face_fraction", g, KOKKOS_LAMBDA(const int i, const int j, const int k) {
        eu(i, j, k) = real(0.5) * (eps(i, j, k) + eps(i + 1, j, k));
        ev(i, j, k) = real(0.5) * (eps(i, j, k) + eps(i, j + 1, k));
        ew(i, j, k) = real(0.5) * (eps(i, j, k) + eps(i, j, k + 1));
      });
}

// The least value of a cell field over the interior cells.
inline real smallest_interior(const View3D<real>& f, const GridViews& g) {
  real least = 0;
  Kokkos::parallel_reduce(
      "fluid::smallest_interior", interior_cells(g),
      KOKKOS_LAMBDA(const int i, const int j, const int k, real& m) {
        if (f(i, j, k) < m) m = f(i, j, k);
      },
      Kokkos::Min<real>(least));
  return least;
}

// rate = (eps - previous) / dt at the interior centres.
inline void fraction_rate(const View3D<real>& eps, const View3D<real>& previous, real dt,
                          const GridViews& g, const View3D<real>& rate) {
  const real inv_dt = 1 / dt;
  for_each_cell(
      "fluid::fraction_rate", g, KOKKOS_LAMBDA(const int i, const int j, const int k) {
        rate(i, j, k) = (eps(i, j, k) - previous(i, j, k)) * inv_dt;
      });
}

}  // namespace barchan::kernels::fluid
