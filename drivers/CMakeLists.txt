# Thin mains: parse the CLI, start MPI and Kokkos, call core/.
add_executable(barchan barchan.cpp)
target_link_libraries(barchan PRIVATE barchan::core barchan_mpi CLI11::CLI11 barchan_compile_flags)
barchan_kokkos_sources(barchan)
