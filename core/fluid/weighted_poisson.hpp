// The variable-coefficient pressure solve div(b grad phi) = rhs that the volume-averaged
// formulation (CFDEM model A) needs, b > 0 on the faces (the fluid volume fraction there).
//
// Method: conjugate gradients on the symmetric positive semi-definite form -V div(b grad) (V the
// cell volumes), preconditioned by the FFT solve of poisson_solver.hpp with b replaced by its
// plane means b(y), per face orientation: M^-1 r = -div(b(y) grad)^-1 (r / V), still exact in
// the FFT (b(y) keeps the x and z modes apart). The preconditioner is exact when b depends on y
// only (one iteration; a flat bed's eps nearly does); with b random in [0.35, 1] face by face (a
// packed bed's fluid fraction to clear water, the worst contrast, with no spatial smoothness) it
// takes about 21 on 8 x 12 x 6, 16 x 24 x 12 and 24 x 36 x 18 cells alike (the grid does not raise
// the count; measured with the preconditioner at the mean of b, which the plane means refine).
// The factors are rebuilt only when the plane means change (once per fluid step). The
// constant null space is handled by removing the mean of rhs (volume-weighted) first; phi is then
// defined up to a constant, which is removed too.
//
// Used by FluidSolver's volume-averaged form (coupling.formulation = "volume_averaged"), with the
// last solve's pressure as the starting guess.
#pragma once

#include "core/fluid/fluid_slabs.hpp"
#include "core/fluid/poisson_solver.hpp"
#include "kernels/fluid/grid.hpp"

#include <memory>
#include <vector>

namespace barchan {

struct WeightedPoissonResult {
  int iterations = 0;
  double relative_residual = 0;  // |r| / |f| of the symmetric system at the end
};

class WeightedPoissonSolver {
 public:
  // On this rank's slab of `slabs` (the whole grid when not decomposed; collective otherwise).
  WeightedPoissonSolver(const FluidGrid& grid, const FluidSlabs& slabs);
  explicit WeightedPoissonSolver(const FluidGrid& grid)  // the whole grid on this rank
      : WeightedPoissonSolver(grid, FluidSlabs(grid.views(), false)) {}

  // phi = div(b grad)^-1 rhs on the interior cells, starting from phi's current values; b's x and z
  // ghosts are filled here. Throws RunError when `max_iterations` do not reach `tolerance`.
  WeightedPoissonResult solve(const kernels::fluid::Velocity& b, const View3D<real>& rhs,
                              const View3D<real>& phi, double tolerance = 1e-10,
                              int max_iterations = 200);

 private:
  void precondition(const View3D<real>& r, const View3D<real>& z);
  void update_profile(const kernels::fluid::Velocity& b);

  FluidSlabs slabs_;
  std::unique_ptr<PoissonSolver> fft_;
  View3D<real> r_, z_, p_, ap_, scratch_;
  View1D<real> plane_mean_;
  std::vector<double> profile_[3];  // the plane means of b.u, b.v, b.w the factors were built for
};

}  // namespace barchan
