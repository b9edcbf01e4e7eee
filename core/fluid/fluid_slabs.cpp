// FluidSlabs (see fluid_slabs.hpp). Every transfer moves runs of planes: a run of planes of a
// LayoutRight field is one contiguous block, and so are a plane's lowest rows; they go through
// host buffers to MPI (parallel.hpp), halos of host fields straight from the field.
#include "core/fluid/fluid_slabs.hpp"

#include "core/system/parallel.hpp"
#include "kernels/fluid/boundaries.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <stdexcept>

namespace barchan {

namespace {

using HostPlanes = Kokkos::View<real***, Kokkos::LayoutRight, HostSpace, Kokkos::MemoryUnmanaged>;

// Planes first .. first + count - 1 of a field (on the device or the host), as a View of their own.
template <class Field>
auto planes_of(const Field& f, int first, int count) {
  using Planes = Kokkos::View<real***, Kokkos::LayoutRight, typename Field::memory_space,
                              Kokkos::MemoryUnmanaged>;
  const std::size_t plane = f.extent(1) * f.extent(2);
  return Planes(f.data() + first * plane, count, f.extent(1), f.extent(2));
}
HostPlanes planes_in(std::vector<double>& buffer, int count, const View3D<real>& like) {
  return HostPlanes(buffer.data(), count, like.extent(1), like.extent(2));
}

// The values of rows j < rows of one plane: a plane is rows of nz + 2 values, j slowest, so they
// are the plane's first rows (nz + 2) values.
std::size_t row_values(const View3D<real>& like, int rows) {
  return static_cast<std::size_t>(rows) * like.extent(2);
}

// Rows j < rows of planes first .. first + count - 1 of a field, one plane after another, into
// `out` (count row_values), through a host copy of the planes for device fields.
template <class Field>
void pack_rows(const Field& f, int first, int count, int rows, double* out) {
  if (count <= 0) return;
  Kokkos::fence();  // the kernels that wrote the field are done (the host reads it below)
  const auto host = Kokkos::create_mirror_view_and_copy(HostSpace(), planes_of(f, first, count));
  const std::size_t plane = f.extent(1) * f.extent(2), take = rows * f.extent(2);
  for (int p = 0; p < count; ++p)
    std::copy(host.data() + p * plane, host.data() + p * plane + take, out + p * take);
}

// The reverse: `in` into those rows, added to them when `add`, the other rows left as they are.
template <class Field>
void unpack_rows(const Field& f, int first, int count, int rows, const double* in, bool add) {
  if (count <= 0) return;
  Kokkos::fence();
  const auto planes = planes_of(f, first, count);
  const auto host = Kokkos::create_mirror_view_and_copy(HostSpace(), planes);
  const std::size_t plane = f.extent(1) * f.extent(2), take = rows * f.extent(2);
  for (int p = 0; p < count; ++p) {
    double* to = host.data() + p * plane;
    const double* from = in + p * take;
    if (add)
      for (std::size_t v = 0; v < take; ++v) to[v] += from[v];
    else
      std::copy(from, from + take, to);
  }
  Kokkos::deep_copy(planes, host);  // nothing to copy where the planes are host memory
}

}  // namespace

FluidSlabs::FluidSlabs(const kernels::fluid::GridViews& whole, bool decompose,
                       const std::string& unavailable)
    : whole_(whole), local_(whole), rank_(parallel::rank()) {
  const int ranks = parallel::size();
  if (decompose && ranks > 1) {
    if (!unavailable.empty())
      kept_whole_because_ = unavailable;
    else if (whole.nx < ranks || whole.nz / 2 + 1 < ranks)
      kept_whole_because_ = fmt::format(
          "fluid.nx = {} and fluid.nz / 2 + 1 = {} must both reach the {} ranks to cut the grid "
          "into x slabs",
          whole.nx, whole.nz / 2 + 1, ranks);
    else
      decomposed_ = true;
  }
  if (!decomposed_) {
    first_ = {0};
    planes_ = {whole.nx};
    return;
  }
  const int base = whole.nx / ranks, extra = whole.nx % ranks;
  for (int r = 0; r < ranks; ++r) {
    first_.push_back(r * base + std::min(r, extra));
    planes_.push_back(base + (r < extra ? 1 : 0));
  }
  local_.nx = planes_[rank_];
  local_.i_offset = first_[rank_];
  local_.periodic_x = false;
}

FluidSlabs::CommunicationTimer::CommunicationTimer(const FluidSlabs& slabs)
    : total_(slabs.communication_s_.get()), start_(std::chrono::steady_clock::now()) {}

FluidSlabs::CommunicationTimer::~CommunicationTimer() {
  *total_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void FluidSlabs::exchange_x_ghosts(const View3D<real>& f) const {
  if (!decomposed_) return;
  const CommunicationTimer timer(*this);
  const int n = local_.nx, ranks = this->ranks();
  const int right = (rank_ + 1) % ranks, left = (rank_ + ranks - 1) % ranks;
  // The last plane goes right and becomes its ghost plane 0; the first goes left, becoming n + 1.
  if constexpr (Kokkos::SpaceAccessibility<HostSpace, MemSpace>::accessible) {
    Kokkos::fence();  // the kernels that wrote the planes are done
    const std::size_t plane = plane_values();
    parallel::send_receive(f.data() + n * plane, plane, right, f.data(), left);
    parallel::send_receive(f.data() + plane, plane, left, f.data() + (n + 1) * plane, right);
    return;
  }
  std::vector<double> out(plane_values()), in(plane_values());
  Kokkos::deep_copy(planes_in(out, 1, f), planes_of(f, n, 1));
  parallel::send_receive(out.data(), out.size(), right, in.data(), left);
  Kokkos::deep_copy(planes_of(f, 0, 1), planes_in(in, 1, f));
  Kokkos::deep_copy(planes_in(out, 1, f), planes_of(f, 1, 1));
  parallel::send_receive(out.data(), out.size(), left, in.data(), right);
  Kokkos::deep_copy(planes_of(f, n + 1, 1), planes_in(in, 1, f));
}

void FluidSlabs::fill_periodic_ghosts(const View3D<real>& f) const {
  exchange_x_ghosts(f);
  kernels::fluid::fill_periodic_ghosts(f, local_);
}

void FluidSlabs::fill_velocity_ghosts(const kernels::fluid::Velocity& v) const {
  for (const View3D<real>* c : {&v.u, &v.v, &v.w}) exchange_x_ghosts(*c);
  kernels::fluid::fill_velocity_ghosts(v, local_);
}

void FluidSlabs::fill_scalar_ghosts(const View3D<real>& f) const {
  exchange_x_ghosts(f);
  kernels::fluid::fill_scalar_ghosts(f, local_);
}

void FluidSlabs::fill_viscosity_ghosts(const View3D<real>& nu) const {
  exchange_x_ghosts(nu);
  kernels::fluid::fill_viscosity_ghosts(nu, local_);
}

FluidSlabs::Region FluidSlabs::clamped(Region region) const {
  if (region.rows < 0 || region.rows > whole_.ny + 2) region.rows = whole_.ny + 2;
  if (region.last < region.first) {
    region.first = 1;
    region.last = whole_.nx;
  }
  region.first = std::max(region.first, 1);
  region.last = std::min(region.last, whole_.nx);
  return region;
}

std::pair<int, int> FluidSlabs::planes_in_region(int rank, const Region& region) const {
  const int first = std::max(first_[rank] + 1, region.first);
  const int last = std::min(first_[rank] + planes_[rank], region.last);
  return {first, std::max(0, last - first + 1)};
}

std::vector<std::size_t> FluidSlabs::region_counts(const Region& region) const {
  std::vector<std::size_t> counts;
  for (int r = 0; r < ranks(); ++r)
    counts.push_back(static_cast<std::size_t>(planes_in_region(r, region).second) * region.rows *
                     (whole_.nz + 2));
  return counts;
}

template <class Whole>
void FluidSlabs::gather_region(const View3D<real>& slab, const Whole& whole,
                               const Region& region) const {
  const CommunicationTimer timer(*this);
  const int rows = region.rows, count = region.last - region.first + 1, nx = whole_.nx;
  const auto [first, mine_count] = planes_in_region(rank_, region);
  const std::size_t take = row_values(slab, rows);
  std::vector<double> mine(mine_count * take), all(count * take);
  pack_rows(slab, first - local_.i_offset, mine_count, rows, mine.data());
  // The ranks' planes within the region, in rank order, are the region's planes in order.
  parallel::all_gather_blocks(mine.data(), all.data(), region_counts(region));
  unpack_rows(whole, region.first, count, rows, all.data(), false);
  if (region.last == nx)  // periodic in x
    unpack_rows(whole, 0, 1, rows, all.data() + (nx - region.first) * take, false);
  if (region.first == 1) unpack_rows(whole, nx + 1, 1, rows, all.data(), false);
}

FluidSlabs::HostField FluidSlabs::gather(const View3D<real>& slab) const {
  HostField whole(Kokkos::view_alloc(Kokkos::WithoutInitializing, "fluid_slabs::whole"),
                  whole_.nx + 2, slab.extent(1), slab.extent(2));
  if (!decomposed_)
    Kokkos::deep_copy(whole, slab);
  else
    gather_region(slab, whole, clamped({}));
  return whole;
}

void FluidSlabs::gather(const View3D<real>& slab, const View3D<real>& whole, Region region) const {
  if (!decomposed_) {
    if (whole.data() != slab.data()) Kokkos::deep_copy(whole, slab);
    return;
  }
  gather_region(slab, whole, clamped(region));
}

void FluidSlabs::extract(const View3D<real>& whole, const View3D<real>& slab) const {
  if (whole.data() == slab.data()) return;
  Kokkos::deep_copy(slab, planes_of(whole, local_.i_offset, local_.nx + 2));
}

void FluidSlabs::extract(const HostField& whole, const View3D<real>& slab) const {
  Kokkos::deep_copy(slab, planes_of(whole, local_.i_offset, local_.nx + 2));
}

void FluidSlabs::add_into_slab(const View3D<real>& whole, const View3D<real>& slab, bool over_ranks,
                               Region region) const {
  if (!decomposed_) {
    if (whole.data() != slab.data())
      throw std::logic_error(
          "FluidSlabs::add_into_slab: the whole grid's slab is the field itself");
    if (over_ranks) sum_over_ranks(slab, region);
    return;
  }
  region = clamped(region);
  const CommunicationTimer timer(*this);
  const int rows = region.rows;
  const auto [first, count] = planes_in_region(rank_, region);
  std::vector<double> mine(count * row_values(whole, rows));
  if (over_ranks) {
    std::vector<double> all((region.last - region.first + 1) * row_values(whole, rows));
    pack_rows(whole, region.first, region.last - region.first + 1, rows, all.data());
    parallel::reduce_scatter_blocks(all.data(), mine.data(), region_counts(region));
  } else {
    pack_rows(whole, first, count, rows, mine.data());
  }
  unpack_rows(slab, first - local_.i_offset, count, rows, mine.data(), true);
}

void FluidSlabs::sum_over_ranks(const View3D<real>& whole, Region region) const {
  if (parallel::size() == 1) return;
  const bool every_plane = region.last < region.first;
  region = clamped(region);
  const CommunicationTimer timer(*this);
  const int first = every_plane ? 0 : region.first;  // every plane: the ghost planes too
  const int planes = every_plane ? static_cast<int>(whole.extent(0)) : region.last - first + 1;
  std::vector<double> values(planes * row_values(whole, region.rows));
  pack_rows(whole, first, planes, region.rows, values.data());
  parallel::sum_in_place(values);
  unpack_rows(whole, first, planes, region.rows, values.data(), false);
}

double FluidSlabs::sum(double local) const {
  if (!decomposed_) return local;
  const CommunicationTimer timer(*this);
  return parallel::sum(local);
}
double FluidSlabs::max(double local) const {
  if (!decomposed_) return local;
  const CommunicationTimer timer(*this);
  return parallel::max(local);  // a NaN anywhere: +inf everywhere
}
double FluidSlabs::min(double local) const {
  if (!decomposed_) return local;
  const CommunicationTimer timer(*this);
  return parallel::min(local);
}
double FluidSlabs::mean(double slab_mean) const {
  return decomposed_ ? sum(slab_mean * local_.nx) / whole_.nx : slab_mean;
}
void FluidSlabs::sum_in_place(std::vector<double>& values) const {
  if (!decomposed_) return;
  const CommunicationTimer timer(*this);
  parallel::sum_in_place(values);
}

}  // namespace barchan
