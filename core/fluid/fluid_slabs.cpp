// FluidSlabs (see fluid_slabs.hpp). Every transfer moves boxes of cells: a run of planes of a
// LayoutRight field is one contiguous block, and within it a box's z cells of each row are a
// contiguous run. They go through host buffers to MPI (parallel.hpp), packed on the device for
// device fields; the x halos of host fields go straight from the field.
#include "core/fluid/fluid_slabs.hpp"

#include "base/errors.hpp"
#include "core/system/parallel.hpp"
#include "kernels/fluid/boundaries.hpp"
#include "kernels/fluid/box_copy.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <numeric>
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

// Each row of a box, planes and rows in order: each(where its cells start in a copy of the box's
// planes, which starts at plane i_first; where they start in the box's values).
template <class Field, class Box, class Each>
void each_box_row(const Field& like, const Box& b, Each&& each) {
  const std::size_t plane = like.extent(1) * like.extent(2), row = like.extent(2);
  std::size_t at = 0;
  for (int p = 0; p < b.planes; ++p)
    for (int j = 0; j < b.rows; ++j, at += b.depth) each(p * plane + j * row + b.k_first, at);
}

template <class Field>
constexpr bool on_host =
    Kokkos::SpaceAccessibility<HostSpace, typename Field::memory_space>::accessible;

// A box of a field (on the device or the host), row after row, into `out` (box.values()): read in
// place on the host, packed on the device and only the box copied over.
// The device buffer of a box transfer, grown to hold n values.
using DeviceBox = Kokkos::View<double*, MemSpace>;
[[maybe_unused]] DeviceBox& box_buffer(DeviceBox& buffer, std::size_t n) {
  if (buffer.extent(0) < n)
    buffer = DeviceBox(Kokkos::view_alloc(Kokkos::WithoutInitializing, "fluid_slabs::box"), n);
  return buffer;
}

template <class Field, class Box>
void pack_box(const Field& f, const Box& b, double* out, DeviceBox& scratch) {
  if (b.values() == 0) return;
  Kokkos::fence();  // the kernels that wrote the field are done (the host reads it below)
  if constexpr (on_host<Field>) {
    const auto planes = planes_of(f, b.i_first, b.planes);
    each_box_row(f, b, [&](std::size_t from, std::size_t to) {
      std::copy(planes.data() + from, planes.data() + from + b.depth, out + to);
    });
  } else {
    const auto buffer = Kokkos::subview(box_buffer(scratch, b.values()),
                                        std::make_pair(std::size_t(0), b.values()));
    kernels::fluid::copy_box<ExecSpace, 1>(
        buffer.data(), kernels::fluid::packed_box(b.rows, b.depth), f.data(),
        kernels::fluid::field_box(f, b.i_first, b.k_first), b.planes, b.rows, b.depth);
    Kokkos::deep_copy(Kokkos::View<double*, HostSpace, Kokkos::MemoryUnmanaged>(out, b.values()),
                      buffer);
  }
}

// The reverse: `in` into the box, added to it when `add`, the rest of the field as it was.
template <class Field, class Box>
void unpack_box(const Field& f, const Box& b, const double* in, bool add, DeviceBox& scratch) {
  if (b.values() == 0) return;
  Kokkos::fence();
  if constexpr (on_host<Field>) {
    const auto planes = planes_of(f, b.i_first, b.planes);
    each_box_row(f, b, [&](std::size_t to, std::size_t from) {
      double* row = planes.data() + to;
      if (add)
        for (int k = 0; k < b.depth; ++k) row[k] += in[from + k];
      else
        std::copy(in + from, in + from + b.depth, row);
    });
  } else {
    const auto buffer = Kokkos::subview(box_buffer(scratch, b.values()),
                                        std::make_pair(std::size_t(0), b.values()));
    Kokkos::deep_copy(
        buffer, Kokkos::View<const double*, HostSpace, Kokkos::MemoryUnmanaged>(in, b.values()));
    const auto box = kernels::fluid::field_box(f, b.i_first, b.k_first);
    const auto packed = kernels::fluid::packed_box(b.rows, b.depth);
    if (add)
      kernels::fluid::copy_box<ExecSpace, 1, true>(f.data(), box, buffer.data(), packed, b.planes,
                                                   b.rows, b.depth);
    else
      kernels::fluid::copy_box<ExecSpace, 1>(f.data(), box, buffer.data(), packed, b.planes, b.rows,
                                             b.depth);
  }
}

// A field's cells i_offset .. i_offset + nx + 1 and k_offset .. k_offset + nz + 1 (a block with
// its ghosts, in whole-grid indices), as a View of its own.
template <class Field>
auto block_of(const Field& whole, const kernels::fluid::GridViews& block) {
  return Kokkos::subview(whole, Kokkos::make_pair(block.i_offset, block.i_offset + block.nx + 2),
                         Kokkos::ALL,
                         Kokkos::make_pair(block.k_offset, block.k_offset + block.nz + 2));
}

}  // namespace

struct FluidSlabs::Scratch {
  Kokkos::View<real**, Kokkos::LayoutRight, MemSpace> sheet_out, sheet_in;  // a z halo's sheets
  Kokkos::View<real**, Kokkos::LayoutRight, MemSpace>::HostMirror sheet_out_host, sheet_in_host;
  DeviceBox box;  // a device field's box (host builds never use it)
};

EvenSplit::EvenSplit(int n, int parts) {
  const int base = n / parts, extra = n % parts;
  for (int r = 0; r < parts; ++r) {
    first.push_back(r * base + std::min(r, extra));
    count.push_back(base + (r < extra ? 1 : 0));
  }
}

FluidSlabs::FluidSlabs(const kernels::fluid::GridViews& whole, bool decompose,
                       const std::string& unavailable, int z_parts)
    : whole_(whole), local_(whole), rank_(parallel::rank()), scratch_(std::make_shared<Scratch>()) {
  const int ranks = parallel::size();
  // x parts need a plane and a z mode each (poisson_solver.cpp splits the z modes over them), z
  // parts a z cell, a y row and an x mode each (the y rows and x modes of the transposes).
  const int most_x = std::min(whole.nx, whole.nz / 2 + 1);
  const int most_z = std::min({whole.nz, whole.ny, whole.nx});
  const auto fits = [&](int z) { return ranks % z == 0 && ranks / z <= most_x && z <= most_z; };
  if (decompose && ranks > 1) {
    if (!unavailable.empty()) {
      kept_whole_because_ = unavailable;
    } else if (z_parts > 0) {
      if (!fits(z_parts))
        throw InputError(fmt::format(
            "fluid.z_ranks = {} does not fit {} ranks on a {} x {} x {} grid: it must divide the "
            "ranks, leave at most min(nx, nz/2 + 1) = {} x parts and be at most min(nx, ny, nz) "
            "= {}",
            z_parts, ranks, whole.nx, whole.ny, whole.nz, most_x, most_z));
      z_parts_ = z_parts;
    } else {
      int z = 1;  // the fewest z parts: slabs where they reach
      while (z <= ranks && !fits(z)) ++z;
      if (z <= ranks)
        z_parts_ = z;
      else
        kept_whole_because_ = fmt::format(
            "no x-by-z grid of {} ranks fits the {} x {} x {} cells: at most min(nx, nz/2 + 1) "
            "= {} x parts of at most min(nx, ny, nz) = {} z parts",
            ranks, whole.nx, whole.ny, whole.nz, most_x, most_z);
    }
    decomposed_ = kept_whole_because_.empty();
  }
  if (!decomposed_) {
    z_parts_ = 1;
    first_ = {0};
    planes_ = {whole.nx};
    k_first_ = {0};
    depth_ = {whole.nz};
    return;
  }
  x_parts_ = ranks / z_parts_;
  const EvenSplit x(whole.nx, x_parts_), z(whole.nz, z_parts_);
  first_ = x.first;
  planes_ = x.count;
  k_first_ = z.first;
  depth_ = z.count;
  const int px = x_part(rank_), pz = z_part(rank_);
  local_.nx = planes_[px];
  local_.i_offset = first_[px];
  local_.periodic_x = x_parts_ == 1;
  local_.nz = depth_[pz];
  local_.k_offset = k_first_[pz];
  local_.periodic_z = z_parts_ == 1;
}

FluidSlabs::CommunicationTimer::CommunicationTimer(const FluidSlabs& slabs)
    : total_(slabs.communication_s_.get()), start_(std::chrono::steady_clock::now()) {}

FluidSlabs::CommunicationTimer::~CommunicationTimer() {
  *total_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void FluidSlabs::exchange_x_ghosts(const View3D<real>& f) const {
  if (x_parts_ == 1) return;
  const CommunicationTimer timer(*this);
  const int n = local_.nx, px = x_part(rank_), pz = z_part(rank_);
  const int right = rank_of((px + 1) % x_parts_, pz),
            left = rank_of((px + x_parts_ - 1) % x_parts_, pz);
  // The last plane goes right and becomes its ghost plane 0; the first goes left, becoming n + 1.
  const std::size_t plane = f.extent(1) * f.extent(2);
  if constexpr (Kokkos::SpaceAccessibility<HostSpace, MemSpace>::accessible) {
    Kokkos::fence();  // the kernels that wrote the planes are done
    parallel::send_receive(f.data() + n * plane, plane, right, f.data(), left);
    parallel::send_receive(f.data() + plane, plane, left, f.data() + (n + 1) * plane, right);
    return;
  }
  std::vector<double> out(plane), in(plane);
  Kokkos::deep_copy(planes_in(out, 1, f), planes_of(f, n, 1));
  parallel::send_receive(out.data(), out.size(), right, in.data(), left);
  Kokkos::deep_copy(planes_of(f, 0, 1), planes_in(in, 1, f));
  Kokkos::deep_copy(planes_in(out, 1, f), planes_of(f, 1, 1));
  parallel::send_receive(out.data(), out.size(), left, in.data(), right);
  Kokkos::deep_copy(planes_of(f, n + 1, 1), planes_in(in, 1, f));
}

void FluidSlabs::exchange_z_ghosts(const View3D<real>& f) const {
  if (z_parts_ == 1) return;
  const CommunicationTimer timer(*this);
  const int n = local_.nz, px = x_part(rank_), pz = z_part(rank_);
  const int up = rank_of(px, (pz + 1) % z_parts_),
            down = rank_of(px, (pz + z_parts_ - 1) % z_parts_);
  // The sheet of cells k of every (i, j), ghosts included: strided, so copied into a buffer
  // (made once: every field of a block has the block's extents).
  Scratch& s = *scratch_;
  if (s.sheet_out.extent(0) != f.extent(0) || s.sheet_out.extent(1) != f.extent(1)) {
    using Sheet = decltype(s.sheet_out);
    s.sheet_out = Sheet(Kokkos::view_alloc(Kokkos::WithoutInitializing, "fluid_slabs::z_out"),
                        f.extent(0), f.extent(1));
    s.sheet_in = Sheet(Kokkos::view_alloc(Kokkos::WithoutInitializing, "fluid_slabs::z_in"),
                       f.extent(0), f.extent(1));
    s.sheet_out_host = Kokkos::create_mirror_view(s.sheet_out);
    s.sheet_in_host = Kokkos::create_mirror_view(s.sheet_in);
  }
  const auto &out = s.sheet_out, &in = s.sheet_in;
  const auto &out_host = s.sheet_out_host, &in_host = s.sheet_in_host;
  const auto trade = [&](int send_k, int to, int receive_k, int from) {
    Kokkos::deep_copy(out, Kokkos::subview(f, Kokkos::ALL, Kokkos::ALL, send_k));
    Kokkos::deep_copy(out_host, out);  // (blocking: the copy above is done)
    parallel::send_receive(out_host.data(), out_host.size(), to, in_host.data(), from);
    Kokkos::deep_copy(in, in_host);
    Kokkos::deep_copy(Kokkos::subview(f, Kokkos::ALL, Kokkos::ALL, receive_k), in);
  };
  // The last z cells go up and become its ghosts k = 0; the first go down, becoming n + 1.
  trade(n, up, 0, down);
  trade(1, down, n + 1, up);
}

void FluidSlabs::fill_periodic_ghosts(const View3D<real>& f) const {
  exchange_x_ghosts(f);
  kernels::fluid::fill_periodic_ghosts(f, local_);
  exchange_z_ghosts(f);
}

void FluidSlabs::fill_velocity_ghosts(const kernels::fluid::Velocity& v) const {
  for (const View3D<real>* c : {&v.u, &v.v, &v.w}) exchange_x_ghosts(*c);
  kernels::fluid::fill_velocity_ghosts(v, local_);
  for (const View3D<real>* c : {&v.u, &v.v, &v.w}) exchange_z_ghosts(*c);
}

void FluidSlabs::fill_scalar_ghosts(const View3D<real>& f) const {
  exchange_x_ghosts(f);
  kernels::fluid::fill_scalar_ghosts(f, local_);
  exchange_z_ghosts(f);
}

void FluidSlabs::fill_viscosity_ghosts(const View3D<real>& nu) const {
  exchange_x_ghosts(nu);
  kernels::fluid::fill_viscosity_ghosts(nu, local_);
  exchange_z_ghosts(nu);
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

FluidSlabs::Box FluidSlabs::box_in_region(int rank, const Region& region) const {
  const int px = x_part(rank), pz = z_part(rank);
  Box b;
  b.i_first = std::max(first_[px] + 1, region.first);
  b.planes = std::max(0, std::min(first_[px] + planes_[px], region.last) - b.i_first + 1);
  b.rows = region.rows;
  b.k_first = pz == 0 ? 0 : k_first_[pz] + 1;
  b.depth = k_first_[pz] + depth_[pz] + (pz == z_parts_ - 1 ? 1 : 0) - b.k_first + 1;
  return b;
}

std::vector<std::size_t> FluidSlabs::region_counts(const Region& region) const {
  std::vector<std::size_t> counts;
  for (int r = 0; r < ranks(); ++r) counts.push_back(box_in_region(r, region).values());
  return counts;
}

template <class Whole>
void FluidSlabs::gather_region(const View3D<real>& slab, const Whole& whole,
                               const Region& region) const {
  const CommunicationTimer timer(*this);
  const std::vector<std::size_t> counts = region_counts(region);
  Box mine = box_in_region(rank_, region);
  std::vector<double> own(mine.values()),
      all(std::accumulate(counts.begin(), counts.end(), std::size_t(0)));
  mine.i_first -= local_.i_offset;
  mine.k_first -= local_.k_offset;
  pack_box(slab, mine, own.data(), scratch_->box);
  parallel::all_gather_blocks(own.data(), all.data(), counts);
  std::size_t at = 0;
  for (int r = 0; r < ranks(); at += counts[r], ++r)
    unpack_box(whole, box_in_region(r, region), all.data() + at, false, scratch_->box);
  // The x ghost planes, periodic in x, from the planes just gathered.
  const int nx = whole_.nx;
  const Box column{0, 1, region.rows, 0, whole_.nz + 2};
  std::vector<double> plane(column.values());
  const auto wrap = [&](int from, int to) {
    pack_box(whole, Box{from, 1, column.rows, 0, column.depth}, plane.data(), scratch_->box);
    unpack_box(whole, Box{to, 1, column.rows, 0, column.depth}, plane.data(), false, scratch_->box);
  };
  if (region.last == nx) wrap(nx, 0);
  if (region.first == 1) wrap(1, nx + 1);
}

FluidSlabs::HostField FluidSlabs::gather(const View3D<real>& slab) const {
  HostField whole(Kokkos::view_alloc(Kokkos::WithoutInitializing, "fluid_slabs::whole"),
                  whole_.nx + 2, whole_.ny + 2, whole_.nz + 2);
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
  Kokkos::deep_copy(slab, block_of(whole, local_));  // a kernel where the block is strided
}

void FluidSlabs::extract(const HostField& whole, const View3D<real>& slab) const {
  const auto host = Kokkos::create_mirror_view(slab);
  Kokkos::deep_copy(host, block_of(whole, local_));
  Kokkos::deep_copy(slab, host);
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
  Box mine = box_in_region(rank_, region);
  std::vector<double> own(mine.values());
  if (over_ranks) {  // every rank's box of `whole`, in rank order, summed and scattered
    const std::vector<std::size_t> counts = region_counts(region);
    std::vector<double> all(std::accumulate(counts.begin(), counts.end(), std::size_t(0)));
    std::size_t at = 0;
    for (int r = 0; r < ranks(); at += counts[r], ++r)
      pack_box(whole, box_in_region(r, region), all.data() + at, scratch_->box);
    parallel::reduce_scatter_blocks(all.data(), own.data(), counts);
  } else {
    pack_box(whole, mine, own.data(), scratch_->box);
  }
  mine.i_first -= local_.i_offset;
  mine.k_first -= local_.k_offset;
  unpack_box(slab, mine, own.data(), true, scratch_->box);
}

void FluidSlabs::sum_over_ranks(const View3D<real>& whole, Region region) const {
  if (parallel::size() == 1) return;
  const bool every_plane = region.last < region.first;
  region = clamped(region);
  const CommunicationTimer timer(*this);
  Box b{region.first, region.last - region.first + 1, region.rows, 0,
        static_cast<int>(whole.extent(2))};
  if (every_plane) {  // the ghost planes too
    b.i_first = 0;
    b.planes = static_cast<int>(whole.extent(0));
  }
  std::vector<double> values(b.values());
  pack_box(whole, b, values.data(), scratch_->box);
  parallel::sum_in_place(values);
  unpack_box(whole, b, values.data(), false, scratch_->box);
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
  if (!decomposed_) return slab_mean;
  return sum(slab_mean * local_.nx * local_.nz) / (static_cast<double>(whole_.nx) * whole_.nz);
}
void FluidSlabs::sum_in_place(std::vector<double>& values) const {
  if (!decomposed_) return;
  const CommunicationTimer timer(*this);
  parallel::sum_in_place(values);
}

void FluidSlabs::plane_means_in_place(std::vector<double>& slab_means) const {
  if (!decomposed_) return;
  const double mine = static_cast<double>(local_.nx) * local_.nz;
  const double all = static_cast<double>(whole_.nx) * whole_.nz;
  for (double& m : slab_means) m *= mine;
  sum_in_place(slab_means);
  for (double& m : slab_means) m /= all;
}

}  // namespace barchan
