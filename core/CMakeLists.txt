# barchan::core: the nouns and the loop, in rooms that run one way (docs/design.md, "Layout"):
# system and io below the physics (dem, fluid, coupling) and the analyses, the input adapters above
# them, then the Simulation, the outputs and the run loop. The sources that need no Kokkos (scene
# parsing, files, logging, MPI) form barchan_core_host and are always compiled by the host
# compiler: under CUDA only the Kokkos sources go through nvcc, which cannot compile toml++.
configure_file(system/build_config.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/build_config.hpp @ONLY)
add_custom_target(barchan_git_hash
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/generated/barchan_git_hash.hpp
          -P ${PROJECT_SOURCE_DIR}/cmake/WriteGitHash.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/generated/barchan_git_hash.hpp
  COMMENT "Recording the git hash")

add_library(barchan_core_host
  input/scene.cpp
  input/scene_schema.cpp
  io/hdf5_file.cpp
  io/output_files.cpp
  io/run_log.cpp
  run/progress.cpp
  system/parallel.cpp
  system/signals.cpp)
target_include_directories(barchan_core_host PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(barchan_core_host
  PUBLIC nlohmann_json::nlohmann_json fmt::fmt-header-only
  PRIVATE barchan_toml barchan_mpi barchan_hdf5 barchan_compile_flags)

add_library(barchan_core
  system/build_info.cpp
  io/checkpoint.cpp
  dem/contact_model.cpp
  dem/dem_engine.cpp
  dem/dem_engine_decomposition.cpp
  dem/grain_decomposition.cpp
  dem/grain_forces.cpp
  dem/grain_insertion.cpp
  dem/grain_set.cpp
  fluid/fluid_field.cpp
  fluid/fluid_grid.cpp
  fluid/fluid_slabs.cpp
  fluid/fluid_solver.cpp
  fluid/poisson_solver.cpp
  fluid/weighted_poisson.cpp
  coupling/coupling.cpp
  analysis/channel_statistics.cpp
  analysis/dune_morphology.cpp
  analysis/exchange_tracks.cpp
  analysis/grain_motion.cpp
  analysis/window_averages.cpp
  analysis/flow_averages.cpp
  analysis/pile_shape.cpp
  input/coupling_scene.cpp
  input/fluid_scene.cpp
  input/grain_scene.cpp
  input/simulation_scene.cpp
  simulation/simulation.cpp
  output/cadence.cpp
  output/checkpoints.cpp
  output/dunes.cpp
  output/exchange.cpp
  output/windows.cpp
  output/snapshots.cpp
  output/statistics.cpp
  output/timeseries.cpp
  run/run.cpp)
add_library(barchan::core ALIAS barchan_core)
add_dependencies(barchan_core barchan_git_hash)
target_include_directories(barchan_core
  PUBLIC ${PROJECT_SOURCE_DIR}
  PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(barchan_core
  PUBLIC barchan_core_host barchan::kernels
  PRIVATE barchan_mpi barchan_hdf5 barchan_fft barchan_compile_flags)
barchan_kokkos_sources(barchan_core)
