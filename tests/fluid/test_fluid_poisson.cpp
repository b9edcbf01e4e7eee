// The pressure Poisson solver (core/fluid/poisson_solver.hpp): against a direct sparse LU solve
// (Eigen) of the same discrete system on stretched grids, and second-order convergence to a
// manufactured solution.
#include <catch2/catch.hpp>

#include "core/fluid/poisson_solver.hpp"
#include "core/fluid/weighted_poisson.hpp"

// Eigen serves the host reference only: under nvcc it must not mark its functions for the device.
#define EIGEN_NO_CUDA
#include <Eigen/Sparse>
#include <Eigen/SparseLU>

#include <cmath>
#include <random>

using namespace barchan;
using kernels::fluid::WallType;

namespace {

FluidGridSpec grid_spec(int nx, int ny, int nz, double stretching, WallType top) {
  FluidGridSpec s;
  s.nx = nx;
  s.ny = ny;
  s.nz = nz;
  s.lx = 0.4;
  s.ly = 0.025;
  s.lz = 0.1;
  s.stretching = stretching;
  s.top = top;
  return s;
}

int cell_index(const FluidGridSpec& s, int i, int j, int k) {  // 0-based interior indices
  return (i * s.ny + j) * s.nz + k;
}

// The unit face coefficient: div(b grad) is then the plain Laplacian.
double unit_coefficient(int /*axis*/, int /*i*/, int /*j*/, int /*k*/) {
  return 1;
}

// The staggered operator div(b grad) of the interior cells as a sparse matrix (periodic x and z,
// zero flux through the walls), row 0 replaced by phi_0 = 0. b(axis, i, j, k) is the coefficient
// on the face of axis 0, 1, 2 above the 0-based cell (i, j, k).
template <class Coefficient = decltype(unit_coefficient)>
Eigen::SparseMatrix<double> laplacian_matrix(const FluidGrid& grid,
                                             const Coefficient& b = unit_coefficient) {
  const auto& s = grid.spec();
  const auto& dy = grid.dy_cell();
  const auto& yc = grid.y_centre();
  const double dx = s.lx / s.nx, dz = s.lz / s.nz;
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < s.nx; ++i)
    for (int j = 0; j < s.ny; ++j)
      for (int k = 0; k < s.nz; ++k) {
        const int row = cell_index(s, i, j, k);
        if (row == 0) {
          t.emplace_back(0, 0, 1.0);
          continue;
        }
        auto add = [&](int ii, int jj, int kk, double c) {
          t.emplace_back(row, cell_index(s, (ii + s.nx) % s.nx, jj, (kk + s.nz) % s.nz), c);
          t.emplace_back(row, row, -c);
        };
        const int im = (i + s.nx - 1) % s.nx, km = (k + s.nz - 1) % s.nz;
        add(i + 1, j, k, b(0, i, j, k) / (dx * dx));
        add(i - 1, j, k, b(0, im, j, k) / (dx * dx));
        add(i, j, k + 1, b(2, i, j, k) / (dz * dz));
        add(i, j, k - 1, b(2, i, j, km) / (dz * dz));
        const int jg = j + 1;  // the grid's 1-based row
        if (j + 1 < s.ny) add(i, j + 1, k, b(1, i, j, k) / (dy[jg] * (yc[jg + 1] - yc[jg])));
        if (j > 0) add(i, j - 1, k, b(1, i, j - 1, k) / (dy[jg] * (yc[jg] - yc[jg - 1])));
      }
  const int n = s.nx * s.ny * s.nz;
  Eigen::SparseMatrix<double> a(n, n);
  a.setFromTriplets(t.begin(), t.end());
  return a;
}

// A cell field (ghosts zero) from values on 0-based interior indices, and back.
View3D<real> to_field(const FluidGridSpec& s, const std::vector<double>& values) {
  View3D<real> f("field", s.nx + 2, s.ny + 2, s.nz + 2);
  auto h = Kokkos::create_mirror_view(f);
  for (int i = 0; i < s.nx; ++i)
    for (int j = 0; j < s.ny; ++j)
      for (int k = 0; k < s.nz; ++k) h(i + 1, j + 1, k + 1) = values[cell_index(s, i, j, k)];
  Kokkos::deep_copy(f, h);
  return f;
}

std::vector<double> from_field(const FluidGridSpec& s, const View3D<real>& f) {
  const auto h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), f);
  std::vector<double> values(static_cast<std::size_t>(s.nx) * s.ny * s.nz);
  for (int i = 0; i < s.nx; ++i)
    for (int j = 0; j < s.ny; ++j)
      for (int k = 0; k < s.nz; ++k) values[cell_index(s, i, j, k)] = h(i + 1, j + 1, k + 1);
  return values;
}

// Solves with the FFT solver (its transforms on `fft_threads` threads, 0: the default): rhs(i, j,
// k) given on 0-based interior indices.
std::vector<double> fft_solve(const FluidGrid& grid, const std::vector<double>& rhs,
                              int fft_threads = 0) {
  const auto& s = grid.spec();
  const View3D<real> phi("phi", s.nx + 2, s.ny + 2, s.nz + 2);
  const auto solver = make_poisson_solver(grid, fft_threads);
#if defined(BARCHAN_HAVE_FFTW_THREADS)
  if (fft_threads > 1)
    CHECK_THAT(solver->name(), Catch::Contains("on " + std::to_string(fft_threads) + " threads"));
#endif
  solver->solve(to_field(s, rhs), phi);
  return from_field(s, phi);
}

void remove_mean(std::vector<double>& f) {
  double mean = 0;
  for (double x : f) mean += x;
  mean /= static_cast<double>(f.size());
  for (double& x : f) x -= mean;
}

}  // namespace

TEST_CASE(
    "the FFT Poisson solve equals a direct sparse solve of the same system, on one FFT thread "
    "or three",
    "[fluid]") {
  for (const auto& [top, threads] :
       {std::pair{WallType::free_slip, 1}, std::pair{WallType::no_slip, 1},
        std::pair{WallType::free_slip, 3}, std::pair{WallType::no_slip, 3}}) {
    const FluidGrid grid(grid_spec(8, 12, 6, 2.2, top));
    const auto& s = grid.spec();
    const auto& dy = grid.dy_cell();
    // A random right-hand side with zero volume integral (as every divergence has).
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> uniform(-1, 1);
    std::vector<double> rhs(s.nx * s.ny * s.nz);
    double integral = 0, volume = 0;
    for (int i = 0; i < s.nx; ++i)
      for (int j = 0; j < s.ny; ++j)
        for (int k = 0; k < s.nz; ++k) {
          double& r = rhs[cell_index(s, i, j, k)];
          r = 1e4 * uniform(rng);
          integral += r * dy[j + 1];
          volume += dy[j + 1];
        }
    for (int i = 0; i < s.nx; ++i)
      for (int j = 0; j < s.ny; ++j)
        for (int k = 0; k < s.nz; ++k) rhs[cell_index(s, i, j, k)] -= integral / volume;

    std::vector<double> fft = fft_solve(grid, rhs, threads);
    Eigen::SparseMatrix<double> a = laplacian_matrix(grid);
    Eigen::VectorXd b = Eigen::Map<const Eigen::VectorXd>(rhs.data(), rhs.size());
    b(0) = 0;
    Eigen::SparseLU<Eigen::SparseMatrix<double>> lu;
    lu.compute(a);
    REQUIRE(lu.info() == Eigen::Success);
    Eigen::VectorXd x = lu.solve(b);
    std::vector<double> direct(x.data(), x.data() + x.size());
    remove_mean(fft);
    remove_mean(direct);
    double largest = 0, difference = 0;
    for (std::size_t n = 0; n < fft.size(); ++n) {
      largest = std::max(largest, std::abs(direct[n]));
      difference = std::max(difference, std::abs(fft[n] - direct[n]));
    }
    CAPTURE(static_cast<int>(top), threads, largest, difference);
    CHECK(largest > 0);
    CHECK(difference < 1e-11 * largest);
  }
}

TEST_CASE(
    "the Poisson solve converges at second order to a manufactured solution on a stretched grid",
    "[fluid]") {
  // phi = cos(2 pi x / lx) cos(2 pi z / lz) cos(pi y / ly): periodic, zero normal gradient at both
  // walls.
  double previous_error = 0;
  for (const int n : {16, 32, 64}) {
    const FluidGrid grid(grid_spec(n, n, n / 2, 2.0, WallType::no_slip));
    const auto& s = grid.spec();
    const auto& yc = grid.y_centre();
    const double pi = std::acos(-1.0), ax = 2 * pi / s.lx, az = 2 * pi / s.lz, ay = pi / s.ly;
    auto exact = [&](int i, int j, int k) {
      return std::cos(ax * (i + 0.5) * s.lx / s.nx) * std::cos(az * (k + 0.5) * s.lz / s.nz) *
             std::cos(ay * yc[j + 1]);
    };
    std::vector<double> rhs(s.nx * s.ny * s.nz);
    for (int i = 0; i < s.nx; ++i)
      for (int j = 0; j < s.ny; ++j)
        for (int k = 0; k < s.nz; ++k)
          rhs[cell_index(s, i, j, k)] = -(ax * ax + ay * ay + az * az) * exact(i, j, k);
    const std::vector<double> phi = fft_solve(grid, rhs);
    double error = 0;
    for (int i = 0; i < s.nx; ++i)
      for (int j = 0; j < s.ny; ++j)
        for (int k = 0; k < s.nz; ++k)
          error = std::max(error, std::abs(phi[cell_index(s, i, j, k)] - exact(i, j, k)));
    CAPTURE(n, error);
    CHECK(error < 0.05);
    if (previous_error > 0) {
      const double order = std::log2(previous_error / error);
      CAPTURE(order);
      CHECK(order > 1.8);
    }
    previous_error = error;
  }
}

TEST_CASE(
    "the variable-coefficient pressure solve equals a direct sparse solve and converges in "
    "few iterations",
    "[fluid]") {
  // div(b grad phi) = rhs with b on the faces: uniform, or layered (a function of y, different on
  // the u, v and w faces: a flat bed; the preconditioner is exact for both), and random in
  // [0.35, 1] (the fluid volume fraction from a packed bed to clear water).
  const FluidGrid grid(grid_spec(8, 12, 6, 2.2, WallType::free_slip));
  const auto& s = grid.spec();
  const auto& g = grid.views();
  const auto& dy = grid.dy_cell();
  enum class Pattern { uniform, layered, random };
  for (const Pattern pattern : {Pattern::uniform, Pattern::layered, Pattern::random}) {
    const bool uniform_b = pattern == Pattern::uniform, layered = pattern == Pattern::layered;
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> unit(0, 1);
    kernels::fluid::Velocity b = kernels::fluid::make_velocity("b", g);
    auto bu = Kokkos::create_mirror_view(b.u), bv = Kokkos::create_mirror_view(b.v),
         bw = Kokkos::create_mirror_view(b.w);
    for (int i = 1; i <= s.nx; ++i)
      for (int j = 1; j <= s.ny; ++j)
        for (int k = 1; k <= s.nz; ++k) {
          const double y = static_cast<double>(j) / s.ny;
          bu(i, j, k) = uniform_b ? 0.6 : layered ? 0.35 + 0.65 * y * y : 0.35 + 0.65 * unit(rng);
          bv(i, j, k) = uniform_b ? 0.6 : layered ? 1 - 0.6 * y : 0.35 + 0.65 * unit(rng);
          bw(i, j, k) = uniform_b ? 0.6
                        : layered ? 0.4 + 0.5 * std::sqrt(y)
                                  : 0.35 + 0.65 * unit(rng);
        }
    Kokkos::deep_copy(b.u, bu);
    Kokkos::deep_copy(b.v, bv);
    Kokkos::deep_copy(b.w, bw);

    // The same operator as a sparse matrix (the device arrays' face (i, j, k) sits above the
    // 0-based cell (i - 1, j - 1, k - 1)).
    const auto face_b = [&](int axis, int i, int j, int k) {
      const auto& f = axis == 0 ? bu : (axis == 1 ? bv : bw);
      return f(i + 1, j + 1, k + 1);
    };
    const Eigen::SparseMatrix<double> a = laplacian_matrix(grid, face_b);
    const int n = s.nx * s.ny * s.nz;

    std::vector<double> rhs(n);
    double integral = 0, volume = 0;
    for (int i = 0; i < s.nx; ++i)
      for (int j = 0; j < s.ny; ++j)
        for (int k = 0; k < s.nz; ++k) {
          double& r = rhs[cell_index(s, i, j, k)];
          r = 1e4 * (2 * unit(rng) - 1);
          integral += r * dy[j + 1];
          volume += dy[j + 1];
        }
    for (double& r : rhs) r -= integral / volume;

    const View3D<real> phi("phi", s.nx + 2, s.ny + 2, s.nz + 2);
    WeightedPoissonSolver solver(grid);
    const WeightedPoissonResult result = solver.solve(b, to_field(s, rhs), phi, 1e-12, 200);
    std::vector<double> pcg = from_field(s, phi);

    Eigen::VectorXd bvec = Eigen::Map<const Eigen::VectorXd>(rhs.data(), n);
    bvec(0) = 0;
    Eigen::SparseLU<Eigen::SparseMatrix<double>> lu;
    lu.compute(a);
    REQUIRE(lu.info() == Eigen::Success);
    Eigen::VectorXd x = lu.solve(bvec);
    std::vector<double> direct(x.data(), x.data() + n);
    remove_mean(pcg);
    remove_mean(direct);
    double largest = 0, difference = 0;
    for (int m = 0; m < n; ++m) {
      largest = std::max(largest, std::abs(direct[m]));
      difference = std::max(difference, std::abs(pcg[m] - direct[m]));
    }
    CAPTURE(static_cast<int>(pattern), result.iterations, result.relative_residual, largest,
            difference);
    CHECK(difference < 1e-9 * largest);
    if (uniform_b || layered)
      CHECK(result.iterations <= 2);
    else
      CHECK(result.iterations <= 60);
  }
}
