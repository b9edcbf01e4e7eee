// STREAM triad benchmark (McCalpin): a = b + s c on Views far larger than the caches, in the
// default execution space. Prints one JSON line last: {"bench": "stream", "gb_per_s": median, ...}.
// Its bandwidth is the reference of every roofline fraction the other benchmarks report.
#include "base/kokkos_compat.hpp"
#include "base/types.hpp"
#include "core/system/build_info.hpp"
#include "kernels/common/vector_ops.hpp"

#include <CLI/CLI.hpp>
#include <Kokkos_Core.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <vector>

int main(int argc, char** argv) {
  Kokkos::ScopeGuard kokkos(argc, argv);
  using namespace barchan;

  long long size = 1LL << 25;  // 3 arrays x 256 MiB: far beyond any cache
  int repeats = 20;
  CLI::App app{"STREAM triad memory bandwidth"};
  app.add_option("--size", size, "entries per array")->check(CLI::Range(1LL << 10, 1LL << 32));
  app.add_option("--repeats", repeats, "timed repetitions")->check(CLI::Range(3, 100000));
  CLI11_PARSE(app, argc, argv);

  const real scalar = 3.0;
  View1D<real> a("a", size), b("b", size), c("c", size);
  Kokkos::deep_copy(b, 1.0);
  Kokkos::deep_copy(c, 2.0);
  kernels::stream_triad(a, b, c, scalar);  // warm-up: first touch, page faults
  compat::fence("stream::warmup");

  std::vector<double> seconds;
  for (int r = 0; r < repeats; ++r) {
    const auto start = std::chrono::steady_clock::now();
    kernels::stream_triad(a, b, c, scalar);
    compat::fence("stream::triad");
    seconds.push_back(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  // The result is checked, so a broken kernel cannot report a bandwidth.
  const real expected = 1.0 + scalar * 2.0;
  const real total = kernels::sum(a);
  if (std::abs(total - expected * static_cast<real>(size)) > 1e-9 * expected * size) {
    std::cerr << "stream: wrong triad result\n";
    return 1;
  }
  std::sort(seconds.begin(), seconds.end());
  const double bytes = 3.0 * sizeof(real) * static_cast<double>(size);
  const double median = seconds[seconds.size() / 2];
  nlohmann::ordered_json result = {
      {"bench", "stream"},
      {"gb_per_s", bytes / median / 1e9},
      {"gb_per_s_best", bytes / seconds.front() / 1e9},
      {"gb_per_s_worst", bytes / seconds.back() / 1e9},
      {"entries", size},
      {"bytes_per_repeat", bytes},
      {"repeats", repeats},
      {"execution_space", ExecSpace::name()},
      {"concurrency", ExecSpace().concurrency()},
      {"build", build_info_json()},
  };
  std::cout << result.dump() << std::endl;
  return 0;
}
