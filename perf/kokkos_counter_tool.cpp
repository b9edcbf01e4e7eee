// A Kokkos Tools connector: the counting hooks of kokkos_counter.cpp exported as the kokkosp_*
// entry points, so that any Kokkos program counts its launches, reductions, fences, deep copies
// and allocations when started with KOKKOS_TOOLS_LIBS=libbarchan_kokkos_counter.so (Kokkos 4;
// KOKKOS_PROFILE_LIBRARY on 3.x). It prints one JSON line of totals to stderr at finalize.
#include "perf/kokkos_counter.hpp"

#include <impl/Kokkos_Profiling_C_Interface.h>

#include <iostream>

extern "C" {
void barchan_count_launch(const char*, const uint32_t, uint64_t*);
void barchan_count_reduction(const char*, const uint32_t, uint64_t*);
void barchan_count_fence(const char*, const uint32_t, uint64_t*);
void barchan_count_deep_copy(Kokkos_Profiling_SpaceHandle, const char*, const void*,
                             Kokkos_Profiling_SpaceHandle, const char*, const void*, uint64_t);
void barchan_count_allocation(const Kokkos_Profiling_SpaceHandle, const char*, const void*,
                              const uint64_t);
void barchan_push_region(const char*);
void barchan_pop_region();

void kokkosp_init_library(const int, const uint64_t, const uint32_t, void*) {}
void kokkosp_finalize_library() {
  const barchan::perf::KokkosCounts c = barchan::perf::kokkos_counts();
  std::cerr << nlohmann::ordered_json{{"kokkos_counts", c.per(1)},
                                      {"in_dem_substeps",
                                       barchan::perf::kokkos_counts_in_substeps().per(1)}}
                   .dump()
            << std::endl;
}
void kokkosp_begin_parallel_for(const char* n, const uint32_t d, uint64_t* k) {
  barchan_count_launch(n, d, k);
}
void kokkosp_begin_parallel_scan(const char* n, const uint32_t d, uint64_t* k) {
  barchan_count_launch(n, d, k);
}
void kokkosp_begin_parallel_reduce(const char* n, const uint32_t d, uint64_t* k) {
  barchan_count_reduction(n, d, k);
}
void kokkosp_begin_fence(const char* n, const uint32_t d, uint64_t* k) {
  barchan_count_fence(n, d, k);
}
void kokkosp_begin_deep_copy(Kokkos_Profiling_SpaceHandle dh, const char* dn, const void* dp,
                             Kokkos_Profiling_SpaceHandle sh, const char* sn, const void* sp,
                             uint64_t size) {
  barchan_count_deep_copy(dh, dn, dp, sh, sn, sp, size);
}
void kokkosp_allocate_data(const Kokkos_Profiling_SpaceHandle h, const char* n, const void* p,
                           const uint64_t size) {
  barchan_count_allocation(h, n, p, size);
}
void kokkosp_push_profile_region(const char* n) {
  barchan_push_region(n);
}
void kokkosp_pop_profile_region() {
  barchan_pop_region();
}
}
