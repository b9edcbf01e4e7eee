# barchan::core: the nouns and the loop (Scene, Simulation, I/O, logging, MPI helper, build info).
# The sources that need no Kokkos (scene parsing, files, logging, MPI) form barchan_core_host and are
# always compiled by the host compiler: under CUDA only the Kokkos sources go through nvcc, which
# cannot compile toml++.
configure_file(build_config.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/build_config.hpp @ONLY)
add_custom_target(barchan_git_hash
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/generated/barchan_git_hash.hpp
          -P ${PROJECT_SOURCE_DIR}/cmake/WriteGitHash.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/generated/barchan_git_hash.hpp
  COMMENT "Recording the git hash")

add_library(barchan_core_host
  hdf5_file.cpp
  output_files.cpp
  parallel.cpp
  progress.cpp
  run_log.cpp
  scene.cpp
  scene_schema.cpp
  signals.cpp)
target_include_directories(barchan_core_host PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(barchan_core_host
  PUBLIC nlohmann_json::nlohmann_json fmt::fmt-header-only
  PRIVATE barchan_toml barchan_mpi barchan_hdf5 barchan_warnings)

add_library(barchan_core
  build_info.cpp
  channel_statistics.cpp
  checkpoint.cpp
  contact_model.cpp
  coupling.cpp
  coupling_scene.cpp
  dem_engine.cpp
  dune_morphology.cpp
  fluid_field.cpp
  fluid_grid.cpp
  fluid_scene.cpp
  fluid_solver.cpp
  grain_forces.cpp
  grain_insertion.cpp
  grain_scene.cpp
  grain_set.cpp
  pile_shape.cpp
  poisson_solver.cpp
  run.cpp
  output/cadence.cpp
  output/checkpoints.cpp
  output/dunes.cpp
  output/snapshots.cpp
  output/statistics.cpp
  output/timeseries.cpp
  simulation.cpp
  simulation_scene.cpp
  weighted_poisson.cpp)
add_library(barchan::core ALIAS barchan_core)
add_dependencies(barchan_core barchan_git_hash)
target_include_directories(barchan_core
  PUBLIC ${PROJECT_SOURCE_DIR}
  PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(barchan_core
  PUBLIC barchan_core_host barchan::kernels
  PRIVATE barchan_mpi barchan_hdf5 barchan_fft barchan_warnings)
barchan_kokkos_sources(barchan_core)
