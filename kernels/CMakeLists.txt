# barchan::kernels: the verbs, pure Kokkos (no MPI, no I/O, no parsing). Header-only for now; the
# families (dem/, fluid/, coupling/) add their sources here.
add_library(barchan_kernels INTERFACE)
add_library(barchan::kernels ALIAS barchan_kernels)
target_include_directories(barchan_kernels INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(barchan_kernels INTERFACE Kokkos::kokkos)
if(BARCHAN_BOUNDS_CHECK)
  target_compile_definitions(barchan_kernels INTERFACE KOKKOS_ENABLE_DEBUG_BOUNDS_CHECK)
endif()
