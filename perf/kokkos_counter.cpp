// The counting hooks of kokkos_counter.hpp: plain C callbacks with the kokkosp_* signatures of the
// Kokkos Tools interface (impl/Kokkos_Profiling_C_Interface.h, the same in Kokkos 3.4 and 4.x).
#include "perf/kokkos_counter.hpp"

#include <impl/Kokkos_Profiling_C_Interface.h>
#include <Kokkos_Core.hpp>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace barchan::perf {

namespace {

KokkosCounts all, in_substeps;
std::vector<std::string> regions;  // the open profiling regions, innermost last
int substep_depth = 0;             // how many open regions are "barchan::dem_substeps"

// BARCHAN_KOKKOS_COUNTER_TRACE=1 prints every deep copy and allocation with its label to stderr.
const bool trace = std::getenv("BARCHAN_KOKKOS_COUNTER_TRACE") != nullptr;

void count(long long KokkosCounts::*field) {
  ++(all.*field);
  if (substep_depth > 0) ++(in_substeps.*field);
}

void note(const char* what, const char* label) {
  if (trace)
    std::fprintf(stderr, "kokkos_counter: %s %s%s\n", what, label,
                 substep_depth > 0 ? " (in the DEM substeps)" : "");
}

}  // namespace

extern "C" {
void barchan_count_launch(const char*, const uint32_t, uint64_t*) {
  count(&KokkosCounts::launches);
}
void barchan_count_reduction(const char*, const uint32_t, uint64_t*) {
  count(&KokkosCounts::launches);
  count(&KokkosCounts::reductions);
}
void barchan_count_fence(const char*, const uint32_t, uint64_t*) {
  count(&KokkosCounts::fences);
}
void barchan_count_deep_copy(Kokkos_Profiling_SpaceHandle, const char*, const void*,
                             Kokkos_Profiling_SpaceHandle, const char* source, const void*,
                             uint64_t) {
  count(&KokkosCounts::deep_copies);
  note("deep copy from", source);
}
void barchan_count_allocation(const Kokkos_Profiling_SpaceHandle, const char* label, const void*,
                              const uint64_t) {
  count(&KokkosCounts::allocations);
  note("allocation", label);
}
void barchan_push_region(const char* name) {
  regions.emplace_back(name);
  if (std::strcmp(name, "barchan::dem_substeps") == 0) ++substep_depth;
}
void barchan_pop_region() {
  if (regions.empty()) return;
  if (regions.back() == "barchan::dem_substeps") --substep_depth;
  regions.pop_back();
}
}

bool fences_are_reported() {
  return KOKKOS_VERSION >= 30600;
}

void install_kokkos_counter() {
  namespace tools = Kokkos::Tools::Experimental;
  tools::set_begin_parallel_for_callback(barchan_count_launch);
  tools::set_begin_parallel_scan_callback(barchan_count_launch);
  tools::set_begin_parallel_reduce_callback(barchan_count_reduction);
  tools::set_begin_fence_callback(barchan_count_fence);
  tools::set_begin_deep_copy_callback(barchan_count_deep_copy);
  tools::set_allocate_data_callback(barchan_count_allocation);
  tools::set_push_region_callback(barchan_push_region);
  tools::set_pop_region_callback(barchan_pop_region);
}

KokkosCounts kokkos_counts() {
  return all;
}
KokkosCounts kokkos_counts_in_substeps() {
  return in_substeps;
}

nlohmann::ordered_json KokkosCounts::per(double n) const {
  const auto ratio = [n](long long c) { return n > 0 ? static_cast<double>(c) / n : 0.0; };
  return {{"launches", ratio(launches)},
          {"reductions", ratio(reductions)},
          {"fences", fences_are_reported() ? nlohmann::ordered_json(ratio(fences)) : nullptr},
          {"deep_copies", ratio(deep_copies)},
          {"allocations", ratio(allocations)}};
}

}  // namespace barchan::perf
