// Shared set-ups for the DEM tests: the paper's material, boxes and grain arrangements.
#pragma once

#include "core/dem/dem_engine.hpp"

#include <random>

namespace barchan::testing {

// Glass-like grains of docs/physics.md section 2.4 (E = 5 MPa, nu = 0.45, rho = 2500), no gravity,
// walls far away.
inline DemSettings isolated_settings(double restitution, double friction) {
  DemSettings s;
  s.restitution = restitution;
  s.friction = friction;
  s.gravity = {0, 0, 0};
  s.box_lo = {-2e-3, -2e-3, -2e-3};
  s.box_hi = {2e-3, 2e-3, 2e-3};
  s.boundary = {GrainBoundary::wall, GrainBoundary::wall, GrainBoundary::wall};
  return s;
}

// Grains on a jittered cubic lattice of spacing `spacing` filling [lo, hi), radii uniform in
// [r_min, r_max], velocities uniform in [-speed, speed]^3; reproducible from `seed`.
inline HostGrains lattice_grains(const std::array<double, 3>& lo, const std::array<double, 3>& hi,
                                 double spacing, double r_min, double r_max, double jitter,
                                 double speed, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(-1, 1), radius(r_min, r_max);
  HostGrains g;
  const int nx = static_cast<int>((hi[0] - lo[0]) / spacing);
  const int ny = static_cast<int>((hi[1] - lo[1]) / spacing);
  const int nz = static_cast<int>((hi[2] - lo[2]) / spacing);
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const std::array<double, 3> p{lo[0] + (i + 0.5) * spacing + jitter * unit(rng),
                                      lo[1] + (j + 0.5) * spacing + jitter * unit(rng),
                                      lo[2] + (k + 0.5) * spacing + jitter * unit(rng)};
        g.add(p, radius(rng), {speed * unit(rng), speed * unit(rng), speed * unit(rng)});
      }
  return g;
}

}  // namespace barchan::testing
