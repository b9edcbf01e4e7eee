// The one place where Kokkos 3.4 (Debian's Trilinos package) and Kokkos 4.x differ for our code:
// the namespace of the math functions, fences with labels, and the list of compiled-in backends.
#pragma once

#include <Kokkos_Core.hpp>

#include <string>
#include <vector>

namespace barchan::compat {

#if KOKKOS_VERSION >= 40000
// Kokkos 4: math functions live in namespace Kokkos (Kokkos_MathematicalFunctions.hpp).
namespace math = ::Kokkos;
#else
// Kokkos 3.4: the same functions are in Kokkos::Experimental.
namespace math = ::Kokkos::Experimental;
#endif

// A labelled fence where the Kokkos version has one (3.6+), a plain fence otherwise.
inline void fence([[maybe_unused]] const std::string& label) {
#if KOKKOS_VERSION >= 30600
  Kokkos::fence(label);
#else
  Kokkos::fence();
#endif
}

// "Major.minor.patch" of the Kokkos these sources were compiled against.
inline std::string kokkos_version_string() {
  constexpr int v = KOKKOS_VERSION;
  return std::to_string(v / 10000) + "." + std::to_string(v / 100 % 100) + "." +
         std::to_string(v % 100);
}

// Names of the execution-space backends compiled into this Kokkos.
inline std::vector<std::string> enabled_backends() {
  std::vector<std::string> names;
#if defined(KOKKOS_ENABLE_SERIAL)
  names.emplace_back("Serial");
#endif
#if defined(KOKKOS_ENABLE_OPENMP)
  names.emplace_back("OpenMP");
#endif
#if defined(KOKKOS_ENABLE_THREADS)
  names.emplace_back("Threads");
#endif
#if defined(KOKKOS_ENABLE_CUDA)
  names.emplace_back("Cuda");
#endif
#if defined(KOKKOS_ENABLE_HIP)
  names.emplace_back("HIP");
#endif
#if defined(KOKKOS_ENABLE_SYCL)
  names.emplace_back("SYCL");
#endif
  return names;
}

}  // namespace barchan::compat
