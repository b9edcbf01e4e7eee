# barchan::kernels: the verbs, pure Kokkos (no MPI, no I/O, no parsing). Header-only for now; the
# families (dem/, fluid/, coupling/) add their sources here.
add_library(barchan_kernels INTERFACE)
add_library(barchan::kernels ALIAS barchan_kernels)
target_include_directories(barchan_kernels INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(barchan_kernels INTERFACE Kokkos::kokkos)
# View bounds checks live in Kokkos' headers, so our code gets them even from a Kokkos built without
# them (checked with Debian's 3.4 and with 4.x); a Kokkos built with them needs nothing added.
if(BARCHAN_BOUNDS_CHECK AND NOT "DEBUG_BOUNDS_CHECK" IN_LIST Kokkos_OPTIONS)
  target_compile_definitions(barchan_kernels INTERFACE KOKKOS_ENABLE_DEBUG_BOUNDS_CHECK)
endif()
