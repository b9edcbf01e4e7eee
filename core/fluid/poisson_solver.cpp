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

// The same solve on a grid cut into x slabs or pencils (fluid_slabs.hpp). On slabs, one
// transpose each way: r2c FFTs along z of the slab's own (i, j) lines; an all-to-all that trades
// the slab's planes for a share of the z modes on every plane (the modes split over the x parts
// as the planes are); c2c FFTs along x; the Thomas solves of the rank's own modes (kx, kz); and
// back. Pencils (z parts Pz > 1, the process grid of CaNS) add a transpose at each end, within
// the ranks of one x part: before the z FFTs they trade z cells for rows (each then holds whole z
// lines of its share of the rows), and before the Thomas solves rows for x modes (each then holds
// whole y lines of its share of the modes). FFTW on the host, staged there for device fields. Its
// modes are those of the whole-grid solver and so is its arithmetic up to the transforms'
// round-off.
class DecomposedPoissonSolver final : public PoissonSolver {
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
        z_part_(pz_, px_) {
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
    threads_ = plan_on_threads(threads);
    const std::size_t lines = static_cast<std::size_t>(planes_) * my_rows_;
    real_ = static_cast<double*>(fftw_malloc(sizeof(double) * lines * nz_));
    z_spectrum_ = static_cast<fftw_complex*>(fftw_malloc(sizeof(fftw_complex) * lines * nzh_));
    x_spectrum_ = static_cast<fftw_complex*>(
        fftw_malloc(sizeof(fftw_complex) * static_cast<std::size_t>(my_kz_) * my_rows_ * nx_));
    if (!real_ || !z_spectrum_ || !x_spectrum_)
      throw std::runtime_error("poisson: out of memory for the FFT buffers");
    const int z_lines = static_cast<int>(lines), x_lines = my_kz_ * my_rows_;
    z_forward_ = fftw_plan_many_dft_r2c(1, &nz_, z_lines, real_, nullptr, 1, nz_, z_spectrum_,
                                        nullptr, 1, nzh_, FFTW_ESTIMATE);
    z_backward_ = fftw_plan_many_dft_c2r(1, &nz_, z_lines, z_spectrum_, nullptr, 1, nzh_, real_,
                                         nullptr, 1, nz_, FFTW_ESTIMATE);
    x_forward_ = fftw_plan_many_dft(1, &nx_, x_lines, x_spectrum_, nullptr, 1, nx_, x_spectrum_,
                                    nullptr, 1, nx_, FFTW_FORWARD, FFTW_ESTIMATE);
    x_backward_ = fftw_plan_many_dft(1, &nx_, x_lines, x_spectrum_, nullptr, 1, nx_, x_spectrum_,
                                     nullptr, 1, nx_, FFTW_BACKWARD, FFTW_ESTIMATE);
    if (!z_forward_ || !z_backward_ || !x_forward_ || !x_backward_)
      throw std::runtime_error("poisson: FFTW could not plan the decomposed transforms");
    if (slabs.pencils()) modes_.resize(2 * static_cast<std::size_t>(my_kz_) * my_kx_ * ny_);
    const std::vector<double> ones(ny_ + 1, 1.0);
    factorise(ones, ones, ones);
  }
  ~DecomposedPoissonSolver() override {
    for (fftw_plan p : {z_forward_, z_backward_, x_forward_, x_backward_}) fftw_destroy_plan(p);
    fftw_free(real_);
    fftw_free(z_spectrum_);
    fftw_free(x_spectrum_);
  }
  DecomposedPoissonSolver(const DecomposedPoissonSolver&) = delete;
  DecomposedPoissonSolver& operator=(const DecomposedPoissonSolver&) = delete;

  std::string name() const override {
    const std::string cut = slabs_.pencils() ? std::to_string(slabs_.x_parts()) + " x " +
                                                   std::to_string(slabs_.z_parts()) + " pencils"
                                             : std::to_string(slabs_.ranks()) + " x slabs";
    return std::string(fftw_version) +
           (threads_ > 1 ? " on " + std::to_string(threads_) + " threads" : "") + " in " + cut +
           " + thomas";
  }

  void set_coefficient_profile(const std::vector<double>& bx, const std::vector<double>& by,
                               const std::vector<double>& bz) override {
    factorise(bx, by, bz);
  }

  void solve(const View3D<real>& rhs, const View3D<real>& phi) override {
    const auto r = Kokkos::create_mirror_view_and_copy(HostSpace(), rhs);
    rows_transpose(true,
                   [&](int i, int j, int k, double* value) { *value = r(i + 1, j + 1, k + 1); });
    fftw_execute(z_forward_);
    x_transpose(true);
    fftw_execute(x_forward_);
    const std::size_t singular = parallel::rank() == 0 ? 0 : std::size_t(-1);  // holds (0, 0)
    if (slabs_.pencils()) {
      modes_transpose(true);
      solve_modes_in_place(modes_.data(), static_cast<std::size_t>(my_kz_) * my_kx_, ny_,
                           RowsTogetherIndex{ny_}, factors_, singular);
      modes_transpose(false);
    } else {
      solve_modes_in_place(reinterpret_cast<double*>(x_spectrum_),
                           static_cast<std::size_t>(my_kz_) * nx_, ny_, ModeMajorIndex{nx_, ny_},
                           factors_, singular);
    }
    fftw_execute(x_backward_);
    x_transpose(false);
    fftw_execute(z_backward_);
    const real scale = 1.0 / (static_cast<double>(nx_) * nz_);  // FFTs are unnormalised
    const auto p = Kokkos::create_mirror_view(phi);
    Kokkos::deep_copy(p, phi);  // keeps the ghosts
    rows_transpose(false, [&](int i, int j, int k, double* value) {
      p(i + 1, j + 1, k + 1) = scale * *value;
    });
    Kokkos::deep_copy(phi, p);
  }

 private:
  // One value between a spectrum or line buffer and a transfer buffer: into the transfer buffer
  // when packing; `values` doubles (2 for a complex value).
  static void move(double* lines, double* buffer, bool pack, int values) {
    for (int v = 0; v < values; ++v) (pack ? buffer : lines)[v] = (pack ? lines : buffer)[v];
  }
  // One stage's all-to-all within `group`: `pack_mine(buffer)` fills the blocks this rank sends,
  // in the group's order; `unpack_theirs(buffer)` reads those it receives.
  template <class Pack, class Unpack>
  void trade(const parallel::RankGroup& group, const std::vector<std::size_t>& out,
             const std::vector<std::size_t>& in, Pack&& pack_mine, Unpack&& unpack_theirs) {
    send_.resize(std::accumulate(out.begin(), out.end(), std::size_t(0)));
    receive_.resize(std::accumulate(in.begin(), in.end(), std::size_t(0)));
    pack_mine(send_.data());
    group.all_to_all_blocks(send_.data(), out, receive_.data(), in);
    unpack_theirs(receive_.data());
  }

  // Forward: the block's field values (i, j, k) (`field(i, j, k, value)` reads one into *value)
  // to the z lines of its share of the rows (i, j local, k) in real_; backward the reverse
  // (`field` writes *value). On slabs every row is the rank's own and nothing travels.
  template <class Field>
  void rows_transpose(bool forward, Field&& field) {
    const int nz = nz_, rows = my_rows_;
    if (!slabs_.pencils()) {
      for (int i = 0; i < planes_; ++i)
        for (int j = 0; j < ny_; ++j)
          for (int k = 0; k < nz; ++k)
            field(i, j, k, real_ + (static_cast<std::size_t>(i) * ny_ + j) * nz + k);
      return;
    }
    // Each block to or from the rank of z part q is ordered (i, j, k) over the sender's z cells
    // and the receiver's rows.
    const auto field_blocks = [&](double* buffer) {  // this block's cells, every part's rows
      for (int q = 0; q < slabs_.z_parts(); ++q)
        for (int i = 0; i < planes_; ++i)
          for (int j = rows_.first[q]; j < rows_.first[q] + rows_.count[q]; ++j)
            for (int k = 0; k < depth_; ++k) field(i, j, k, buffer++);
    };
    const auto line_blocks = [&](double* buffer, bool pack) {  // every part's cells, my rows
      for (int q = 0; q < slabs_.z_parts(); ++q)
        for (int i = 0; i < planes_; ++i)
          for (int j = 0; j < rows; ++j)
            for (int k = slabs_.first_cell(q); k < slabs_.first_cell(q) + slabs_.depth(q); ++k)
              move(real_ + (static_cast<std::size_t>(i) * rows + j) * nz + k, buffer++, pack, 1);
    };
    const FluidSlabs::CommunicationTimer timer(slabs_);  // the packing is the transpose's too
    if (forward)
      trade(x_part_, rows_out_, rows_in_, field_blocks, [&](double* b) { line_blocks(b, false); });
    else
      trade(
          x_part_, rows_in_, rows_out_, [&](double* b) { line_blocks(b, true); }, field_blocks);
  }

  // Forward: the z spectra of the block's lines (i, j, kz) to the x lines of the rank's own z
  // modes (kz, j, i) over every plane; backward the reverse. Each block to or from the rank of x
  // part p is ordered (i, j, kz) over the sender's planes and the receiver's modes.
  void x_transpose(bool forward) {
    const int rows = my_rows_, nx = nx_;
    double* z = reinterpret_cast<double*>(z_spectrum_);
    double* x = reinterpret_cast<double*>(x_spectrum_);
    const auto z_blocks = [&](double* buffer, bool pack) {  // my planes, every part's modes
      for (int p = 0; p < slabs_.x_parts(); ++p)
        for (int i = 0; i < planes_; ++i)
          for (int j = 0; j < rows; ++j)
            for (int kz = kz_.first[p]; kz < kz_.first[p] + kz_.count[p]; ++kz, buffer += 2)
              move(z + 2 * ((static_cast<std::size_t>(i) * rows + j) * nzh_ + kz), buffer, pack, 2);
    };
    const auto x_blocks = [&](double* buffer, bool pack) {  // every part's planes, my modes
      for (int p = 0; p < slabs_.x_parts(); ++p)
        for (int i = slabs_.first_plane(p); i < slabs_.first_plane(p) + slabs_.planes(p); ++i)
          for (int j = 0; j < rows; ++j)
            for (int kz = 0; kz < my_kz_; ++kz, buffer += 2)
              move(x + 2 * ((static_cast<std::size_t>(kz) * rows + j) * nx + i), buffer, pack, 2);
    };
    const FluidSlabs::CommunicationTimer timer(slabs_);
    if (forward)
      trade(
          z_part_, x_out_, x_in_, [&](double* b) { z_blocks(b, true); },
          [&](double* b) { x_blocks(b, false); });
    else
      trade(
          z_part_, x_in_, x_out_, [&](double* b) { x_blocks(b, true); },
          [&](double* b) { z_blocks(b, false); });
  }

  // Pencils only. Forward: the x spectra of the rank's rows (kz, j, kx) to whole y lines of its
  // share of the x modes (kz, kx, j) in modes_; backward the reverse. Each block to or from the
  // rank of z part q is ordered (kz, j, kx) over the sender's rows and the receiver's x modes.
  void modes_transpose(bool forward) {
    const int rows = my_rows_, nx = nx_, ny = ny_;
    double* x = reinterpret_cast<double*>(x_spectrum_);
    const auto x_blocks = [&](double* buffer, bool pack) {  // my rows, every part's x modes
      for (int q = 0; q < slabs_.z_parts(); ++q)
        for (int kz = 0; kz < my_kz_; ++kz)
          for (int j = 0; j < rows; ++j)
            for (int kx = kx_.first[q]; kx < kx_.first[q] + kx_.count[q]; ++kx, buffer += 2)
              move(x + 2 * ((static_cast<std::size_t>(kz) * rows + j) * nx + kx), buffer, pack, 2);
    };
    const auto mode_blocks = [&](double* buffer, bool pack) {  // every part's rows, my x modes
      for (int q = 0; q < slabs_.z_parts(); ++q)
        for (int kz = 0; kz < my_kz_; ++kz)
          for (int j = rows_.first[q]; j < rows_.first[q] + rows_.count[q]; ++j)
            for (int kx = 0; kx < my_kx_; ++kx, buffer += 2)
              move(modes_.data() + 2 * ((static_cast<std::size_t>(kz) * my_kx_ + kx) * ny + j),
                   buffer, pack, 2);
    };
    const FluidSlabs::CommunicationTimer timer(slabs_);
    if (forward)
      trade(
          x_part_, modes_out_, modes_in_, [&](double* b) { x_blocks(b, true); },
          [&](double* b) { mode_blocks(b, false); });
    else
      trade(
          x_part_, modes_in_, modes_out_, [&](double* b) { mode_blocks(b, true); },
          [&](double* b) { x_blocks(b, false); });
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
  int my_rows_, my_kz_, my_kx_, threads_ = 1;
  // The ranks of this x part (numbered by z part: the rows and modes transposes) and of this z
  // part (by x part: the x transpose), and the doubles to and from each in each transpose.
  parallel::RankGroup x_part_, z_part_;
  std::vector<std::size_t> rows_out_, rows_in_, x_out_, x_in_, modes_out_, modes_in_;
  std::vector<double> send_, receive_, modes_;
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
    return std::make_unique<DecomposedPoissonSolver>(grid, *slabs, fft_threads);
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
