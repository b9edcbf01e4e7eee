// Time-window averages on the device (docs/analyses.md, "Window averages"): once per run step,
// while a window is open, every free grain adds to a top-view grid of cells and to its own sums by
// global id. Per cell: the mass of moving grains passing through it (a moving grain counts once per
// passage: when its motion starts there, or when it enters the cell from another), the moving
// grains and their velocities per sample, and the resultant forces m_p a of every grain in it per
// sample. Per grain: its resultant forces summed over the samples. Cells and grains are read and
// cleared by the host at the window's end only.
#pragma once

#include "base/kokkos_compat.hpp"
#include "kernels/dem/grains.hpp"

#include <cstdint>

namespace barchan::kernels::analysis {

// A top-view grid of square cells (index cx * cells_z + cz); positions beyond it take its edge
// cells.
struct TopViewGrid {
  real lo_x = 0, lo_z = 0, cell = 1;
  int cells_x = 1, cells_z = 1;

  KOKKOS_INLINE_FUNCTION int cell_of(real x, real z) const {
    int cx = static_cast<int>(compat::math::floor((x - lo_x) / cell));
    int cz = static_cast<int>(compat::math::floor((z - lo_z) / cell));
    cx = cx < 0 ? 0 : (cx >= cells_x ? cells_x - 1 : cx);
    cz = cz < 0 ? 0 : (cz >= cells_z ? cells_z - 1 : cz);
    return cx * cells_z + cz;
  }
};

// The per-cell sums, one row per cell.
struct WindowCellSums {
  static constexpr int passing_mass = 0;              // [kg]
  static constexpr int moving_samples = 1;            // moving grains summed over the samples
  static constexpr int moving_vx = 2, moving_vz = 3;  // their velocities summed [m/s]
  static constexpr int grain_samples = 4;             // every free grain, summed over the samples
  static constexpr int force_x = 5, force_z = 6;      // their resultant forces summed [N]
  static constexpr int count = 7;
};
using WindowCellView = Kokkos::View<real * [WindowCellSums::count], MemSpace>;
// Per grain id: resultant force x, z summed [N], and the samples.
using WindowGrainView = Kokkos::View<real* [3], MemSpace>;

struct SampleWindow {
  dem::GrainViews grains;
  Kokkos::View<std::uint8_t*, MemSpace> moving;  // by id (grain_motion.hpp), this sample's
  Kokkos::View<int*, MemSpace> last_cell;        // by id: where its passing mass was last counted
  WindowCellView cells;
  WindowGrainView per_grain;
  TopViewGrid grid;

  KOKKOS_INLINE_FUNCTION void operator()(const int i) const {
    const std::int64_t id = grains.id(i);
    if (id < 0 || id >= static_cast<std::int64_t>(moving.extent(0))) return;
    // Fixed grains are not dune grains; a sleeping one (inverse mass 0 while asleep) is at rest.
    if (grains.inv_mass(i) == 0) {
      last_cell(id) = -1;
      return;
    }
    // The resultant m_p a = m_p F / (m_p + C_vm rho_f V) (inv_mass holds the added mass).
    const real share = grains.mass(i) * grains.inv_mass(i);
    const real fx = share * grains.force(i, 0), fz = share * grains.force(i, 2);
    per_grain(id, 0) += fx;
    per_grain(id, 1) += fz;
    per_grain(id, 2) += 1;
    const int c = grid.cell_of(grains.x(i, 0), grains.x(i, 2));
    Kokkos::atomic_add(&cells(c, WindowCellSums::grain_samples), real(1));
    Kokkos::atomic_add(&cells(c, WindowCellSums::force_x), fx);
    Kokkos::atomic_add(&cells(c, WindowCellSums::force_z), fz);
    if (!moving(id)) {
      last_cell(id) = -1;
      return;
    }
    Kokkos::atomic_add(&cells(c, WindowCellSums::moving_samples), real(1));
    Kokkos::atomic_add(&cells(c, WindowCellSums::moving_vx), grains.v(i, 0));
    Kokkos::atomic_add(&cells(c, WindowCellSums::moving_vz), grains.v(i, 2));
    if (last_cell(id) != c) {
      Kokkos::atomic_add(&cells(c, WindowCellSums::passing_mass), grains.mass(i));
      last_cell(id) = c;
    }
  }
};

}  // namespace barchan::kernels::analysis
