# Benchmarks: one executable per benchmark, run through scripts/bench NAME.
add_executable(bench_stream stream.cpp)
target_link_libraries(bench_stream PRIVATE barchan::core CLI11::CLI11 barchan_warnings)
barchan_kokkos_sources(bench_stream)

add_executable(bench_dem dem.cpp)
target_link_libraries(bench_dem PRIVATE barchan::core CLI11::CLI11 barchan_warnings)
barchan_kokkos_sources(bench_dem)

add_executable(bench_dem_dt dem_dt.cpp)
target_link_libraries(bench_dem_dt PRIVATE barchan::core CLI11::CLI11 barchan_warnings)
barchan_kokkos_sources(bench_dem_dt)

add_executable(bench_fluid fluid.cpp)
target_link_libraries(bench_fluid PRIVATE barchan::core CLI11::CLI11 barchan_warnings)
barchan_kokkos_sources(bench_fluid)
