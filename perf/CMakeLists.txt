# Benchmarks: one executable per benchmark, run through scripts/bench NAME.
add_executable(bench_stream stream.cpp)
target_link_libraries(bench_stream PRIVATE barchan::core CLI11::CLI11 barchan_compile_flags)
barchan_kokkos_sources(bench_stream)

add_executable(bench_dem dem.cpp)
target_link_libraries(bench_dem PRIVATE barchan::core CLI11::CLI11 barchan_compile_flags)
barchan_kokkos_sources(bench_dem)

add_executable(bench_dem_dt dem_dt.cpp)
target_link_libraries(bench_dem_dt PRIVATE barchan::core CLI11::CLI11 barchan_compile_flags)
barchan_kokkos_sources(bench_dem_dt)

add_executable(bench_fluid fluid.cpp)
target_link_libraries(bench_fluid PRIVATE barchan::core CLI11::CLI11 barchan_compile_flags)
barchan_kokkos_sources(bench_fluid)

# Counting what Kokkos is asked to do (kokkos_counter.hpp): in-process for bench dem and the
# launch-budget test, and as a Kokkos Tools connector for any program (built on request:
# cmake --build <dir> --target barchan_kokkos_counter_tool).
add_library(barchan_kokkos_counter STATIC kokkos_counter.cpp)
target_include_directories(barchan_kokkos_counter PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(barchan_kokkos_counter PUBLIC Kokkos::kokkos nlohmann_json::nlohmann_json
                                             PRIVATE barchan_compile_flags)
set_target_properties(barchan_kokkos_counter PROPERTIES POSITION_INDEPENDENT_CODE ON)
barchan_kokkos_sources(barchan_kokkos_counter)
add_library(barchan_kokkos_counter_tool MODULE EXCLUDE_FROM_ALL kokkos_counter_tool.cpp)
target_link_libraries(barchan_kokkos_counter_tool PRIVATE barchan_kokkos_counter barchan_compile_flags)
set_target_properties(barchan_kokkos_counter_tool PROPERTIES OUTPUT_NAME barchan_kokkos_counter)
barchan_kokkos_sources(barchan_kokkos_counter_tool)
target_link_libraries(bench_dem PRIVATE barchan_kokkos_counter)
