// What one DEM substep asks of Kokkos, counted through the Tools hooks (perf/kokkos_counter.hpp)
// and held to the budget of a device step (issue 14; docs/numerics.md, "The DEM batch"): at most 3
// launches per substep and no blocking reduction, fence, deep copy or allocation inside a batch of
// substeps; a DEM-only run reads its status every batch (<= 0.1 deep copies and fences per
// substep with rebuilds); a coupled run's substeps inside a fluid step touch the host not at all
// (but for the list's overflow check at a rebuild). The coupled substep launches 2 kernels
// (contacts, and the integration, which applies the coupling's fluid forces) plus the batch's
// closing integration and the rebuilds' kernels, at most 3 per substep in all. The Serial build
// counts the same calls a CUDA build would make.
#include "core/simulation/simulation.hpp"
#include "perf/kokkos_counter.hpp"
#include "tests/dem/dem_test_helpers.hpp"

#include <catch2/catch.hpp>

#include <iostream>

using namespace barchan;
using perf::KokkosCounts;

namespace {

void show(const char* what, const KokkosCounts& c, double per) {
  std::cout << what << ": " << c.per(per).dump() << "\n";
}

}  // namespace

TEST_CASE("a DEM-only batch of substeps keeps to the device budget, rebuilds included",
          "[budget]") {
  perf::install_kokkos_counter();
  // A gas of touching grains in a walled box: collisions all along, and neighbour rebuilds.
  DemSettings s;
  s.restitution = 0.5;
  s.gravity = {0, -9.81, 0};
  s.box_lo = {0, 0, 0};
  s.box_hi = {2e-3, 2e-3, 2e-3};
  s.boundary = {GrainBoundary::wall, GrainBoundary::wall, GrainBoundary::wall};
  s.skin = 2e-5;
  const HostGrains g =
      testing::lattice_grains(s.box_lo, s.box_hi, 0.21e-3, 0.09e-3, 0.1e-3, 0.0, 0.05, 5);
  DemEngine engine(s, g);
  const int batch = 50;
  for (int k = 0; k < 4; ++k) engine.advance(batch);  // the slots grow to their steady size
  const long long rebuilds = engine.rebuilds(), reads = engine.status_reads();
  const KokkosCounts before = perf::kokkos_counts(), inside = perf::kokkos_counts_in_substeps();
  const int batches = 20;
  for (int k = 0; k < batches; ++k) engine.advance(batch);
  const KokkosCounts all = perf::kokkos_counts() - before;
  const KokkosCounts in_loop = perf::kokkos_counts_in_substeps() - inside;
  const double substeps = static_cast<double>(batch) * batches;
  show("DEM-only, per substep", all, substeps);
  INFO("rebuilds " << engine.rebuilds() - rebuilds << ", status reads "
                   << engine.status_reads() - reads);
  REQUIRE(engine.rebuilds() - rebuilds >= 5);  // the budget includes rebuilds
  CHECK(engine.status_reads() - reads == batches);
  CHECK(all.launches <= 3 * substeps);
  CHECK(all.deep_copies <= 0.1 * substeps);
  if (perf::fences_are_reported()) CHECK(all.fences <= 0.1 * substeps);
  CHECK(all.allocations == 0);
  // Inside the substeps the only wait is the list's overflow check, once per rebuild.
  CHECK(in_loop.reductions <= engine.rebuilds() - rebuilds);
  CHECK(in_loop.deep_copies == 0);
  CHECK(in_loop.fences == 0);
}

TEST_CASE("a coupled run's DEM substeps inside a fluid step never touch the host", "[budget]") {
  perf::install_kokkos_counter();
  // Grains on the floor of a sheared channel, two-way coupled with the implicit drag.
  const std::string scene =
      "[run]\nend_time = 1.0\ndt = 2e-4\n"
      "[domain]\nlx = 4e-3\nly = 3e-3\nlz = 2e-3\n"
      "[grains]\nboundary_x = \"periodic\"\nboundary_y = \"wall\"\ntop_wall = false\n"
      "boundary_z = \"periodic\"\n"
      "[[insert]]\ncount = 80\nhi_x = 4e-3\nhi_y = 0.8e-3\nhi_z = 2e-3\n"
      "[fluid]\nnx = 8\nny = 8\nnz = 4\nstretching = 0.0\nbulk_velocity = 0.05\n"
      "perturbation = 0.3\n[coupling]\nimplicit_drag = true\n";
  Simulation simulation(Scene::parse(scene, "coupled.toml", "."));
  PhaseTimer timer;
  for (int k = 0; k < 20; ++k) simulation.step(timer);  // the grains settle, the slots grow
  const DemEngine& dem = *simulation.dem();
  const long long substeps_before = dem.steps(), rebuilds = dem.rebuilds();
  const long long batches = dem.status_reads();
  const KokkosCounts before = perf::kokkos_counts(), inside = perf::kokkos_counts_in_substeps();
  const int fluid_steps = 10;
  for (int k = 0; k < fluid_steps; ++k) simulation.step(timer);
  const KokkosCounts all = perf::kokkos_counts() - before;
  const KokkosCounts in_loop = perf::kokkos_counts_in_substeps() - inside;
  const double substeps = static_cast<double>(dem.steps() - substeps_before);
  show("coupled, per fluid step (fluid solver included)", all, fluid_steps);
  show("coupled, inside the DEM substeps, per substep", in_loop, substeps);
  INFO("substeps " << substeps << ", rebuilds " << dem.rebuilds() - rebuilds);
  REQUIRE(substeps >= 10 * fluid_steps);
  // Contacts and the integration with the fluid forces per substep, the batch's last integration,
  // and at most 8 kernels per rebuild (bins: clear, count, scan, clear, scatter; list; history).
  const long long rebuilt = dem.rebuilds() - rebuilds;
  CHECK(in_loop.launches <= 2 * substeps + (dem.status_reads() - batches) + 8 * rebuilt);
  CHECK(in_loop.launches <= 3 * substeps);  // the device budget
  CHECK(in_loop.reductions <= rebuilt);
  CHECK(in_loop.deep_copies == 0);
  CHECK(in_loop.fences == 0);
  CHECK(in_loop.allocations == 0);
  // Nor does the fluid step around them allocate: the coupling keeps its scatters and scratch.
  CHECK(all.allocations == 0);
}
