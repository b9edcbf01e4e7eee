// Fluid throughput benchmark: the turbulent half channel of the paper (WALE, flow-rate forcing,
// implicit wall-normal diffusion, adaptive CFL 0.5) on an NX x NY x NZ grid. Starts from the
// laminar profile with perturbations, runs warm-up steps so the flow is no longer laminar, then
// times STEPS steps REPEATS times. One "cell-step" is one full RK3 step (three substeps, three
// projections) of one cell. Prints one JSON line last: the median cell-steps/s, the phase split and
// the bytes per cell-step our kernels move at the least (the traffic model below), for the roofline
// fraction. Under mpiexec the grid is cut into x slabs, one per rank (core/fluid/fluid_slabs.hpp):
// a repeat lasts as long as its slowest rank, and the JSON (rank 0's) adds the ranks and the share
// of the timed steps spent communicating.
#include "core/fluid/fluid_solver.hpp"
#include "core/system/build_info.hpp"
#include "core/system/parallel.hpp"

#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <Kokkos_Core.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>

using namespace barchan;

namespace {

// Array sweeps (8-byte values per cell, reads + writes) of one RK3 step as the kernels are written,
// counting each array once per kernel that touches it (ideal caching within a kernel). Once per
// step:
//   subgrid        u v w -> nu_sgs                                   4
// Per substep:
//   momentum       u v w nu_sgs H_prev -> H_prev delta               13
//   implicit y     delta nu_sgs scratch -> delta scratch             10
//   add increment  u v w delta -> u v w                              9
//   bulk velocity  u                                                 1
//   divergence     u v w -> rhs                                      4
//   poisson        pack 2, r2c 2, thomas 4 (spectrum + factors), c2r 2, unpack 2   12
//   projection     u v w phi -> u v w                                7
constexpr double sweeps_per_substep = 13 + 10 + 9 + 1 + 4 + 12 + 7;
constexpr double bytes_per_cell_step = (4 + 3 * sweeps_per_substep) * sizeof(real);

}  // namespace

int main(int argc, char** argv) {
  parallel::MpiSession mpi(argc, argv);
  Kokkos::ScopeGuard kokkos(argc, argv);
  std::string grid = "40x30x50";
  int steps = 20, repeats = 3, warmup = 30;
  CLI::App app{"Fluid (LES) throughput on the turbulent half channel"};
  app.add_option("--grid", grid, "NXxNYxNZ cells");
  app.add_option("--steps", steps, "timed steps per repeat")->check(CLI::Range(1, 1000000));
  app.add_option("--repeats", repeats, "timed repeats (median reported)")
      ->check(CLI::Range(1, 100));
  app.add_option("--warmup", warmup, "untimed steps first")->check(CLI::Range(0, 1000000));
  int fft_threads = 0;
  app.add_option("--fft-threads", fft_threads,
                 "threads of FFTW's transforms (0: the host execution space's, one on Serial)")
      ->check(CLI::Range(0, 1024));
  int z_ranks = 0;
  app.add_option("--z-ranks", z_ranks,
                 "on several ranks, the ranks across z (fluid.z_ranks; 0: slabs while they reach)")
      ->check(CLI::Range(0, 1 << 20));
  CLI11_PARSE(app, argc, argv);
  FluidSettings s;
  s.fft_threads = fft_threads;
  s.z_ranks = z_ranks;
  if (std::sscanf(grid.c_str(), "%dx%dx%d", &s.grid.nx, &s.grid.ny, &s.grid.nz) != 3 ||
      s.grid.nx < 1 || s.grid.ny < 2 || s.grid.nz < 1) {
    std::cerr << "bench fluid: --grid must be NXxNYxNZ with NX, NZ >= 1 and NY >= 2 (got '" << grid
              << "')\n";
    return 2;
  }
  s.grid.stretching = 2.5;
  s.decompose = true;
  FluidSolver fluid(s);
  fluid.set_laminar_perturbed(0.2, 1);
  for (int n = 0; n < warmup; ++n) fluid.step(fluid.stable_dt(0.01));
  const PhaseTimer before = fluid.timer();
  const double communication_before = fluid.slabs().communication_seconds();
  std::vector<double> seconds;
  for (int r = 0; r < repeats; ++r) {
    parallel::barrier();
    const auto start = std::chrono::steady_clock::now();
    for (int n = 0; n < steps; ++n) fluid.step(fluid.stable_dt(0.01));
    Kokkos::fence();
    seconds.push_back(parallel::max(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()));
  }
  const double communication = fluid.slabs().communication_seconds() - communication_before;
  std::vector<double> sorted = seconds;
  std::sort(sorted.begin(), sorted.end());
  const double median = sorted[sorted.size() / 2];
  const double cells = static_cast<double>(fluid.grid().cells());
  nlohmann::ordered_json phases = nlohmann::ordered_json::object();
  double timed = 0;
  for (const double t : seconds) timed += t;
  for (const auto& [name, t] : fluid.timer().phases()) {
    const auto it = before.phases().find(name);
    const double spent = t.seconds - (it == before.phases().end() ? 0.0 : it->second.seconds);
    phases[name] = spent / timed;
  }
  const nlohmann::ordered_json result = {
      {"bench", "fluid"},
      {"cells", fluid.grid().cells()},
      {"grid", grid},
      {"steps", steps},
      {"repeats", repeats},
      {"cell_steps_per_s", cells * steps / median},
      {"cell_steps_per_s_best", cells * steps / sorted.front()},
      {"phases", phases},
      {"bytes_per_cell_step", bytes_per_cell_step},
      {"re_tau_now", fluid.friction_velocity() * s.grid.ly / s.viscosity},
      {"poisson", fluid.poisson_name()},
      {"ranks", parallel::size()},
      {"decomposed", fluid.slabs().decomposed()},
      {"x_parts", fluid.slabs().x_parts()},
      {"z_parts", fluid.slabs().z_parts()},
      {"communication_fraction", communication / timed},
      {"backend", build_info_json()["execution space"]},
  };
  if (parallel::is_root()) std::cout << result.dump() << std::endl;
  return 0;
}
