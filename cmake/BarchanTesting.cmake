# ctest registration. One ctest entry per Catch2 tag group, labelled unit, scene, mpi or slow; MPI
# entries run through mpiexec at each of the given rank counts (--oversubscribe, and
# --allow-run-as-root when configured as root).

set(BARCHAN_MPIEXEC_FLAGS "")
if(BARCHAN_ENABLE_MPI)
  find_program(BARCHAN_MPIEXEC NAMES mpiexec mpirun REQUIRED)
  execute_process(COMMAND id -u OUTPUT_VARIABLE _uid OUTPUT_STRIP_TRAILING_WHITESPACE)
  execute_process(COMMAND ${BARCHAN_MPIEXEC} --version OUTPUT_VARIABLE _mpi_version ERROR_QUIET)
  if(_mpi_version MATCHES "Open MPI|OpenRTE")
    list(APPEND BARCHAN_MPIEXEC_FLAGS --oversubscribe)
    if(_uid STREQUAL "0")
      list(APPEND BARCHAN_MPIEXEC_FLAGS --allow-run-as-root)
    endif()
  endif()
endif()

# Kokkos' OpenMP backend asks for OMP_PROC_BIND=false in unit tests (threads share 2 cores with ctest -j).
set(BARCHAN_TEST_ENVIRONMENT "OMP_PROC_BIND=false;OMP_NUM_THREADS=2")
if(BARCHAN_SANITIZE)
  # Full stacks so that MPI's own allocations are recognised by the suppressions; stop on any UB.
  list(APPEND BARCHAN_TEST_ENVIRONMENT
       "LSAN_OPTIONS=suppressions=${PROJECT_SOURCE_DIR}/tests/sanitizers/lsan.supp:fast_unwind_on_malloc=0:print_suppressions=0"
       "UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")
endif()

# barchan_catch_test(NAME n TARGET exe TAGS "[a][b]" LABELS l... [RANKS 1 2])
function(barchan_catch_test)
  cmake_parse_arguments(T "" "NAME;TARGET;TAGS" "LABELS;RANKS" ${ARGN})
  set_property(GLOBAL APPEND PROPERTY BARCHAN_REGISTERED_TAGS_${T_TARGET} "${T_TAGS}")
  if(NOT T_RANKS OR NOT BARCHAN_ENABLE_MPI)
    add_test(NAME ${T_NAME} COMMAND $<TARGET_FILE:${T_TARGET}> "${T_TAGS}")
    set_tests_properties(${T_NAME} PROPERTIES LABELS "${T_LABELS}"
                                              ENVIRONMENT "${BARCHAN_TEST_ENVIRONMENT}")
    return()
  endif()
  foreach(ranks IN LISTS T_RANKS)
    add_test(NAME ${T_NAME}_np${ranks}
             COMMAND ${BARCHAN_MPIEXEC} ${BARCHAN_MPIEXEC_FLAGS} -n ${ranks}
                     $<TARGET_FILE:${T_TARGET}> "${T_TAGS}")
    set_tests_properties(${T_NAME}_np${ranks} PROPERTIES LABELS "${T_LABELS};mpi"
                                                         PROCESSORS ${ranks}
                                                         ENVIRONMENT "${BARCHAN_TEST_ENVIRONMENT}")
  endforeach()
endfunction()

# A test case whose tags no ctest entry selects would never run: this entry lists the test cases of
# TARGET that none of the registered tag groups select, and fails if there is any.
function(barchan_check_every_test_registered target)
  get_property(tags GLOBAL PROPERTY BARCHAN_REGISTERED_TAGS_${target})
  set(exclusion "")
  foreach(tag IN LISTS tags)
    string(APPEND exclusion "~${tag}")
  endforeach()
  add_test(NAME ${target}_all_registered
           COMMAND $<TARGET_FILE:${target}> --list-test-names-only "${exclusion}")
  set_tests_properties(${target}_all_registered PROPERTIES LABELS unit
                       ENVIRONMENT "${BARCHAN_TEST_ENVIRONMENT}"
                       FAIL_REGULAR_EXPRESSION "[A-Za-z]")
endfunction()
