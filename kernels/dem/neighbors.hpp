// Neighbour search: a parallel counting sort of grains into cells (histogram, scan, scatter) and a
// Verlet list with a skin built from it, in fixed-capacity per-grain slots. A half list has grain i
// list partner j when id(j) > id(i), so a pair has one owner whatever the grains' order and its
// contact history (contact_history.hpp) stays with that owner across rebuilds and reorders; the
// force kernel then adds the partner's share atomically. A full list has every grain list all its
// partners: each pair is computed twice (once from each side, bitwise antisymmetric) and no grain
// is written by another's thread.
#pragma once

#include "kernels/dem/grains.hpp"
#include "kernels/dem/walls.hpp"

namespace barchan::kernels::dem {

struct CellGrid {
  int n[3] = {1, 1, 1};
  real size[3] = {1, 1, 1};
  real lo[3] = {0, 0, 0};

  KOKKOS_INLINE_FUNCTION int cells() const { return n[0] * n[1] * n[2]; }
  KOKKOS_INLINE_FUNCTION int axis_cell(int a, real p) const {
    int c = static_cast<int>(compat::math::floor((p - lo[a]) / size[a]));
    return c < 0 ? 0 : (c >= n[a] ? n[a] - 1 : c);
  }
  KOKKOS_INLINE_FUNCTION int flat(int cx, int cy, int cz) const {
    return (cz * n[1] + cy) * n[0] + cx;
  }
};

// The extent of the grains' positions along each axis (a reduction read on the host: used outside
// the substep loop, which takes the span from the DEM status instead).
struct GrainSpan {
  real lo[3], hi[3];
};

inline GrainSpan grain_span(const GrainViews& g) {
  GrainSpan span;
  const auto x = g.x;
  for (int a = 0; a < 3; ++a) {
    Kokkos::MinMaxScalar<real> extent;
    Kokkos::parallel_reduce(
        "dem::grain_span", RangePolicy(0, g.count),
        KOKKOS_LAMBDA(const int i, Kokkos::MinMaxScalar<real>& e) {
          if (x(i, a) < e.min_val) e.min_val = x(i, a);
          if (x(i, a) > e.max_val) e.max_val = x(i, a);
        },
        Kokkos::MinMax<real>(extent));
    span.lo[a] = extent.min_val;
    span.hi[a] = extent.max_val;
  }
  return span;
}

// Cells at least `min_size` wide: the whole box along periodic axes, and along bounded axes the
// span of the grains (grown by one cell, clipped to the box), so that a tall or long domain with
// grains in one corner (the paper's piles) holds no empty cells. Rebuilt with every list; a grain
// outside the span goes to the edge cell, which is still correct (clamping merges cells, it never
// separates neighbours), so a span a few steps old serves as well as a fresh one.
inline CellGrid make_cell_grid(const GrainSpan& span, const Box& box, real min_size) {
  CellGrid grid;
  for (int a = 0; a < 3; ++a) {
    real lo = box.lo[a], hi = box.hi[a];
    if (!box.periodic[a] && span.hi[a] >= span.lo[a]) {
      lo = span.lo[a] - min_size > lo ? span.lo[a] - min_size : lo;
      hi = span.hi[a] + min_size < hi ? span.hi[a] + min_size : hi;
      if (!(hi > lo)) hi = lo + min_size;  // grains outside the box: one cell, soon removed
    }
    const real l = hi - lo;
    grid.n[a] = static_cast<int>(l / min_size);
    if (grid.n[a] < 1) grid.n[a] = 1;
    grid.size[a] = l / grid.n[a];
    grid.lo[a] = lo;
  }
  return grid;
}

// Grains sorted by cell: sorted(cell_start(c) .. cell_start(c+1)-1) are the grains in cell c.
struct CellBins {
  CellGrid grid;
  IntView cell_of;     // per grain (grow-only: may be longer)
  IntView cell_start;  // cells + 1 used (grow-only: may be longer)
  IntView sorted;      // grain indices ordered by cell
  IntView fill;        // cells + 1 used, scratch of the sort
};

// Grows a View to at least `size` rows (with headroom, so that a slowly changing size does not
// allocate at every rebuild); never shrinks it.
inline void grow_to(IntView& view, int size, const char* label) {
  if (static_cast<int>(view.extent(0)) >= size) return;
  view = IntView(Kokkos::view_alloc(Kokkos::WithoutInitializing, std::string(label)),
                 size + size / 4 + 16);
}

// Bins every row, ghosts included (grains.hpp).
inline void bin_grains(const GrainViews& g, const CellGrid& grid, CellBins& bins) {
  const int n = g.count + g.ghosts, cells = grid.cells();
  bins.grid = grid;
  grow_to(bins.cell_of, n, "dem::cell_of");
  grow_to(bins.sorted, n, "dem::sorted");
  grow_to(bins.cell_start, cells + 1, "dem::cell_start");
  grow_to(bins.fill, cells + 1, "dem::cell_fill");
  const auto counts = bins.fill;
  Kokkos::parallel_for(
      "dem::bin_clear", RangePolicy(0, cells + 1), KOKKOS_LAMBDA(const int c) { counts(c) = 0; });
  const auto x = g.x;
  const auto cell_of = bins.cell_of;
  Kokkos::parallel_for(
      "dem::bin_count", RangePolicy(0, n), KOKKOS_LAMBDA(const int i) {
        const int c = grid.flat(grid.axis_cell(0, x(i, 0)), grid.axis_cell(1, x(i, 1)),
                                grid.axis_cell(2, x(i, 2)));
        cell_of(i) = c;
        Kokkos::atomic_add(&counts(c), 1);
      });
  const auto start = bins.cell_start;
  Kokkos::parallel_scan(
      "dem::bin_scan", RangePolicy(0, cells + 1),
      KOKKOS_LAMBDA(const int c, int& running, const bool final) {
        const int here = counts(c);
        if (final) start(c) = running;
        running += here;
      });
  Kokkos::parallel_for(
      "dem::bin_clear", RangePolicy(0, cells + 1), KOKKOS_LAMBDA(const int c) { counts(c) = 0; });
  const auto sorted = bins.sorted;
  Kokkos::parallel_for(
      "dem::bin_scatter", RangePolicy(0, n), KOKKOS_LAMBDA(const int i) {
        const int c = cell_of(i);
        sorted(start(c) + Kokkos::atomic_fetch_add(&counts(c), 1)) = i;
      });
}

// The cells to visit along one axis around cell c: c-1..c+1 clipped on bounded axes, wrapped on
// periodic ones, and every cell once when a periodic axis has fewer than 3.
struct AxisRange {
  int cells[3];
  int count;
};

KOKKOS_INLINE_FUNCTION AxisRange neighbour_cells(int c, int n, bool periodic) {
  AxisRange r{{0, 0, 0}, 0};
  if (periodic && n < 3) {
    for (int k = 0; k < n; ++k) r.cells[r.count++] = k;
    return r;
  }
  for (int d = -1; d <= 1; ++d) {
    int k = c + d;
    if (periodic) k = (k + n) % n;
    if (k < 0 || k >= n) continue;
    r.cells[r.count++] = k;
  }
  return r;
}

// Verlet list: partner(i, s) for s < count(i) (count may exceed the capacity: overflow), and the
// walls near each grain.
struct NeighbourList {
  Kokkos::View<int**, MemSpace> partner;
  IntView count;
  // Per grain: the walls within the skin at the build, bit w for wall w (walls.hpp).
  Kokkos::View<std::uint32_t*, MemSpace> near_walls;
  int capacity = 0;
  real skin = 0;
  bool full = false;  // false: half list (partners with a larger id only)
};

// Builds `list` for the owned grains (and their near walls among `walls`), their partners among all
// binned rows: a half list keeps a pair of owned grains in the row of the smaller id and a pair
// with a ghost in the owned grain's row (the ghost's owner lists it too, so each rank computes the
// force on its own grain, as LAMMPS' `newton off` across ranks); returns the largest count,
// which exceeds list.capacity when the slots overflowed (the caller grows the capacity and builds
// again: no pair is ever dropped).
inline int build_neighbour_list(const GrainViews& g, const Box& box, const WallSet& walls,
                                const CellBins& bins, NeighbourList& list) {
  const int n = g.count;
  const auto x = g.x;
  const auto radius = g.radius;
  const auto id = g.id;
  const auto grid = bins.grid;
  const auto start = bins.cell_start;
  const auto sorted = bins.sorted;
  const auto cell_of = bins.cell_of;
  const auto partner = list.partner;
  const auto count = list.count;
  const auto near = list.near_walls;
  const int capacity = list.capacity;
  const real skin = list.skin;
  const bool full = list.full;
  int largest = 0;
  Kokkos::parallel_reduce(
      "dem::neighbour_list", RangePolicy(0, n),
      KOKKOS_LAMBDA(const int i, int& most) {
        const Vec3 xi = load3(x, i);
        const real ri = radius(i);
        const std::int64_t idi = id(i);
        const int c = cell_of(i);
        const int cx = c % grid.n[0], cy = (c / grid.n[0]) % grid.n[1],
                  cz = c / (grid.n[0] * grid.n[1]);
        const AxisRange rx = neighbour_cells(cx, grid.n[0], box.periodic[0]);
        const AxisRange ry = neighbour_cells(cy, grid.n[1], box.periodic[1]);
        const AxisRange rz = neighbour_cells(cz, grid.n[2], box.periodic[2]);
        int found = 0;
        for (int a = 0; a < rx.count; ++a)
          for (int b = 0; b < ry.count; ++b)
            for (int e = 0; e < rz.count; ++e) {
              const int cell = grid.flat(rx.cells[a], ry.cells[b], rz.cells[e]);
              for (int k = start(cell); k < start(cell + 1); ++k) {
                const int j = sorted(k);
                if (full ? j == i : (j < n && id(j) <= idi)) continue;
                const Vec3 d = box.minimum_image(xi - load3(x, j));
                const real reach = ri + radius(j) + skin;
                if (dot(d, d) < reach * reach) {
                  if (found < capacity) partner(i, found) = j;
                  ++found;
                }
              }
            }
        count(i) = found;
        near(i) = near_walls(walls, xi, ri, skin);
        if (found > most) most = found;
      },
      Kokkos::Max<int>(largest));
  return largest > 0 ? largest : 0;
}

}  // namespace barchan::kernels::dem
