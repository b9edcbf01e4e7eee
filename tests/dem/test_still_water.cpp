// Grains settling in water at rest (grains.still_water): a single grain reaches the terminal
// velocity docs/physics.md section 4.4 gives for each drag law, and the drag laws stay finite at
// rest.
#include <catch2/catch.hpp>

#include "kernels/coupling/drag_laws.hpp"
#include "tests/dem/dem_test_helpers.hpp"

#include <cmath>

using namespace barchan;
using namespace barchan::testing;

namespace {

// Drops one grain of diameter d from rest in a tall box of still water and returns its speed after
// 0.2 s (over 20 particle response times rho_p d^2 / (18 mu) for d <= 0.25 mm: terminal).
double settling_speed(double d, StillWaterDrag law) {
  DemSettings s = isolated_settings(0.1, 0.6);
  s.gravity = {0, -9.81, 0};
  s.box_lo = {-1e-3, -10e-3, -1e-3};
  s.box_hi = {1e-3, 1e-3, 1e-3};
  s.still_water = law;
  s.dt = 0.2 * rayleigh_time(0.5 * d, s.material);
  HostGrains g;
  g.add({0, 0, 0}, 0.5 * d);
  DemEngine engine(s, g);
  const int steps = static_cast<int>(0.2 / s.dt);
  for (int k = 0; k < steps; ++k) engine.step();
  const HostGrains after = engine.host_grains();
  CHECK(after.x[0][1] > s.box_lo[1] + d);  // still falling freely, far from the floor
  CHECK(std::abs(after.v[0][0]) < 1e-12);
  return -after.v[0][1];
}

}  // namespace

TEST_CASE("a grain in still water falls at the terminal velocity of its drag law", "[dem]") {
  // docs/physics.md section 4.4 (rho_p = 2500, rho_f = 1000 kg/m^3, nu = 1e-6 m^2/s, g = 9.81
  // m/s^2), given to three figures: 1 % covers their rounding.
  const double diameters[] = {0.15e-3, 0.20e-3, 0.25e-3};
  const double di_felice[] = {13.6e-3, 21.1e-3, 29.0e-3};
  const double schiller_naumann[] = {14.6e-3, 22.9e-3, 31.5e-3};
  for (int k = 0; k < 3; ++k) {
    CAPTURE(diameters[k]);
    CHECK(settling_speed(diameters[k], StillWaterDrag::di_felice) ==
          Approx(di_felice[k]).epsilon(0.01));
    CHECK(settling_speed(diameters[k], StillWaterDrag::schiller_naumann) ==
          Approx(schiller_naumann[k]).epsilon(0.01));
  }
}

TEST_CASE("the drag laws vanish at zero slip and oppose it otherwise", "[dem]") {
  using kernels::Vec3;
  using namespace kernels::coupling;
  const Vec3 zero = DiFeliceDrag::force(Vec3(), 2e-4, 1000, 1e-6, 1);
  CHECK(zero.x == 0);
  CHECK(zero.y == 0);
  CHECK(SchillerNaumannDrag::force(Vec3(), 2e-4, 1000, 1e-6, 1).y == 0);
  // Stokes limit: both tend to 3 pi mu d u as Re -> 0 (Di Felice's Cd -> 23.04/Re, 4 % above).
  const double u = 1e-6, d = 2e-4, stokes = 3 * M_PI * 1e-3 * d * u;
  CHECK(SchillerNaumannDrag::force(Vec3(0, u, 0), d, 1000, 1e-6, 1).y ==
        Approx(stokes).epsilon(1e-3));
  CHECK(DiFeliceDrag::force(Vec3(0, u, 0), d, 1000, 1e-6, 1).y ==
        Approx(stokes * 23.04 / 24).epsilon(1e-2));
  // A denser suspension (eps < 1) drags more at the same slip (eps^(2 - chi) > 1 for chi > 2).
  CHECK(DiFeliceDrag::force(Vec3(0.01, 0, 0), d, 1000, 1e-6, 0.6).x >
        DiFeliceDrag::force(Vec3(0.01, 0, 0), d, 1000, 1e-6, 1).x);
}
