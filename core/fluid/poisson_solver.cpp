// The spectral Poisson solver (see poisson_solver.hpp): one implementation of the method, with the
// FFT library as a small backend class. FFTW runs the transforms on the host; cuFFT on the GPU. The
// per-mode tridiagonal solves run in the backend's execution space, and the packing of the ghosted
// fields into the transform layout in the fields' own space (staged through host memory when FFTW
// serves device fields).
#include "core/fluid/poisson_solver.hpp"

#include "core/fluid/fluid_slabs.hpp"
#include "core/system/parallel.hpp"
#include "kernels/fluid/box_copy.hpp"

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

#if defined(BARCHAN_HAVE_FFTW) || (defined(BARCHAN_HAVE_CUFFT) && defined(KOKKOS_ENABLE_CUDA))
// The slabs' layout: a mode (kz local, kx) holds its row j at (kz ny + j) nx + kx, the x
// transforms' layout; on pencils each mode's rows lie together, at mode ny + j. (At namespace
// scope: nvcc takes no private type into a kernel.)
struct ModeMajorIndex {
  int nx, ny;
  KOKKOS_INLINE_FUNCTION std::size_t operator()(std::size_t mode, int j) const {
    return ((mode / nx) * ny + j) * nx + mode % nx;
  }
};
struct RowsTogetherIndex {
  int ny;
  KOKKOS_INLINE_FUNCTION std::size_t operator()(std::size_t mode, int j) const {
    return mode * ny + j;
  }
};

using kernels::fluid::AffineMap;
using kernels::fluid::copy_box;
using kernels::fluid::packed_box;

#if defined(BARCHAN_HAVE_FFTW)
// The decomposed solve's batched 1D transforms with FFTW on the host: r2c and c2r along z of
// `z_lines` lines of nz reals (spectra of nz/2 + 1), c2c along x of `x_lines` lines of nx, in
// place. Planned with FFTW_ESTIMATE, as FftwBackend.
class FftwLines {
 public:
  using execution_space = Kokkos::DefaultHostExecutionSpace;
  FftwLines(int threads, double* real, double* z, int z_lines, int nz, double* x, int x_lines,
            int nx) {
    threads_ = plan_on_threads(threads);
    const int nzh = nz / 2 + 1;
    auto* zc = reinterpret_cast<fftw_complex*>(z);
    auto* xc = reinterpret_cast<fftw_complex*>(x);
    z_forward_ = fftw_plan_many_dft_r2c(1, &nz, z_lines, real, nullptr, 1, nz, zc, nullptr, 1, nzh,
                                        FFTW_ESTIMATE);
    z_backward_ = fftw_plan_many_dft_c2r(1, &nz, z_lines, zc, nullptr, 1, nzh, real, nullptr, 1, nz,
                                         FFTW_ESTIMATE);
    x_forward_ = fftw_plan_many_dft(1, &nx, x_lines, xc, nullptr, 1, nx, xc, nullptr, 1, nx,
                                    FFTW_FORWARD, FFTW_ESTIMATE);
    x_backward_ = fftw_plan_many_dft(1, &nx, x_lines, xc, nullptr, 1, nx, xc, nullptr, 1, nx,
                                     FFTW_BACKWARD, FFTW_ESTIMATE);
    if (!z_forward_ || !z_backward_ || !x_forward_ || !x_backward_)
      throw std::runtime_error("poisson: FFTW could not plan the decomposed transforms");
  }
  ~FftwLines() {
    for (fftw_plan p : {z_forward_, z_backward_, x_forward_, x_backward_})
      if (p) fftw_destroy_plan(p);
  }
  FftwLines(const FftwLines&) = delete;
  FftwLines& operator=(const FftwLines&) = delete;
  void z_forward() { fftw_execute(z_forward_); }
  void z_backward() { fftw_execute(z_backward_); }
  void x_forward() { fftw_execute(x_forward_); }
  void x_backward() { fftw_execute(x_backward_); }
  std::string name() const {
    return std::string(fftw_version) +
           (threads_ > 1 ? " on " + std::to_string(threads_) + " threads" : "");
  }

 private:
  int threads_ = 1;
  fftw_plan z_forward_ = nullptr, z_backward_ = nullptr, x_forward_ = nullptr,
            x_backward_ = nullptr;
};
#endif

#if defined(BARCHAN_HAVE_CUFFT) && defined(KOKKOS_ENABLE_CUDA)
// The same transforms with cuFFT on Kokkos' CUDA stream, the lines in device memory.
class CufftLines {
 public:
  using execution_space = Kokkos::Cuda;
  CufftLines(int /* threads */, double* real, double* z, int z_lines, int nz, double* x,
             int x_lines, int nx)
      : real_(real),
        z_(reinterpret_cast<cufftDoubleComplex*>(z)),
        x_(reinterpret_cast<cufftDoubleComplex*>(x)) {
    const int nzh = nz / 2 + 1;
    int n_z[1] = {nz}, n_x[1] = {nx};
    if (cufftPlanMany(&z_forward_, 1, n_z, nullptr, 1, nz, nullptr, 1, nzh, CUFFT_D2Z, z_lines) !=
            CUFFT_SUCCESS ||
        cufftPlanMany(&z_backward_, 1, n_z, nullptr, 1, nzh, nullptr, 1, nz, CUFFT_Z2D, z_lines) !=
            CUFFT_SUCCESS ||
        cufftPlanMany(&x_plan_, 1, n_x, nullptr, 1, nx, nullptr, 1, nx, CUFFT_Z2Z, x_lines) !=
            CUFFT_SUCCESS)
      throw std::runtime_error("poisson: cuFFT could not plan the decomposed transforms");
    for (cufftHandle p : {z_forward_, z_backward_, x_plan_})
      cufftSetStream(p, execution_space().cuda_stream());
  }
  ~CufftLines() {
    for (cufftHandle p : {z_forward_, z_backward_, x_plan_}) cufftDestroy(p);
  }
  CufftLines(const CufftLines&) = delete;
  CufftLines& operator=(const CufftLines&) = delete;
  void z_forward() { check(cufftExecD2Z(z_forward_, real_, z_)); }
  void z_backward() { check(cufftExecZ2D(z_backward_, z_, real_)); }
  void x_forward() { check(cufftExecZ2Z(x_plan_, x_, x_, CUFFT_FORWARD)); }
  void x_backward() { check(cufftExecZ2Z(x_plan_, x_, x_, CUFFT_INVERSE)); }
  std::string name() const { return "cufft"; }

 private:
  static void check(cufftResult r) {
    if (r != CUFFT_SUCCESS) throw std::runtime_error("poisson: a cuFFT transform failed");
  }
  double* real_;
  cufftDoubleComplex *z_, *x_;
  cufftHandle z_forward_ = 0, z_backward_ = 0, x_plan_ = 0;
};
#endif

// The same solve on a grid cut into x slabs or pencils (fluid_slabs.hpp). On slabs, one
// transpose each way: r2c FFTs along z of the slab's own (i, j) lines; an all-to-all that trades
// the slab's planes for a share of the z modes on every plane (the modes split over the x parts
// as the planes are); c2c FFTs along x; the Thomas solves of the rank's own modes (kx, kz); and
// back. Pencils (z parts Pz > 1, the process grid of CaNS) add a transpose at each end, within
// the ranks of one x part: before the z FFTs they trade z cells for rows (each then holds whole z
// lines of its share of the rows), and before the Thomas solves rows for x modes (each then holds
// whole y lines of its share of the modes). One code path for both FFT libraries (Lines: FftwLines
// on the host, device fields staged there; CufftLines on the GPU): the packing and unpacking are
// kernels in the transforms' execution space, and the all-to-alls go through host buffers. Its
// modes are those of the whole-grid solver and so is its arithmetic up to the transforms'
// round-off.
template <class Lines>
class DecomposedPoissonSolver final : public PoissonSolver {
  using Exec = typename Lines::execution_space;
  using Buffer = Kokkos::View<double*, typename Exec::memory_space>;
  using HostBuffer = typename Buffer::HostMirror;

 public:
  DecomposedPoissonSolver(const FluidGrid& grid, const FluidSlabs& slabs, int threads)
      : grid_(grid),
        slabs_(slabs),
        nx_(grid.spec().nx),
        ny_(grid.spec().ny),
        nz_(grid.spec().nz),
        nzh_(nz_ / 2 + 1),
        px_(slabs.x_part(parallel::rank())),
        pz_(slabs.z_part(parallel::rank())),
        planes_(slabs.local().nx),
        depth_(slabs.local().nz),
        rows_(ny_, slabs.z_parts()),
        kz_(nzh_, slabs.x_parts()),
        kx_(nx_, slabs.z_parts()),
        my_rows_(rows_.count[pz_]),
        my_kz_(kz_.count[px_]),
        my_kx_(kx_.count[pz_]),
        x_part_(px_, pz_),
        z_part_(pz_, px_),
        real_("poisson::z_lines", static_cast<std::size_t>(planes_) * my_rows_ * nz_),
        z_spectrum_("poisson::z_spectra", 2 * static_cast<std::size_t>(planes_) * my_rows_ * nzh_),
        x_spectrum_("poisson::x_spectra", 2 * static_cast<std::size_t>(my_kz_) * my_rows_ * nx_),
        modes_("poisson::y_lines",
               slabs.pencils() ? 2 * static_cast<std::size_t>(my_kz_) * my_kx_ * ny_ : 0),
        lines_(threads, real_.data(), z_spectrum_.data(), planes_ * my_rows_, nz_,
               x_spectrum_.data(), my_kz_ * my_rows_, nx_) {
    for (int q = 0; q < slabs.z_parts(); ++q) {  // to and from the ranks of this x part
      rows_out_.push_back(static_cast<std::size_t>(planes_) * rows_.count[q] * depth_);
      rows_in_.push_back(static_cast<std::size_t>(planes_) * my_rows_ * slabs.depth(q));
      modes_out_.push_back(2 * static_cast<std::size_t>(my_kz_) * my_rows_ * kx_.count[q]);
      modes_in_.push_back(2 * static_cast<std::size_t>(my_kz_) * rows_.count[q] * my_kx_);
    }
    for (int p = 0; p < slabs.x_parts(); ++p) {  // this z part's; complex values as pairs
      x_out_.push_back(2 * static_cast<std::size_t>(planes_) * my_rows_ * kz_.count[p]);
      x_in_.push_back(2 * static_cast<std::size_t>(slabs.planes(p)) * my_rows_ * my_kz_);
    }
    const std::vector<double> ones(ny_ + 1, 1.0);
    factorise(ones, ones, ones);
  }

  std::string name() const override {
    const std::string cut = slabs_.pencils() ? std::to_string(slabs_.x_parts()) + " x " +
                                                   std::to_string(slabs_.z_parts()) + " pencils"
                                             : std::to_string(slabs_.ranks()) + " x slabs";
    return lines_.name() + " in " + cut + " + thomas";
  }

  void set_coefficient_profile(const std::vector<double>& bx, const std::vector<double>& by,
                               const std::vector<double>& bz) override {
    factorise(bx, by, bz);
  }

  void solve(const View3D<real>& rhs, const View3D<real>& phi) override {
    const auto r = Kokkos::create_mirror_view_and_copy(typename Exec::memory_space(), rhs);
    rows_transpose(true, r.data(), interior(r), 1);
    Kokkos::fence();
    lines_.z_forward();
    x_transpose(true);
    Kokkos::fence();
    lines_.x_forward();
    solve_modes();
    lines_.x_backward();
    Kokkos::fence();
    x_transpose(false);
    Kokkos::fence();
    lines_.z_backward();
    Kokkos::fence();
    const auto p = Kokkos::create_mirror_view(typename Exec::memory_space(), phi);
    Kokkos::deep_copy(p, phi);                                  // keeps the ghosts
    const real scale = 1.0 / (static_cast<double>(nx_) * nz_);  // FFTs are unnormalised
    rows_transpose(false, p.data(), interior(p), scale);
    Kokkos::deep_copy(phi, p);
  }

  // Public only because nvcc requires the function around a device lambda to be.
  void solve_modes() {
    const std::size_t singular = parallel::rank() == 0 ? 0 : std::size_t(-1);  // holds (0, 0)
    if (slabs_.pencils()) {
      modes_transpose(true);
      solve_modes_in_place(modes_.data(), static_cast<std::size_t>(my_kz_) * my_kx_, ny_,
                           RowsTogetherIndex{ny_}, factors_, singular);
      modes_transpose(false);
    } else {
      solve_modes_in_place(x_spectrum_.data(), static_cast<std::size_t>(my_kz_) * nx_, ny_,
                           ModeMajorIndex{nx_, ny_}, factors_, singular);
    }
  }

 private:
  // The interior cell (a + 1, b + 1, c + 1) of a ghosted field.
  template <class Field>
  static AffineMap interior(const Field& f) {
    AffineMap cell = kernels::fluid::field_box(f, 1, 1);
    cell.base += cell.sb;
    return cell;
  }

  // One transpose within `group` between two sides, a (this rank's blocks for every rank of the
  // group, counts a_counts) and b (every rank's blocks for this one, b_counts): forward from a to
  // b, backward from b to a. side(buffer, starts, pack) moves each block between the side's lines
  // and the buffer at starts[r], into the buffer when packing. Through host buffers (no GPU-aware
  // MPI is assumed).
  template <class SideA, class SideB>
  void transpose(const parallel::RankGroup& group, const std::vector<std::size_t>& a_counts,
                 const std::vector<std::size_t>& b_counts, bool forward, SideA&& a, SideB&& b) {
    const std::vector<std::size_t>& out = forward ? a_counts : b_counts;
    const std::vector<std::size_t>& in = forward ? b_counts : a_counts;
    // The buffers and their host mirrors (the same Views on host backends), grown once.
    const auto grow = [](Buffer& buffer, HostBuffer& host, std::size_t n) {
      if (buffer.extent(0) >= n) return;
      buffer = Buffer(Kokkos::view_alloc(Kokkos::WithoutInitializing, buffer.label()), n);
      host = Kokkos::create_mirror_view(buffer);
    };
    const std::size_t sent = std::accumulate(out.begin(), out.end(), std::size_t(0));
    const std::size_t received = std::accumulate(in.begin(), in.end(), std::size_t(0));
    grow(send_, send_host_, sent);
    grow(receive_, receive_host_, received);
    const FluidSlabs::CommunicationTimer timer(slabs_);  // the packing is the transpose's too
    if (forward)
      a(send_.data(), starts(out), true);
    else
      b(send_.data(), starts(out), true);
    Kokkos::fence();
    const auto part = [](const auto& v, std::size_t n) {
      return Kokkos::subview(v, std::make_pair(std::size_t(0), n));
    };
    Kokkos::deep_copy(part(send_host_, sent), part(send_, sent));  // nothing to copy on the host
    group.all_to_all_blocks(send_host_.data(), out, receive_host_.data(), in);
    Kokkos::deep_copy(part(receive_, received), part(receive_host_, received));
    if (forward)
      b(receive_.data(), starts(in), false);
    else
      a(receive_.data(), starts(in), false);
  }
  // Where each rank's block starts in a transpose's buffer.
  static std::vector<std::size_t> starts(const std::vector<std::size_t>& counts) {
    std::vector<std::size_t> at(counts.size(), 0);
    for (std::size_t r = 1; r < counts.size(); ++r) at[r] = at[r - 1] + counts[r - 1];
    return at;
  }
  // One block between lines (element (a, b, c) at `at`) and a buffer (packed n0 x n1 x n2),
  // into the buffer when packing, out of it times `scale` otherwise.
  template <int Values>
  static void move_box(bool pack, double* buffer, double* lines, AffineMap at, int n0, int n1,
                       int n2, double scale = 1) {
    const AffineMap packed = packed_box(n1, n2);
    if (pack)
      copy_box<Exec, Values>(buffer, packed, lines, at, n0, n1, n2);
    else
      copy_box<Exec, Values>(lines, at, buffer, packed, n0, n1, n2, scale);
  }

  // Forward: the block's interior cells of `field` (at `cell`) to the z lines of its share of the
  // rows in real_; backward the reverse, times `scale`. On slabs every row is the rank's own and
  // nothing travels. Each block to or from the rank of z part q is ordered (i, j, k) over the
  // sender's z cells and the receiver's rows.
  void rows_transpose(bool forward, double* field, AffineMap cell, double scale) {
    const int nz = nz_, rows = my_rows_;
    const AffineMap lines{0, static_cast<std::ptrdiff_t>(rows) * nz, nz, 1};
    if (!slabs_.pencils()) {
      if (forward)
        copy_box<Exec, 1>(real_.data(), lines, field, cell, planes_, ny_, nz);
      else
        copy_box<Exec, 1>(field, cell, real_.data(), lines, planes_, ny_, nz, scale);
      return;
    }
    const auto field_side = [&](double* buffer, const std::vector<std::size_t>& at, bool pack) {
      for (int q = 0; q < slabs_.z_parts(); ++q) {  // this block's cells, part q's rows
        AffineMap c = cell;
        c.base += rows_.first[q] * cell.sb;
        move_box<1>(pack, buffer + at[q], field, c, planes_, rows_.count[q], depth_, scale);
      }
    };
    const auto line_side = [&](double* buffer, const std::vector<std::size_t>& at, bool pack) {
      for (int q = 0; q < slabs_.z_parts(); ++q) {  // part q's cells, my rows
        AffineMap l = lines;
        l.base = slabs_.first_cell(q);
        move_box<1>(pack, buffer + at[q], real_.data(), l, planes_, rows, slabs_.depth(q));
      }
    };
    transpose(x_part_, rows_out_, rows_in_, forward, field_side, line_side);
  }

  // Forward: the z spectra of the block's lines (i, j, kz) to the x lines of the rank's own z
  // modes (kz, j, i) over every plane; backward the reverse. Each block to or from the rank of x
  // part p is ordered (i, j, kz) over the sender's planes and the receiver's modes.
  void x_transpose(bool forward) {
    const int rows = my_rows_, nx = nx_;
    const auto z_side = [&](double* buffer, const std::vector<std::size_t>& at, bool pack) {
      for (int p = 0; p < slabs_.x_parts(); ++p) {  // my planes, part p's modes
        const AffineMap z{kz_.first[p], static_cast<std::ptrdiff_t>(rows) * nzh_, nzh_, 1};
        move_box<2>(pack, buffer + at[p], z_spectrum_.data(), z, planes_, rows, kz_.count[p]);
      }
    };
    const auto x_side = [&](double* buffer, const std::vector<std::size_t>& at, bool pack) {
      for (int p = 0; p < slabs_.x_parts(); ++p) {  // part p's planes, my modes
        const AffineMap x{slabs_.first_plane(p), 1, nx, static_cast<std::ptrdiff_t>(rows) * nx};
        move_box<2>(pack, buffer + at[p], x_spectrum_.data(), x, slabs_.planes(p), rows, my_kz_);
      }
    };
    transpose(z_part_, x_out_, x_in_, forward, z_side, x_side);
  }

  // Pencils only. Forward: the x spectra of the rank's rows (kz, j, kx) to whole y lines of its
  // share of the x modes (kz, kx, j) in modes_; backward the reverse. Each block to or from the
  // rank of z part q is ordered (kz, j, kx) over the sender's rows and the receiver's x modes.
  void modes_transpose(bool forward) {
    const int rows = my_rows_, nx = nx_, ny = ny_;
    const auto x_side = [&](double* buffer, const std::vector<std::size_t>& at, bool pack) {
      for (int q = 0; q < slabs_.z_parts(); ++q) {  // my rows, part q's x modes
        const AffineMap x{kx_.first[q], static_cast<std::ptrdiff_t>(rows) * nx, nx, 1};
        move_box<2>(pack, buffer + at[q], x_spectrum_.data(), x, my_kz_, rows, kx_.count[q]);
      }
    };
    const auto mode_side = [&](double* buffer, const std::vector<std::size_t>& at, bool pack) {
      for (int q = 0; q < slabs_.z_parts(); ++q) {  // part q's rows, my x modes
        const AffineMap m{rows_.first[q], static_cast<std::ptrdiff_t>(my_kx_) * ny, 1, ny};
        move_box<2>(pack, buffer + at[q], modes_.data(), m, my_kz_, rows_.count[q], my_kx_);
      }
    };
    transpose(x_part_, modes_out_, modes_in_, forward, x_side, mode_side);
  }

  // The rank's modes (kx, kz) in the order of its Thomas solves: kz slowest.
  void factorise(const std::vector<double>& bx, const std::vector<double>& by,
                 const std::vector<double>& bz) {
    std::vector<std::array<int, 2>> modes;
    const int kx_first = slabs_.pencils() ? kx_.first[pz_] : 0;
    const int kx_count = slabs_.pencils() ? my_kx_ : nx_;
    for (int kz = 0; kz < my_kz_; ++kz)
      for (int kx = 0; kx < kx_count; ++kx) modes.push_back({kx_first + kx, kz_.first[px_] + kz});
    factors_.upload(factorise_modes(modes, grid_, bx, by, bz));
  }

  FluidGrid grid_;
  FluidSlabs slabs_;
  int nx_, ny_, nz_, nzh_, px_, pz_, planes_, depth_;
  EvenSplit rows_, kz_, kx_;  // the rows and x modes over the z parts, the z modes over the x parts
  int my_rows_, my_kz_, my_kx_;
  // The ranks of this x part (numbered by z part: the rows and modes transposes) and of this z
  // part (by x part: the x transpose), and the doubles to and from each in each transpose.
  parallel::RankGroup x_part_, z_part_;
  std::vector<std::size_t> rows_out_, rows_in_, x_out_, x_in_, modes_out_, modes_in_;
  // The lines of each stage (complex values as pairs of doubles), and the trades' buffers.
  Buffer real_, z_spectrum_, x_spectrum_, modes_, send_{"poisson::send", 0},
      receive_{"poisson::receive", 0};
  HostBuffer send_host_, receive_host_;
  Lines lines_;  // after the buffers it transforms
  DeviceFactors<Exec> factors_;
};
#endif

}  // namespace

std::string decomposed_poisson_unavailable() {
#if defined(BARCHAN_HAVE_CUFFT) && defined(KOKKOS_ENABLE_CUDA)
  if (std::is_same<ExecSpace, Kokkos::Cuda>::value) return "";
#endif
#if defined(BARCHAN_HAVE_FFTW)
  return "";
#else
  return "this build has no FFT library for the decomposed Poisson solve (FFTW, or cuFFT on "
         "CUDA)";
#endif
}

std::unique_ptr<PoissonSolver> make_poisson_solver([[maybe_unused]] const FluidGrid& grid,
                                                   [[maybe_unused]] int fft_threads,
                                                   [[maybe_unused]] const FluidSlabs* slabs) {
  if (slabs && slabs->decomposed()) {
#if defined(BARCHAN_HAVE_CUFFT) && defined(KOKKOS_ENABLE_CUDA)
    if constexpr (std::is_same<ExecSpace, Kokkos::Cuda>::value)
      return std::make_unique<DecomposedPoissonSolver<CufftLines>>(grid, *slabs, 1);
#endif
#if defined(BARCHAN_HAVE_FFTW)
    if (fft_threads <= 0) fft_threads = Kokkos::DefaultHostExecutionSpace().concurrency();
    return std::make_unique<DecomposedPoissonSolver<FftwLines>>(grid, *slabs, fft_threads);
#else
    throw std::runtime_error(
        "the fluid on several ranks needs FFTW (or cuFFT on CUDA) for its decomposed Poisson "
        "solve (configure with -DBARCHAN_FFT=fftw)");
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
