// The MPI helper's global reductions and byte exchanges, run at 1 and 2 ranks (label mpi); on one
// rank they are identities.
#include <catch2/catch.hpp>

#include "core/system/parallel.hpp"

#include <string>
#include <vector>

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

TEST_CASE("byte exchanges deliver every rank's buffers, with or without the sizes known", "[mpi]") {
  const int me = parallel::rank(), n = parallel::size();
  // Rank s sends rank r the bytes (s, r) repeated s + r + 1 times (rank 0 to itself: one pair).
  const auto message = [](int from, int to) {
    std::vector<char> bytes;
    for (int k = 0; k <= from + to; ++k) {
      bytes.push_back(static_cast<char>(from));
      bytes.push_back(static_cast<char>(to));
    }
    return bytes;
  };
  std::vector<std::vector<char>> outgoing(n);
  std::vector<std::size_t> sizes(n);
  for (int r = 0; r < n; ++r) {
    outgoing[r] = message(me, r);
    sizes[r] = message(r, me).size();
  }
  const auto incoming = parallel::exchange(outgoing);
  const auto known = parallel::exchange(outgoing, sizes);
  REQUIRE(static_cast<int>(incoming.size()) == n);
  REQUIRE(static_cast<int>(known.size()) == n);
  for (int s = 0; s < n; ++s) {
    CHECK(incoming[s] == message(s, me));
    CHECK(known[s] == message(s, me));
  }
  const auto gathered = parallel::all_gather(message(me, me));
  REQUIRE(static_cast<int>(gathered.size()) == n);
  for (int s = 0; s < n; ++s) CHECK(gathered[s] == message(s, s));
  CHECK(parallel::broadcast(me == 0 ? "from rank 0" : "", 0) == "from rank 0");
  CHECK(parallel::first_rank_with(me == n - 1) == n - 1);
  CHECK(parallel::first_rank_with(false) == -1);
  CHECK(parallel::min(static_cast<double>(me)) == 0);
}
