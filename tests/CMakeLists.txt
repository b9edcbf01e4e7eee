# The test suite: Catch2 v2 unit tests (custom main: MPI + Kokkos once) and command-line tests that
# run the built executables, in folders that match the code's rooms. Labels: unit, scene, mpi, slow.
find_package(Catch2 2.13 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
include(BarchanTesting)

add_executable(barchan_unit_tests main.cpp
  analysis/test_dune_morphology.cpp analysis/test_grain_motion.cpp
  coupling/test_coupling.cpp coupling/test_coupling_decomposition.cpp
  dem/test_dem_contact.cpp dem/test_dem_decomposition.cpp dem/test_dem_engine.cpp dem/test_dem_repose.cpp
  dem/test_dem_guards.cpp dem/test_dem_sleep.cpp dem/test_grain_insertion.cpp dem/test_still_water.cpp
  fluid/test_fluid_poisson.cpp fluid/test_fluid_slabs.cpp fluid/test_fluid_solver.cpp
  input/test_scene.cpp
  io/test_checkpoint.cpp io/test_output_files.cpp
  output/test_outputs.cpp
  system/test_dispatch.cpp system/test_kokkos.cpp system/test_launch_budget.cpp
  system/test_parallel.cpp)
target_link_libraries(barchan_unit_tests PRIVATE barchan::core barchan_kokkos_counter barchan_mpi barchan_hdf5
                                                 Catch2::Catch2 Eigen3::Eigen barchan_compile_flags)
barchan_kokkos_sources(barchan_unit_tests)
# The shipped scenes (cases/) that the scene corpus test sets every numeric key of.
target_compile_definitions(barchan_unit_tests PRIVATE BARCHAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

set(BARCHAN_TEST_SCRATCH ${CMAKE_BINARY_DIR}/test_scratch)
# Debian's python3-h5py and python3-numpy belong to /usr/bin/python3 (scripts/setup installs them).
set(BARCHAN_TEST_PYTHON /usr/bin/python3 CACHE FILEPATH
    "the Python with h5py and numpy that independently checks output files")
# How the command-line tests start a run on several ranks (empty without MPI).
set(BARCHAN_MPIEXEC_COMMAND "")
if(BARCHAN_ENABLE_MPI)
  list(JOIN BARCHAN_MPIEXEC_FLAGS " " _mpiexec_flags)
  set(BARCHAN_MPIEXEC_COMMAND "${BARCHAN_MPIEXEC} ${_mpiexec_flags}")
endif()
add_executable(barchan_cli_tests cli/cli_main.cpp cli/test_cli.cpp)
target_link_libraries(barchan_cli_tests PRIVATE nlohmann_json::nlohmann_json Catch2::Catch2
                                                barchan_compile_flags)
target_compile_definitions(barchan_cli_tests PRIVATE
  BARCHAN_EXE="$<TARGET_FILE:barchan>"
  BARCHAN_BENCH_STREAM="$<TARGET_FILE:bench_stream>"
  BARCHAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  BARCHAN_TEST_SCRATCH="${BARCHAN_TEST_SCRATCH}"
  BARCHAN_TEST_PYTHON="${BARCHAN_TEST_PYTHON}"
  BARCHAN_MPIEXEC_COMMAND="${BARCHAN_MPIEXEC_COMMAND}")
add_dependencies(barchan_cli_tests barchan bench_stream)

barchan_catch_test(NAME unit_kokkos TARGET barchan_unit_tests TAGS "[kokkos]" LABELS unit)
barchan_catch_test(NAME unit_common TARGET barchan_unit_tests TAGS "[common]" LABELS unit)
barchan_catch_test(NAME unit_scene TARGET barchan_unit_tests TAGS "[scene]" LABELS unit scene)
barchan_catch_test(NAME unit_dem TARGET barchan_unit_tests TAGS "[dem]" LABELS unit)
barchan_catch_test(NAME unit_fluid TARGET barchan_unit_tests TAGS "[fluid]" LABELS unit)
barchan_catch_test(NAME unit_coupling TARGET barchan_unit_tests TAGS "[coupling]" LABELS unit)
barchan_catch_test(NAME unit_budget TARGET barchan_unit_tests TAGS "[budget]" LABELS unit)
barchan_catch_test(NAME unit_dunes TARGET barchan_unit_tests TAGS "[dunes]" LABELS unit)
barchan_catch_test(NAME unit_motion TARGET barchan_unit_tests TAGS "[motion]" LABELS unit)
barchan_catch_test(NAME unit_windows TARGET barchan_unit_tests TAGS "[windows]" LABELS unit)
barchan_catch_test(NAME unit_repose TARGET barchan_unit_tests TAGS "[repose]" LABELS unit slow)
barchan_catch_test(NAME unit_insertion TARGET barchan_unit_tests TAGS "[insertion]" LABELS unit)
barchan_catch_test(NAME unit_files TARGET barchan_unit_tests TAGS "[files]" LABELS unit)
barchan_catch_test(NAME unit_checkpoint TARGET barchan_unit_tests TAGS "[checkpoint]" LABELS unit)
barchan_catch_test(NAME unit_outputs TARGET barchan_unit_tests TAGS "[outputs]" LABELS unit)
barchan_catch_test(NAME unit_parallel TARGET barchan_unit_tests TAGS "[mpi]" LABELS unit
                   RANKS 1 2)
barchan_catch_test(NAME unit_decomposition TARGET barchan_unit_tests TAGS "[decomposition]"
                   LABELS unit mpi RANKS 1 2 3 4)
barchan_catch_test(NAME cli TARGET barchan_cli_tests TAGS "[cli]" LABELS scene)
barchan_catch_test(NAME cli_snapshots TARGET barchan_cli_tests TAGS "[snapshots]" LABELS scene)
barchan_catch_test(NAME scene_piles TARGET barchan_cli_tests TAGS "[piles]" LABELS scene slow)
barchan_check_every_test_registered(barchan_unit_tests)
barchan_check_every_test_registered(barchan_cli_tests)

# Every C++ source formatted by .clang-format (scripts/format fixes it).
add_test(NAME format COMMAND ${PROJECT_SOURCE_DIR}/scripts/format --check)
set_tests_properties(format PROPERTIES LABELS unit)

# scripts/bench itself: builds nothing here (BARCHAN_BENCH_NO_BUILD), must end on the JSON line.
add_test(NAME bench_script_stream
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/bench stream --size 100000 --repeats 3)
set_tests_properties(bench_script_stream PROPERTIES
  LABELS unit
  ENVIRONMENT "BARCHAN_BENCH_NO_BUILD=1;BARCHAN_BUILD_DIR=${CMAKE_BINARY_DIR};${BARCHAN_TEST_ENVIRONMENT}"
  PASS_REGULAR_EXPRESSION "\\{\"bench\":\"stream\",\"gb_per_s\":[0-9]")
add_test(NAME bench_script_dem
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/bench dem --particles 300 --steps 20 --repeats 2
                 --settle-steps 50 --no-peer)
set_tests_properties(bench_script_dem PROPERTIES
  LABELS unit
  ENVIRONMENT "BARCHAN_BENCH_NO_BUILD=1;BARCHAN_BUILD_DIR=${CMAKE_BINARY_DIR};${BARCHAN_TEST_ENVIRONMENT}"
  PASS_REGULAR_EXPRESSION "\\{\"bench\": \"dem\", \"particles\": 300, \"steps\": 20, \"particle_steps_per_s\": [0-9]")
if(BARCHAN_ENABLE_MPI)
  add_test(NAME bench_script_mpi
           COMMAND ${PROJECT_SOURCE_DIR}/scripts/bench mpi --particles 300 --steps 20 --repeats 1
                   --settle-steps 50 --no-peer --coupled-bed-grains 300 --coupled-bed-time 0.01
                   --coupled-time 5e-4 --fluid-grid 16x12x8 --fluid-steps 2)
  set_tests_properties(bench_script_mpi PROPERTIES
    LABELS "unit;mpi"
    ENVIRONMENT "BARCHAN_BENCH_NO_BUILD=1;BARCHAN_BUILD_DIR=${CMAKE_BINARY_DIR};${BARCHAN_TEST_ENVIRONMENT}"
    PASS_REGULAR_EXPRESSION "\\{\"bench\": \"mpi\", \"dem\": \\{\"particles\": 300, .*\"speedup_2_ranks\": [0-9].*\"coupled\": \\{\"scene\": \"bedload.*\"grains\": 300, .*\"speedup_2_ranks\": [0-9].*\"fluid\": \\{\"grid\": \"16x12x8\", .*\"speedup_2_ranks\": [0-9].*\"decomposed_2_ranks\": true.*\"poisson_2_ranks_pencils\": \"[^\"]* in 1 x 2 pencils")
endif()
add_test(NAME bench_script_dem_dt
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/bench dem-dt --fractions 0.3 --grains 100
                 --out ${BARCHAN_TEST_SCRATCH}/bench_dem_dt)
set_tests_properties(bench_script_dem_dt PROPERTIES
  LABELS unit
  ENVIRONMENT "BARCHAN_BENCH_NO_BUILD=1;BARCHAN_BUILD_DIR=${CMAKE_BINARY_DIR};${BARCHAN_TEST_ENVIRONMENT}"
  PASS_REGULAR_EXPRESSION "\\{\"bench\":\"dem-dt\",.*\"rows\":\\[\\{\"dt_over_rayleigh\":0.3,.*\"float_against_double\":\\[\\{\"dt_over_rayleigh\":0.3,")
add_test(NAME bench_script_fluid
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/bench fluid --grid 8x6x8 --steps 2 --repeats 1 --no-peer)
set_tests_properties(bench_script_fluid PROPERTIES
  LABELS unit
  ENVIRONMENT "BARCHAN_BENCH_NO_BUILD=1;BARCHAN_BUILD_DIR=${CMAKE_BINARY_DIR};${BARCHAN_TEST_ENVIRONMENT}"
  PASS_REGULAR_EXPRESSION "\\{\"bench\": \"fluid\", \"cells\": 384, \"steps\": 2, \"cell_steps_per_s\": [0-9]")
add_test(NAME bench_script_tradeoff
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/bench tradeoff --end-time 0.01 --variants dt_0.3
                 --pile-set insert[1].count=400 insert[1].radius=4e-3 run.end_time=0.02
                 --out ${BARCHAN_TEST_SCRATCH}/bench_tradeoff)
set_tests_properties(bench_script_tradeoff PROPERTIES
  LABELS unit
  ENVIRONMENT "BARCHAN_BENCH_NO_BUILD=1;BARCHAN_BUILD_DIR=${CMAKE_BINARY_DIR};${BARCHAN_TEST_ENVIRONMENT}"
  PASS_REGULAR_EXPRESSION "\\{\"bench\": \"tradeoff\", \"scene\": \"quickstart\", \"end_time_s\": 0.01,.*\"name\": \"dt_0.3\",.*\"failed\": \\[\\]\\}")
add_test(NAME bench_script_channel
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/bench channel --cases closed open paper
                 --grid closed=8x12x8 --grid open=8x12x8 --grid paper=8x12x8 --turnovers 0.5
                 --paper-time-scale 0.02 --paper-set output.timeseries_every=1
                 --out ${BARCHAN_TEST_SCRATCH}/bench_channel)
set_tests_properties(bench_script_channel PROPERTIES
  LABELS unit
  ENVIRONMENT "BARCHAN_BENCH_NO_BUILD=1;BARCHAN_BUILD_DIR=${CMAKE_BINARY_DIR};${BARCHAN_TEST_ENVIRONMENT}"
  PASS_REGULAR_EXPRESSION "\\{\"bench\": \"channel\", \"runs\": \\[\\{\"case\": \"closed\", \"grid\": \"8x12x8\", \"cells\": 768.*\"case\": \"paper\", \"grid\": \"8x12x8\", \"cells\": 768,.*\"u_tau_drift\": -?[0-9]")
add_test(NAME bench_script_bedload
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/bench bedload --end-time 0.005 --bed-grains 800
                 --out ${BARCHAN_TEST_SCRATCH}/bench_bedload)
set_tests_properties(bench_script_bedload PROPERTIES
  LABELS unit
  ENVIRONMENT "BARCHAN_BENCH_NO_BUILD=1;BARCHAN_BUILD_DIR=${CMAKE_BINARY_DIR};${BARCHAN_TEST_ENVIRONMENT}"
  PASS_REGULAR_EXPRESSION "\\{\"bench\":\"bedload\",\"shields\":0.087,.*\"worst_momentum_balance_error\":[0-9.e-]+")

# The performance regression runs' quick form (perf/regress.py): instruction counts against
# perf/baselines/regress.json; skipped (77) when the baseline belongs to another build. The second
# test compares the same figures made 3 % worse and must fail, naming every case.
add_test(NAME bench_regress_quick
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/bench regress --quick
                 --results-out ${BARCHAN_TEST_SCRATCH}/regress_quick.json)
set_tests_properties(bench_regress_quick PROPERTIES
  LABELS unit SKIP_RETURN_CODE 77 FIXTURES_SETUP regress_figures
  ENVIRONMENT "BARCHAN_BENCH_NO_BUILD=1;BARCHAN_BUILD_DIR=${CMAKE_BINARY_DIR};${BARCHAN_TEST_ENVIRONMENT}")
add_test(NAME bench_regress_detects
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/bench regress --quick --scale-measured 1.03
                 --results-in ${BARCHAN_TEST_SCRATCH}/regress_quick.json)
set_tests_properties(bench_regress_detects PROPERTIES
  LABELS unit SKIP_RETURN_CODE 77 FIXTURES_REQUIRED regress_figures
  ENVIRONMENT "BARCHAN_BENCH_NO_BUILD=1;BARCHAN_BUILD_DIR=${CMAKE_BINARY_DIR};${BARCHAN_TEST_ENVIRONMENT}"
  PASS_REGULAR_EXPRESSION "FAILED stream: instructions .* is 3.00 % above.*FAILED dem: .*FAILED fluid: .*FAILED coupled: .*\"passed\": false")

# The stability map's quick subset (perf/stability.py): a grid mode past the fluid's limit, DEM
# impacts past the overlap guard, overlapping grains, a grain fired into a bed, and a fixed bed's
# explicit drag exchange either side of its limit (measured where theory puts it, at drag number
# 2, within 1 %) and two beds refused as they start; every failing run must end cleanly (one line
# naming the step, a checkpoint before it, no non-finite output).
add_test(NAME bench_stability_quick
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/bench stability --quick
                 --out ${BARCHAN_TEST_SCRATCH}/bench_stability)
set_tests_properties(bench_stability_quick PROPERTIES
  LABELS unit
  ENVIRONMENT "BARCHAN_BENCH_NO_BUILD=1;BARCHAN_BUILD_DIR=${CMAKE_BINARY_DIR};${BARCHAN_TEST_ENVIRONMENT}"
  PASS_REGULAR_EXPRESSION "\\{\"bench\": \"stability\", \"form\": \"quick\",.*\"bed\": \"cubic_paper\".*\"measured_limit\": (1\\.99|2\\.0[01]).*\"clean_failures\": \\{\"runs\": 16, \"failed\": 7, \"hung\": 0, \"unclean\": 0")
