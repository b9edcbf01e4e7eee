// Catch2 main of the unit tests: initialises MPI and Kokkos once for the whole session, so every
// test runs in the default execution space (Serial, OpenMP or CUDA, the same source for all three).
#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>

#include "core/system/parallel.hpp"

#include <Kokkos_Core.hpp>

int main(int argc, char** argv) {
  barchan::parallel::MpiSession mpi(argc, argv);
  int result = 0;
  {
    Kokkos::ScopeGuard kokkos(argc, argv);
    Catch::Session session;
    // Only rank 0 reports, so a 2-rank run prints one result; failures on any rank still count.
    if (!barchan::parallel::is_root()) session.configData().outputFilename = "%debug";
    result = session.run(argc, argv);
  }
  return barchan::parallel::any(result != 0) ? 1 : 0;
}
