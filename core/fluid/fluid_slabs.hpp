// FluidSlabs: the fluid grid cut along x into one slab of whole y-z planes per rank, or kept
// whole on every rank (not decomposed: one rank, or a grid too small to cut). Each slab is a
// GridViews of its own planes (i_offset, periodic_x false) with one ghost plane on each side,
// which the halo exchange fills from the neighbouring slabs; y and z stay whole, so the wall and
// spanwise ghosts, the implicit y solves and the z transforms stay local.
//
// Why x slabs: the fields are LayoutRight (i, j, k) Views, so a plane of fixed i is one contiguous
// block, and so are its lowest rows (j slowest in a plane). A halo, a slab and the whole grid are
// then contiguous runs of planes, and exchanging, gathering or summing them needs no packing
// beyond a copy of each plane's first rows where only the rows the grains reach travel. The Poisson
// solve transposes once each way (poisson_solver.cpp). Slabs reach min(nx, nz/2 + 1) ranks;
// docs/numerics.md ("The fluid on several ranks") has the volumes and where pencils would take
// over.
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

  // The slabs of `whole` over parallel::size() ranks when `decompose`, the grid has at least
  // one plane and one z mode per rank, and `unavailable` (why the build cannot, e.g. its FFT) is
  // empty; otherwise the whole grid on every rank.
  FluidSlabs(const kernels::fluid::GridViews& whole, bool decompose,
             const std::string& unavailable = "");

  bool decomposed() const { return decomposed_; }
  const kernels::fluid::GridViews& whole() const { return whole_; }
  const kernels::fluid::GridViews& local() const { return local_; }  // this rank's slab
  int ranks() const { return static_cast<int>(first_.size()); }
  int first_plane(int rank) const { return first_[rank]; }  // its planes are first + 1 .. first + n
  int planes(int rank) const { return planes_[rank]; }
  // Why the grid was not cut although asked to (empty when it was, or when not asked).
  const std::string& kept_whole_because() const { return kept_whole_because_; }

  // Ghosts of a slab's field (the whole field when not decomposed): the x ghost planes from the
  // neighbouring slabs, then kernels/fluid/boundaries.hpp's z and y ghosts.
  void exchange_x_ghosts(const View3D<real>& f) const;
  void fill_periodic_ghosts(const View3D<real>& f) const;
  void fill_velocity_ghosts(const kernels::fluid::Velocity& v) const;
  void fill_scalar_ghosts(const View3D<real>& f) const;
  void fill_viscosity_ghosts(const View3D<real>& nu) const;

  // The whole field on every rank from every slab's interior planes (collective), x ghost planes
  // filled periodically; the y and z ghosts come as the slabs hold them. Not decomposed: a copy.
  HostField gather(const View3D<real>& slab) const;
  // The same into a field of the whole grid, only its `region` (the rest keeps what it held).
  void gather(const View3D<real>& slab, const View3D<real>& whole, Region region = {}) const;
  // This slab's planes, ghosts included, out of a whole field with its ghosts filled.
  void extract(const View3D<real>& whole, const View3D<real>& slab) const;
  void extract(const HostField& whole, const View3D<real>& slab) const;
  // Adds this slab's interior planes of `whole`, summed over every rank when `over_ranks`
  // (collective: each rank held a part, e.g. its own grains' forces), to the slab's interior
  // planes (its ghost planes untouched); only within `region` (`whole` must be zero outside it).
  // Not decomposed, `slab` must be `whole` itself, summed in place when `over_ranks`.
  void add_into_slab(const View3D<real>& whole, const View3D<real>& slab, bool over_ranks,
                     Region region = {}) const;
  // A field of the whole grid summed over every rank in place, every plane with its ghosts, or
  // only `region`'s interior planes where it names some (collective on several ranks, decomposed
  // or not).
  void sum_over_ranks(const View3D<real>& whole, Region region = {}) const;

  // Reductions of per-slab results over the slabs (the value itself when not decomposed): a sum,
  // an extreme (a NaN on any rank gives +inf or -inf on every rank, so that every rank's check
  // refuses it), and the whole grid's mean from each slab's mean over its own cells.
  double sum(double local) const;
  double max(double local) const;
  double min(double local) const;
  double mean(double slab_mean) const;
  void sum_in_place(std::vector<double>& values) const;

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
  std::size_t plane_values() const {
    return static_cast<std::size_t>(whole_.ny + 2) * (whole_.nz + 2);
  }
  // `region` with its rows and planes within the grid (every one where it names none).
  Region clamped(Region region) const;
  // Rank r's interior planes within `region`: first (whole-grid index) and count (0: none).
  std::pair<int, int> planes_in_region(int rank, const Region& region) const;
  std::vector<std::size_t> region_counts(const Region& region) const;  // each rank's values
  template <class Whole>
  void gather_region(const View3D<real>& slab, const Whole& whole, const Region& region) const;

  kernels::fluid::GridViews whole_, local_;
  bool decomposed_ = false;
  int rank_ = 0;
  std::vector<int> first_, planes_;
  std::string kept_whole_because_;
  std::shared_ptr<double> communication_s_ = std::make_shared<double>(0.0);
};

}  // namespace barchan
