// Shared set-ups for the coupling tests: water boxes, the sheared channel, grains in the fluid's
// box, and one coupled step as Simulation takes it.
#pragma once

#include "core/coupling/coupling.hpp"

namespace barchan::testing {

// A channel box of water (no forcing, no subgrid model) carrying the grains' reaction.
inline FluidSettings water_box(int nx, int ny, int nz, double lx, double ly, double lz,
                               double stretching) {
  FluidSettings s;
  s.grid = {nx,
            ny,
            nz,
            lx,
            ly,
            lz,
            stretching,
            kernels::fluid::WallType::no_slip,
            kernels::fluid::WallType::free_slip,
            0};
  s.viscosity = 1e-6;
  s.density = 1000;
  s.subgrid.model = kernels::fluid::SubgridModel::none;
  s.forcing = FluidForcing::none;
  s.bulk_velocity = 0;
  s.momentum_source = true;
  s.divergence_every = 1;
  return s;
}

// The sheared channel of the coupled tests: 12 x 16 x 8 cells over 6 x 4 x 4 mm (stretched in y),
// the flow rate held at a bulk velocity of 0.05 m/s, WALE.
inline FluidSettings sheared_channel() {
  FluidSettings s = water_box(12, 16, 8, 6e-3, 4e-3, 4e-3, 1.5);
  s.forcing = FluidForcing::flow_rate;
  s.bulk_velocity = 0.05;
  s.subgrid.model = kernels::fluid::SubgridModel::wale;
  return s;
}

// Glass grains in the fluid's box: periodic in x and z, walls at the bottom and the top.
inline DemSettings grains_in(const FluidSettings& f, double dt) {
  DemSettings s;
  s.dt = dt;
  s.box_lo = {0, 0, 0};
  s.box_hi = {f.grid.lx, f.grid.ly, f.grid.lz};
  s.boundary = {GrainBoundary::periodic, GrainBoundary::wall, GrainBoundary::periodic};
  return s;
}

// One coupled fluid step as Simulation takes it: feed, fluid step, sample, DEM substeps.
inline void coupled_step(Coupling& coupling, FluidSolver& fluid, DemEngine& dem, double dt,
                         int substeps) {
  coupling.feed_fluid();
  fluid.step(dt);
  coupling.sample_fluid(dt);
  for (int s = 0; s < substeps; ++s) dem.step();
}

}  // namespace barchan::testing
