// The spectral Poisson solver (see poisson_solver.hpp): one implementation of the method, with the
// FFT library as a small backend class. FFTW runs the transforms on the host; cuFFT on the GPU. The
// per-mode tridiagonal solves run in the backend's execution space, and the packing of the ghosted
// fields into the transform layout in the fields' own space (staged through host memory when FFTW
// serves device fields).
#include "core/fluid/poisson_solver.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#if defined(BARCHAN_HAVE_FFTW)
#include <fftw3.h>
#endif
#if defined(BARCHAN_HAVE_CUFFT) && defined(KOKKOS_ENABLE_CUDA)
#include <cufft.h>
#endif

namespace barchan {

namespace {

#if defined(BARCHAN_HAVE_FFTW)
// FFTW, planned with FFTW_ESTIMATE on `threads` threads: the same plan every run with the same
// thread count, so runs are reproducible bit for bit. Without FFTW's threads library, one thread.
class FftwBackend {
 public:
  using execution_space = Kokkos::DefaultHostExecutionSpace;
  FftwBackend(int nx, int ny, int nz, int threads) {
#if defined(BARCHAN_HAVE_FFTW_THREADS)
    static const bool threads_ready = fftw_init_threads() != 0;  // once per process
    threads_ = threads_ready ? std::max(1, threads) : 1;
    fftw_plan_with_nthreads(threads_);
#else
    (void)threads;
#endif
    const int nzh = nz / 2 + 1, plane = nx * nz, modes = nx * nzh;
    real_ =
        static_cast<double*>(fftw_malloc(sizeof(double) * static_cast<std::size_t>(plane) * ny));
    spectrum_ = static_cast<fftw_complex*>(
        fftw_malloc(sizeof(fftw_complex) * static_cast<std::size_t>(modes) * ny));
    if (!real_ || !spectrum_)
      throw std::runtime_error("poisson: out of memory for the FFT buffers");
    int n[2] = {nx, nz};
    forward_ = fftw_plan_many_dft_r2c(2, n, ny, real_, nullptr, 1, plane, spectrum_, nullptr, 1,
                                      modes, FFTW_ESTIMATE);
    backward_ = fftw_plan_many_dft_c2r(2, n, ny, spectrum_, nullptr, 1, modes, real_, nullptr, 1,
                                       plane, FFTW_ESTIMATE);
    if (!forward_ || !backward_)
      throw std::runtime_error("poisson: FFTW could not plan the transforms");
  }
  ~FftwBackend() {
    fftw_destroy_plan(forward_);
    fftw_destroy_plan(backward_);
    fftw_free(real_);
    fftw_free(spectrum_);
  }
  FftwBackend(const FftwBackend&) = delete;
  FftwBackend& operator=(const FftwBackend&) = delete;
  double* real() {
    return real_;
  }
  double* spectrum() {
    return reinterpret_cast<double*>(spectrum_);
  }
  void forward() {
    fftw_execute(forward_);
  }
  void backward() {
    fftw_execute(backward_);
  }
  std::string name() const {
    return std::string(fftw_version) +
           (threads_ > 1 ? " on " + std::to_string(threads_) + " threads" : "") + " + thomas";
  }

 private:
  int threads_ = 1;
  double* real_ = nullptr;
  fftw_complex* spectrum_ = nullptr;
  fftw_plan forward_ = nullptr, backward_ = nullptr;
};
#endif

#if defined(BARCHAN_HAVE_CUFFT) && defined(KOKKOS_ENABLE_CUDA)
// cuFFT on Kokkos' CUDA stream, buffers in device memory.
class CufftBackend {
 public:
  using execution_space = Kokkos::Cuda;
  CufftBackend(int nx, int ny, int nz, int /* threads: the transforms run on the device */)
      : real_("poisson::real", static_cast<std::size_t>(nx) * nz * ny),
        spectrum_("poisson::spectrum", 2 * static_cast<std::size_t>(nx) * (nz / 2 + 1) * ny) {
    const int nzh = nz / 2 + 1, plane = nx * nz, modes = nx * nzh;
    int n[2] = {nx, nz};
    if (cufftPlanMany(&forward_, 2, n, nullptr, 1, plane, nullptr, 1, modes, CUFFT_D2Z, ny) !=
            CUFFT_SUCCESS ||
        cufftPlanMany(&backward_, 2, n, nullptr, 1, modes, nullptr, 1, plane, CUFFT_Z2D, ny) !=
            CUFFT_SUCCESS)
      throw std::runtime_error("poisson: cuFFT could not plan the transforms");
    cufftSetStream(forward_, execution_space().cuda_stream());
    cufftSetStream(backward_, execution_space().cuda_stream());
  }
  ~CufftBackend() {
    cufftDestroy(forward_);
    cufftDestroy(backward_);
  }
  CufftBackend(const CufftBackend&) = delete;
  CufftBackend& operator=(const CufftBackend&) = delete;
  double* real() { return real_.data(); }
  double* spectrum() { return spectrum_.data(); }
  void forward() {
    check(cufftExecD2Z(forward_, real(), reinterpret_cast<cufftDoubleComplex*>(spectrum())));
  }
  void backward() {
    check(cufftExecZ2D(backward_, reinterpret_cast<cufftDoubleComplex*>(spectrum()), real()));
  }
  static std::string name() { return "cufft + thomas"; }

 private:
  static void check(cufftResult r) {
    if (r != CUFFT_SUCCESS) throw std::runtime_error("poisson: a cuFFT transform failed");
  }
  Kokkos::View<double*, Kokkos::CudaSpace> real_, spectrum_;
  cufftHandle forward_ = 0, backward_ = 0;
};
#endif

template <class Backend>
class SpectralPoissonSolver final : public PoissonSolver {
  using FftExec = typename Backend::execution_space;
  using FftMem = typename FftExec::memory_space;
  using FftView = Kokkos::View<double*, FftMem>;
  using Packed = Kokkos::View<real***, Kokkos::LayoutRight, MemSpace>;
  using PackedUnmanaged =
      Kokkos::View<real***, Kokkos::LayoutRight, FftMem, Kokkos::MemoryUnmanaged>;
  // The fields and the transforms share memory: pack straight into the transform buffer.
  static constexpr bool shared_memory = std::is_same<FftMem, MemSpace>::value;

 public:
  SpectralPoissonSolver(const FluidGrid& grid, int fft_threads)
      : nx_(grid.spec().nx),
        ny_(grid.spec().ny),
        nz_(grid.spec().nz),
        modes_(static_cast<std::size_t>(nx_) * (nz_ / 2 + 1)),
        fft_(nx_, ny_, nz_, fft_threads),
        dy_(grid.dy_cell()),
        yc_(grid.y_centre()),
        dx_(grid.spec().lx / nx_),
        dz_(grid.spec().lz / nz_) {
    const std::vector<double> ones(ny_ + 1, 1.0);
    factorise(ones, ones, ones);
    if constexpr (shared_memory)
      packed_ = Packed(fft_.real(), ny_, nx_, nz_);
    else
      packed_ = Packed("poisson::packed", ny_, nx_, nz_);
  }

  std::string name() const override { return fft_.name(); }

  void set_coefficient_profile(const std::vector<double>& bx, const std::vector<double>& by,
                               const std::vector<double>& bz) override {
    factorise(bx, by, bz);
  }

  void solve(const View3D<real>& rhs, const View3D<real>& phi) override {
    const auto packed = packed_;
    using Policy = Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>;
    Kokkos::parallel_for(
        "poisson::pack", Policy({0, 0, 0}, {ny_, nx_, nz_}),
        KOKKOS_LAMBDA(const int j, const int i, const int k) {
          packed(j, i, k) = rhs(i + 1, j + 1, k + 1);
        });
    if constexpr (!shared_memory)
      Kokkos::deep_copy(PackedUnmanaged(fft_.real(), ny_, nx_, nz_), packed);
    Kokkos::fence();
    fft_.forward();
    solve_modes();
    fft_.backward();
    Kokkos::fence();
    if constexpr (!shared_memory)
      Kokkos::deep_copy(packed, PackedUnmanaged(fft_.real(), ny_, nx_, nz_));
    const real scale = 1.0 / (static_cast<double>(nx_) * nz_);  // FFTs are unnormalised
    Kokkos::parallel_for(
        "poisson::unpack", Policy({0, 0, 0}, {nx_, ny_, nz_}),
        KOKKOS_LAMBDA(const int i, const int j, const int k) {
          phi(i + 1, j + 1, k + 1) = scale * packed(j, i, k);
        });
  }

  // The tridiagonal solve of every mode along y, in place on the interleaved complex spectrum
  // (index 2 (j modes + mode) + {0, 1}). Public only because nvcc requires the function around a
  // device lambda to be.
  void solve_modes() {
    const std::size_t modes = modes_;
    const int ny = ny_;
    double* const s = fft_.spectrum();
    const auto lower = lower_, cp = c_prime_, inv = inv_denominator_;
    Kokkos::parallel_for(
        "poisson::tridiagonal", Kokkos::RangePolicy<FftExec>(0, modes),
        KOKKOS_LAMBDA(const std::size_t mode) {
          const std::size_t base = mode * ny;
          auto at = [=](int j) { return s + 2 * (static_cast<std::size_t>(j) * modes + mode); };
          double* x = at(0);
          if (mode == 0) x[0] = x[1] = 0;
          double re = x[0] * inv(base), im = x[1] * inv(base);
          x[0] = re;
          x[1] = im;
          for (int j = 1; j < ny; ++j) {
            x = at(j);
            re = (x[0] - lower(j) * re) * inv(base + j);
            im = (x[1] - lower(j) * im) * inv(base + j);
            x[0] = re;
            x[1] = im;
          }
          for (int j = ny - 2; j >= 0; --j) {
            x = at(j);
            const double* above = at(j + 1);
            x[0] -= cp(base + j) * above[0];
            x[1] -= cp(base + j) * above[1];
          }
        });
    Kokkos::fence();
  }

 private:
  // Thomas factors per mode of a(j) x(j-1) + b(j) x(j) + c(j) x(j+1) = r(j) for the coefficient
  // profile bx, by, bz (set_coefficient_profile); a and c depend on j only, b on the mode through
  // the modified wavenumbers.
  void factorise(const std::vector<double>& bx, const std::vector<double>& by,
                 const std::vector<double>& bz) {
    const auto& dy = dy_;
    const auto& yc = yc_;
    const int nzh = nz_ / 2 + 1;
    std::vector<double> lower(ny_, 0), upper(ny_, 0);
    for (int j = 1; j <= ny_; ++j) {
      if (j > 1) lower[j - 1] = by[j - 1] / (dy[j] * (yc[j] - yc[j - 1]));
      if (j < ny_) upper[j - 1] = by[j] / (dy[j] * (yc[j + 1] - yc[j]));
    }
    if (lower_.extent(0) == 0) {
      lower_ = FftView("poisson::lower", ny_);
      c_prime_ = FftView("poisson::c_prime", modes_ * ny_);
      inv_denominator_ = FftView("poisson::inv_denominator", modes_ * ny_);
    }
    auto lower_h = Kokkos::create_mirror_view(lower_);
    auto cp_h = Kokkos::create_mirror_view(c_prime_);
    auto inv_h = Kokkos::create_mirror_view(inv_denominator_);
    const double pi = std::acos(-1.0), dx = dx_, dz = dz_;
    for (int j = 0; j < ny_; ++j) lower_h(j) = lower[j];
    for (int m = 0; m < nx_; ++m)
      for (int n = 0; n < nzh; ++n) {
        const double sx = std::sin(pi * m / nx_), sz = std::sin(pi * n / nz_);
        const double kx2 = 4 * sx * sx / (dx * dx), kz2 = 4 * sz * sz / (dz * dz);
        const std::size_t mode = static_cast<std::size_t>(m) * nzh + n;
        for (int j = 0; j < ny_; ++j) {
          const double k2 = kx2 * bx[j + 1] + kz2 * bz[j + 1];  // kx2 + kz2 exactly at b = 1
          double b = -lower[j] - upper[j] - k2, c = upper[j];
          if (mode == 0 && j == 0) {  // phi = 0 replaces the singular mode's first row
            b = 1;
            c = 0;
          }
          const double den = j == 0 ? b : b - lower[j] * cp_h(mode * ny_ + j - 1);
          inv_h(mode * ny_ + j) = 1 / den;
          cp_h(mode * ny_ + j) = c / den;
        }
      }
    Kokkos::deep_copy(lower_, lower_h);
    Kokkos::deep_copy(c_prime_, cp_h);
    Kokkos::deep_copy(inv_denominator_, inv_h);
  }

  int nx_, ny_, nz_;
  std::size_t modes_;
  Backend fft_;
  std::vector<double> dy_, yc_;  // the grid's dy_cell and y_centre (ghosts included)
  double dx_, dz_;
  FftView lower_, c_prime_, inv_denominator_;
  Packed packed_;
};

}  // namespace

std::unique_ptr<PoissonSolver> make_poisson_solver([[maybe_unused]] const FluidGrid& grid,
                                                   [[maybe_unused]] int fft_threads) {
#if defined(BARCHAN_HAVE_CUFFT) && defined(KOKKOS_ENABLE_CUDA)
  if constexpr (std::is_same<ExecSpace, Kokkos::Cuda>::value)
    return std::make_unique<SpectralPoissonSolver<CufftBackend>>(grid, 1);
#endif
#if defined(BARCHAN_HAVE_FFTW)
  if (fft_threads <= 0) fft_threads = Kokkos::DefaultHostExecutionSpace().concurrency();
  return std::make_unique<SpectralPoissonSolver<FftwBackend>>(grid, fft_threads);
#else
  throw std::runtime_error(
      "this build of barchan has no FFT library for the pressure Poisson solve (configure with "
      "-DBARCHAN_FFT=fftw, or cufft with CUDA)");
#endif
}

}  // namespace barchan
