// FluidSlabs: the fluid grid cut over the MPI ranks into x slabs of whole y-z planes, or, past
// the ranks slabs reach, into pencils cut along x and z (each rank a block of x planes and z
// cells, every y row); or kept whole on every rank (not decomposed: one rank, or a grid too small
// to cut). A rank's block is a GridViews of its own cells (i_offset, k_offset, periodic_x and
// periodic_z false along a cut axis) with one ghost layer, which the halo exchanges fill from the
// neighbouring blocks; y stays whole, so the wall ghosts and the implicit y solves stay local.
//
// Why slabs first: the fields are LayoutRight (i, j, k) Views, so a plane of fixed i is one
// contiguous block, and so are its lowest rows (j slowest in a plane). A halo, a slab and the
// whole grid are then contiguous runs of planes, and the Poisson solve transposes once each way.
// Slabs reach min(nx, nz/2 + 1) ranks; pencils multiply that by up to min(nx, ny, nz), at the
// price of z halos packed from strided rows and two more transposes each way
// (poisson_solver.cpp). docs/numerics.md ("The fluid on several ranks") has the volumes.
#pragma once

#include "kernels/fluid/grid.hpp"

#include <chrono>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace barchan {

// The part of the whole grid a transfer carries: rows j < rows (all where negative) of the
// interior planes first .. last (all where last < first), e.g. those the grains reach.
struct FluidRegion {
  int rows = -1, first = 1, last = 0;
};

class FluidSlabs {
 public:
  using HostField = View3D<real>::HostMirror;
  using Region = FluidRegion;

  // The cut of `whole` over parallel::size() ranks when `decompose` and `unavailable` (why the
  // build cannot, e.g. its FFT) is empty; otherwise the whole grid on every rank. `z_parts` ranks
  // across z (fluid.z_ranks; 0 chooses: slabs while they reach, then the fewest z parts). Each of
  // the x parts needs an x plane and a z mode (nz/2 + 1), each z part a z cell, a y row and an x
  // mode; a grid without a fitting cut stays whole, and an explicit `z_parts` that does not fit
  // is an InputError.
  FluidSlabs(const kernels::fluid::GridViews& whole, bool decompose,
             const std::string& unavailable = "", int z_parts = 0);

  bool decomposed() const { return decomposed_; }
  bool pencils() const { return z_parts_ > 1; }  // cut along z too
  const kernels::fluid::GridViews& whole() const { return whole_; }
  const kernels::fluid::GridViews& local() const { return local_; }  // this rank's block
  int ranks() const { return x_parts_ * z_parts_; }
  int x_parts() const { return x_parts_; }
  int z_parts() const { return z_parts_; }
  // Rank r's place in the process grid: x part r / z_parts(), z part r % z_parts().
  int x_part(int rank) const { return rank / z_parts_; }
  int z_part(int rank) const { return rank % z_parts_; }
  int rank_of(int x_part, int z_part) const { return x_part * z_parts_ + z_part; }
  // An x part's planes are first_plane + 1 .. first_plane + planes; a z part's cells first_cell
  // + 1 .. first_cell + depth (whole-grid indices).
  int first_plane(int x_part) const { return first_[x_part]; }
  int planes(int x_part) const { return planes_[x_part]; }
  int first_cell(int z_part) const { return k_first_[z_part]; }
  int depth(int z_part) const { return depth_[z_part]; }
  // Why the grid was not cut although asked to (empty when it was, or when not asked).
  const std::string& kept_whole_because() const { return kept_whole_because_; }

  // Ghosts of a block's field (the whole field when not decomposed): the x ghost planes from the
  // neighbouring blocks, then kernels/fluid/boundaries.hpp's periodic and wall ghosts, then the z
  // ghosts from the neighbouring blocks (over every i and j, so the corners come from the
  // diagonal neighbours through the x exchange).
  void exchange_x_ghosts(const View3D<real>& f) const;
  void exchange_z_ghosts(const View3D<real>& f) const;
  void fill_periodic_ghosts(const View3D<real>& f) const;
  void fill_velocity_ghosts(const kernels::fluid::Velocity& v) const;
  void fill_scalar_ghosts(const View3D<real>& f) const;
  void fill_viscosity_ghosts(const View3D<real>& nu) const;

  // The whole field on every rank from every block's interior cells (collective), x ghost
  // planes filled periodically; the y ghosts, and the z ghosts k = 0 and nz + 1, come as the
  // first and last z parts hold them. Not decomposed: a copy.
  HostField gather(const View3D<real>& slab) const;
  // The same into a field of the whole grid, only its `region` (the rest keeps what it held).
  void gather(const View3D<real>& slab, const View3D<real>& whole, Region region = {}) const;
  // This block's cells, ghosts included, out of a whole field with its ghosts filled.
  void extract(const View3D<real>& whole, const View3D<real>& slab) const;
  void extract(const HostField& whole, const View3D<real>& slab) const;
  // Adds this block's interior planes of `whole` (its z cells, and the z ghosts at the ends of
  // the grid), summed over every rank when `over_ranks` (collective: each rank held a part,
  // e.g. its own grains' forces), to the block's own (its ghost planes untouched); only within
  // `region` (`whole` must be zero outside it). Not decomposed, `slab` must be `whole` itself,
  // summed in place when `over_ranks`.
  void add_into_slab(const View3D<real>& whole, const View3D<real>& slab, bool over_ranks,
                     Region region = {}) const;
  // A field of the whole grid summed over every rank in place, every plane with its ghosts, or
  // only `region`'s interior planes where it names some (collective on several ranks, decomposed
  // or not).
  void sum_over_ranks(const View3D<real>& whole, Region region = {}) const;

  // Reductions of per-block results over the blocks (the value itself when not decomposed): a
  // sum, an extreme (a NaN on any rank gives +inf or -inf on every rank, so that every rank's
  // check refuses it), the whole grid's mean from each block's mean over its own cells, and the
  // whole x-z planes' means from each block's means over its own part of each plane.
  double sum(double local) const;
  double max(double local) const;
  double min(double local) const;
  double mean(double slab_mean) const;
  void sum_in_place(std::vector<double>& values) const;
  void plane_means_in_place(std::vector<double>& slab_means) const;

  // Wall seconds spent in the calls above that talk to other ranks (halo exchanges, gathers, sums
  // into the slabs, reductions) and in the Poisson solve's transposes, by this object and its
  // copies: the communication part of a step.
  double communication_seconds() const { return *communication_s_; }
  // Times one such call: adds its wall seconds to communication_seconds() when it ends.
  class CommunicationTimer {
   public:
    explicit CommunicationTimer(const FluidSlabs& slabs);
    ~CommunicationTimer();
    CommunicationTimer(const CommunicationTimer&) = delete;
    CommunicationTimer& operator=(const CommunicationTimer&) = delete;

   private:
    double* total_;
    std::chrono::steady_clock::time_point start_;
  };

 private:
  // A box of a field's cells, in that field's own indices: planes i_first .. i_first + planes -
  // 1, rows j < rows, z cells k_first .. k_first + depth - 1.
  struct Box {
    int i_first = 0, planes = 0, rows = 0, k_first = 0, depth = 0;
    std::size_t values() const { return static_cast<std::size_t>(planes) * rows * depth; }
  };
  // `region` with its rows and planes within the grid (every one where it names none).
  Region clamped(Region region) const;
  // Rank r's part of `region` in whole-grid indices: its interior planes there, and its z cells
  // with the z ghosts at the grid's ends (the z parts share k = 0 .. nz + 1 out among them).
  Box box_in_region(int rank, const Region& region) const;
  std::vector<std::size_t> region_counts(const Region& region) const;  // each rank's values
  template <class Whole>
  void gather_region(const View3D<real>& slab, const Whole& whole, const Region& region) const;

  kernels::fluid::GridViews whole_, local_;
  bool decomposed_ = false;
  int rank_ = 0, x_parts_ = 1, z_parts_ = 1;
  std::vector<int> first_, planes_, k_first_, depth_;
  std::string kept_whole_because_;
  std::shared_ptr<double> communication_s_ = std::make_shared<double>(0.0);
  // The buffers the transfers reuse, shared by this object's copies: grown, never shrunk, so that
  // a step allocates nothing once they have their size (fluid_slabs.cpp).
  struct Scratch;
  std::shared_ptr<Scratch> scratch_;
};

// n cells split into `parts` runs as even as they go, the first n % parts one longer: the first
// cell (from 0) and the length of each.
struct EvenSplit {
  std::vector<int> first, count;
  EvenSplit(int n, int parts);
};

}  // namespace barchan
