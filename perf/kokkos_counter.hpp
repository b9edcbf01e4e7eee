// Counts what Kokkos is asked to do, through its Tools interface (the kokkosp_* hooks): kernel
// launches (parallel_for, parallel_reduce, parallel_scan), reductions among them (each one into a
// host value waits for the device), fences, deep copies and allocations. Installed in-process by
// bench dem and the launch-budget test; the same hooks build the Kokkos Tools connector
// libbarchan_kokkos_counter.so (perf/kokkos_counter_tool.cpp), which any Kokkos program loads
// through KOKKOS_TOOLS_LIBS. Events inside a profiling region named "barchan::dem_substeps" (the
// DEM's substep loop, DemEngine::run_batch) are also counted apart.
#pragma once

#include <nlohmann/json.hpp>

namespace barchan::perf {

struct KokkosCounts {
  long long launches = 0, reductions = 0, fences = 0, deep_copies = 0, allocations = 0;

  KokkosCounts operator-(const KokkosCounts& o) const {
    return {launches - o.launches, reductions - o.reductions, fences - o.fences,
            deep_copies - o.deep_copies, allocations - o.allocations};
  }
  // {"launches": .., ...} each divided by `per` (fences null where Kokkos reports none).
  nlohmann::ordered_json per(double per) const;
};

// Whether this Kokkos reports fences to tools (3.6 and later; 3.4's Serial backend does not).
bool fences_are_reported();

// Registers the counting hooks (after Kokkos::initialize; replaces any tool's callbacks).
void install_kokkos_counter();
// Since install: everything, and what happened inside the region "barchan::dem_substeps".
KokkosCounts kokkos_counts();
KokkosCounts kokkos_counts_in_substeps();

}  // namespace barchan::perf
