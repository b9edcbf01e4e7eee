// ChannelStatistics (see channel_statistics.hpp).
#include "core/analysis/channel_statistics.hpp"

#include "core/io/archive.hpp"
#include "core/io/output_files.hpp"
#include "kernels/fluid/diagnostics.hpp"

#include <fmt/format.h>

#include <cmath>
#include <vector>

namespace barchan {

using namespace kernels::fluid;

ChannelStatistics::ChannelStatistics(const FluidGrid& grid)
    : grid_(grid), sums_("fluid::statistics", grid.spec().ny + 2, plane_moment_count) {}

void ChannelStatistics::sample(const FluidSolver& solver) {
  const FluidSlabs& slabs = solver.slabs();
  if (!slabs.decomposed()) {
    add_plane_moments(solver.velocity(), slabs.local(), sums_);
  } else {  // each slab's sums over its own planes, summed over the slabs on every rank
    const View2D<real> slab_sums("fluid::statistics_slab", sums_.extent(0), sums_.extent(1));
    add_plane_moments(solver.velocity(), slabs.local(), slab_sums);
    const auto host = Kokkos::create_mirror_view_and_copy(HostSpace(), slab_sums);
    std::vector<double> values(host.data(), host.data() + host.span());
    slabs.sum_in_place(values);
    auto sums = Kokkos::create_mirror_view_and_copy(HostSpace(), sums_);
    for (std::size_t n = 0; n < values.size(); ++n) sums.data()[n] += values[n];
    Kokkos::deep_copy(sums_, sums);
  }
  WallGradients g = mean_wall_gradients(solver.velocity(), slabs.local());
  g.bottom = slabs.mean(g.bottom);
  g.top = slabs.mean(g.top);
  wall_gradient_sum_ += grid_.spec().top == WallType::no_slip ? 0.5 * (g.bottom + g.top) : g.bottom;
  ++samples_;
}

double ChannelStatistics::friction_velocity(double nu) const {
  return samples_ > 0 ? std::sqrt(nu * std::abs(wall_gradient_sum_ / samples_)) : 0.0;
}

void ChannelStatistics::serialize(Archive& a) {
  a.view("statistics.sums", sums_, Archive::Extents::fixed);
  a.value("statistics.samples", samples_);
  a.value("statistics.wall_gradient_sum", wall_gradient_sum_);
}

void ChannelStatistics::write_csv(const std::string& path, double nu) const {
  auto sums = Kokkos::create_mirror_view(sums_);
  Kokkos::deep_copy(sums, sums_);
  const auto& s = grid_.spec();
  const double per_sample =
      1.0 / (static_cast<double>(s.nx) * s.nz * std::max<long long>(samples_, 1));
  const double ut = friction_velocity(nu);
  const double ut_safe = ut > 0 ? ut : 1;
  std::string out;
  {
    out += fmt::format(
        "# plane-and-time averages over {} samples; u_tau = {:.6g} m/s, nu = {:g} m^2/s\n",
        samples_, ut, nu);
    out += "y,y_plus,U,u_rms,v_rms,w_rms,uv,U_plus,u_rms_plus,v_rms_plus,w_rms_plus,uv_plus\n";
    for (int j = 1; j <= s.ny; ++j) {
      double m[plane_moment_count];
      for (int c = 0; c < plane_moment_count; ++c) m[c] = sums(j, c) * per_sample;
      const double U = m[0];
      const double u_rms = std::sqrt(std::max(0.0, m[3] - m[0] * m[0]));
      const double v_rms = std::sqrt(std::max(0.0, m[4] - m[1] * m[1]));
      const double w_rms = std::sqrt(std::max(0.0, m[5] - m[2] * m[2]));
      const double uv = m[6] - m[0] * m[1];
      const double y = grid_.y_centre()[j];
      out += fmt::format(
          "{:.8g},{:.8g},{:.8g},{:.8g},{:.8g},{:.8g},{:.8g},{:.8g},{:.8g},{:.8g},{:.8g},{:.8g}\n",
          y, y * ut / nu, U, u_rms, v_rms, w_rms, uv, U / ut_safe, u_rms / ut_safe, v_rms / ut_safe,
          w_rms / ut_safe, uv / (ut_safe * ut_safe));
    }
  }
  write_file_atomically(path, out);
}

}  // namespace barchan
