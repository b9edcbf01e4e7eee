// Hertz-Mindlin contacts against theory: restitution of head-on impacts (sphere-sphere and
// sphere-wall), the Hertz contact time, the Coulomb cap and the 5/7 rolling speed of a sliding
// sphere.
#include <catch2/catch.hpp>

#include "tests/dem/dem_test_helpers.hpp"

#include <cmath>
#include <limits>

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

// A sphere falling onto the floor at impact_speed from `start_gap` above it (the default: a
// quarter of the contact's travel, so it touches at once), stepped in batches of `batch`.
Impact wall_impact(double e, double steps_per_contact, double start_gap = -1, int batch = 1) {
  DemSettings s = isolated_settings(e, 0.6);
  const double m = s.material.density * M_PI / 6 * d * d * d;
  const auto model = make_contact_model(s.material, s.material, e, 0.6, 0);
  const double t_c = hertz_contact_time(m, r, model.y_eff, impact_speed);
  s.dt = t_c / steps_per_contact;
  s.allow_large_dt = true;
  HostGrains g;
  const double gap = start_gap >= 0 ? start_gap : 0.25 * impact_speed * t_c;
  g.add({0, s.box_lo[1] + r + gap, 0}, r, {0, -impact_speed, 0});
  DemEngine engine(s, g);
  int in_contact = 0;
  const int fall_steps = static_cast<int>(gap / (impact_speed * s.dt));
  for (int step = 0; step < fall_steps + 20 * steps_per_contact; step += batch) {
    engine.advance(batch);
    const HostGrains h = engine.host_grains();
    const bool touching = h.x[0][1] - s.box_lo[1] < r;
    if (touching) in_contact += batch;  // steps in contact, to within a batch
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

TEST_CASE("a sphere falling from beyond the skin meets the floor it was not near at the build",
          "[dem]") {
  // Ten skins above the floor, the wall is outside the grain's near walls at the first build;
  // the Verlet rule rebuilds the list before the sphere can reach it, in batches of 1 and 20.
  // Checked by the restitution, and by the sphere never passing through the floor.
  for (const int batch : {1, 20}) {
    const Impact impact = wall_impact(0.5, 100, 10 * isolated_settings(0.5, 0.6).skin, batch);
    INFO("batch " << batch << ", measured " << impact.restitution);
    CHECK(impact.contact_steps >= 50);
    CHECK(impact.restitution == Approx(0.5).epsilon(0.01));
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

TEMPLATE_TEST_CASE(
    "a sticking spring follows a rolling contact's turning normal: it stays tangent and "
    "its force is the closed form, with the springs stored in double or float",
    "[dem]", double, float) {
  // Grain 1 rolls around the fixed grain 0 at orbital speed U with a small slip eps_t at the
  // contact point; the normal turns through half a radian while the spring sticks. Projected onto
  // each new tangent plane, the spring after N steps is eps_t dt sum_{m<N} cos(W dt)^m along the
  // contact's tangent (docs/physics.md section 2.1), W = U / D the orbit's angular speed.
  using namespace kernels::dem;
  using kernels::Vec3;
  const DemSettings s = isolated_settings(0.5, 0.6);
  const double r = 0.1e-3, overlap = 2e-6, distance = 2 * r - overlap;
  const double orbit_speed = 0.05, slip = 2e-4, dt = 1e-6;
  const double w = orbit_speed / distance;         // orbit's angular speed
  const int n = static_cast<int>(0.5 / (w * dt));  // the normal turns half a radian
  HostGrains host;
  host.add({0, 0, 0}, r, {}, {}, 0, /*is_fixed=*/true);
  host.add({distance, 0, 0}, r);
  GrainViews g = make_grain_views(host, s.material.density);
  NeighbourList list;
  list.capacity = 1;
  list.partner = Kokkos::View<int**, MemSpace>("partner", 2, 1);
  list.count = IntView("count", 2);
  list.near_walls = Kokkos::View<std::uint32_t*, MemSpace>("near_walls", 2);  // no walls
  auto partner = Kokkos::create_mirror_view(list.partner);
  auto count = Kokkos::create_mirror_view(list.count);
  partner(0, 0) = 1;  // the half list's owner is the smaller id
  count(0) = 1;
  count(1) = 0;
  Kokkos::deep_copy(list.partner, partner);
  Kokkos::deep_copy(list.count, count);
  ContactHistory<TestType> history(2, 1, false);
  Kokkos::deep_copy(history.shear, TestType(0));
  Kokkos::deep_copy(history.roll, TestType(0));
  WallHistory walls_history{Kokkos::View<real** [3], MemSpace>("wall_shear", 2, 0),
                            Kokkos::View<real** [3], MemSpace>("wall_roll", 2, 0)};
  ContactGuard guard;
  guard.target.status = StatusView(std::string("status"));
  guard.overlap_limit = 1;
  Box box;
  for (int a = 0; a < 3; ++a) box.lo[a] = -1, box.hi[a] = 1;
  const ContactModel model =
      make_contact_model(s.material, s.material, s.restitution, s.friction, s.rolling_friction);
  const double arm = r - 0.5 * overlap;
  HostGrainViews h = host_mirror(g);
  for (int k = 1; k <= n; ++k) {
    const double theta = k * w * dt;
    const Vec3 radial(std::cos(theta), std::sin(theta), 0),
        tangent(-std::sin(theta), std::cos(theta), 0);
    for (int a = 0; a < 3; ++a) {
      h.x(1, a) = distance * radial[a];
      h.v(1, a) = orbit_speed * tangent[a];
      h.force(0, a) = h.force(1, a) = h.torque(0, a) = h.torque(1, a) = 0;
    }
    // Spin that leaves `slip` of the orbital speed at the contact point.
    h.omega(1, 2) = (orbit_speed - slip) / arm;
    for_each_grain_field(
        [](const char*, auto& view, auto& mirror) { Kokkos::deep_copy(view, mirror); }, g, h);
    contact_forces<HertzMindlin<RollingResistance::none>, false, false, false>(
        g, box, list, history, WallSet{}, walls_history, model, dt, guard, SleepContacts{});
  }
  const double theta = n * w * dt;
  const Vec3 normal(-std::cos(theta), -std::sin(theta), 0);  // grain 1 -> grain 0
  const Vec3 tangent(-std::sin(theta), std::cos(theta), 0);  // grain 1's motion
  const auto shear_h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), history.shear);
  const Vec3 shear(shear_h(0, 0, 0), shear_h(0, 0, 1), shear_h(0, 0, 2));
  const double c = std::cos(w * dt);
  const double spring = slip * dt * (1 - std::pow(c, n)) / (1 - c);
  // Stored springs round once per step: at most n roundings of the storage precision, and the
  // last one leaves a component off the tangent plane of one rounding.
  const double storage_eps = std::numeric_limits<TestType>::epsilon();
  const double tolerance = std::max(1e-9, n * storage_eps);
  CHECK(std::abs(dot(shear, normal)) <= std::max(1e-12, 4 * storage_eps) * norm(shear));
  // The spring and the relative sliding of grain 0 against grain 1 point against grain 1's motion.
  CHECK(shear.y * tangent.y + shear.x * tangent.x == Approx(-spring).epsilon(tolerance));
  CHECK(norm(shear) == Approx(spring).epsilon(tolerance));
  const double root_rd = std::sqrt(0.5 * r * overlap);  // R* = r / 2
  const double k_n = 4.0 / 3.0 * model.y_eff * root_rd, k_t = 8 * model.g_eff * root_rd;
  const double mass = s.material.density * 4.0 / 3.0 * M_PI * r * r * r;  // m* of a fixed partner
  const double gamma_t = model.damping_tangential * std::sqrt(root_rd * mass);
  const double f_t = k_t * spring + gamma_t * slip;  // along +tangent on grain 0
  REQUIRE(f_t < s.friction * k_n * overlap);         // sticking throughout
  Kokkos::deep_copy(h.force, g.force);
  for (int a = 0; a < 3; ++a)
    CHECK(h.force(0, a) ==
          Approx(normal[a] * k_n * overlap + tangent[a] * f_t).margin(tolerance * k_n * overlap));
}
