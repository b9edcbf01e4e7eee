// The numeric type, execution and memory spaces, and View aliases used by every layer. Chosen once
// here so that switching precision or backend is one edit.
#pragma once

#include <Kokkos_Core.hpp>

#include <cstdint>

namespace barchan {

using real = double;  // precision of every field and grain quantity
inline constexpr const char* precision_name = "double";

using ExecSpace = Kokkos::DefaultExecutionSpace;
using MemSpace = ExecSpace::memory_space;
using HostSpace = Kokkos::HostSpace;

template <class T>
using View1D = Kokkos::View<T*, MemSpace>;
template <class T>
using View2D = Kokkos::View<T**, Kokkos::LayoutRight, MemSpace>;
template <class T>
using View3D = Kokkos::View<T***, Kokkos::LayoutRight, MemSpace>;

using RangePolicy = Kokkos::RangePolicy<ExecSpace>;

}  // namespace barchan
