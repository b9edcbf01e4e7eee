// The spectral Poisson solver (see poisson_solver.hpp): one implementation of the method, with the
// FFT library as a small backend class. FFTW runs the transforms on the host; cuFFT on the GPU. The
// per-mode tridiagonal solves run in the backend's execution space, and the packing of the ghosted
// fields into the transform layout in the fields' own space (staged through host memory when FFTW
// serves device fields).
#include "core/fluid/poisson_solver.hpp"

#include "core/fluid/fluid_slabs.hpp"
#include "core/system/parallel.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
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

// The Thomas factors of a(j) x(j-1) + b(j) x(j) + c(j) x(j+1) = r(j) for every mode (m, n) of
// `modes` (x and z wavenumber indices) and the coefficient profile bx, by, bz
// (set_coefficient_profile): a and c depend on j only (`lower`), b on the mode through the
// modified wavenumbers. c_prime and inv_denominator are indexed mode * ny + j. The mode (0, 0)'s
// first row becomes phi = 0.
struct ThomasFactors {
  std::vector<double> lower, c_prime, inv_denominator;
};
ThomasFactors factorise_modes(const std::vector<std::array<int, 2>>& modes, const FluidGrid& grid,
                              const std::vector<double>& bx, const std::vector<double>& by,
                              const std::vector<double>& bz) {
  const auto& spec = grid.spec();
  const int nx = spec.nx, ny = spec.ny, nz = spec.nz;
  const std::vector<double>& dy = grid.dy_cell();
  const std::vector<double>& yc = grid.y_centre();
  const double dx = spec.lx / nx, dz = spec.lz / nz;
  std::vector<double> upper(ny, 0);
  ThomasFactors t;
  t.lower.assign(ny, 0);
  for (int j = 1; j <= ny; ++j) {
    if (j > 1) t.lower[j - 1] = by[j - 1] / (dy[j] * (yc[j] - yc[j - 1]));
    if (j < ny) upper[j - 1] = by[j] / (dy[j] * (yc[j + 1] - yc[j]));
  }
  t.c_prime.resize(modes.size() * ny);
  t.inv_denominator.resize(modes.size() * ny);
  const double pi = std::acos(-1.0);
  for (std::size_t mode = 0; mode < modes.size(); ++mode) {
    const int m = modes[mode][0], n = modes[mode][1];
    const double sx = std::sin(pi * m / nx), sz = std::sin(pi * n / nz);
    const double kx2 = 4 * sx * sx / (dx * dx), kz2 = 4 * sz * sz / (dz * dz);
    for (int j = 0; j < ny; ++j) {
      const double k2 = kx2 * bx[j + 1] + kz2 * bz[j + 1];  // kx2 + kz2 exactly at b = 1
      double b = -t.lower[j] - upper[j] - k2, c = upper[j];
      if (m == 0 && n == 0 && j == 0) {  // phi = 0 replaces the singular mode's first row
        b = 1;
        c = 0;
      }
      const double den = j == 0 ? b : b - t.lower[j] * t.c_prime[mode * ny + j - 1];
      t.inv_denominator[mode * ny + j] = 1 / den;
      t.c_prime[mode * ny + j] = c / den;
    }
  }
  return t;
}

// The factors on the device of an execution space.
template <class Exec>
struct DeviceFactors {
  using FactorView = Kokkos::View<double*, typename Exec::memory_space>;
  FactorView lower, c_prime, inv_denominator;
  void upload(const ThomasFactors& t) {
    auto put = [](FactorView& to, const std::vector<double>& from, const std::string& label) {
      if (to.extent(0) != from.size()) to = FactorView(label, from.size());
      Kokkos::deep_copy(to, Kokkos::View<const double*, HostSpace, Kokkos::MemoryUnmanaged>(
                                from.data(), from.size()));
    };
    put(lower, t.lower, "poisson::lower");
    put(c_prime, t.c_prime, "poisson::c_prime");
    put(inv_denominator, t.inv_denominator, "poisson::inv_denominator");
  }
};

// The tridiagonal solve along y of every mode, in place on an interleaved complex spectrum
// (element j of a mode at 2 at(mode, j) + {0, 1}); the singular mode (0, 0), when `singular`
// names it, has its first row's right-hand side zeroed (phi = 0 there).
template <class Exec, class Index>
void solve_modes_in_place(double* const s, std::size_t modes, int ny, const Index at_index,
                          const DeviceFactors<Exec>& f, std::size_t singular) {
  const auto lower = f.lower, cp = f.c_prime, inv = f.inv_denominator;
  Kokkos::parallel_for(
      "poisson::tridiagonal", Kokkos::RangePolicy<Exec>(0, modes),
      KOKKOS_LAMBDA(const std::size_t mode) {
        const std::size_t base = mode * ny;
        auto at = [=](int j) { return s + 2 * at_index(mode, j); };
        double* x = at(0);
        if (mode == singular) x[0] = x[1] = 0;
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

// The whole grid's layout: plane j of the 2D transforms holds every mode m nzh + n.
struct PlaneMajorIndex {
  std::size_t modes;
  KOKKOS_INLINE_FUNCTION std::size_t operator()(std::size_t mode, int j) const {
    return static_cast<std::size_t>(j) * modes + mode;
  }
};

#if defined(BARCHAN_HAVE_FFTW)
// The next FFTW plans run on `threads` threads (one without FFTW's threads library); returns the
// count they get.
int plan_on_threads(int threads) {
#if defined(BARCHAN_HAVE_FFTW_THREADS)
  static const bool threads_ready = fftw_init_threads() != 0;  // once per process
  threads = threads_ready ? std::max(1, threads) : 1;
  fftw_plan_with_nthreads(threads);
  return threads;
#else
  (void)threads;
  return 1;
#endif
}

// FFTW, planned with FFTW_ESTIMATE on `threads` threads: the same plan every run with the same
// thread count, so runs are reproducible bit for bit. Without FFTW's threads library, one thread.
class FftwBackend {
 public:
  using execution_space = Kokkos::DefaultHostExecutionSpace;
  FftwBackend(int nx, int ny, int nz, int threads) {
    threads_ = plan_on_threads(threads);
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
  double* real() { return real_; }
  double* spectrum() { return reinterpret_cast<double*>(spectrum_); }
  void forward() { fftw_execute(forward_); }
  void backward() { fftw_execute(backward_); }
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
  using Packed = Kokkos::View<real***, Kokkos::LayoutRight, MemSpace>;
  using PackedUnmanaged =
      Kokkos::View<real***, Kokkos::LayoutRight, FftMem, Kokkos::MemoryUnmanaged>;
  // The fields and the transforms share memory: pack straight into the transform buffer.
  static constexpr bool shared_memory = std::is_same<FftMem, MemSpace>::value;

 public:
  SpectralPoissonSolver(const FluidGrid& grid, int fft_threads)
      : grid_(grid),
        nx_(grid.spec().nx),
        ny_(grid.spec().ny),
        nz_(grid.spec().nz),
        modes_(static_cast<std::size_t>(nx_) * (nz_ / 2 + 1)),
        fft_(nx_, ny_, nz_, fft_threads) {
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

  // Public only because nvcc requires the function around a device lambda to be.
  void solve_modes() {
    solve_modes_in_place(fft_.spectrum(), modes_, ny_, PlaneMajorIndex{modes_}, factors_, 0);
  }

 private:
  void factorise(const std::vector<double>& bx, const std::vector<double>& by,
                 const std::vector<double>& bz) {
    std::vector<std::array<int, 2>> modes;
    const int nzh = nz_ / 2 + 1;
    for (int m = 0; m < nx_; ++m)
      for (int n = 0; n < nzh; ++n) modes.push_back({m, n});
    factors_.upload(factorise_modes(modes, grid_, bx, by, bz));
  }

  FluidGrid grid_;
  int nx_, ny_, nz_;
  std::size_t modes_;
  Backend fft_;
  DeviceFactors<FftExec> factors_;
  Packed packed_;
};

#if defined(BARCHAN_HAVE_FFTW)
// The slab solver's layout: a mode (kz local, kx) holds its row j at (kz ny + j) nx + kx, the
// x transforms' layout. (At namespace scope: nvcc takes no private type into a kernel.)
struct ModeMajorIndex {
  int nx, ny;
  KOKKOS_INLINE_FUNCTION std::size_t operator()(std::size_t mode, int j) const {
    return ((mode / nx) * ny + j) * nx + mode % nx;
  }
};

// The same solve on a grid cut into x slabs (fluid_slabs.hpp), one transpose each way: r2c FFTs
// along z of the slab's own (i, j) lines; an all-to-all that trades the slab's planes for a share
// of the z modes on every plane (the modes split over the ranks as the planes are); c2c FFTs along
// x; the Thomas solves of the rank's own modes (kx, kz); and back. FFTW on the host, staged there
// for device fields. Its modes are those of the whole-grid solver and so is its arithmetic up to
// the transforms' round-off.
class SlabPoissonSolver final : public PoissonSolver {
 public:
  SlabPoissonSolver(const FluidGrid& grid, const FluidSlabs& slabs, int threads)
      : grid_(grid),
        slabs_(slabs),
        nx_(grid.spec().nx),
        ny_(grid.spec().ny),
        nz_(grid.spec().nz),
        nzh_(nz_ / 2 + 1),
        planes_(slabs.local().nx) {
    const int ranks = slabs.ranks(), me = parallel::rank();
    const int base = nzh_ / ranks, extra = nzh_ % ranks;
    for (int r = 0; r < ranks; ++r) {
      kz_first_.push_back(r * base + std::min(r, extra));
      kz_count_.push_back(base + (r < extra ? 1 : 0));
    }
    my_kz_ = kz_count_[me];
    for (int r = 0; r < ranks; ++r) {  // complex values as pairs of doubles
      slab_side_.push_back(2 * static_cast<std::size_t>(planes_) * ny_ * kz_count_[r]);
      mode_side_.push_back(2 * static_cast<std::size_t>(slabs.planes(r)) * ny_ * my_kz_);
    }
    threads_ = plan_on_threads(threads);
    const std::size_t lines = static_cast<std::size_t>(planes_) * ny_;
    real_ = static_cast<double*>(fftw_malloc(sizeof(double) * lines * nz_));
    z_spectrum_ = static_cast<fftw_complex*>(fftw_malloc(sizeof(fftw_complex) * lines * nzh_));
    x_spectrum_ = static_cast<fftw_complex*>(
        fftw_malloc(sizeof(fftw_complex) * static_cast<std::size_t>(my_kz_) * ny_ * nx_));
    if (!real_ || !z_spectrum_ || !x_spectrum_)
      throw std::runtime_error("poisson: out of memory for the FFT buffers");
    const int z_lines = static_cast<int>(lines), x_lines = my_kz_ * ny_;
    z_forward_ = fftw_plan_many_dft_r2c(1, &nz_, z_lines, real_, nullptr, 1, nz_, z_spectrum_,
                                        nullptr, 1, nzh_, FFTW_ESTIMATE);
    z_backward_ = fftw_plan_many_dft_c2r(1, &nz_, z_lines, z_spectrum_, nullptr, 1, nzh_, real_,
                                         nullptr, 1, nz_, FFTW_ESTIMATE);
    x_forward_ = fftw_plan_many_dft(1, &nx_, x_lines, x_spectrum_, nullptr, 1, nx_, x_spectrum_,
                                    nullptr, 1, nx_, FFTW_FORWARD, FFTW_ESTIMATE);
    x_backward_ = fftw_plan_many_dft(1, &nx_, x_lines, x_spectrum_, nullptr, 1, nx_, x_spectrum_,
                                     nullptr, 1, nx_, FFTW_BACKWARD, FFTW_ESTIMATE);
    if (!z_forward_ || !z_backward_ || !x_forward_ || !x_backward_)
      throw std::runtime_error("poisson: FFTW could not plan the slab transforms");
    slab_buffer_.resize(std::accumulate(slab_side_.begin(), slab_side_.end(), std::size_t(0)));
    mode_buffer_.resize(std::accumulate(mode_side_.begin(), mode_side_.end(), std::size_t(0)));
    const std::vector<double> ones(ny_ + 1, 1.0);
    factorise(ones, ones, ones);
  }
  ~SlabPoissonSolver() override {
    for (fftw_plan p : {z_forward_, z_backward_, x_forward_, x_backward_}) fftw_destroy_plan(p);
    fftw_free(real_);
    fftw_free(z_spectrum_);
    fftw_free(x_spectrum_);
  }
  SlabPoissonSolver(const SlabPoissonSolver&) = delete;
  SlabPoissonSolver& operator=(const SlabPoissonSolver&) = delete;

  std::string name() const override {
    return std::string(fftw_version) +
           (threads_ > 1 ? " on " + std::to_string(threads_) + " threads" : "") + " in " +
           std::to_string(slabs_.ranks()) + " x slabs + thomas";
  }

  void set_coefficient_profile(const std::vector<double>& bx, const std::vector<double>& by,
                               const std::vector<double>& bz) override {
    factorise(bx, by, bz);
  }

  void solve(const View3D<real>& rhs, const View3D<real>& phi) override {
    const auto r = Kokkos::create_mirror_view_and_copy(HostSpace(), rhs);
    const int n = planes_, ny = ny_, nz = nz_;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < ny; ++j)
        for (int k = 0; k < nz; ++k)
          real_[(static_cast<std::size_t>(i) * ny + j) * nz + k] = r(i + 1, j + 1, k + 1);
    fftw_execute(z_forward_);
    transpose(true);
    fftw_execute(x_forward_);
    const std::size_t singular = parallel::rank() == 0 ? 0 : std::size_t(-1);  // holds kz = 0
    solve_modes_in_place(reinterpret_cast<double*>(x_spectrum_),
                         static_cast<std::size_t>(my_kz_) * nx_, ny_, ModeMajorIndex{nx_, ny_},
                         factors_, singular);
    fftw_execute(x_backward_);
    transpose(false);
    fftw_execute(z_backward_);
    const real scale = 1.0 / (static_cast<double>(nx_) * nz_);  // FFTs are unnormalised
    const auto p = Kokkos::create_mirror_view(phi);
    Kokkos::deep_copy(p, phi);  // keeps the ghosts
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < ny; ++j)
        for (int k = 0; k < nz; ++k)
          p(i + 1, j + 1, k + 1) = scale * real_[(static_cast<std::size_t>(i) * ny + j) * nz + k];
    Kokkos::deep_copy(phi, p);
  }

 private:
  // Forward: the z spectra of the slab's lines (i, j, kz) to the x lines of the rank's own z
  // modes (kz, j, i) over every plane; backward the reverse. Each block to or from rank r is
  // ordered (i, j, kz) over the sender's planes and the receiver's modes.
  void transpose(bool forward) {
    const int ranks = slabs_.ranks(), ny = ny_, nx = nx_;
    double* z = reinterpret_cast<double*>(z_spectrum_);
    double* x = reinterpret_cast<double*>(x_spectrum_);
    // One complex value between a spectrum and a buffer: into the buffer when packing.
    const auto move = [](double* spectrum, double* buffer, bool pack) {
      double* to = pack ? buffer : spectrum;
      const double* from = pack ? spectrum : buffer;
      to[0] = from[0];
      to[1] = from[1];
    };
    auto slab_blocks = [&](bool pack) {  // this slab's planes, every rank's modes
      std::size_t at = 0;
      for (int r = 0; r < ranks; ++r)
        for (int i = 0; i < planes_; ++i)
          for (int j = 0; j < ny; ++j)
            for (int kz = kz_first_[r]; kz < kz_first_[r] + kz_count_[r]; ++kz, at += 2) {
              move(z + 2 * ((static_cast<std::size_t>(i) * ny + j) * nzh_ + kz),
                   slab_buffer_.data() + at, pack);
            }
    };
    auto mode_blocks = [&](bool pack) {  // every slab's planes, this rank's modes
      std::size_t at = 0;
      for (int s = 0; s < ranks; ++s)
        for (int i = slabs_.first_plane(s); i < slabs_.first_plane(s) + slabs_.planes(s); ++i)
          for (int j = 0; j < ny; ++j)
            for (int kz = 0; kz < my_kz_; ++kz, at += 2) {
              move(x + 2 * ((static_cast<std::size_t>(kz) * ny + j) * nx + i),
                   mode_buffer_.data() + at, pack);
            }
    };
    const FluidSlabs::CommunicationTimer timer(slabs_);  // the packing is the transpose's too
    if (forward) {
      slab_blocks(true);
      parallel::all_to_all_blocks(slab_buffer_.data(), slab_side_, mode_buffer_.data(), mode_side_);
      mode_blocks(false);
    } else {
      mode_blocks(true);
      parallel::all_to_all_blocks(mode_buffer_.data(), mode_side_, slab_buffer_.data(), slab_side_);
      slab_blocks(false);
    }
  }

  void factorise(const std::vector<double>& bx, const std::vector<double>& by,
                 const std::vector<double>& bz) {
    std::vector<std::array<int, 2>> modes;
    const int first = kz_first_[parallel::rank()];
    for (int kz = 0; kz < my_kz_; ++kz)
      for (int kx = 0; kx < nx_; ++kx) modes.push_back({kx, first + kz});
    factors_.upload(factorise_modes(modes, grid_, bx, by, bz));
  }

  FluidGrid grid_;
  FluidSlabs slabs_;
  int nx_, ny_, nz_, nzh_, planes_, my_kz_ = 0, threads_ = 1;
  std::vector<int> kz_first_, kz_count_;
  std::vector<std::size_t> slab_side_, mode_side_;  // doubles to and from each rank
  std::vector<double> slab_buffer_, mode_buffer_;
  double* real_ = nullptr;
  fftw_complex *z_spectrum_ = nullptr, *x_spectrum_ = nullptr;
  fftw_plan z_forward_ = nullptr, z_backward_ = nullptr, x_forward_ = nullptr,
            x_backward_ = nullptr;
  DeviceFactors<Kokkos::DefaultHostExecutionSpace> factors_;
};
#endif

}  // namespace

std::string slab_poisson_unavailable() {
#if defined(BARCHAN_HAVE_FFTW)
  return "";
#else
  return "this build has no FFTW for the slab Poisson solve (a cuFFT one is not written yet)";
#endif
}

std::unique_ptr<PoissonSolver> make_poisson_solver([[maybe_unused]] const FluidGrid& grid,
                                                   [[maybe_unused]] int fft_threads,
                                                   const FluidSlabs* slabs) {
  if (slabs && slabs->decomposed()) {
#if defined(BARCHAN_HAVE_FFTW)
    if (fft_threads <= 0) fft_threads = Kokkos::DefaultHostExecutionSpace().concurrency();
    return std::make_unique<SlabPoissonSolver>(grid, *slabs, fft_threads);
#else
    throw std::runtime_error(
        "the fluid on several ranks needs FFTW for its slab Poisson solve (configure with "
        "-DBARCHAN_FFT=fftw)");
#endif
  }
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
