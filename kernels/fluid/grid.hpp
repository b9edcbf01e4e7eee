// The staggered (MAC) grid as the fluid kernels see it: sizes, the uniform x and z spacings and the
// wall-normal metrics of the stretched y grid, as device Views. Built by core/fluid/fluid_grid.hpp.
//
// Storage: every field is a View3D (i, j, k) = (x, y, z) with one ghost layer on each side, so an
// interior index runs 1..n. Cell (i, j, k) spans x in [(i-1) dx, i dx], y in [y_face(j-1),
// y_face(j)], z in [(k-1) dz, k dz]. Velocities live on the upper face of their cell along their
// own axis: u(i, j, k) at x = i dx, v(i, j, k) at y = y_face(j), w(i, j, k) at z = k dz. Pressure,
// the subgrid viscosity and volume fractions live at cell centres. v(., 0, .) and v(., ny, .) are
// the bottom and top boundaries (zero: no penetration).
#pragma once

#include "base/kokkos_compat.hpp"
#include "base/types.hpp"

#include <cstddef>
#include <limits>
#include <stdexcept>

namespace barchan::kernels::fluid {

// What the top and bottom boundaries impose on the tangential velocity.
enum class WallType { no_slip, free_slip };

struct GridViews {
  int nx = 0, ny = 0, nz = 0;  // interior cells per axis
  real dx = 0, dz = 0, inv_dx = 0, inv_dz = 0;
  real lx = 0, ly = 0, lz = 0;
  // Indexed 0..ny+1 (ghost cells mirror the first and last cell about the wall):
  View1D<real> y_centre, dy_cell, inv_dy_cell;
  View1D<real>
      inv_dy_centres;  // 1 / (y_centre(j+1) - y_centre(j-1)) for j = 1..ny (0 at the ghosts)
  // Indexed 0..ny: y_face(j) is the upper face of cell j; dy_face(j) = y_centre(j+1) - y_centre(j)
  // is the distance between the centres either side of that face (the v control volume's height).
  View1D<real> y_face, dy_face, inv_dy_face;
  real first_centre_height = 0, last_centre_depth = 0;  // y_centre(1) and ly - y_centre(ny)
  WallType bottom = WallType::no_slip, top = WallType::free_slip;
  real top_velocity = 0;  // x velocity of a no-slip top wall (Couette), m/s
  // A block of a grid cut along x, and along z for pencils (core/fluid/fluid_slabs.hpp): nx and
  // nz count this block's planes and z cells, its cell (i, j, k) is the whole grid's
  // (i + i_offset, j, k + k_offset), and along a cut axis its ghosts come from the neighbouring
  // blocks, not from its own far side (periodic_x or periodic_z false).
  int i_offset = 0, k_offset = 0;
  bool periodic_x = true, periodic_z = true;

  long long cells() const { return static_cast<long long>(nx) * ny * nz; }
};

// The velocity field: one View3D per component, each with the ghost layer; HostVelocity is its
// host copy (the same Views where the fields live on the host).
template <class FieldView>
struct VelocityFields {
  FieldView u, v, w;
};
using Velocity = VelocityFields<View3D<real>>;
using HostVelocity = VelocityFields<View3D<real>::HostMirror>;

// A field's storage as a raw pointer and int strides, for kernels whose inner loop must
// vectorise: the index i s_i + j s_j + k is visibly unit-stride in k, where the View's own offset
// arithmetic (64-bit, read through the View) keeps GCC 12 from seeing it. It does not own the data:
// the View it was made from must outlive the kernel. With View bounds checks on
// (BARCHAN_BOUNDS_CHECK) it checks its indices as a View would.
struct FieldAccess {
  real* data = nullptr;
  int stride_i = 0, stride_j = 0;
#if defined(KOKKOS_ENABLE_DEBUG_BOUNDS_CHECK)  // set for all of our code or none (kernels/CMake)
  int extent[3] = {0, 0, 0};
#endif
  FieldAccess() = default;
  FieldAccess(const View3D<real>& f)  // implicit: a kernel's members take Views as they are
      : data(f.data()),
        stride_i(static_cast<int>(f.stride_0())),
        stride_j(static_cast<int>(f.stride_1())) {
    if (f.span() > static_cast<std::size_t>(std::numeric_limits<int>::max()))
      throw std::length_error("FieldAccess: the field has more elements than an int can index");
#if defined(KOKKOS_ENABLE_DEBUG_BOUNDS_CHECK)
    for (int r = 0; r < 3; ++r) extent[r] = static_cast<int>(f.extent(r));
#endif
  }
  KOKKOS_FORCEINLINE_FUNCTION real& operator()(int i, int j, int k) const {
#if defined(KOKKOS_ENABLE_DEBUG_BOUNDS_CHECK)
    if (i < 0 || i >= extent[0] || j < 0 || j >= extent[1] || k < 0 || k >= extent[2])
      Kokkos::abort("FieldAccess: index out of bounds");
#endif
    return data[i * stride_i + j * stride_j + k];
  }
};
struct VelocityAccess {
  FieldAccess u, v, w;
  VelocityAccess() = default;
  VelocityAccess(const Velocity& f) : u(f.u), v(f.v), w(f.w) {}  // implicit, as FieldAccess
};

inline View3D<real> make_field(const std::string& label, const GridViews& g) {
  return View3D<real>(label, g.nx + 2, g.ny + 2, g.nz + 2);
}

inline Velocity make_velocity(const std::string& label, const GridViews& g) {
  return {make_field(label + "_u", g), make_field(label + "_v", g), make_field(label + "_w", g)};
}

// The interior cells (one ghost layer): 1..n on each axis. v's unknowns are faces 1..ny-1 (faces
// 0 and ny are the walls); kernels over cells mask or skip face ny.
using Policy3D =
    Kokkos::MDRangePolicy<ExecSpace,
                          Kokkos::Rank<3, Kokkos::Iterate::Right, Kokkos::Iterate::Right>>;
inline Policy3D interior_cells(const GridViews& g) {
  return Policy3D({1, 1, 1}, {g.nx + 1, g.ny + 1, g.nz + 1});
}

// Tells the host compiler that a loop's iterations are independent, so that it vectorises without
// proving that the fields' stores do not alias their loads.
#if defined(__CUDA_ARCH__) || defined(__HIP_DEVICE_COMPILE__)
#define BARCHAN_INDEPENDENT_ITERATIONS
#elif defined(__clang__)
#define BARCHAN_INDEPENDENT_ITERATIONS _Pragma("clang loop vectorize(assume_safety)")
#elif defined(__GNUC__)
#define BARCHAN_INDEPENDENT_ITERATIONS _Pragma("GCC ivdep")
#else
#define BARCHAN_INDEPENDENT_ITERATIONS
#endif

// Runs f(i, j, k) over the interior cells. f may write only at its own cell and may read there
// what it writes, as any parallel_for over cells must (on a device the cells run in any order).
// On host backends one work item is an (i, j) row with the contiguous k loop inside, which the
// compiler vectorises (given that independence, and fields read through FieldAccess) and which
// avoids the tile bookkeeping of a 3D MDRange; on devices a 3D MDRange gives every cell its own
// thread.
template <class Functor>
void for_each_cell(const char* label, const GridViews& g, const Functor& f) {
  if constexpr (Kokkos::SpaceAccessibility<HostSpace, MemSpace>::accessible) {
    const int ny = g.ny, nz = g.nz;
    Kokkos::parallel_for(
        label, RangePolicy(0, g.nx * ny), KOKKOS_LAMBDA(const int row) {
          const int i = row / ny + 1, j = row % ny + 1;
          // A local copy: the stores of the loop cannot alias it, so its members stay in
          // registers and the loop can vectorise.
          const Functor local = f;
          BARCHAN_INDEPENDENT_ITERATIONS
          for (int k = 1; k <= nz; ++k) local(i, j, k);
        });
  } else {
    Kokkos::parallel_for(label, interior_cells(g), f);
  }
}

}  // namespace barchan::kernels::fluid
