// WeightedPoissonSolver (see weighted_poisson.hpp).
#include "core/fluid/weighted_poisson.hpp"

#include "base/errors.hpp"
#include "kernels/fluid/boundaries.hpp"
#include "kernels/fluid/diagnostics.hpp"
#include "kernels/fluid/weighted_laplacian.hpp"

#include <fmt/format.h>

#include <cmath>

namespace barchan {

using namespace kernels::fluid;

WeightedPoissonSolver::WeightedPoissonSolver(const FluidGrid& grid, const FluidSlabs& slabs)
    : slabs_(slabs), fft_(make_poisson_solver(grid, 0, &slabs_)) {
  const GridViews& g = slabs_.local();
  r_ = make_field("weighted_poisson::r", g);
  z_ = make_field("weighted_poisson::z", g);
  p_ = make_field("weighted_poisson::p", g);
  ap_ = make_field("weighted_poisson::ap", g);
  scratch_ = make_field("weighted_poisson::scratch", g);
  plane_mean_ = View1D<real>("weighted_poisson::plane_mean", g.ny + 1);
  for (auto& p : profile_) p.assign(g.ny + 1, 1.0);  // the FFT solver starts at b = 1
}

void WeightedPoissonSolver::precondition(const View3D<real>& r, const View3D<real>& z) {
  const GridViews& g = slabs_.local();
  divide_by_volume(r, -1, g, scratch_);
  fft_->solve(scratch_, z);
}

void WeightedPoissonSolver::update_profile(const Velocity& b) {
  const GridViews& g = slabs_.local();
  bool changed = false;
  const View3D<real>* faces[3] = {&b.u, &b.v, &b.w};
  for (int a = 0; a < 3; ++a) {
    plane_means(*faces[a], g, plane_mean_);
    const auto host = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), plane_mean_);
    std::vector<double> means(host.data(), host.data() + host.size());
    slabs_.plane_means_in_place(means);  // each block's means -> the whole planes'
    for (int j = 1; j <= g.ny; ++j) {
      const double m = a == 1 && j == g.ny ? 1.0 : means[j];  // no v face above the top row
      changed = changed || m != profile_[a][j];
      profile_[a][j] = m;
    }
  }
  if (changed) fft_->set_coefficient_profile(profile_[0], profile_[1], profile_[2]);
}

WeightedPoissonResult WeightedPoissonSolver::solve(const Velocity& b, const View3D<real>& rhs,
                                                   const View3D<real>& phi, double tolerance,
                                                   int max_iterations) {
  const GridViews& g = slabs_.local();
  for (const View3D<real>* f : {&b.u, &b.v, &b.w}) slabs_.fill_periodic_ghosts(*f);
  update_profile(b);
  const auto dot = [&](const View3D<real>& x, const View3D<real>& y) {
    return slabs_.sum(interior_dot(x, y, g));
  };

  // f = -V (rhs - mean(rhs)), into r_ for now: the right-hand side of the symmetric system.
  const double mean_rhs = slabs_.mean(volume_mean(rhs, g));
  times_volume(rhs, -mean_rhs, -1, g, r_);
  const double f_norm = std::sqrt(dot(r_, r_));
  WeightedPoissonResult result;
  if (f_norm == 0) {
    Kokkos::deep_copy(phi, 0.0);
    return result;
  }
  // r = f - A phi
  slabs_.fill_periodic_ghosts(phi);
  apply_weighted_laplacian(phi, b, g, ap_);
  interior_axpy(-1, ap_, r_, g);
  precondition(r_, z_);
  Kokkos::deep_copy(p_, z_);
  double rz = dot(r_, z_);
  for (int it = 1; it <= max_iterations; ++it) {
    slabs_.fill_periodic_ghosts(p_);
    apply_weighted_laplacian(p_, b, g, ap_);
    const double alpha = rz / dot(p_, ap_);
    interior_axpy(alpha, p_, phi, g);
    interior_axpy(-alpha, ap_, r_, g);
    result.iterations = it;
    result.relative_residual = std::sqrt(dot(r_, r_)) / f_norm;
    if (result.relative_residual <= tolerance) break;
    precondition(r_, z_);
    const double rz_next = dot(r_, z_);
    interior_xpby(z_, rz_next / rz, p_, g);
    rz = rz_next;
  }
  add_constant(phi, -slabs_.mean(volume_mean(phi, g)), g);
  slabs_.fill_scalar_ghosts(phi);
  if (!(result.relative_residual <= tolerance))
    throw RunError(
        fmt::format("fluid: the weighted pressure solve reached a residual of {:.3g} "
                    "after {} iterations (tolerance {:.3g})",
                    result.relative_residual, result.iterations, tolerance));
  return result;
}

}  // namespace barchan
