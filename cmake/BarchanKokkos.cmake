# Finds Kokkos and repairs the Debian/Trilinos packaging of it.
#
# A proper Kokkos 4.x install (given with -DKokkos_ROOT=... or on CMAKE_PREFIX_PATH) is used exactly as
# it exports itself. Debian 12 ships Kokkos 3.4.1 only inside Trilinos (libtrilinos-kokkos-dev): its
# Kokkos::kokkos target points INTERFACE_INCLUDE_DIRECTORIES at <prefix>/lib/include, which does not
# exist; the headers are in /usr/include/trilinos (the package's own Kokkos_INCLUDE_DIRS says so).
# We rewrite only include directories that do not exist, so a correct install is never touched.
#
# Sets for the rest of the build:
#   BARCHAN_KOKKOS_CUDA          ON when Kokkos has the CUDA backend
#   BARCHAN_KOKKOS_CUDA_LANGUAGE ON when Kokkos was built with Kokkos_ENABLE_COMPILE_AS_CMAKE_LANGUAGE
#                                (our Kokkos sources are then compiled as the CUDA language)
# and the function barchan_kokkos_sources(TARGET) that applies the latter to a target's sources.

find_package(Kokkos REQUIRED)

get_target_property(_barchan_kokkos_includes Kokkos::kokkos INTERFACE_INCLUDE_DIRECTORIES)
if(_barchan_kokkos_includes)
  set(_barchan_fixed_includes "")
  set(_barchan_kokkos_repaired OFF)
  foreach(_dir IN LISTS _barchan_kokkos_includes)
    if(_dir MATCHES "^\\$<" OR EXISTS "${_dir}")
      list(APPEND _barchan_fixed_includes "${_dir}")
    else()
      set(_barchan_kokkos_repaired ON)
    endif()
  endforeach()
  if(_barchan_kokkos_repaired)
    # Debian's config names the right place in Kokkos_INCLUDE_DIRS; fall back to the usual spot.
    set(_barchan_candidates ${Kokkos_INCLUDE_DIRS} /usr/include/trilinos)
    set(_barchan_found_header "")
    foreach(_dir IN LISTS _barchan_candidates)
      if(NOT _barchan_found_header AND EXISTS "${_dir}/Kokkos_Core.hpp")
        get_filename_component(_barchan_found_header "${_dir}" REALPATH)
      endif()
    endforeach()
    if(NOT _barchan_found_header)
      message(FATAL_ERROR "Kokkos::kokkos names include directories that do not exist "
                          "(${_barchan_kokkos_includes}) and Kokkos_Core.hpp was not found in "
                          "${_barchan_candidates}")
    endif()
    list(APPEND _barchan_fixed_includes "${_barchan_found_header}")
    set_target_properties(Kokkos::kokkos PROPERTIES INTERFACE_INCLUDE_DIRECTORIES
                                                    "${_barchan_fixed_includes}")
    message(STATUS "barchan: repaired Kokkos include path -> ${_barchan_found_header}")
  endif()
endif()

# Version: Kokkos 4.x exports Kokkos_VERSION; Trilinos' config does not, so read it from the header.
if(NOT Kokkos_VERSION)
  find_file(_barchan_kokkos_config_h KokkosCore_config.h
            PATHS ${_barchan_fixed_includes} ${_barchan_kokkos_includes} NO_DEFAULT_PATH)
  if(_barchan_kokkos_config_h)
    file(STRINGS "${_barchan_kokkos_config_h}" _line REGEX "#define KOKKOS_VERSION [0-9]+")
    string(REGEX REPLACE ".*KOKKOS_VERSION ([0-9]+).*" "\\1" _v "${_line}")
    math(EXPR _major "${_v} / 10000")
    math(EXPR _minor "${_v} / 100 % 100")
    math(EXPR _patch "${_v} % 100")
    set(Kokkos_VERSION "${_major}.${_minor}.${_patch}")
  endif()
endif()
message(STATUS "barchan: Kokkos ${Kokkos_VERSION}, devices: ${Kokkos_DEVICES}")

set(BARCHAN_KOKKOS_CUDA OFF)
if("CUDA" IN_LIST Kokkos_DEVICES OR Kokkos_ENABLE_CUDA)
  set(BARCHAN_KOKKOS_CUDA ON)
endif()
set(BARCHAN_KOKKOS_CUDA_LANGUAGE OFF)
if(BARCHAN_KOKKOS_CUDA AND Kokkos_COMPILE_LANGUAGE STREQUAL "CUDA")
  set(BARCHAN_KOKKOS_CUDA_LANGUAGE ON)
  enable_language(CUDA)
endif()

# Our sources that include Kokkos are compiled as CUDA when Kokkos asks for it
# (Kokkos_ENABLE_COMPILE_AS_CMAKE_LANGUAGE); with nvcc_wrapper (Kokkos' launcher) or without CUDA
# they stay C++. Call from the CMakeLists.txt that created the target.
function(barchan_kokkos_sources target)
  if(NOT BARCHAN_KOKKOS_CUDA_LANGUAGE)
    return()
  endif()
  get_target_property(_sources ${target} SOURCES)
  foreach(_source IN LISTS _sources)
    if(_source MATCHES "\\.cpp$")
      set_source_files_properties(${_source} PROPERTIES LANGUAGE CUDA)
    endif()
  endforeach()
endfunction()
