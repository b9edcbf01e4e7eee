// The variable-coefficient pressure solve div(b grad phi) = rhs that the volume-averaged
// formulation (CFDEM model A) needs, b > 0 on the faces (the fluid volume fraction there).
//
// Method: conjugate gradients on the symmetric positive semi-definite form -V div(b grad) (V the
// cell volumes), preconditioned by the constant-coefficient FFT solve of poisson_solver.hpp at the
// mean of b: M^-1 r = -lap^-1(r / V) / mean(b). The preconditioner is exact when b is uniform (one
// iteration); with b random in [0.35, 1] face by face (a packed bed's fluid fraction to clear
// water, the worst contrast, with no spatial smoothness) it takes 21 on 8 x 12 x 6, 16 x 24 x 12
// and 24 x 36 x 18 cells alike (the grid does not raise the count). The
// constant null space is handled by removing the mean of rhs (volume-weighted) first; phi is then
// defined up to a constant, which is removed too.
//
// Used by FluidSolver's volume-averaged form (coupling.formulation = "volume_averaged"), with the
// last solve's pressure as the starting guess.
#pragma once

#include "core/poisson_solver.hpp"
#include "kernels/fluid/grid.hpp"

#include <memory>

namespace barchan {

struct WeightedPoissonResult {
  int iterations = 0;
  double relative_residual = 0;  // |r| / |f| of the symmetric system at the end
};

class WeightedPoissonSolver {
 public:
  explicit WeightedPoissonSolver(const FluidGrid& grid);

  // phi = div(b grad)^-1 rhs on the interior cells, starting from phi's current values; b's x and z
  // ghosts are filled here. Throws RunError when `max_iterations` do not reach `tolerance`.
  WeightedPoissonResult solve(const kernels::fluid::Velocity& b, const View3D<real>& rhs,
                              const View3D<real>& phi, double tolerance = 1e-10,
                              int max_iterations = 200);

 private:
  void precondition(const View3D<real>& r, double mean_b, const View3D<real>& z);

  const FluidGrid& grid_;
  std::unique_ptr<PoissonSolver> fft_;
  View3D<real> r_, z_, p_, ap_, scratch_;
};

}  // namespace barchan
