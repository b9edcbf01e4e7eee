// Hertz-Mindlin contacts against theory: restitution of head-on impacts (sphere-sphere and
// sphere-wall), the Hertz contact time, the Coulomb cap and the 5/7 rolling speed of a sliding
// sphere.
#include <catch2/catch.hpp>

#include "tests/dem/dem_test_helpers.hpp"

#include <cmath>

using namespace barchan;
using namespace barchan::testing;

namespace {

constexpr double d = 0.2e-3, r = 0.1e-3, impact_speed = 0.1;

struct Impact {
  double restitution;
  double contact_time;
  int contact_steps;
};

// Two equal spheres closing at impact_speed along x; contact resolved by steps_per_contact steps.
Impact pair_impact(double e, double steps_per_contact) {
  DemSettings s = isolated_settings(e, 0.6);
  const double m = s.material.density * M_PI / 6 * d * d * d;
  const auto model = make_contact_model(s.material, s.material, e, 0.6, 0);
  const double t_c = hertz_contact_time(m / 2, r / 2, model.y_eff, impact_speed);
  s.dt = t_c / steps_per_contact;
  s.allow_large_dt = true;
  HostGrains g;
  const double gap = 0.25 * impact_speed * t_c;  // contact begins within the first steps
  g.add({-r - gap, 0, 0}, r, {impact_speed / 2, 0, 0});
  g.add({r + gap, 0, 0}, r, {-impact_speed / 2, 0, 0});
  DemEngine engine(s, g);
  int in_contact = 0;
  for (int step = 0; step < 20 * steps_per_contact; ++step) {
    engine.step();
    const HostGrains h = engine.host_grains();
    const double dist = std::abs(h.x[1][0] - h.x[0][0]);
    if (dist < 2 * r) ++in_contact;
    if (in_contact > 0 && dist > 2 * r) {
      return {(h.v[1][0] - h.v[0][0]) / impact_speed, in_contact * s.dt, in_contact};
    }
  }
  FAIL("the spheres did not separate");
  return {};
}

Impact wall_impact(double e, double steps_per_contact) {
  DemSettings s = isolated_settings(e, 0.6);
  const double m = s.material.density * M_PI / 6 * d * d * d;
  const auto model = make_contact_model(s.material, s.material, e, 0.6, 0);
  const double t_c = hertz_contact_time(m, r, model.y_eff, impact_speed);
  s.dt = t_c / steps_per_contact;
  s.allow_large_dt = true;
  HostGrains g;
  g.add({0, s.box_lo[1] + r + 0.25 * impact_speed * t_c, 0}, r, {0, -impact_speed, 0});
  DemEngine engine(s, g);
  int in_contact = 0;
  for (int step = 0; step < 20 * steps_per_contact; ++step) {
    engine.step();
    const HostGrains h = engine.host_grains();
    const bool touching = h.x[0][1] - s.box_lo[1] < r;
    if (touching) ++in_contact;
    if (in_contact > 0 && !touching)
      return {h.v[0][1] / impact_speed, in_contact * s.dt, in_contact};
  }
  FAIL("the sphere did not rebound");
  return {};
}

}  // namespace

TEST_CASE("the clamped-force damping factor reproduces each restitution", "[dem]") {
  for (const double e : {0.05, 0.1, 0.3, 0.5, 0.9, 0.99}) {
    const double beta = clamped_hertz_damping_factor(e);
    CHECK(clamped_hertz_restitution(beta) == Approx(e).epsilon(1e-9));
    // Clamping removes the attractive tail, so more damping is needed than LIGGGHTS' formula gives.
    CHECK(beta < liggghts_damping_factor(e));
  }
  CHECK(clamped_hertz_damping_factor(1.0) == 0.0);
  // Why the calibration exists: LIGGGHTS' beta(e) with the clamp rebounds far above e.
  CHECK(clamped_hertz_restitution(liggghts_damping_factor(0.1)) == Approx(0.2527).epsilon(0.002));
  CHECK(clamped_hertz_restitution(liggghts_damping_factor(0.5)) == Approx(0.5503).epsilon(0.002));
}

TEST_CASE("head-on sphere-sphere impact rebounds with the input restitution", "[dem]") {
  for (const double e : {0.1, 0.3, 0.5, 0.9}) {
    const Impact impact = pair_impact(e, 100);
    INFO("e = " << e << ", measured " << impact.restitution << " over " << impact.contact_steps
                << " steps");
    CHECK(impact.contact_steps >= 50);
    CHECK(impact.restitution == Approx(e).epsilon(0.01));
  }
}

TEST_CASE("head-on sphere-wall impact rebounds with the input restitution", "[dem]") {
  for (const double e : {0.1, 0.3, 0.5, 0.9}) {
    const Impact impact = wall_impact(e, 100);
    INFO("e = " << e << ", measured " << impact.restitution);
    CHECK(impact.contact_steps >= 50);
    CHECK(impact.restitution == Approx(e).epsilon(0.01));
  }
}

TEST_CASE("an elastic impact lasts the Hertz contact time", "[dem]") {
  // docs/physics.md section 2.5: 40.5 us for d = 0.2 mm, E = 5 MPa, nu = 0.45 at 0.1 m/s.
  const Impact impact = pair_impact(1.0, 1000);
  CHECK(impact.restitution == Approx(1.0).epsilon(0.001));
  CHECK(impact.contact_time == Approx(40.5e-6).epsilon(0.02));
  const Impact wall = wall_impact(1.0, 1000);
  CHECK(wall.restitution == Approx(1.0).epsilon(0.001));
}

TEST_CASE("a sliding sphere is held to mu Fn and ends rolling at 5/7 of its speed", "[dem]") {
  DemSettings s = isolated_settings(0.1, 0.3);
  s.gravity = {0, -9.81, 0};
  s.boundary = {GrainBoundary::periodic, GrainBoundary::wall, GrainBoundary::periodic};
  s.box_lo = {0, 0, 0};
  s.box_hi = {0.2, 2e-3, 2e-3};
  const double m = s.material.density * M_PI / 6 * d * d * d;
  const auto model = make_contact_model(s.material, s.material, 0.1, 0.3, 0);
  s.dt = 0.2 * rayleigh_time(r, s.material);
  // Start at the static overlap under gravity, delta = (3 m g / (4 Y* sqrt(R)))^(2/3), so the
  // sphere does not bounce.
  const double overlap = std::pow(3 * m * 9.81 / (4 * model.y_eff * std::sqrt(r)), 2.0 / 3.0);
  const double v0 = 0.05;
  HostGrains g;
  g.add({0.01, r - overlap, 1e-3}, r, {v0, 0, 0});
  DemEngine engine(s, g);
  // Sliding lasts 2 v0 / (7 mu g) = 4.9 ms; run 12 ms.
  const int steps = static_cast<int>(12e-3 / s.dt);
  bool saw_sliding = false;
  for (int step = 0; step < steps; ++step) {
    engine.step();
    const HostGrains h = engine.host_grains();
    const double tangential = std::abs(h.force[0][0]);
    const double normal = h.force[0][1] + m * 9.81;  // contact part of the y force
    REQUIRE(tangential <= 0.3 * normal * (1 + 1e-9) + 1e-18);
    if (step > 20 && step < 100 && tangential > 0.3 * normal * (1 - 1e-6)) saw_sliding = true;
  }
  CHECK(saw_sliding);
  const HostGrains h = engine.host_grains();
  CHECK(h.v[0][0] == Approx(5.0 / 7.0 * v0).epsilon(0.01));
  CHECK(-h.omega[0][2] * r == Approx(h.v[0][0]).epsilon(0.01));  // rolling without slip
}
