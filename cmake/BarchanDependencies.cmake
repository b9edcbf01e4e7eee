# Finds every dependency other than Kokkos and wraps each in one target, so the layers link names, not
# paths. Header-only libraries (toml++, CLI11, fmt, nlohmann/json) are all a bare GPU node needs besides
# Kokkos; MPI, HDF5 and the FFT library are optional (BARCHAN_ENABLE_MPI, BARCHAN_ENABLE_HDF5, BARCHAN_FFT).

# --- header-only --------------------------------------------------------------------------------------
find_path(BARCHAN_TOMLPP_INCLUDE toml++/toml.h REQUIRED)
add_library(barchan_toml INTERFACE)
target_include_directories(barchan_toml SYSTEM INTERFACE ${BARCHAN_TOMLPP_INCLUDE})
target_compile_definitions(barchan_toml INTERFACE TOML_HEADER_ONLY=1 TOML_EXCEPTIONS=1)

find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3.9 CONFIG REQUIRED)
find_package(fmt CONFIG REQUIRED)

# --- MPI ----------------------------------------------------------------------------------------------
add_library(barchan_mpi INTERFACE)
if(BARCHAN_ENABLE_MPI)
  find_package(MPI REQUIRED COMPONENTS C)
  target_link_libraries(barchan_mpi INTERFACE MPI::MPI_C)
  # C API only: keep Open MPI and MPICH from dragging in their deprecated C++ bindings.
  target_compile_definitions(barchan_mpi INTERFACE BARCHAN_HAVE_MPI=1 OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
endif()

# --- HDF5 ---------------------------------------------------------------------------------------------
add_library(barchan_hdf5 INTERFACE)
if(BARCHAN_ENABLE_HDF5)
  if(BARCHAN_ENABLE_MPI)
    set(HDF5_PREFER_PARALLEL TRUE)
  endif()
  find_package(HDF5 REQUIRED COMPONENTS C)
  if(BARCHAN_ENABLE_MPI AND NOT HDF5_IS_PARALLEL)
    message(WARNING "barchan: HDF5 ${HDF5_VERSION} is not parallel; snapshots are gathered on rank 0")
  endif()
  target_include_directories(barchan_hdf5 SYSTEM INTERFACE ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
  target_link_libraries(barchan_hdf5 INTERFACE ${HDF5_C_LIBRARIES} ${HDF5_LIBRARIES})
  target_compile_definitions(barchan_hdf5 INTERFACE BARCHAN_HAVE_HDF5=1 ${HDF5_DEFINITIONS})
endif()

# --- FFT ----------------------------------------------------------------------------------------------
set(BARCHAN_FFT_BACKEND "${BARCHAN_FFT}")
if(BARCHAN_FFT_BACKEND STREQUAL "auto")
  if(BARCHAN_KOKKOS_CUDA)
    set(BARCHAN_FFT_BACKEND "cufft")
  else()
    set(BARCHAN_FFT_BACKEND "fftw")
  endif()
endif()
add_library(barchan_fft INTERFACE)
if(BARCHAN_FFT_BACKEND STREQUAL "fftw")
  find_path(BARCHAN_FFTW_INCLUDE fftw3.h REQUIRED)
  find_library(BARCHAN_FFTW_LIBRARY fftw3 REQUIRED)
  target_include_directories(barchan_fft SYSTEM INTERFACE ${BARCHAN_FFTW_INCLUDE})
  target_link_libraries(barchan_fft INTERFACE ${BARCHAN_FFTW_LIBRARY})
  target_compile_definitions(barchan_fft INTERFACE BARCHAN_HAVE_FFTW=1)
  # FFTW's threads (POSIX threads, apart from Kokkos' own), for builds whose host execution space
  # has several (docs/numerics.md, "Pressure"): optional, the transforms run on one thread without.
  find_library(BARCHAN_FFTW_THREADS_LIBRARY fftw3_threads)
  if(BARCHAN_FFTW_THREADS_LIBRARY)
    find_package(Threads REQUIRED)
    target_link_libraries(barchan_fft INTERFACE ${BARCHAN_FFTW_THREADS_LIBRARY} Threads::Threads)
    target_compile_definitions(barchan_fft INTERFACE BARCHAN_HAVE_FFTW_THREADS=1)
  endif()
elseif(BARCHAN_FFT_BACKEND STREQUAL "cufft")
  find_package(CUDAToolkit REQUIRED)
  target_link_libraries(barchan_fft INTERFACE CUDA::cufft)
  target_compile_definitions(barchan_fft INTERFACE BARCHAN_HAVE_CUFFT=1)
elseif(NOT BARCHAN_FFT_BACKEND STREQUAL "none")
  message(FATAL_ERROR "BARCHAN_FFT must be auto, fftw, cufft or none (got '${BARCHAN_FFT}')")
endif()
message(STATUS "barchan: MPI ${BARCHAN_ENABLE_MPI}, HDF5 ${BARCHAN_ENABLE_HDF5}, FFT ${BARCHAN_FFT_BACKEND}")
