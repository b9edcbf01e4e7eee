// The pressure Poisson solve of the projection: lap_h(phi) = rhs on the cells of a FluidGrid,
// periodic in x and z, zero normal gradient at both walls, with lap_h the staggered grid's
// div(grad) (projection.hpp's operators composed). Behind one interface so that the FFT library
// (FFTW on the host, cuFFT on CUDA) is chosen once, when the solver is made, and callers never see
// it.
//
// Method: real-to-complex FFT in x and z of every y plane; per wavenumber pair (kx, kz) a
// tridiagonal system in y, solved with precomputed Thomas factors, whose diagonal holds the
// modified wavenumbers
// -(2 - 2 cos(kx dx)) / dx^2 - (2 - 2 cos(kz dz)) / dz^2 (exact eigenvalues of the discrete
// operator, so the solve is exact to round-off); inverse FFT. The (0, 0) mode is singular (phi is
// fixed up to a constant): its first row is replaced by phi = 0, which leaves the other rows exact
// when rhs has zero volume integral, as every divergence of a field with v = 0 on the walls does.
// With a coefficient b(y) (set_coefficient_profile) the same holds with b in the y differences
// and the modified wavenumbers weighted by b of the row: the variable-coefficient solve's
// preconditioner (weighted_poisson.hpp).
#pragma once

#include "core/fluid/fluid_grid.hpp"

#include <memory>
#include <string>
#include <vector>

namespace barchan {

class FluidSlabs;

class PoissonSolver {
 public:
  virtual ~PoissonSolver() = default;
  // phi = lap_h^-1 rhs on the interior cells (ghosts of phi untouched; rhs is left unchanged).
  virtual void solve(const View3D<real>& rhs, const View3D<real>& phi) = 0;
  virtual std::string name() const = 0;  // e.g. "fftw-3.3.10-sse2-avx + thomas"
  // From now on solve div(b grad phi) = rhs with a coefficient b that depends on y only: bx[j] and
  // bz[j] on the u and w faces of row j (1..ny), by[j] on the v face above row j (1..ny-1); index
  // 0 unused. All ones is lap_h again. Still exact: b(y) keeps the x and z modes apart.
  virtual void set_coefficient_profile(const std::vector<double>& bx, const std::vector<double>& by,
                                       const std::vector<double>& bz) = 0;
};

// The solver this build provides for `grid` (throws std::runtime_error when it has no FFT library).
// FFTW's transforms run on `fft_threads` threads (0: as many as the host execution space has, one
// on Serial; one without FFTW's threads library); cuFFT ignores it. With `slabs` cut across the
// ranks (x slabs or pencils), the solver of one block each (collective: every rank solves at
// once).
std::unique_ptr<PoissonSolver> make_poisson_solver(const FluidGrid& grid, int fft_threads = 0,
                                                   const FluidSlabs* slabs = nullptr);
// Why this build cannot solve on a cut grid (empty when it can): the decomposed solve runs FFTW,
// or cuFFT where the fields live on a CUDA device; a build with neither keeps the grid whole.
std::string decomposed_poisson_unavailable();

}  // namespace barchan
