// FlowAverages (see flow_averages.hpp).
#include "core/analysis/flow_averages.hpp"

#include "core/io/archive.hpp"

#include <algorithm>
#include <cmath>

namespace barchan {

FlowAverages::FlowAverages(const FluidGrid& grid)
    : grid_(grid),
      sums_("windows.flow_sums", static_cast<std::size_t>(grid.spec().nx),
            static_cast<std::size_t>(grid.spec().ny), static_cast<std::size_t>(grid.spec().nz),
            kernels::fluid::plane_moment_count) {}

void FlowAverages::reset() {
  Kokkos::deep_copy(sums_, 0.0);
  samples_ = 0;
}

void FlowAverages::sample(const FluidSolver& solver) {
  const FluidSlabs& slabs = solver.slabs();
  if (!slabs.decomposed()) {
    kernels::fluid::add_cell_moments(solver.velocity(), grid_.views(), sums_);
  } else {  // the whole field from the slabs on every rank (collective), then as on one rank
    if (!whole_.u.is_allocated())
      whole_ = kernels::fluid::make_velocity("windows.flow", grid_.views());
    const kernels::fluid::Velocity& v = solver.velocity();
    slabs.gather(v.u, whole_.u);
    slabs.gather(v.v, whole_.v);
    slabs.gather(v.w, whole_.w);
    kernels::fluid::add_cell_moments(whole_, grid_.views(), sums_);
  }
  ++samples_;
}

namespace {

// The cells of a periodic axis of n cells of size h covering [centre - before, centre + after],
// in order (wrapped), all n when that is longer than the axis; and their first face, unwrapped.
std::vector<int> periodic_range(double centre, double before, double after, int n, double h,
                                double& first_face) {
  const int lo = static_cast<int>(std::floor((centre - before) / h));
  const int hi = static_cast<int>(std::floor((centre + after) / h));
  const int count = std::min(n, hi - lo + 1);
  std::vector<int> cells;
  for (int c = 0; c < count; ++c) cells.push_back(((lo + c) % n + n) % n);
  first_face = (count == n ? 0 : lo) * h;
  return cells;
}

}  // namespace

std::vector<DuneFlow> FlowAverages::finish(const std::vector<DuneMeasure>& dunes) const {
  const auto sums = Kokkos::create_mirror_view_and_copy(HostSpace(), sums_);
  const FluidGridSpec& s = grid_.spec();
  const double hx = s.lx / s.nx, hz = s.lz / s.nz;
  const double per = samples_ > 0 ? 1.0 / static_cast<double>(samples_) : 0.0;
  std::vector<DuneFlow> out;
  for (const DuneMeasure& m : dunes) {
    if (m.grains == 0) continue;
    DuneFlow f;
    f.name = m.name;
    double x0 = 0, z0 = 0;
    const std::vector<int> xs = periodic_range(m.centroid_x, m.length, 2 * m.length, s.nx, hx, x0);
    const std::vector<int> zs = periodic_range(m.centroid_z, m.width, m.width, s.nz, hz, z0);
    f.nx = static_cast<int>(xs.size());
    f.ny = s.ny;
    f.nz = static_cast<int>(zs.size());
    for (int i = 0; i <= f.nx; ++i) f.x_nodes.push_back(x0 + i * hx);
    for (int j = 0; j <= s.ny; ++j)
      f.y_nodes.push_back(grid_.y_face()[static_cast<std::size_t>(j)]);
    for (int k = 0; k <= f.nz; ++k) f.z_nodes.push_back(z0 + k * hz);
    for (const int k : zs)
      for (int j = 0; j < s.ny; ++j)
        for (const int i : xs) {
          double q[kernels::fluid::plane_moment_count];
          for (int c = 0; c < kernels::fluid::plane_moment_count; ++c)
            q[c] = sums(static_cast<std::size_t>(i), static_cast<std::size_t>(j),
                        static_cast<std::size_t>(k), static_cast<std::size_t>(c)) *
                   per;
          f.U.push_back(q[0]);
          f.V.push_back(q[1]);
          f.W.push_back(q[2]);
          f.uu.push_back(q[3] - q[0] * q[0]);
          f.vv.push_back(q[4] - q[1] * q[1]);
          f.ww.push_back(q[5] - q[2] * q[2]);
          f.uv.push_back(q[6] - q[0] * q[1]);
        }
    out.push_back(std::move(f));
  }
  return out;
}

void FlowAverages::serialize(Archive& a) {
  a.view("windows.flow_sums", sums_, Archive::Extents::fixed);
  a.value("windows.flow_samples", samples_);
}

}  // namespace barchan
