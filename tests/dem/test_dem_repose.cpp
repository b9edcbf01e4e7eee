// The angle of repose of the paper's grains (mu = 0.6): a column of grains settles behind a gate on
// a rough base of fixed grains, the gate is removed and the column slumps into a heap whose flank
// slope is measured once every grain is at rest (a quasi-2D dam break, periodic across a 1.6 mm
// span). A wide physical band is asserted and the measured angle is printed.
#include <catch2/catch.hpp>

#include "core/dem/grain_insertion.hpp"
#include "kernels/dem/integrate.hpp"
#include "tests/dem/dem_test_helpers.hpp"

#include <cmath>
#include <map>

using namespace barchan;
using namespace barchan::testing;

namespace {

const DiameterDistribution paper{0.2e-3, 0.025e-3, 0.15e-3, 0.25e-3};  // docs/physics.md section 1

// Flank angle [degrees] of the heap of free grains: the surface height (highest grain top) in
// 0.25 mm bins along x, fitted by least squares between 20 % and 80 % of the heap height,
// downstream of its highest bin.
double flank_angle(const HostGrains& g) {
  const double bin = 0.25e-3;
  std::map<int, double> surface;
  for (std::size_t i = 0; i < g.size(); ++i) {
    if (g.fixed[i]) continue;
    const int b = static_cast<int>(std::floor(g.x[i][0] / bin));
    surface[b] = std::max(surface[b], g.x[i][1] + g.radius[i]);
  }
  int peak = 0;
  double height = 0;
  for (const auto& [b, h] : surface)
    if (h > height) height = h, peak = b;
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int n = 0;
  for (const auto& [b, h] : surface) {
    if (b <= peak || h < 0.2 * height || h > 0.8 * height) continue;
    const double x = (b + 0.5) * bin;
    sx += x, sy += h, sxx += x * x, sxy += x * h, ++n;
  }
  REQUIRE(n >= 6);
  const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  return std::atan(-slope) * 180 / M_PI;
}

double repose_angle(kernels::dem::RollingResistance rolling, double rolling_friction) {
  DemSettings s;
  s.restitution = 0.1;
  s.friction = 0.6;
  s.rolling = rolling;
  s.rolling_friction = rolling_friction;
  s.box_lo = {0, 0, 0};
  s.box_hi = {10e-3, 8e-3, 1.6e-3};
  s.boundary = {GrainBoundary::wall, GrainBoundary::wall, GrainBoundary::periodic};
  s.top_wall = false;
  s.dt = 0.2 * rayleigh_time(0.5 * paper.min, s.material);

  // A rough base (fixed grains, 22 per mm of length) under the column ...
  const auto rough_base = [&](HostGrains& g, double x_lo, double x_hi, std::uint64_t seed) {
    InsertionRequest base{std::lround(22e3 * (x_hi - x_lo)), paper, {}, {0, 0, 0}, 0, seed};
    base.region.lo = {x_lo, 0, 0};
    base.region.hi = {x_hi, 0.35e-3, 1.6e-3};
    base.fixed = true;
    insert_grains(g, base);
  };
  HostGrains grains;
  rough_base(grains, 0, 3e-3, 1);
  InsertionRequest column{1500, paper, {}, {0, 0, 0}, 1, 2};
  column.region.lo = {0, 0.4e-3, 0};
  column.region.hi = {3e-3, 8e-3, 1.6e-3};
  insert_grains(grains, column);

  // ... settles behind a gate at x = 3 mm; then the gate goes, the base extends to x = 10 mm and
  // the column slumps until it is at rest.
  DemSettings gated = s;
  gated.extra_walls.push_back({{3e-3, 0, 0}, {-1, 0, 0}});
  DemEngine settling(gated, grains);
  for (int k = 0; k < static_cast<int>(0.05 / s.dt); ++k) settling.step();
  HostGrains settled = settling.host_grains();
  rough_base(settled, 3e-3, 10e-3, 3);
  DemEngine slump(s, settled);
  // At rest: every grain slower than 1 mm/s (in 10 ms chunks, at most 0.4 s; it takes about
  // 0.15 s with rolling resistance).
  double t = 0;
  while (kernels::dem::max_speed(slump.grains()) > 1e-3 && t < 0.4) {
    for (int k = 0; k < static_cast<int>(0.01 / s.dt); ++k) slump.step();
    t += 0.01;
  }
  REQUIRE(kernels::dem::max_speed(slump.grains()) <= 1e-3);
  return flank_angle(slump.host_grains());
}

}  // namespace

TEST_CASE("a heap of the paper's grains stands at a physical angle of repose", "[repose]") {
  // With the rolling resistance of the pile scenes (EPSD2, mu_r = 0.1). Without any, the heap never
  // comes to rest on this time scale: spheres roll, and after 0.4 s grains still creep at 1 mm/s
  // (its flank is at 21 degrees after 80 ms and sinking; docs/running.md, "Angle of repose").
  const double angle = repose_angle(kernels::dem::RollingResistance::epsd2, 0.1);
  WARN("angle of repose at mu = 0.6, EPSD2 mu_r = 0.1: " << angle << " degrees");
  CHECK(angle > 20);
  CHECK(angle < 35);
}
