// FluidSlabs (see fluid_slabs.hpp). Every transfer moves whole planes: a run of planes of a
// LayoutRight field is one contiguous block, copied through host buffers (device fields) and
// handed to MPI as it is (parallel.hpp).
#include "core/fluid/fluid_slabs.hpp"

#include "core/system/parallel.hpp"
#include "kernels/fluid/boundaries.hpp"

#include <fmt/format.h>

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

}  // namespace

FluidSlabs::FluidSlabs(const kernels::fluid::GridViews& whole, bool decompose)
    : whole_(whole), local_(whole), rank_(parallel::rank()) {
  const int ranks = parallel::size();
  if (decompose && ranks > 1) {
    if (whole.nx < ranks || whole.nz / 2 + 1 < ranks)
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

std::vector<std::size_t> FluidSlabs::plane_counts() const {
  std::vector<std::size_t> counts;
  for (const int n : planes_) counts.push_back(static_cast<std::size_t>(n) * plane_values());
  return counts;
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

FluidSlabs::HostField FluidSlabs::gather(const View3D<real>& slab) const {
  HostField whole(Kokkos::view_alloc(Kokkos::WithoutInitializing, "fluid_slabs::whole"),
                  whole_.nx + 2, slab.extent(1), slab.extent(2));
  if (!decomposed_) {
    Kokkos::deep_copy(whole, slab);
    return whole;
  }
  const CommunicationTimer timer(*this);
  const int n = local_.nx, nx = whole_.nx;
  std::vector<double> mine(static_cast<std::size_t>(n) * plane_values());
  Kokkos::deep_copy(planes_in(mine, n, slab), planes_of(slab, 1, n));
  parallel::all_gather_blocks(mine.data(), planes_of(whole, 1, nx).data(), plane_counts());
  Kokkos::deep_copy(planes_of(whole, 0, 1), planes_of(whole, nx, 1));  // periodic in x
  Kokkos::deep_copy(planes_of(whole, nx + 1, 1), planes_of(whole, 1, 1));
  return whole;
}

void FluidSlabs::gather(const View3D<real>& slab, const View3D<real>& whole) const {
  if (!decomposed_) {
    if (whole.data() != slab.data()) Kokkos::deep_copy(whole, slab);
    return;
  }
  Kokkos::deep_copy(whole, gather(slab));
}

void FluidSlabs::extract(const View3D<real>& whole, const View3D<real>& slab) const {
  if (whole.data() == slab.data()) return;
  Kokkos::deep_copy(slab, planes_of(whole, local_.i_offset, local_.nx + 2));
}

void FluidSlabs::extract(const HostField& whole, const View3D<real>& slab) const {
  Kokkos::deep_copy(slab, planes_of(whole, local_.i_offset, local_.nx + 2));
}

void FluidSlabs::add_into_slab(const View3D<real>& whole, const View3D<real>& slab,
                               bool over_ranks) const {
  if (!decomposed_) {
    if (whole.data() != slab.data())
      throw std::logic_error(
          "FluidSlabs::add_into_slab: the whole grid's slab is the field itself");
    if (!over_ranks) return;
    const auto host = Kokkos::create_mirror_view(slab);  // the field itself on host backends
    Kokkos::deep_copy(host, slab);
    parallel::sum_in_place(host.data(), host.span());
    Kokkos::deep_copy(slab, host);
    return;
  }
  const CommunicationTimer timer(*this);
  const int n = local_.nx, nx = whole_.nx;
  std::vector<double> mine(static_cast<std::size_t>(n) * plane_values());
  if (over_ranks) {
    std::vector<double> all(static_cast<std::size_t>(nx) * plane_values());
    Kokkos::deep_copy(planes_in(all, nx, whole), planes_of(whole, 1, nx));
    parallel::reduce_scatter_blocks(all.data(), mine.data(), plane_counts());
  } else {
    Kokkos::deep_copy(planes_in(mine, n, whole), planes_of(whole, local_.i_offset + 1, n));
  }
  const auto host = Kokkos::create_mirror_view_and_copy(HostSpace(), slab);
  const HostPlanes own = planes_of(host, 1, n);
  for (std::size_t v = 0; v < mine.size(); ++v) own.data()[v] += mine[v];
  Kokkos::deep_copy(slab, host);
}

double FluidSlabs::sum(double local) const {
  if (!decomposed_) return local;
  const CommunicationTimer timer(*this);
  return parallel::sum(local);
}
double FluidSlabs::max(double local) const {
  if (!decomposed_) return local;
  const CommunicationTimer timer(*this);
  return parallel::max(local);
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
