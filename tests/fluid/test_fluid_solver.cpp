// The fluid solver (core/fluid/fluid_solver.hpp) against exact solutions: Taylor-Green decay
// (second order in space), laminar Couette (exact) and Poiseuille (second order) on stretched
// grids, a flow driven by a prescribed momentum source, kinetic-energy conservation of the inviscid
// scheme, divergence at round-off after every projection, the wall conditions, the subgrid models,
// stored fields and the channel statistics.
#include <catch2/catch.hpp>

#include "base/errors.hpp"
#include "core/analysis/channel_statistics.hpp"
#include "core/fluid/fluid_field.hpp"
#include "core/fluid/fluid_solver.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

using namespace barchan;
using namespace barchan::kernels::fluid;

namespace {

const double pi = std::acos(-1.0);

FluidSettings laminar_settings(int ny, double stretching, WallType top) {
  FluidSettings s;
  s.grid.nx = 2;
  s.grid.ny = ny;
  s.grid.nz = 2;
  s.grid.lx = 4;
  s.grid.ly = 1;
  s.grid.lz = 4;
  s.grid.stretching = stretching;
  s.grid.top = top;
  s.viscosity = 1;
  s.density = 1;
  s.subgrid.model = SubgridModel::none;
  s.forcing = FluidForcing::none;
  s.divergence_every = 1;
  s.divergence_limit = 1e-10;
  return s;
}

// The solver's velocity on the host, as `h` (so tests read v.h.u(i, j, k)).
struct HostCopy {
  HostVelocity h;
  explicit HostCopy(const FluidSolver& f) : h(f.host_velocity()) {}
};

void run_until(FluidSolver& f, double end_time, double dt) {
  while (f.time() < end_time * (1 - 1e-12)) f.step(std::min(dt, end_time - f.time()));
}

// Largest |u(y_centre) - exact(y)| / max|exact| over the cells of column (1, ., 1).
template <class Exact>
double profile_error(const FluidSolver& f, Exact exact) {
  const HostCopy v(f);
  const auto& yc = f.grid().y_centre();
  double error = 0, scale = 0;
  for (int j = 1; j <= f.grid().spec().ny; ++j) {
    error = std::max(error, std::abs(v.h.u(1, j, 1) - exact(yc[j])));
    scale = std::max(scale, std::abs(exact(yc[j])));
  }
  return error / scale;
}

}  // namespace

TEST_CASE("a Taylor-Green vortex decays as the exact solution, second order in space", "[fluid]") {
  // u = U sin(x) cos(z), w = -U cos(x) sin(z) in the periodic x-z plane, free-slip walls in y:
  // exact decay exp(-2 nu t).
  double previous = 0;
  for (const int n : {16, 32, 64}) {
    FluidSettings s = laminar_settings(2, 0, WallType::free_slip);
    s.grid.bottom = WallType::free_slip;
    s.grid.nx = s.grid.nz = n;
    s.grid.lx = s.grid.lz = 2 * pi;
    s.viscosity = 0.05;
    FluidSolver f(s);
    HostCopy init(f);
    const double dx = 2 * pi / n;
    for (int i = 0; i <= n + 1; ++i)
      for (int j = 0; j <= 3; ++j)
        for (int k = 0; k <= n + 1; ++k) {
          init.h.u(i, j, k) = std::sin(i * dx) * std::cos((k - 0.5) * dx);
          init.h.w(i, j, k) = -std::cos((i - 0.5) * dx) * std::sin(k * dx);
          init.h.v(i, j, k) = 0;
        }
    f.set_velocity(init.h);
    const double end = 2.0;
    run_until(f, end, 0.2 * dx);
    const HostCopy v(f);
    const double decay = std::exp(-2 * s.viscosity * end);
    double error = 0;
    for (int i = 1; i <= n; ++i)
      for (int k = 1; k <= n; ++k)
        error = std::max(
            {error, std::abs(v.h.u(i, 1, k) - decay * std::sin(i * dx) * std::cos((k - 0.5) * dx)),
             std::abs(v.h.w(i, 2, k) + decay * std::cos((i - 0.5) * dx) * std::sin(k * dx))});
    error /= decay;
    CAPTURE(n, error);
    CHECK(error < 0.02);
    if (previous > 0) {
      CAPTURE(std::log2(previous / error));
      CHECK(std::log2(previous / error) > 1.8);
    }
    previous = error;
  }
}

TEST_CASE("laminar Couette flow is exact on a stretched grid", "[fluid]") {
  // Closed channel, top wall moving at U: u = U y / ly, the linear profile every second-order
  // scheme holds exactly. From rest the explicit scheme must converge there (the slowest mode
  // decays as exp(-pi^2 nu t / ly^2)); the implicit one must keep it as its steady state (from rest
  // it converges too, but Crank-Nicolson damps the stiffest near-wall modes slowly at large
  // nu dt / dy^2, so "from rest" would test the time step, not the profile).
  const auto exact = [](double y) { return 0.5 * y; };
  for (const bool implicit : {false, true}) {
    FluidSettings s = laminar_settings(24, 2.0, WallType::no_slip);
    s.grid.top_velocity = 0.5;
    s.implicit_diffusion = implicit;
    FluidSolver f(s);
    if (implicit) {
      HostCopy init(f);
      const auto& yc = f.grid().y_centre();
      for (int i = 0; i < 4; ++i)
        for (int j = 0; j <= 25; ++j)
          for (int k = 0; k < 4; ++k) init.h.u(i, j, k) = exact(yc[j]);
      f.set_velocity(init.h);
    }
    run_until(f, implicit ? 1.0 : 4.0, f.stable_dt(0.02));
    const double error = profile_error(f, exact);
    CAPTURE(implicit, error);
    CHECK(error < 1e-12);
  }
}

TEST_CASE("laminar Poiseuille flow in the half and closed channels converges at second order",
          "[fluid]") {
  for (const WallType top : {WallType::free_slip, WallType::no_slip}) {
    double previous = 0;
    for (const int ny : {16, 32, 64}) {
      FluidSettings s = laminar_settings(ny, 2.0, top);
      s.forcing = FluidForcing::pressure_gradient;
      s.pressure_gradient = 2.0;  // G = -dP/dx / rho
      FluidSolver f(s);
      run_until(f, 12.0, 0.05);
      const double G = 2.0, ly = 1.0;
      const double error = profile_error(f, [&](double y) {
        // Half channel: u = G/nu (ly y - y^2/2); closed: u = G/(2 nu) y (ly - y).
        return top == WallType::free_slip ? G * (ly * y - 0.5 * y * y) : 0.5 * G * y * (ly - y);
      });
      CAPTURE(static_cast<int>(top), ny, error);
      // The wall shear balances the driving force: u_tau^2 = G delta (delta = ly under a free-slip
      // top, ly / 2 in the closed channel, whose two walls the statistics average).
      ChannelStatistics statistics(f.grid());
      statistics.sample(f);
      const double delta = top == WallType::free_slip ? 1.0 : 0.5;
      CHECK(statistics.friction_velocity(1.0) ==
            Approx(std::sqrt(G * delta)).epsilon(ny == 64 ? 2e-3 : 2e-2));
      // The claim is the order; the bound only catches a gross error (measured at 64 cells with
      // gamma = 2: 1.05e-3 half channel, whose top cells are 14x the wall cell, less when closed).
      if (ny == 64) CHECK(error < 2e-3);
      if (previous > 0) {
        CAPTURE(std::log2(previous / error));
        CHECK(std::log2(previous / error) > 1.8);
      }
      previous = error;
    }
  }
}

TEST_CASE("a prescribed momentum source drives the flow it should", "[fluid]") {
  // f_x = G cos(a y), a = pi / (2 ly), in the half channel: nu u'' = -f with u(0) = 0, u'(ly) = 0
  // gives u = G / (nu a^2) (cos(a y) - 1) + G / (nu a) y.
  FluidSettings s = laminar_settings(48, 2.0, WallType::free_slip);
  s.momentum_source = true;
  FluidSolver f(s);
  const double G = 3.0, a = pi / 2;
  auto src = Kokkos::create_mirror_view(f.source().u);
  const auto& yc = f.grid().y_centre();
  for (int i = 0; i < 4; ++i)
    for (int j = 1; j <= 48; ++j)
      for (int k = 0; k < 4; ++k) src(i, j, k) = G * std::cos(a * yc[j]);
  Kokkos::deep_copy(f.source().u, src);
  run_until(f, 12.0, 0.05);
  const double error =
      profile_error(f, [&](double y) { return G / a / a * (std::cos(a * y) - 1) + G / a * y; });
  CAPTURE(error);
  CHECK(error < 1e-3);
}

TEST_CASE("the inviscid scheme conserves kinetic energy up to the time-stepping error", "[fluid]") {
  // A perturbed closed-channel flow with nu = 0: advection is skew-symmetric and the projection
  // orthogonal, so only RK3's own damping changes the energy: |R(i w dt)|^2 = 1 - (w dt)^4 / 12 per
  // step, O(dt^3) per unit time, so halving dt must divide the change by about 8.
  double previous = 0;
  for (const double cfl : {0.4, 0.2}) {
    FluidSettings s;
    s.grid = FluidGridSpec{16, 16, 16, 1.0, 1.0, 1.0, 1.5, WallType::no_slip, WallType::no_slip, 0};
    s.viscosity = 0;
    s.subgrid.model = SubgridModel::none;
    s.forcing = FluidForcing::none;
    s.bulk_velocity = 1;
    s.cfl = cfl;
    s.implicit_diffusion = false;
    FluidSolver f(s);
    f.set_laminar_perturbed(0.5, 11);
    const double e0 = f.kinetic_energy();
    const double dt = f.stable_dt(1.0);
    run_until(f, 0.5, dt);
    const double change = std::abs(f.kinetic_energy() - e0) / e0;
    CAPTURE(cfl, dt, change);
    CHECK(change < 1e-3);
    if (previous > 0) {
      CAPTURE(previous / change);
      CHECK(previous / change > 6.5);  // order > 2.7
    }
    previous = change;
  }
}

TEST_CASE("every projection leaves the field divergence free and the wall conditions hold",
          "[fluid]") {
  for (const WallType top : {WallType::free_slip, WallType::no_slip}) {
    for (const SubgridModel model : {SubgridModel::wale, SubgridModel::smagorinsky}) {
      FluidSettings s;
      s.grid = FluidGridSpec{16, 12, 8, 0.4, 0.025, 0.1, 2.0, WallType::no_slip, top, 0};
      s.subgrid.model = model;
      s.divergence_every = 1;
      s.divergence_limit = 1e-12;
      FluidSolver f(s);
      f.set_laminar_perturbed(0.3, 3);
      for (int n = 0; n < 10; ++n) REQUIRE_NOTHROW(f.step(f.stable_dt(1.0)));
      CHECK(f.last_divergence() >= 0);
      CHECK(f.last_divergence() < 1e-12);
      CHECK(std::abs(f.bulk_velocity() - s.bulk_velocity) < 1e-12);
      const HostCopy v(f);
      const int ny = s.grid.ny;
      double worst = 0;
      for (int i = 0; i <= s.grid.nx + 1; ++i)
        for (int k = 0; k <= s.grid.nz + 1; ++k) {
          worst = std::max({worst, std::abs(v.h.v(i, 0, k)), std::abs(v.h.v(i, ny, k)),
                            std::abs(v.h.u(i, 0, k) + v.h.u(i, 1, k)),
                            std::abs(v.h.w(i, 0, k) + v.h.w(i, 1, k))});
          const double top_sign = top == WallType::no_slip ? -1 : 1;
          worst = std::max({worst, std::abs(v.h.u(i, ny + 1, k) - top_sign * v.h.u(i, ny, k)),
                            std::abs(v.h.w(i, ny + 1, k) - top_sign * v.h.w(i, ny, k))});
        }
      CHECK(worst == 0);
    }
  }
}

TEST_CASE("a divergence past the limit stops the run with a clear error", "[fluid]") {
  FluidSettings s;
  s.grid = FluidGridSpec{8, 8, 8, 0.4, 0.025, 0.1, 2.0, WallType::no_slip, WallType::free_slip, 0};
  s.divergence_every = 1;
  s.divergence_limit = 0;  // nothing passes a zero limit: round-off is never exactly zero
  FluidSolver f(s);
  f.set_laminar_perturbed(0.3, 3);
  CHECK_THROWS_WITH(f.step(1e-3), Catch::Contains("fluid.divergence_limit"));
}

TEST_CASE("WALE's eddy viscosity of a linear velocity field equals its formula", "[fluid]") {
  // u_a = G_ab x_b with a traceless G that is neither pure shear nor pure rotation: the staggered
  // differences of a linear field are exact, so every cell must give the closed form of
  // nu_sgs = (C_w D)^2 (Sd:Sd)^(3/2) / ((S:S)^(5/2) + (Sd:Sd)^(5/4)) for that G.
  const double G[3][3] = {{0.3, 1.2, -0.4}, {0.5, -0.1, 0.7}, {-0.6, 0.2, -0.2}};
  const int n = 6;
  const FluidGrid grid(
      FluidGridSpec{n, n, n, 1.0, 1.0, 1.0, 0, WallType::no_slip, WallType::no_slip, 0});
  const double h = 1.0 / n;
  Velocity vel = make_velocity("linear", grid.views());
  HostVelocity host{Kokkos::create_mirror_view(vel.u), Kokkos::create_mirror_view(vel.v),
                    Kokkos::create_mirror_view(vel.w)};
  auto linear = [&](int a, double x, double y, double z) {
    return G[a][0] * x + G[a][1] * y + G[a][2] * z;
  };
  for (int i = 0; i <= n + 1; ++i)
    for (int j = 0; j <= n + 1; ++j)
      for (int k = 0; k <= n + 1; ++k) {
        const double xc = (i - 0.5) * h, yc = (j - 0.5) * h, zc = (k - 0.5) * h;
        host.u(i, j, k) = linear(0, i * h, yc, zc);
        host.v(i, j, k) = linear(1, xc, j * h, zc);
        host.w(i, j, k) = linear(2, xc, yc, k * h);
      }
  Kokkos::deep_copy(vel.u, host.u);
  Kokkos::deep_copy(vel.v, host.v);
  Kokkos::deep_copy(vel.w, host.w);
  SubgridParameters p;
  p.model = SubgridModel::wale;
  View1D<real> length2("length2", n + 2);
  View3D<real> nu = make_field("nu_sgs", grid.views());
  kernels::fluid::subgrid_viscosity(vel, grid.views(), p, length2, nu);
  auto result = Kokkos::create_mirror_view(nu);
  Kokkos::deep_copy(result, nu);

  double ss = 0, sdsd = 0, g2[3][3] = {};
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      for (int c = 0; c < 3; ++c) g2[a][b] += G[a][c] * G[c][b];
  const double trace = (g2[0][0] + g2[1][1] + g2[2][2]) / 3;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      ss += std::pow(0.5 * (G[a][b] + G[b][a]), 2);
      sdsd += std::pow(0.5 * (g2[a][b] + g2[b][a]) - (a == b ? trace : 0), 2);
    }
  const double cd = 0.325 * h;  // D = cube root of the cell volume
  const double expected =
      cd * cd * std::pow(sdsd, 1.5) / (std::pow(ss, 2.5) + std::pow(sdsd, 1.25));
  REQUIRE(expected > 0);
  for (int i = 1; i <= n; ++i)
    for (int j = 1; j <= n; ++j)
      for (int k = 1; k <= n; ++k) REQUIRE(result(i, j, k) == Approx(expected).epsilon(1e-10));
}

TEST_CASE("subgrid models: WALE vanishes in pure shear, Smagorinsky gives (C_s D f)^2 |S|",
          "[fluid]") {
  for (const SubgridModel model : {SubgridModel::wale, SubgridModel::smagorinsky}) {
    FluidSettings s;
    s.grid = FluidGridSpec{4, 16, 4, 1.0, 1.0, 1.0, 0, WallType::no_slip, WallType::free_slip, 0};
    s.viscosity = 1e-3;
    s.subgrid.model = model;
    FluidSolver f(s);
    HostCopy init(f);
    const auto& yc = f.grid().y_centre();
    const double shear = 2.0;
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 18; ++j)
        for (int k = 0; k < 6; ++k) init.h.u(i, j, k) = shear * yc[j];
    f.set_velocity(init.h);
    auto nu = Kokkos::create_mirror_view(f.subgrid_viscosity());
    Kokkos::deep_copy(nu, f.subgrid_viscosity());
    const double delta = std::cbrt(0.25 * (1.0 / 16) * 0.25), u_tau = std::sqrt(1e-3 * shear);
    for (int j = 2; j <= 15; ++j) {
      CAPTURE(j, nu(2, j, 2));
      if (model == SubgridModel::wale) {
        CHECK(std::abs(nu(2, j, 2)) < 1e-15);
      } else {
        const double damping = 1 - std::exp(-yc[j] * u_tau / 1e-3 / 26);
        CHECK(nu(2, j, 2) == Approx(std::pow(0.1 * delta * damping, 2) * shear).epsilon(1e-10));
      }
    }
  }
}

TEST_CASE("a stored field restarts exactly on its own grid and interpolates onto another",
          "[fluid]") {
  const std::string file = "fluid_solver_test.field";
  FluidSettings s;
  s.grid =
      FluidGridSpec{16, 12, 8, 0.4, 0.025, 0.1, 2.0, WallType::no_slip, WallType::free_slip, 0};
  // A smooth divergence-free field: u(y) the laminar half-channel profile, w(x, y) a spanwise wave.
  const double pi = std::acos(-1.0);
  auto u_exact = [&](double y) { return 0.42 * (2 * y / 0.025 - y * y / (0.025 * 0.025)); };
  auto w_exact = [&](double x, double y) {
    return 0.05 * std::sin(2 * pi * x / 0.4) * std::sin(pi * y / 0.05);
  };
  FluidSolver first(s);
  {
    HostCopy init(first);
    const auto& yc = first.grid().y_centre();
    const double dx = 0.4 / 16;
    for (int i = 0; i < 18; ++i)
      for (int j = 0; j < 14; ++j)
        for (int k = 0; k < 10; ++k) {
          init.h.u(i, j, k) = u_exact(yc[j]);
          init.h.v(i, j, k) = 0;
          init.h.w(i, j, k) = w_exact((i - 0.5) * dx, yc[j]);
        }
    first.set_velocity(init.h);
  }
  write_fluid_field(file, first);

  FluidSolver same(s);
  load_fluid_field(file, same);
  const HostCopy a(first), b(same);
  for (int i = 1; i <= 16; ++i)
    for (int j = 1; j <= 12; ++j)
      for (int k = 1; k <= 8; ++k) {
        REQUIRE(a.h.u(i, j, k) == b.h.u(i, j, k));
        REQUIRE(a.h.v(i, j, k) == b.h.v(i, j, k));
        REQUIRE(a.h.w(i, j, k) == b.h.w(i, j, k));
      }

  FluidSettings finer = s;
  finer.grid.nx = 32;
  finer.grid.ny = 20;
  finer.grid.nz = 12;
  finer.grid.stretching = 1.5;
  FluidSolver other(finer);
  load_fluid_field(file, other);
  const HostCopy c(other);
  const auto& yc = other.grid().y_centre();
  double error_u = 0, error_w = 0;
  for (int i = 1; i <= 32; ++i)
    for (int j = 2; j <= 19; ++j)  // inside the stored grid's first and last centres
      for (int k = 1; k <= 12; ++k) {
        error_u = std::max(error_u, std::abs(c.h.u(i, j, k) - u_exact(yc[j])));
        error_w =
            std::max(error_w, std::abs(c.h.w(i, j, k) - w_exact((i - 0.5) * 0.4 / 32, yc[j])));
      }
  CAPTURE(error_u, error_w);
  CHECK(error_u < 0.01 * 0.42);  // linear interpolation of a resolved profile: h^2 u'' / 8
  CHECK(error_w < 0.03 * 0.05);
  CHECK(other.max_divergence_now() * 1e-3 < 1e-12);  // projected on the new grid

  // A field for another box is refused, naming the file.
  FluidSettings wider = s;
  wider.grid.lz = 0.2;
  FluidSolver elsewhere(wider);
  CHECK_THROWS_WITH(load_fluid_field(file, elsewhere),
                    Catch::Contains(file) && Catch::Contains("box"));
  std::remove(file.c_str());
}

TEST_CASE("channel statistics give the plane means and rms of a known field", "[fluid]") {
  // u = U(y) + A cos(2 pi z / lz), w = B cos(2 pi x / lx), v = 0 (divergence free, so the
  // projection keeps it): U is the plane mean, u_rms = A / sqrt(2), w_rms = B / sqrt(2), v_rms = 0.
  FluidSettings s;
  s.grid = FluidGridSpec{8, 6, 8, 1.0, 1.0, 1.0, 1.5, WallType::no_slip, WallType::free_slip, 0};
  s.viscosity = 1e-3;
  FluidSolver f(s);
  const double A = 0.3, B = 0.2, pi = std::acos(-1.0);
  HostCopy init(f);
  const auto& yc = f.grid().y_centre();
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 8; ++j)
      for (int k = 0; k < 10; ++k) {
        init.h.u(i, j, k) = yc[j] + A * std::cos(2 * pi * (k - 0.5) / 8);
        init.h.v(i, j, k) = 0;
        init.h.w(i, j, k) = B * std::cos(2 * pi * (i - 0.5) / 8);
      }
  f.set_velocity(init.h);
  ChannelStatistics statistics(f.grid());
  statistics.sample(f);
  statistics.sample(f);
  const std::string file = "channel_statistics_test.csv";
  statistics.write_csv(file, s.viscosity);
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);  // comment
  std::getline(in, line);  // header
  CHECK(line == "y,y_plus,U,u_rms,v_rms,w_rms,uv,U_plus,u_rms_plus,v_rms_plus,w_rms_plus,uv_plus");
  int rows = 0;
  while (std::getline(in, line)) {
    ++rows;
    std::vector<double> c;
    std::stringstream fields(line);
    for (std::string x; std::getline(fields, x, ',');) c.push_back(std::stod(x));
    REQUIRE(c.size() == 12);
    CAPTURE(rows);
    CHECK(c[0] == Approx(yc[rows]).epsilon(1e-7));
    CHECK(c[2] == Approx(yc[rows]).epsilon(1e-7));            // U
    CHECK(c[3] == Approx(A / std::sqrt(2.0)).epsilon(1e-6));  // u_rms
    CHECK(std::abs(c[4]) < 1e-6);                             // v_rms
    CHECK(c[5] == Approx(B / std::sqrt(2.0)).epsilon(1e-6));  // w_rms
    CHECK(std::abs(c[6]) < 1e-9);                             // uv
  }
  CHECK(rows == 6);
  std::remove(file.c_str());
}

TEST_CASE("a damaged stored field is refused, naming its first bad number", "[fluid]") {
  const std::string file = "fluid_damaged_test.field";
  FluidSettings s;
  s.grid = FluidGridSpec{4, 3, 2, 0.4, 0.025, 0.1, 1.0, WallType::no_slip, WallType::free_slip, 0};
  write_fluid_field(file, FluidSolver(s));
  std::string bytes;
  {
    std::ifstream in(file, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  // The layout (fluid_field.hpp): magic (16), nx ny nz (24), lx ly lz time (32), y faces (ny + 1),
  // then u (nx ny nz), v (nx (ny + 1) nz), w, each (i, j, k) with k fastest, all 8-byte values.
  const std::size_t u_at = 16 + 24 + 32 + 8 * 4;
  const auto damaged = [&](std::size_t at, double value) {
    std::string copy = bytes;
    std::memcpy(&copy[at], &value, 8);
    std::ofstream(file, std::ios::binary) << copy;
    FluidSolver solver(s);
    try {
      load_fluid_field(file, solver);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  // u at 0-based (1, 2, 1): ((1 * 3 + 2) * 2 + 1) = 11
  CHECK_THAT(damaged(u_at + 8 * 11, nan),
             Catch::Contains(file) &&
                 Catch::Contains("has a non-finite u = nan at 0-based (i, j, k) = (1, 2, 1)"));
  const std::size_t w_at = u_at + 8 * (24 + 32);  // past u and v
  CHECK_THAT(damaged(w_at, -inf),
             Catch::Contains("non-finite w = -inf at 0-based (i, j, k) = (0, 0, 0)"));
  CHECK_THAT(damaged(16 + 24 + 8, -0.025), Catch::Contains("box length ly = -0.025"));
  CHECK_THAT(damaged(16 + 24 + 24, inf), Catch::Contains("has a non-finite time inf"));
  CHECK_THAT(damaged(16 + 24 + 32 + 8 * 2, nan), Catch::Contains("has y face 2 at nan"));
  CHECK(damaged(0, 0).find("not a barchan fluid field") != std::string::npos);
  std::remove(file.c_str());
}

// The step's linear stability (docs/numerics.md, "Time stepping"): the fastest grid mode, four
// cells long in x (k dx = pi/2), carried by a uniform u = 1 between free-slip walls, is multiplied
// each step by RK3's amplification factor R(i c) at the CFL number c = u dt / dx, whose modulus
// crosses 1 at c = sqrt(3).
TEST_CASE("the fastest grid mode grows per step by RK3's amplification factor at its CFL number",
          "[fluid]") {
  for (const double cfl : {1.0, 1.5, 1.7, 1.8, 2.0}) {
    FluidSettings s = laminar_settings(2, 0, WallType::free_slip);
    s.grid.bottom = WallType::free_slip;
    s.grid.nx = 16;
    s.grid.lx = 16;  // dx = 1
    s.viscosity = 1e-12;
    FluidSolver f(s);
    const auto amplitude = [&] {
      const HostCopy c(f);
      double w = 0;
      for (int i = 1; i <= 16; ++i) w = std::max(w, std::abs(c.h.w(i, 1, 1)));
      return w;
    };
    {
      HostCopy init(f);
      for (int i = 0; i < 18; ++i)
        for (int j = 0; j < 4; ++j)
          for (int k = 0; k < 4; ++k) {
            init.h.u(i, j, k) = 1.0;
            init.h.v(i, j, k) = 0;
            init.h.w(i, j, k) = 1e-6 * std::sin(0.5 * pi * i + 0.3);  // divergence free: w(x)
          }
      f.set_velocity(init.h);
    }
    const double start = amplitude();
    const int steps = 40;
    for (int n = 0; n < steps; ++n) f.step(cfl);  // dt = c dx / u
    const double measured = std::pow(amplitude() / start, 1.0 / steps);
    const double re = 1 - cfl * cfl / 2, im = cfl - cfl * cfl * cfl / 6;
    CAPTURE(cfl, measured);
    CHECK(measured == Approx(std::hypot(re, im)).epsilon(0.005));
    CHECK((measured < 1) == (cfl < std::sqrt(3.0)));
  }
}
