// Collects the facts of build_info.hpp from the configured header, Kokkos, MPI, FFTW and HDF5.
#include "core/system/build_info.hpp"

#include "barchan_git_hash.hpp"
#include "base/kokkos_compat.hpp"
#include "base/types.hpp"
#include "build_config.hpp"
#include "core/system/parallel.hpp"

#include <fmt/format.h>

#if defined(BARCHAN_HAVE_FFTW)
#include <fftw3.h>
#endif
#if defined(BARCHAN_HAVE_CUFFT)
#include <cuda_runtime_api.h>
#endif
#if defined(BARCHAN_HAVE_HDF5)
#include <hdf5.h>
#endif

namespace barchan {

namespace {

std::string join(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& s : items) out += (out.empty() ? "" : ", ") + s;
  return out;
}

std::string fft_description() {
#if defined(BARCHAN_HAVE_FFTW)
  return fftw_version;
#elif defined(BARCHAN_HAVE_CUFFT)
  return "cuFFT (CUDA " + std::to_string(CUDART_VERSION / 1000) + "." +
         std::to_string(CUDART_VERSION % 1000 / 10) + ")";
#else
  return "none (built with BARCHAN_FFT=none)";
#endif
}

std::string hdf5_description() {
#if defined(BARCHAN_HAVE_HDF5)
  unsigned major = 0, minor = 0, release = 0;
  H5get_libversion(&major, &minor, &release);
#if defined(H5_HAVE_PARALLEL)
  const char* parallel = "parallel";
#else
  const char* parallel = "serial";
#endif
  return fmt::format("{}.{}.{} ({})", major, minor, release, parallel);
#else
  return "none (built with BARCHAN_ENABLE_HDF5=OFF)";
#endif
}

}  // namespace

std::string version_string() {
  return fmt::format("barchan {} (git {})", BARCHAN_VERSION, BARCHAN_GIT_HASH);
}

std::vector<std::pair<std::string, std::string>> build_info() {
  const std::string mpi = parallel::mpi_enabled()
                              ? fmt::format("{}, {} rank{}", parallel::mpi_library(),
                                            parallel::size(), parallel::size() == 1 ? "" : "s")
                              : "none (built with BARCHAN_ENABLE_MPI=OFF)";
  return {
      {"version", BARCHAN_VERSION},
      {"git", BARCHAN_GIT_HASH},
      {"build type", BARCHAN_BUILD_TYPE},
      {"compiler", BARCHAN_CXX_COMPILER},
      {"kokkos", compat::kokkos_version_string()},
      {"kokkos backends", join(compat::enabled_backends())},
      {"execution space",
       fmt::format("{} (concurrency {})", ExecSpace::name(), ExecSpace().concurrency())},
      {"precision", precision_name},
      {"mpi", mpi},
      {"fft", fft_description()},
      {"hdf5", hdf5_description()},
  };
}

std::string checkpoint_build_identity() {
  return fmt::format("{}; {} build by {}; Kokkos {} on {}; {} precision; FFT {}", version_string(),
                     BARCHAN_BUILD_TYPE, BARCHAN_CXX_COMPILER, compat::kokkos_version_string(),
                     ExecSpace::name(), precision_name, fft_description());
}

nlohmann::ordered_json build_info_json() {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  for (const auto& [label, value] : build_info()) j[label] = value;
  return j;
}

}  // namespace barchan
