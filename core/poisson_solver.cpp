// The FFTW implementation of PoissonSolver (see poisson_solver.hpp). The transforms run on the host;
// when the fields live in device memory they are staged through host buffers.
#include "core/poisson_solver.hpp"

#include <cmath>
#include <stdexcept>

#if defined(BARCHAN_HAVE_FFTW)
#include <fftw3.h>
#endif

namespace barchan {

#if defined(BARCHAN_HAVE_FFTW)
namespace {

using HostExec = Kokkos::DefaultHostExecutionSpace;
using HostReal3D = Kokkos::View<real***, Kokkos::LayoutRight, HostSpace, Kokkos::MemoryUnmanaged>;

class FftwPoissonSolver final : public PoissonSolver {
 public:
  explicit FftwPoissonSolver(const FluidGrid& grid)
      : g_(grid.views()), nx_(g_.nx), ny_(g_.ny), nz_(g_.nz), nzh_(g_.nz / 2 + 1),
        modes_(static_cast<std::size_t>(nx_) * nzh_) {
    const std::size_t plane = static_cast<std::size_t>(nx_) * nz_;
    real_ = static_cast<double*>(fftw_malloc(sizeof(double) * plane * ny_));
    spectrum_ = static_cast<fftw_complex*>(fftw_malloc(sizeof(fftw_complex) * modes_ * ny_));
    if (!real_ || !spectrum_) throw std::runtime_error("poisson: out of memory for the FFT buffers");
    int n[2] = {nx_, nz_};
    forward_ = fftw_plan_many_dft_r2c(2, n, ny_, real_, nullptr, 1, static_cast<int>(plane), spectrum_,
                                      nullptr, 1, static_cast<int>(modes_), FFTW_ESTIMATE);
    backward_ = fftw_plan_many_dft_c2r(2, n, ny_, spectrum_, nullptr, 1, static_cast<int>(modes_), real_,
                                       nullptr, 1, static_cast<int>(plane), FFTW_ESTIMATE);
    if (!forward_ || !backward_) throw std::runtime_error("poisson: FFTW could not plan the transforms");
    factorise(grid);
    if constexpr (!host_fields) packed_ = View3D<real>("poisson::packed", ny_, nx_, nz_);
  }
  ~FftwPoissonSolver() override {
    fftw_destroy_plan(forward_);
    fftw_destroy_plan(backward_);
    fftw_free(real_);
    fftw_free(spectrum_);
  }
  FftwPoissonSolver(const FftwPoissonSolver&) = delete;
  FftwPoissonSolver& operator=(const FftwPoissonSolver&) = delete;

  std::string name() const override { return std::string(fftw_version) + " + thomas"; }

  void solve(const View3D<real>& rhs, const View3D<real>& phi) override {
    const HostReal3D host(real_, ny_, nx_, nz_);
    pack(rhs, host);
    fftw_execute(forward_);
    solve_modes();
    fftw_execute(backward_);
    unpack(host, phi, 1.0 / (static_cast<double>(nx_) * nz_));
  }

 private:
  static constexpr bool host_fields = Kokkos::SpaceAccessibility<HostSpace, MemSpace>::accessible;

  // Thomas factors per mode: a(j) x(j-1) + b(j) x(j) + c(j) x(j+1) = r(j); a and c depend on j only.
  void factorise(const FluidGrid& grid) {
    const auto& dy = grid.dy_cell();
    const auto& yc = grid.y_centre();
    lower_.assign(ny_, 0);
    upper_.assign(ny_, 0);
    for (int j = 1; j <= ny_; ++j) {
      if (j > 1) lower_[j - 1] = 1 / (dy[j] * (yc[j] - yc[j - 1]));
      if (j < ny_) upper_[j - 1] = 1 / (dy[j] * (yc[j + 1] - yc[j]));
    }
    c_prime_.assign(modes_ * ny_, 0);
    inv_denominator_.assign(modes_ * ny_, 0);
    const double pi = std::acos(-1.0);
    for (int m = 0; m < nx_; ++m)
      for (int n = 0; n < nzh_; ++n) {
        const double sx = std::sin(pi * m / nx_), sz = std::sin(pi * n / nz_);
        const double k2 = 4 * sx * sx / (g_.dx * g_.dx) + 4 * sz * sz / (g_.dz * g_.dz);
        const std::size_t mode = static_cast<std::size_t>(m) * nzh_ + n;
        double* cp = &c_prime_[mode * ny_];
        double* inv = &inv_denominator_[mode * ny_];
        for (int j = 0; j < ny_; ++j) {
          double b = -lower_[j] - upper_[j] - k2, c = upper_[j];
          if (mode == 0 && j == 0) {  // phi = 0 replaces the singular mode's first row
            b = 1;
            c = 0;
          }
          const double den = j == 0 ? b : b - lower_[j] * cp[j - 1];
          inv[j] = 1 / den;
          cp[j] = c / den;
        }
      }
  }

  void solve_modes() {
    const std::size_t modes = modes_;
    const int ny = ny_;
    double* s = reinterpret_cast<double*>(spectrum_);
    const double* lower = lower_.data();
    const double* cp_all = c_prime_.data();
    const double* inv_all = inv_denominator_.data();
    Kokkos::parallel_for(
        "poisson::tridiagonal", Kokkos::RangePolicy<HostExec>(0, modes), [=](const std::size_t mode) {
          const double* cp = cp_all + mode * ny;
          const double* inv = inv_all + mode * ny;
          auto at = [&](int j) { return s + 2 * (static_cast<std::size_t>(j) * modes + mode); };
          if (mode == 0) at(0)[0] = at(0)[1] = 0;
          double re = at(0)[0] * inv[0], im = at(0)[1] * inv[0];
          at(0)[0] = re;
          at(0)[1] = im;
          for (int j = 1; j < ny; ++j) {
            double* x = at(j);
            re = (x[0] - lower[j] * re) * inv[j];
            im = (x[1] - lower[j] * im) * inv[j];
            x[0] = re;
            x[1] = im;
          }
          for (int j = ny - 2; j >= 0; --j) {
            double* x = at(j);
            const double* above = at(j + 1);
            x[0] -= cp[j] * above[0];
            x[1] -= cp[j] * above[1];
          }
        });
  }

  // Interior of a ghosted field (i, j, k) into the FFT layout (j, i, k), and back.
  void pack(const View3D<real>& rhs, const HostReal3D& host) {
    if constexpr (host_fields) {
      Kokkos::parallel_for(
          "poisson::pack", Kokkos::MDRangePolicy<HostExec, Kokkos::Rank<3>>({0, 0, 0}, {ny_, nx_, nz_}),
          [=](const int j, const int i, const int k) { host(j, i, k) = rhs(i + 1, j + 1, k + 1); });
    } else {
      const auto packed = packed_;
      Kokkos::parallel_for(
          "poisson::pack", Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>({0, 0, 0}, {ny_, nx_, nz_}),
          KOKKOS_LAMBDA(const int j, const int i, const int k) { packed(j, i, k) = rhs(i + 1, j + 1, k + 1); });
      Kokkos::deep_copy(host, packed);
    }
  }
  void unpack(const HostReal3D& host, const View3D<real>& phi, double scale) {
    if constexpr (host_fields) {
      Kokkos::parallel_for(
          "poisson::unpack", Kokkos::MDRangePolicy<HostExec, Kokkos::Rank<3>>({0, 0, 0}, {nx_, ny_, nz_}),
          [=](const int i, const int j, const int k) { phi(i + 1, j + 1, k + 1) = scale * host(j, i, k); });
    } else {
      const auto packed = packed_;
      Kokkos::deep_copy(packed, host);
      Kokkos::parallel_for(
          "poisson::unpack", Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>({0, 0, 0}, {nx_, ny_, nz_}),
          KOKKOS_LAMBDA(const int i, const int j, const int k) {
            phi(i + 1, j + 1, k + 1) = scale * packed(j, i, k);
          });
    }
  }

  kernels::fluid::GridViews g_;
  int nx_, ny_, nz_, nzh_;
  std::size_t modes_;
  double* real_ = nullptr;
  fftw_complex* spectrum_ = nullptr;
  fftw_plan forward_ = nullptr, backward_ = nullptr;
  std::vector<double> lower_, upper_, c_prime_, inv_denominator_;
  View3D<real> packed_;  // device staging (only when fields are not host-accessible)
};

}  // namespace
#endif

std::unique_ptr<PoissonSolver> make_poisson_solver([[maybe_unused]] const FluidGrid& grid) {
#if defined(BARCHAN_HAVE_FFTW)
  return std::make_unique<FftwPoissonSolver>(grid);
#else
  throw std::runtime_error(
      "this build of barchan has no FFT library for the pressure Poisson solve (configure with "
      "-DBARCHAN_FFT=fftw)");
#endif
}

}  // namespace barchan
