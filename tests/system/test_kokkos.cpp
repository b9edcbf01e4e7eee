// Kokkos smoke tests in the default execution space: a parallel_reduce and the whole-array kernels
// of kernels/common against their exact values.
#include <catch2/catch.hpp>

#include "base/types.hpp"
#include "kernels/common/vector_ops.hpp"

using namespace barchan;

TEST_CASE("parallel_reduce sums 1..n exactly", "[kokkos]") {
  const long long n = GENERATE(1LL, 7LL, 1000LL, 1000003LL);
  long long total = 0;
  Kokkos::parallel_reduce(
      "test::sum_integers", Kokkos::RangePolicy<ExecSpace>(1, n + 1),
      KOKKOS_LAMBDA(const long long i, long long& partial) { partial += i; }, total);
  CHECK(total == n * (n + 1) / 2);
}

TEST_CASE("stream triad, sum and max_abs give exact results", "[kokkos]") {
  const std::size_t n = 4099;  // not a multiple of any vector or team width
  View1D<real> a("a", n), b("b", n), c("c", n);
  auto b_host = Kokkos::create_mirror_view(b);
  auto c_host = Kokkos::create_mirror_view(c);
  for (std::size_t i = 0; i < n; ++i) {
    b_host(i) = static_cast<real>(i);
    c_host(i) = (i % 2 ? -1.0 : 1.0) * 0.5;
  }
  Kokkos::deep_copy(b, b_host);
  Kokkos::deep_copy(c, c_host);
  kernels::stream_triad(a, b, c, 2.0);  // a(i) = i +- 1
  auto a_host = Kokkos::create_mirror_view_and_copy(HostSpace(), a);
  for (std::size_t i = 0; i < n; ++i) REQUIRE(a_host(i) == static_cast<real>(i) + (i % 2 ? -1 : 1));
  // sum of i over 0..n-1 plus (+1 -1 +1 ... ) with n odd leaves +1
  CHECK(kernels::sum(a) == static_cast<real>(n * (n - 1) / 2 + 1));
  CHECK(kernels::max_abs(a) == static_cast<real>(n));  // i = n-1 is even: a = n
  CHECK(kernels::max_abs(c) == 0.5);
}
