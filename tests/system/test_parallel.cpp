// The MPI helper's global reductions, run at 1 and 2 ranks (label mpi); on one rank they are
// identities.
#include <catch2/catch.hpp>

#include "core/system/parallel.hpp"

using namespace barchan;

TEST_CASE("global reductions agree on every rank", "[mpi]") {
  const int r = parallel::rank(), n = parallel::size();
  CHECK(parallel::sum(static_cast<double>(r + 1)) == n * (n + 1) / 2.0);
  CHECK(parallel::sum(static_cast<long long>(r)) == static_cast<long long>(n) * (n - 1) / 2);
  CHECK(parallel::max(static_cast<double>(r)) == n - 1);
  CHECK(parallel::any(r == n - 1));
  CHECK_FALSE(parallel::any(false));
  CHECK(parallel::is_root() == (r == 0));
}
