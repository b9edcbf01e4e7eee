// The CFD-DEM coupling: the filter conserves volume and force on stretched, periodic grids and
// keeps a packed bed's volume fraction physical; interpolation is exact for linear fields; every
// fluid step balances momentum; one grain settling in still water follows its drag law; a fixed
// porous bed in laminar flow carries the pressure drop the walls do not. The volume-averaged
// formulation (CFDEM model A): the paper's step where eps = 1, volume-averaged mass conservation
// after every step, the same momentum balance, porous bed and settling grain, and a pressure solve
// that fails loudly.
#include "core/coupling/coupling.hpp"
#include "core/dem/grain_set.hpp"
#include "kernels/coupling/interpolation.hpp"
#include "kernels/coupling/projection.hpp"
#include "kernels/fluid/diagnostics.hpp"
#include "kernels/fluid/projection.hpp"
#include "kernels/fluid/weighted_laplacian.hpp"
#include "tests/coupling/coupling_test_helpers.hpp"
#include "tests/dem/dem_test_helpers.hpp"

#include <catch2/catch.hpp>

#include <array>
#include <cmath>
#include <iomanip>
#include <optional>
#include <random>

using namespace barchan;
using namespace barchan::testing;
using kernels::Vec3;
using kernels::fluid::SubgridModel;
using kernels::fluid::WallType;

namespace {

const double pi = std::acos(-1.0);

double sphere_volume(double r) {
  return 4.0 / 3.0 * pi * r * r * r;
}

// Random grains in [lo, hi) with radii in [r_min, r_max], reproducible from `seed`.
HostGrains scattered_grains(int count, const std::array<double, 3>& lo,
                            const std::array<double, 3>& hi, double r_min, double r_max,
                            unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0, 1);
  HostGrains g;
  for (int n = 0; n < count; ++n) {
    const double r = r_min + (r_max - r_min) * unit(rng);
    g.add({lo[0] + (hi[0] - lo[0]) * unit(rng), std::max(r, lo[1] + (hi[1] - lo[1]) * unit(rng)),
           lo[2] + (hi[2] - lo[2]) * unit(rng)},
          r);
  }
  return g;
}

// Sum over the interior cells of a cell field times the cell volumes.
double cell_integral(const View3D<real>& f, const FluidGrid& grid) {
  const auto h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), f);
  const auto& g = grid.views();
  double sum = 0;
  for (int i = 1; i <= g.nx; ++i)
    for (int j = 1; j <= g.ny; ++j)
      for (int k = 1; k <= g.nz; ++k) sum += h(i, j, k) * g.dx * grid.dy_cell()[j] * g.dz;
  return sum;
}

}  // namespace

TEST_CASE(
    "the filter conserves solid volume and force on a stretched grid, across the periodic "
    "seams and at the wall",
    "[coupling]") {
  const FluidSettings fs = water_box(8, 24, 6, 4e-3, 3e-3, 3e-3, 2.0);
  const FluidGrid grid(fs.grid);
  const auto filter = make_filter_grid(grid, 1.5);
  // Grains everywhere, including straddling x = 0 and z = 0 and touching the bottom wall (the wall
  // cells, about 25 um, are far smaller than the grains).
  HostGrains host = scattered_grains(60, {0, 0, 0}, {4e-3, 2.5e-3, 3e-3}, 75e-6, 125e-6, 7);
  host.add({0.02e-3, 0.1e-3, 2.99e-3}, 0.1e-3);
  host.add({3.99e-3, 0.08e-3, 0.01e-3}, 0.08e-3);
  const kernels::dem::GrainViews grains = make_grain_views(host, 2500);

  double volume = 0;
  for (const double r : host.radius) volume += sphere_volume(r);
  View3D<real> solid = kernels::fluid::make_field("solid", grid.views());
  kernels::coupling::add_solid_fraction(grains, filter, solid);
  CHECK(cell_integral(solid, grid) == Approx(volume).epsilon(1e-12));

  // Forces (N) per grain, spread as force densities: their face integral is their sum.
  kernels::dem::Vec3View force("force", grains.count);
  auto fh = Kokkos::create_mirror_view(force);
  Vec3 total;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> unit(-1, 1);
  for (int p = 0; p < grains.count; ++p) {
    for (int a = 0; a < 3; ++a) fh(p, a) = 1e-6 * unit(rng);
    total = total + Vec3(fh(p, 0), fh(p, 1), fh(p, 2));
  }
  Kokkos::deep_copy(force, fh);
  const kernels::fluid::Velocity source = kernels::fluid::make_velocity("source", grid.views());
  View3D<real> solid_too = kernels::fluid::make_field("solid_too", grid.views());
  kernels::coupling::ProjectionScatters scatters;
  kernels::coupling::add_face_forces(grains, force, 1, filter, source, scatters, {}, 0, {},
                                     solid_too);
  const Vec3 spread = kernels::coupling::face_integral(source, grid.views());
  // The force pass projects the same volume fraction when asked to.
  const auto a = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), solid);
  const auto b = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), solid_too);
  double largest_difference = 0;
  for (std::size_t n = 0; n < a.size(); ++n)
    largest_difference = std::max(largest_difference, std::abs(a.data()[n] - b.data()[n]));
  CHECK(largest_difference < 1e-14);
  CHECK(spread.x == Approx(total.x).epsilon(1e-12));
  CHECK(spread.y == Approx(total.y).epsilon(1e-12));
  CHECK(spread.z == Approx(total.z).epsilon(1e-12));
}

TEST_CASE(
    "a packed bed on the wall keeps a physical volume fraction on wall cells smaller than "
    "its grains",
    "[coupling]") {
  // Simple cubic packing of d = 0.2 mm spheres (solid fraction pi/6 = 0.524) six layers deep, on a
  // grid whose first cells are 15 um tall.
  const double d = 0.2e-3;
  const FluidSettings fs = water_box(10, 40, 10, 2e-3, 4e-3, 2e-3, 2.5);
  const FluidGrid grid(fs.grid);
  REQUIRE(grid.y_face()[1] < 0.1 * d);
  HostGrains host;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 6; ++j)
      for (int k = 0; k < 10; ++k) host.add({(i + 0.5) * d, (j + 0.5) * d, (k + 0.5) * d}, d / 2);
  const kernels::dem::GrainViews grains = make_grain_views(host, 2500);
  View3D<real> solid = kernels::fluid::make_field("solid", grid.views());
  kernels::coupling::add_solid_fraction(grains, make_filter_grid(grid, 1.5), solid);
  const auto h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), solid);
  const double packing = pi / 6;
  double largest = 0;
  for (int j = 1; j <= 40; ++j) {
    for (int i = 1; i <= 10; ++i)
      for (int k = 1; k <= 10; ++k) largest = std::max(largest, h(i, j, k));
    // Inside the bed (below 0.8 mm: the top 0.4 mm are smoothed over the filter width) the
    // plane average is the packing, up to the wall.
    if (grid.y_centre()[j] < 0.8e-3) {
      double mean = 0;
      for (int i = 1; i <= 10; ++i)
        for (int k = 1; k <= 10; ++k) mean += h(i, j, k) / 100;
      CHECK(mean == Approx(packing).epsilon(0.02));
    }
    if (grid.y_centre()[j] > 1.2e-3 + 1.5 * d) CHECK(h(5, j, 5) == 0);
  }
  CHECK(largest <= 1.05 * packing);
}

TEST_CASE("interpolation reproduces linear fields exactly on the staggered stretched grid",
          "[coupling]") {
  const FluidSettings fs = water_box(6, 20, 5, 3e-3, 2e-3, 2.5e-3, 2.0);
  const FluidGrid grid(fs.grid);
  const auto& g = grid.views();
  const auto& yc = grid.y_centre();
  const auto& yf = grid.y_face();
  auto linear = [](double x, double y, double z, double a) { return a + 2 * x - 3 * y + 5 * z; };
  kernels::fluid::Velocity vel = kernels::fluid::make_velocity("vel", g);
  View3D<real> p = kernels::fluid::make_field("p", g);
  auto hu = Kokkos::create_mirror_view(vel.u), hv = Kokkos::create_mirror_view(vel.v),
       hw = Kokkos::create_mirror_view(vel.w), hp = Kokkos::create_mirror_view(p);
  for (int i = 0; i <= g.nx + 1; ++i)
    for (int j = 0; j <= g.ny + 1; ++j)
      for (int k = 0; k <= g.nz + 1; ++k) {
        const double xc = (i - 0.5) * g.dx, zc = (k - 0.5) * g.dz;
        hu(i, j, k) = linear(i * g.dx, yc[j], zc, 1);
        hv(i, j, k) = linear(xc, yf[std::min(j, g.ny)], zc, 2);
        hw(i, j, k) = linear(xc, yc[j], k * g.dz, 3);
        hp(i, j, k) = linear(xc, yc[j], zc, 4);
      }
  Kokkos::deep_copy(vel.u, hu);
  Kokkos::deep_copy(vel.v, hv);
  Kokkos::deep_copy(vel.w, hw);
  Kokkos::deep_copy(p, hp);

  // Points away from the periodic seams (where a linear field cannot be periodic), from below the
  // first cell centre (the ghosts) to the top.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> ux(g.dx, g.lx - g.dx), uy(1e-6, g.ly - 1e-6),
      uz(g.dz, g.lz - g.dz);
  const int n = 200;
  View2D<real> values("values", n, 9);
  View2D<real> points("points", n, 3);
  auto hpts = Kokkos::create_mirror_view(points);
  for (int m = 0; m < n; ++m) {
    hpts(m, 0) = ux(rng);
    hpts(m, 1) = uy(rng);
    hpts(m, 2) = uz(rng);
  }
  Kokkos::deep_copy(points, hpts);
  Kokkos::parallel_for(
      "test::sample", RangePolicy(0, n), KOKKOS_LAMBDA(const int m) {
        const Vec3 x(points(m, 0), points(m, 1), points(m, 2));
        const Vec3 u = kernels::coupling::sample_vector(vel, g, x, true);
        const Vec3 grad = kernels::coupling::sample_gradient(p, g, x);
        const real s = kernels::coupling::sample(p, kernels::coupling::at_centres, g, x, true);
        const real row[9] = {u.x, u.y, u.z, grad.x, grad.y, grad.z, s, 0, 0};
        for (int c = 0; c < 7; ++c) values(m, c) = row[c];
      });
  const auto hval = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), values);
  for (int m = 0; m < n; ++m) {
    const double x = hpts(m, 0), y = hpts(m, 1), z = hpts(m, 2);
    CHECK(hval(m, 0) == Approx(linear(x, y, z, 1)).margin(1e-12));
    CHECK(hval(m, 1) == Approx(linear(x, y, z, 2)).margin(1e-12));
    CHECK(hval(m, 2) == Approx(linear(x, y, z, 3)).margin(1e-12));
    CHECK(hval(m, 6) == Approx(linear(x, y, z, 4)).margin(1e-12));
    CHECK(hval(m, 3) == Approx(2).margin(1e-9));
    CHECK(hval(m, 5) == Approx(5).margin(1e-9));
    // d/dy between the wall faces, whose ghost rows here are linear too.
    CHECK(hval(m, 4) == Approx(-3).margin(1e-9));
  }
}

namespace {

// The terminal velocity of a grain of diameter d under its drag law: F_d(v) = (m - m_f) g.
template <class Drag>
double terminal_velocity(double d, double rho_p, double rho_f, double nu, double g) {
  const double weight = (rho_p - rho_f) * sphere_volume(d / 2) * g;
  double lo = 0, hi = 1;
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (Drag::force(Vec3(mid, 0, 0), d, rho_f, nu, 1).x < weight ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace

TEST_CASE("every coupled step balances momentum between the grains and the fluid", "[coupling]") {
  // A sheared channel over falling grains, every force on, and the DEM reordering its grains at
  // every rebuild, so that the per-grain sums are flushed mid-step as well.
  FluidSettings fs = sheared_channel();
  FluidSolver fluid(fs);
  fluid.set_laminar_perturbed(0.2, 5);
  DemSettings ds = grains_in(fs, 2e-6);
  ds.reorder_every = 1;
  DemEngine dem(ds, testing::lattice_grains({0, 0, 0}, {6e-3, 1.5e-3, 4e-3}, 0.3e-3, 80e-6, 120e-6,
                                            20e-6, 0.01, 9));
  for (const DragLaw law : {DragLaw::di_felice, DragLaw::schiller_naumann}) {
    CouplingSettings cs;
    cs.drag = law;
    // Explicit drag: the fluid gets exactly minus the grains' force.
    Coupling coupling(cs, fluid, dem);
    dem.add_force_contribution(coupling);
    const long long rebuilds = dem.rebuilds();
    for (int step = 0; step < 8; ++step) {
      coupled_step(coupling, fluid, dem, 2e-4, 100);
      if (step == 0) continue;  // the first feed has nothing to give
      const auto& grain = coupling.grain_force();
      const auto& water = coupling.fluid_force();
      const double size = std::hypot(grain[0], grain[1], grain[2]);
      REQUIRE(size > 0);
      for (int a = 0; a < 3; ++a) CHECK(std::abs(grain[a] + water[a]) <= 1e-12 * size);
    }
    CHECK(dem.rebuilds() > rebuilds);
    CHECK(coupling.worst_balance_error() <= 1e-12);
  }
}

namespace {

// The coupling as a contribution that is never fused: its fluid forces through their own kernel.
class OwnKernelCoupling final : public GrainForceContribution {
 public:
  OwnKernelCoupling(Coupling& coupling, DemEngine& dem) : coupling_(coupling), dem_(dem) {
    dem.add_force_contribution(*this);
  }
  ~OwnKernelCoupling() override { dem_.remove_force_contribution(*this); }
  const char* name() const override { return coupling_.name(); }
  void add_forces(const DemForceState& state) override { coupling_.add_forces(state); }
  double speed_limit() const override { return coupling_.speed_limit(); }
  void before_layout_change(const kernels::dem::GrainViews& g, LayoutChange change) override {
    coupling_.before_layout_change(g, change);
  }
  GrainColumns grain_columns() override { return coupling_.grain_columns(); }

 private:
  Coupling& coupling_;
  DemEngine& dem_;
};

}  // namespace

TEST_CASE(
    "the fluid forces applied by the integration kernel step bit for bit as their own kernel "
    "does",
    "[coupling]") {
  // Falling grains in a sheared channel, every force on, reordered at every rebuild; the paper's
  // form with explicit drag, and the volume-averaged one with the implicit drag.
  for (const bool averaged : {false, true}) {
    FluidSettings fs = sheared_channel();
    fs.volume_averaged = averaged;
    fs.implicit_source = averaged;
    CouplingSettings cs;
    cs.volume_averaged = averaged;
    cs.implicit_drag = averaged;
    DemSettings ds = grains_in(fs, 2e-6);
    ds.reorder_every = 1;
    const HostGrains start = testing::lattice_grains({0, 0, 0}, {6e-3, 1.5e-3, 4e-3}, 0.3e-3, 80e-6,
                                                     120e-6, 20e-6, 0.01, 9);
    struct Run {
      HostGrains grains;
      kernels::fluid::HostVelocity velocity;
      std::vector<std::string> contributions;
      bool in_integration;  // the coupling's report: its forces came from the integration kernel
    };
    auto run = [&](bool fused) {
      FluidSolver fluid(fs);
      fluid.set_laminar_perturbed(0.2, 5);
      DemEngine dem(ds, start);
      Coupling coupling(cs, fluid, dem);
      std::optional<OwnKernelCoupling> own;
      if (fused)
        dem.add_force_contribution(coupling);
      else
        own.emplace(coupling, dem);
      for (int step = 0; step < 6; ++step) coupled_step(coupling, fluid, dem, 2e-4, 100);
      return Run{dem.host_grains(), fluid.host_velocity(), dem.force_contribution_names(),
                 coupling.report().at("fluid_forces_in_dem_integration").get<bool>()};
    };
    const Run fused = run(true), own = run(false);
    CHECK(fused.in_integration);
    CHECK_FALSE(own.in_integration);
    CHECK(fused.contributions == own.contributions);
    REQUIRE(fused.grains.size() == own.grains.size());
    std::size_t moved = 0, differ = 0;
    for (std::size_t i = 0; i < own.grains.size(); ++i) {
      if (own.grains.x[i] != start.x[i]) ++moved;
      if (fused.grains.x[i] != own.grains.x[i] || fused.grains.v[i] != own.grains.v[i] ||
          fused.grains.omega[i] != own.grains.omega[i] ||
          fused.grains.force[i] != own.grains.force[i])
        ++differ;
    }
    INFO((averaged ? "volume-averaged" : "paper's form")
         << ": " << differ << " of " << own.grains.size() << " grains differ");
    CHECK(moved == own.grains.size());
    CHECK(differ == 0);
    for (const auto& [a, b] :
         {std::pair{fused.velocity.u, own.velocity.u}, std::pair{fused.velocity.v, own.velocity.v},
          std::pair{fused.velocity.w, own.velocity.w}}) {
      REQUIRE(a.size() == b.size());
      std::size_t nonzero = 0, unequal = 0;
      for (std::size_t n = 0; n < a.size(); ++n) {
        nonzero += a.data()[n] != 0;
        unequal += a.data()[n] != b.data()[n];
      }
      CHECK(nonzero > 0);
      CHECK(unequal == 0);
    }
  }
}

TEST_CASE(
    "one grain settling in still water reaches its drag law's terminal velocity along the "
    "expected approach",
    "[coupling]") {
  const double rho_p = 2500, rho_f = 1000, nu = 1e-6, gravity = 9.81;
  // docs/physics.md section 4.4: Di Felice 13.6 / 21.1 / 29.0 mm/s, Schiller-Naumann 14.6 / 22.9
  // / 31.5.
  struct Case {
    double d, di_felice, schiller_naumann;
  };
  for (const Case c : {Case{0.15e-3, 13.6e-3, 14.6e-3}, Case{0.20e-3, 21.1e-3, 22.9e-3},
                       Case{0.25e-3, 29.0e-3, 31.5e-3}}) {
    for (const DragLaw law : {DragLaw::di_felice, DragLaw::schiller_naumann}) {
      double one_way_speed = 0;
      for (const bool two_way : {false, true}) {
        const bool df = law == DragLaw::di_felice;
        const double expected =
            df ? terminal_velocity<kernels::coupling::DiFeliceDrag>(c.d, rho_p, rho_f, nu, gravity)
               : terminal_velocity<kernels::coupling::SchillerNaumannDrag>(c.d, rho_p, rho_f, nu,
                                                                           gravity);
        CHECK(expected == Approx(df ? c.di_felice : c.schiller_naumann).epsilon(0.01));

        // Cells of 2.5 d across, the filter's default half width of 2 d.
        FluidSettings fs = water_box(10, 16, 10, 25 * c.d, 40 * c.d, 25 * c.d, 0);
        FluidSolver fluid(fs);
        fluid.set_laminar_perturbed(0, 1);
        HostGrains one;
        one.add({12.5 * c.d, 32 * c.d, 12.5 * c.d}, c.d / 2);
        DemEngine dem(grains_in(fs, 2e-6), one);
        CouplingSettings cs;
        cs.drag = law;
        cs.two_way = two_way;
        Coupling coupling(cs, fluid, dem);
        dem.add_force_contribution(coupling);

        // The expected approach: (m + C_vm m_f) dv/dt = (m - m_f) g - F_d(v) (RK4, one-way).
        const double volume = sphere_volume(c.d / 2), m = rho_p * volume, mf = rho_f * volume;
        auto dvdt = [&](double v) {
          const double drag =
              df ? kernels::coupling::DiFeliceDrag::force(Vec3(v, 0, 0), c.d, rho_f, nu, 1).x
                 : kernels::coupling::SchillerNaumannDrag::force(Vec3(v, 0, 0), c.d, rho_f, nu, 1)
                       .x;
          return ((m - mf) * gravity - drag) / (m + 0.5 * mf);
        };
        double v_ode = 0, worst_approach = 0;
        const double dt_fluid = 2e-4;
        double t = 0, speed = 0;
        while (t < 0.04) {
          coupled_step(coupling, fluid, dem, dt_fluid, 100);
          for (int s = 0; s < 20; ++s) {
            const double h = dt_fluid / 20;
            const double k1 = dvdt(v_ode), k2 = dvdt(v_ode + h / 2 * k1),
                         k3 = dvdt(v_ode + h / 2 * k2), k4 = dvdt(v_ode + h * k3);
            v_ode += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
          }
          t += dt_fluid;
          speed = -copy_to_host(dem.grains()).v[0][1];
          worst_approach = std::max(worst_approach, std::abs(speed - v_ode) / expected);
        }
        INFO("d = " << c.d << (df ? " Di Felice" : " Schiller-Naumann")
                    << (two_way ? " two-way" : " one-way") << ": terminal " << speed
                    << " m/s, expected " << expected << ", worst approach error "
                    << worst_approach);
        // One-way the grain sees the still water: its drag law's terminal velocity and approach.
        // Two-way its own reaction drags the water near it down (the self-induced velocity of the
        // point-particle model, docs/physics.md section 6), measured 3 to 6 % fast at these grids;
        // the bound pins that down until the undisturbed-velocity correction exists.
        const double tolerance = two_way ? 0.07 : 0.02;
        CHECK(speed > expected * (1 - 0.02));
        CHECK(speed < expected * (1 + tolerance));
        CHECK(worst_approach < tolerance);
        // The reaction does reach the water: two-way falls measurably faster than one-way.
        if (two_way)
          CHECK(speed > 1.01 * one_way_speed);
        else
          one_way_speed = speed;
      }
    }
  }
}

namespace {

// Fixed grains of diameter d on a simple cubic lattice of nx x ny x nz sites, one at the centre of
// each cube of edge `spacing` from the origin.
HostGrains fixed_cubic_bed(int nx, int ny, int nz, double spacing, double d) {
  HostGrains bed;
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      for (int k = 0; k < nz; ++k)
        bed.add({(i + 0.5) * spacing, (j + 0.5) * spacing, (k + 0.5) * spacing}, d / 2, {}, {}, 0,
                true);
  return bed;
}

}  // namespace

TEST_CASE("a fixed porous bed in laminar flow carries the pressure drop the wall does not",
          "[coupling]") {
  // Four layers of fixed 0.2 mm grains (spacing 0.25 mm) under 1 mm of clear fluid, driven by a
  // mean pressure gradient; a viscous fluid (nu = 1e-4) reaches the steady state in 0.04 s. There,
  // the driving force on the whole box, -dP/dx V, is carried by the drag on the bed plus the shear
  // on the bottom wall. Explicitly at the step the lagged exchange allows (0.5 (1 - c) / rate,
  // about 1.6e-5 s here: the bed damps the fluid at ~2.7e4 1/s, and the virtual mass's share c is
  // 0.13), and with the semi-implicit drag at five times that step.
  // Volume-averaged, the bed's force is its drag plus its pressure-gradient force (the fluid
  // carries the rest of the drive itself), and the fluid touches the wall on its fraction eps
  // there; the viscous force V div tau on the grains is off, because model A's fluid keeps its own
  // div(eps tau) and the pair does not conserve momentum (docs/physics.md section 4.3).
  const double d = 0.2e-3, spacing = 0.25e-3;
  for (const bool averaged : {false, true})
    for (const bool implicit : {false, true}) {
      FluidSettings fs = water_box(8, 32, 8, 2e-3, 2e-3, 2e-3, 1.0);
      fs.viscosity = 1e-4;
      fs.forcing = FluidForcing::pressure_gradient;
      fs.pressure_gradient = 1000;  // Pa/m
      fs.implicit_source = implicit;
      fs.volume_averaged = averaged;
      FluidSolver fluid(fs);
      fluid.set_laminar_perturbed(0, 1);
      const HostGrains bed = fixed_cubic_bed(8, 4, 8, spacing, d);
      DemSettings ds = grains_in(fs, 1e-5);
      ds.allow_large_dt = true;  // the grains never move
      DemEngine dem(ds, bed);
      CouplingSettings cs;
      cs.implicit_drag = implicit;
      cs.volume_averaged = averaged;
      cs.viscous_force = !averaged;
      Coupling coupling(cs, fluid, dem);
      dem.add_force_contribution(coupling);
      double t = 0, largest_dt = 0;
      while (t < 0.04) {
        const double dt = std::min(1e-4, coupling.stable_dt());
        largest_dt = std::max(largest_dt, dt);
        coupled_step(coupling, fluid, dem, dt, 1);
        t += dt;
      }
      coupling.feed_fluid();
      INFO("largest step " << largest_dt << " s");
      // Volume-averaged the bed damps u at that rate over eps (0.73 at the grains), and c is 0.18.
      CHECK(largest_dt == Approx(implicit   ? 1e-4
                                 : averaged ? 1.1e-5
                                            : 1.6e-5)
                              .epsilon(implicit ? 1e-12 : 0.3));

      const double volume = fs.grid.lx * fs.grid.ly * fs.grid.lz, area = fs.grid.lx * fs.grid.lz;
      const double driving = fs.pressure_gradient * volume;
      // The lattice is as periodic as the cells: eps is uniform in x and z.
      const double wall_fraction = averaged
                                       ? Kokkos::create_mirror_view_and_copy(
                                             Kokkos::HostSpace(), fluid.fluid_fraction())(1, 1, 1)
                                       : 1.0;
      const double wall =
          wall_fraction * fs.density * std::pow(fluid.friction_velocity(), 2) * area;
      const double bed_drag = coupling.grain_force()[0] + coupling.grain_unexchanged_force()[0];
      INFO((averaged ? "volume-averaged " : "paper ")
           << (implicit ? "implicit" : "explicit") << ": driving " << driving << " N, bed "
           << bed_drag << " N (drag " << coupling.grain_force()[0] << " N), wall " << wall
           << " N, eps at the wall " << wall_fraction);
      CHECK(bed_drag > 0.8 * driving);
      CHECK(bed_drag + wall == Approx(driving).epsilon(0.005));
      if (averaged) CHECK(wall_fraction < 0.8);  // the bed does reach the wall
      // At the steady state the implicit part has nothing left to add.
      INFO("implicit part " << coupling.implicit_drag_force()[0] << " N");
      CHECK(std::abs(coupling.implicit_drag_force()[0]) < 1e-4 * driving);
    }
}

namespace {

// The growth per step of a uniform flow through a bed that holds its grains, with the explicit
// exchange: the fluid gets -a u^n from the drag (a = dt x its drag rate) and -c (u^n - u^{n-1})
// from the virtual mass, so z^2 + (a + c - 1) z - c = 0; the root of larger modulus
// (docs/numerics.md, "Stability and the implicit drag").
double exchange_growth(double a, double c) {
  const double b = a + c - 1, root = std::sqrt(b * b + 4 * c);
  const double plus = (-b + root) / 2, minus = (-b - root) / 2;
  return std::abs(plus) > std::abs(minus) ? plus : minus;
}

}  // namespace

TEST_CASE("the explicit exchange damps a flow through a fixed bed as its linear theory says",
          "[coupling]") {
  // A simple cubic lattice of fixed 0.2 mm grains, one per 0.25 mm cell, filling a box between
  // free-slip walls, and a uniform u = 1e-12 m/s (Stokes drag: linear): each step multiplies u by
  // the theory's root at the step's a and the virtual mass's share c = C_vm phi (over eps
  // volume-averaged: 0.13 and 0.18 here). drag_number caps a at drag_number (1 - c), so the
  // exchange is stable below drag_number 2 whatever c is. Without the (1 - c) the dense beds of
  // the volume-averaged form would break at drag_number 0.5 (stability.py maps one).
  const double d = 0.2e-3, spacing = 0.25e-3;
  for (const bool averaged : {false, true})
    for (const double number : {0.5, 1.9, 2.1}) {
      FluidSettings fs = water_box(8, 8, 8, 2e-3, 2e-3, 2e-3, 0.0);
      fs.grid.bottom = WallType::free_slip;
      fs.volume_averaged = averaged;
      FluidSolver fluid(fs);
      kernels::fluid::HostVelocity start = fluid.host_velocity();
      Kokkos::deep_copy(start.u, 1e-12);
      Kokkos::deep_copy(start.v, 0.0);
      Kokkos::deep_copy(start.w, 0.0);
      fluid.set_velocity(start);
      const HostGrains bed = fixed_cubic_bed(8, 8, 8, spacing, d);
      DemSettings ds = grains_in(fs, 1e-5);
      ds.gravity = {0, 0, 0};
      ds.allow_large_dt = true;  // the grains never move
      DemEngine dem(ds, bed);
      CouplingSettings cs;
      cs.volume_averaged = averaged;
      cs.drag_number = number;
      Coupling coupling(cs, fluid, dem);
      dem.add_force_contribution(coupling);
      std::vector<double> u;
      double dt = 1e-3;
      for (int step = 0; step < 20; ++step) {
        if (step > 0) dt = coupling.stable_dt();
        coupled_step(coupling, fluid, dem, dt, 1);
        u.push_back(fluid.bulk_velocity());
      }
      const double c = coupling.added_mass_ratio();
      const double a = dt * coupling.fluid_drag_rate();
      CHECK(a == Approx(number * (1 - c)).epsilon(1e-12));
      CHECK(c == Approx(0.5 * (1 - coupling.smallest_voidage()) /
                        (averaged ? coupling.smallest_voidage() : 1.0))
                     .epsilon(1e-12));
      const double growth = u[19] / u[18];
      INFO((averaged ? "volume-averaged" : "paper") << ", drag number " << number << ": a = " << a
                                                    << ", c = " << c << ", growth " << growth);
      CHECK(growth == Approx(exchange_growth(a, c)).epsilon(0.01));
      CHECK((std::abs(growth) < 1) == (number < 2));
    }
}

namespace {

// The fluid force on one fixed grain of radius r near the middle of a 4 mm box of water driven by
// the mean pressure gradient rho_f g_drive, from the laminar start of fs, after `steps` coupled
// steps of dt: one-way, no gravity, no buoyancy, cs's other switches.
std::array<double, 3> fixed_grain_force(FluidSettings fs, CouplingSettings cs, double g_drive,
                                        double r, int steps, double dt) {
  fs.forcing = FluidForcing::pressure_gradient;
  fs.pressure_gradient = fs.density * g_drive;
  fs.momentum_source = false;
  FluidSolver fluid(fs);
  fluid.set_laminar_perturbed(0, 1);
  HostGrains one;
  one.add({2.1e-3, 2.05e-3, 1.9e-3}, r, {}, {}, 0, true);
  DemSettings ds = grains_in(fs, 1e-6);
  ds.gravity = {0, 0, 0};
  DemEngine dem(ds, one);
  cs.two_way = false;
  cs.buoyancy = false;
  Coupling coupling(cs, fluid, dem);
  dem.add_force_contribution(coupling);
  for (int step = 0; step < steps; ++step) coupled_step(coupling, fluid, dem, dt, 1);
  return copy_to_host(dem.grains()).force[0];
}

}  // namespace

TEST_CASE(
    "in steady Poiseuille flow the pressure-gradient and viscous forces are -V grad P and "
    "V div tau, and cancel",
    "[coupling]") {
  // Laminar flow under a free surface driven by G = -dP/dx / rho_f, on a uniform grid where the
  // discrete Laplacian of the parabola is exact: nu d2u/dy2 = -G in the interior. A fixed grain at
  // mid-height feels +V rho_f G from the pressure gradient and -V rho_f G from the viscous stress;
  // the fluid does not accelerate, so the virtual mass adds nothing (two steps give Du/Dt).
  // Differences between runs with a force on and off remove the drag, which all share.
  const double g_drive = 0.5, nu = 1e-6, rho = 1000, r = 0.1e-3;
  FluidSettings fs = water_box(8, 32, 8, 4e-3, 4e-3, 4e-3, 0);
  fs.bulk_velocity = g_drive * 4e-3 * 4e-3 / (3 * nu);  // the laminar profile's mean
  auto fluid_force = [&](bool pressure, bool viscous, bool virtual_mass) {
    CouplingSettings cs;
    cs.pressure_force = pressure;
    cs.viscous_force = viscous;
    cs.virtual_mass = virtual_mass;
    return fixed_grain_force(fs, cs, g_drive, r, 2, 1e-5);
  };
  const double expected = sphere_volume(r) * rho * g_drive;
  const auto none = fluid_force(false, false, false);
  const auto p = fluid_force(true, false, false);
  const auto tau = fluid_force(false, true, false);
  const auto both = fluid_force(true, true, false);
  const auto all = fluid_force(true, true, true);
  CHECK(p[0] - none[0] == Approx(expected).epsilon(1e-9));
  CHECK(tau[0] - none[0] == Approx(-expected).epsilon(1e-6));
  CHECK(std::abs(both[0] - none[0]) < 1e-6 * expected);
  CHECK(std::abs(all[0] - both[0]) < 1e-6 * expected);
  for (int a = 1; a < 3; ++a) CHECK(std::abs(both[a] - none[a]) < 1e-9 * expected);
}

TEST_CASE("in a uniformly accelerating fluid a fixed grain feels the virtual mass C_vm rho_f V a",
          "[coupling]") {
  // Free-slip top and bottom: the mean pressure gradient G accelerates the fluid at rest
  // uniformly, u = G t, so Du/Dt = G everywhere. Differences with the virtual mass on and off give
  // its fluid-acceleration part (the grain is fixed, so its own dv/dt is 0).
  const double g_drive = 0.5, rho = 1000, r = 0.1e-3, c_vm = 0.5;
  FluidSettings fs = water_box(8, 16, 8, 4e-3, 4e-3, 4e-3, 0);
  fs.grid.bottom = WallType::free_slip;
  fs.bulk_velocity = 0;  // from rest: u = G t, uniform (no shear to diffuse)
  auto fluid_force = [&](bool virtual_mass) {
    CouplingSettings cs;
    cs.virtual_mass = virtual_mass;
    cs.added_mass_coefficient = c_vm;
    return fixed_grain_force(fs, cs, g_drive, r, 3, 1e-4)[0];
  };
  const double difference = fluid_force(true) - fluid_force(false);
  INFO(std::setprecision(12) << "difference " << difference << " expected "
                             << c_vm * rho * sphere_volume(r) * g_drive);
  CHECK(difference == Approx(c_vm * rho * sphere_volume(r) * g_drive).epsilon(1e-6));
}

namespace {

// The largest |a - b| over the interior of two host copies of a face field, and the largest |a|.
template <class HostField>
std::array<double, 2> largest_difference(const HostField& a, const HostField& b,
                                         const FluidGrid& grid) {
  const auto& g = grid.views();
  double diff = 0, size = 0;
  for (int i = 1; i <= g.nx; ++i)
    for (int j = 1; j <= g.ny; ++j)
      for (int k = 1; k <= g.nz; ++k) {
        diff = std::max(diff, std::abs(a(i, j, k) - b(i, j, k)));
        size = std::max(size, std::abs(a(i, j, k)));
      }
  return {diff, size};
}

// The largest |f| over the interior cells of a cell field.
double largest_magnitude(const View3D<real>& f, const FluidGrid& grid) {
  const auto h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), f);
  const auto& g = grid.views();
  double most = 0;
  for (int i = 1; i <= g.nx; ++i)
    for (int j = 1; j <= g.ny; ++j)
      for (int k = 1; k <= g.nz; ++k) most = std::max(most, std::abs(h(i, j, k)));
  return most;
}

// The same smooth, non-trivial momentum source in a solver's source field (m/s^2).
void fill_source(const FluidSolver& fluid, double amplitude, int step) {
  const auto& g = fluid.grid().views();
  for (const View3D<real>* f : {&fluid.source().u, &fluid.source().v, &fluid.source().w}) {
    auto h = Kokkos::create_mirror_view(*f);
    Kokkos::deep_copy(h, 0.0);
    for (int i = 1; i <= g.nx; ++i)
      for (int j = 1; j < g.ny; ++j)
        for (int k = 1; k <= g.nz; ++k)
          h(i, j, k) =
              amplitude * std::sin(0.7 * i + 1.3 * j + 0.4 * k + step + (f == &fluid.source().v));
    Kokkos::deep_copy(*f, h);
  }
}

}  // namespace

TEST_CASE("volume-averaged: with eps = 1 everywhere the fluid step is the paper's to round-off",
          "[coupling]") {
  // A sheared, perturbed channel with every term of the step on: WALE, flow-rate forcing, a
  // momentum source, explicit and implicit wall-normal diffusion.
  for (const bool implicit_diffusion : {false, true}) {
    FluidSettings fs = sheared_channel();
    fs.implicit_diffusion = implicit_diffusion;
    FluidSolver paper(fs);
    fs.volume_averaged = true;
    FluidSolver averaged(fs);
    averaged.set_solid_fraction(kernels::fluid::make_field("no_grains", averaged.grid().views()));
    for (FluidSolver* f : {&paper, &averaged}) f->set_laminar_perturbed(0.2, 5);
    for (int step = 0; step < 5; ++step)
      for (FluidSolver* f : {&paper, &averaged}) {
        fill_source(*f, 0.5, step);
        f->step(1e-3);
      }
    const auto a = paper.host_velocity(), b = averaged.host_velocity();
    for (const auto& [x, y] : {std::pair{a.u, b.u}, std::pair{a.v, b.v}, std::pair{a.w, b.w}}) {
      const auto [diff, size] = largest_difference(x, y, paper.grid());
      INFO("largest difference " << diff << " m/s of " << size);
      CHECK(size > 0);
      CHECK(diff <= 1e-13 * 0.05);
    }
    // The pressure up to its constant (the weighted solve returns the zero-mean one).
    auto zero_mean_pressure = [](const FluidSolver& f) {
      View3D<real> p("pressure", f.pressure().layout());
      Kokkos::deep_copy(p, f.pressure());
      kernels::fluid::add_constant(p, -kernels::fluid::volume_mean(p, f.grid().views()),
                                   f.grid().views());
      return Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p);
    };
    const auto [diff, size] =
        largest_difference(zero_mean_pressure(paper), zero_mean_pressure(averaged), paper.grid());
    INFO("pressure: largest difference " << diff << " of " << size);
    CHECK(diff <= 1e-12 * size);
    // The forcing's shift is U_b minus a bulk velocity within 1e-4 of it: the bulk's round-off
    // (1e-16 relative) is 1e-12 of the gradient.
    INFO("mean pressure gradients " << std::setprecision(17) << paper.mean_pressure_gradient()
                                    << ", " << averaged.mean_pressure_gradient());
    CHECK(averaged.mean_pressure_gradient() ==
          Approx(paper.mean_pressure_gradient()).epsilon(1e-10));
    // The FFT preconditioner is exact for a uniform coefficient.
    CHECK(averaged.pressure_solves().solves == 1 + 5 * 3);  // the initial projection, 3 per step
    CHECK(averaged.pressure_solves().most_iterations == 1);
  }
}

TEST_CASE(
    "volume-averaged: every coupled step conserves the fluid's volume and balances the "
    "grains' drag and virtual mass",
    "[coupling]") {
  // Falling grains in a sheared channel, every force on, the DEM reordering its grains at every
  // rebuild: after every step div(eps u) + d eps/dt vanishes to the pressure solve's tolerance
  // while div u alone does not, and the fluid receives exactly minus the grains' drag and virtual
  // mass (their pressure-gradient and viscous forces are the fluid's own -eps grad p and
  // div(eps tau)).
  FluidSettings fs = sheared_channel();
  fs.volume_averaged = true;
  for (const bool implicit : {false, true}) {
    fs.implicit_source = implicit;
    FluidSolver fluid(fs);
    fluid.set_laminar_perturbed(0.2, 5);
    DemSettings ds = grains_in(fs, 2e-6);
    ds.reorder_every = 1;
    DemEngine dem(ds, testing::lattice_grains({0, 0, 0}, {6e-3, 1.5e-3, 4e-3}, 0.3e-3, 80e-6,
                                              120e-6, 20e-6, 0.01, 9));
    CouplingSettings cs;
    cs.volume_averaged = true;
    cs.implicit_drag = implicit;
    Coupling coupling(cs, fluid, dem);
    dem.add_force_contribution(coupling);
    const long long rebuilds = dem.rebuilds();
    const double dt = 2e-4;
    for (int step = 0; step < 8; ++step) {
      coupled_step(coupling, fluid, dem, dt, 100);
      const auto& g = fluid.grid().views();
      const double rate = largest_magnitude(fluid.fluid_fraction_rate(), fluid.grid());
      const double continuity = fluid.max_divergence_now();
      const double plain = kernels::fluid::max_abs_divergence(fluid.velocity(), g);
      INFO("step " << step << ": max|d eps/dt| " << rate << " 1/s, max|div(eps u) + d eps/dt| "
                   << continuity << " 1/s, max|div u| " << plain << " 1/s, superficial bulk "
                   << std::setprecision(15) << fluid.bulk_velocity() << " m/s");
      // The flow-rate forcing holds the superficial bulk velocity; the projection after the shift
      // moves it by -c mean(eps dphi/dx), which the next substep's shift takes back.
      CHECK(std::abs(fluid.bulk_velocity() - fs.bulk_velocity) <= 1e-6 * fs.bulk_velocity);
      CHECK(continuity <= fs.pressure_tolerance * std::max(rate, plain));
      if (step > 0) {
        CHECK(rate > 0);  // the grains move
        CHECK(plain > 1e3 * continuity);
        const auto& grain = coupling.grain_force();
        const auto& water = coupling.fluid_force();
        const double size = std::hypot(grain[0], grain[1], grain[2]);
        REQUIRE(size > 0);
        for (int a = 0; a < 3; ++a) CHECK(std::abs(grain[a] + water[a]) <= 1e-12 * size);
        // The pressure and viscous forces are there, and not exchanged.
        const auto& other = coupling.grain_unexchanged_force();
        CHECK(std::hypot(other[0], other[1], other[2]) > 1e-3 * size);
      }
    }
    CHECK(dem.rebuilds() > rebuilds);
    CHECK(coupling.worst_balance_error() <= 1e-12);
    const PressureSolveStatistics& p = fluid.pressure_solves();
    INFO("pressure solves " << p.solves << ", mean iterations "
                            << static_cast<double>(p.iterations) / p.solves << ", most "
                            << p.most_iterations << ", worst residual " << p.worst_residual);
    CHECK(p.solves == 8 * 3 + 1);  // three substeps per step, and the initial projection
    CHECK(p.most_iterations > 1);  // eps varies
    CHECK(p.most_iterations < 50);
    CHECK(p.worst_residual <= fs.pressure_tolerance);
  }
}

TEST_CASE(
    "volume-averaged: a pressure solve that does not converge, or a cell with no fluid, "
    "stops the run with an error naming the step",
    "[coupling]") {
  FluidSettings fs = water_box(12, 16, 8, 6e-3, 4e-3, 4e-3, 1.5);
  fs.volume_averaged = true;
  fs.pressure_max_iterations = 2;
  FluidSolver fluid(fs);
  fluid.set_laminar_perturbed(0, 1);
  DemEngine dem(grains_in(fs, 2e-6),
                testing::lattice_grains({0, 0, 0}, {6e-3, 1.5e-3, 4e-3}, 0.3e-3, 80e-6, 120e-6,
                                        20e-6, 0.01, 9));
  CouplingSettings cs;
  cs.volume_averaged = true;
  Coupling coupling(cs, fluid, dem);
  dem.add_force_contribution(coupling);
  coupled_step(coupling, fluid, dem, 2e-4, 100);  // the grains start to move
  coupling.feed_fluid();
  CHECK_THROWS_WITH(fluid.step(2e-4), Catch::Contains("weighted pressure solve") &&
                                          Catch::Contains("fluid step 2") &&
                                          Catch::Contains("coupling.pressure_max_iterations"));

  const View3D<real> packed = kernels::fluid::make_field("solid", fluid.grid().views());
  Kokkos::deep_copy(Kokkos::subview(packed, 3, 2, 4), 1.0);
  CHECK_THROWS_WITH(fluid.set_solid_fraction(packed), Catch::Contains("solid fraction reaches 1") &&
                                                          Catch::Contains("filter_half_width"));
}

TEST_CASE("volume-averaged: one grain settling in still water reaches its terminal velocity",
          "[coupling]") {
  // Di Felice, d = 0.2 mm (21.1 mm/s), as the paper formulation's test: one-way within 2 % (the
  // fluid does not see the grain, as in the paper formulation); two-way within the same 7 %, and
  // faster than one-way (the reaction reaches the water).
  const double d = 0.2e-3, rho_p = 2500, rho_f = 1000, nu = 1e-6, gravity = 9.81;
  const double expected =
      terminal_velocity<kernels::coupling::DiFeliceDrag>(d, rho_p, rho_f, nu, gravity);
  double one_way_speed = 0;
  for (const bool two_way : {false, true}) {
    FluidSettings fs = water_box(10, 16, 10, 25 * d, 40 * d, 25 * d, 0);
    fs.momentum_source = two_way;
    fs.volume_averaged = two_way;
    FluidSolver fluid(fs);
    fluid.set_laminar_perturbed(0, 1);
    HostGrains one;
    one.add({12.5 * d, 32 * d, 12.5 * d}, d / 2);
    DemEngine dem(grains_in(fs, 2e-6), one);
    CouplingSettings cs;
    cs.two_way = two_way;
    cs.volume_averaged = true;
    Coupling coupling(cs, fluid, dem);
    dem.add_force_contribution(coupling);
    double t = 0, speed = 0;
    while (t < 0.04) {
      coupled_step(coupling, fluid, dem, 2e-4, 100);
      t += 2e-4;
    }
    speed = -copy_to_host(dem.grains()).v[0][1];
    INFO((two_way ? "two-way" : "one-way")
         << ": terminal " << speed << " m/s, expected " << expected);
    CHECK(speed > expected * (1 - 0.02));
    CHECK(speed < expected * (1 + (two_way ? 0.07 : 0.02)));
    if (two_way)
      CHECK(speed > 1.01 * one_way_speed);
    else
      one_way_speed = speed;
  }
}

TEST_CASE(
    "the drag at a fixed voidage of 0.5 and 0.7 is Di Felice's, on its own and in the "
    "substep kernel",
    "[coupling]") {
  // docs/physics.md section 4.1, written out here independently of drag_laws.hpp.
  const auto di_felice = [](double slip, double d, double rho, double nu, double eps) {
    const double re = eps * d * slip / nu;
    const double cd = std::pow(0.63 + 4.8 / std::sqrt(re), 2);
    const double chi = 3.7 - 0.65 * std::exp(-std::pow(1.5 - std::log10(re), 2) / 2);
    return 0.125 * cd * rho * M_PI * d * d * std::pow(eps, 2 - chi) * slip * slip;
  };
  const double d = 0.2e-3, rho = 1000, nu = 1e-6;
  for (const double eps : {0.5, 0.7})
    for (const double slip : {1e-3, 0.03, 0.2, 2.0}) {  // Re from 0.1 to 280: chi from 3.05 to 3.7
      INFO("eps " << eps << ", slip " << slip << " m/s");
      const double expected = di_felice(slip, d, rho, nu, eps);
      const Vec3 direct = kernels::coupling::DiFeliceDrag::force(Vec3(slip, 0, 0), d, rho, nu, eps);
      CHECK(direct.x == Approx(expected).epsilon(1e-12));
      // The substep kernel: the speed-independent parts sampled at this slip, then the force.
      HostGrains host;
      host.add({0, 0, 0}, 0.5 * d);
      const kernels::dem::GrainViews g = make_grain_views(host, 2500);
      Kokkos::deep_copy(g.force, 0.0);
      kernels::coupling::GrainFluidState state;
      state.u_fluid = kernels::dem::Vec3View("u_fluid", 1);
      state.fixed = kernels::dem::Vec3View("fixed", 1);
      state.exchanged = kernels::dem::Vec3View("exchanged", 1);
      state.voidage = kernels::dem::RealView("voidage", 1);
      state.drag_root = kernels::dem::RealView("drag_root", 1);
      state.drag_scale = kernels::dem::RealView("drag_scale", 1);
      Kokkos::deep_copy(Kokkos::subview(state.u_fluid, 0, 0), slip);
      Kokkos::deep_copy(state.voidage, eps);
      using kernels::coupling::DiFeliceDrag;
      Kokkos::deep_copy(state.drag_root, DiFeliceDrag::viscous_root(d, nu, eps));
      Kokkos::deep_copy(
          state.drag_scale,
          DiFeliceDrag::scale(d, rho, DiFeliceDrag::voidage_factor(eps, eps * d * slip / nu)));
      kernels::coupling::FluidForceParameters fp;
      fp.density = rho;
      fp.viscosity = nu;
      kernels::coupling::add_fluid_forces<
          kernels::coupling::FluidForceOnGrain<DiFeliceDrag, true, false, false, false>>(g, state,
                                                                                         fp);
      const HostGrains out = copy_to_host(g);
      CHECK(out.force[0][0] == Approx(expected).epsilon(1e-12));
    }
}

TEST_CASE("a grain leaving through an open outlet gives the fluid its reaction up to its departure",
          "[coupling]") {
  // Grain A crosses x = lx half-way through the first fluid step's 10 DEM steps; grain B, fixed
  // far from it, stays. A and B never interact within the step, and the fluid is the same for
  // all three runs until the second feed, which reports the grains' mean force over the first
  // step: with A leaving (open), with A staying (periodic), and without A. A's share when it
  // leaves is its force over the steps before its departure: about half of its whole step's.
  const FluidSettings fs = sheared_channel();
  const double r = 0.1e-3, dt = 2e-6;
  const auto second_feed_force = [&](bool open, bool with_a) {
    DemSettings ds = grains_in(fs, dt);
    ds.gravity = {0, 0, 0};
    if (open) ds.boundary[0] = GrainBoundary::open;
    HostGrains g;
    g.add({0.5 * fs.grid.lx, 2e-3, 0.5 * fs.grid.lz}, r, {}, {}, 0, /*is_fixed=*/true);
    if (with_a) g.add({fs.grid.lx - 0.9e-6, 2e-3, 0.25 * fs.grid.lz}, r, {0.1, 0, 0});
    FluidSolver fluid(fs);
    fluid.set_laminar_perturbed(0.2, 5);
    DemEngine dem(ds, g);
    Coupling coupling(CouplingSettings(), fluid, dem);
    dem.add_force_contribution(coupling);
    coupled_step(coupling, fluid, dem, 10 * dt, 10);
    CHECK(dem.removed_grains() == (open && with_a ? 1 : 0));
    coupling.feed_fluid();
    return coupling.grain_force();
  };
  const auto b_alone = second_feed_force(true, false);
  const auto a_leaving = second_feed_force(true, true);
  const auto a_staying = second_feed_force(false, true);
  double leaving = 0, staying = 0;
  for (int a = 0; a < 3; ++a) {
    leaving += std::pow(a_leaving[a] - b_alone[a], 2);
    staying += std::pow(a_staying[a] - b_alone[a], 2);
  }
  REQUIRE(staying > 0);
  const double share = std::sqrt(leaving / staying);
  INFO("the leaving grain's share of its whole step's force: " << share);
  CHECK(share > 0.4);
  CHECK(share < 0.6);
}
