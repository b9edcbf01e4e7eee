// The DEM engine as a whole: the Verlet list against an O(N^2) search (periodic axes, polydisperse,
// before and after reorder and rebuild), contact history across rebuilds, energy conservation of an
// elastic gas, outlet removal and the stability guards.
#include <catch2/catch.hpp>

#include "base/errors.hpp"
#include "kernels/dem/integrate.hpp"
#include "tests/dem/dem_test_helpers.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <string>
#include <vector>

using namespace barchan;
using namespace barchan::testing;

namespace {

using PairSet = std::set<std::pair<std::int64_t, std::int64_t>>;

double periodic_delta(double d, double length, bool periodic) {
  if (!periodic) return d;
  if (d > 0.5 * length) d -= length;
  if (d < -0.5 * length) d += length;
  return d;
}

// Every pair within r_i + r_j + skin, by brute force, as (smaller id, larger id).
PairSet brute_force_pairs(const HostGrains& g, const DemSettings& s) {
  PairSet pairs;
  for (std::size_t i = 0; i < g.size(); ++i)
    for (std::size_t j = i + 1; j < g.size(); ++j) {
      double d2 = 0;
      for (int a = 0; a < 3; ++a) {
        const double d = periodic_delta(g.x[i][a] - g.x[j][a], s.box_hi[a] - s.box_lo[a],
                                        s.boundary[a] == GrainBoundary::periodic);
        d2 += d * d;
      }
      const double reach = g.radius[i] + g.radius[j] + s.skin;
      if (d2 < reach * reach) pairs.emplace(std::min(g.id[i], g.id[j]), std::max(g.id[i], g.id[j]));
    }
  return pairs;
}

PairSet listed(const DemEngine& engine) {
  PairSet pairs;
  for (const auto& [a, b] : engine.listed_pairs_by_id()) {
    REQUIRE(a < b);                       // half list: the smaller id owns the pair
    REQUIRE(pairs.emplace(a, b).second);  // and lists it once
  }
  return pairs;
}

DemSettings packed_box_settings() {
  DemSettings s;
  s.gravity = {0, 0, 0};
  s.box_lo = {0, 0, 0};
  s.box_hi = {3e-3, 2e-3, 2.5e-3};
  s.boundary = {GrainBoundary::periodic, GrainBoundary::wall, GrainBoundary::periodic};
  s.dt = 0.1 * rayleigh_time(0.075e-3, s.material);
  return s;
}

// Largest difference between the forces two engines hold on the same grain (matched by id),
// relative to the largest force component.
double relative_force_difference(const DemEngine& a, const DemEngine& b) {
  const HostGrains ga = a.host_grains(), gb = b.host_grains();
  std::map<std::int64_t, std::array<double, 3>> force_b;
  for (std::size_t i = 0; i < gb.size(); ++i) force_b[gb.id[i]] = gb.force[i];
  double largest = 0, worst = 0;
  for (std::size_t i = 0; i < ga.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      largest = std::max(largest, std::abs(ga.force[i][k]));
      worst = std::max(worst, std::abs(ga.force[i][k] - force_b.at(ga.id[i])[k]));
    }
  REQUIRE(largest > 0);
  return worst / largest;
}

}  // namespace

TEST_CASE("the Verlet list equals a brute-force search, before and after reorder", "[dem]") {
  DemSettings s = packed_box_settings();
  s.skin = 0.1e-3;
  // Spacing 0.23 mm, radii 0.075-0.1 mm, jitter 0.01 mm: no overlaps, most lattice neighbours
  // within reach (0.25-0.3 mm), and pairs across the periodic x and z boundaries.
  const HostGrains g =
      lattice_grains(s.box_lo, s.box_hi, 0.23e-3, 0.075e-3, 0.1e-3, 0.01e-3, 0.2, 7);
  DemEngine engine(s, g);
  const PairSet expected = brute_force_pairs(engine.host_grains(), s);
  REQUIRE(expected.size() > 2 * g.size());
  CHECK(listed(engine) == expected);

  engine.rebuild(/*reorder=*/true);
  CHECK(listed(engine) == expected);

  for (int step = 0; step < 1000; ++step) engine.step();
  CHECK(engine.rebuilds() > 3);  // the grains moved more than half the skin, several times
  engine.rebuild(true);
  CHECK(listed(engine) == brute_force_pairs(engine.host_grains(), s));
}

TEST_CASE("grains in one corner of a large box are listed as by brute force", "[dem]") {
  // The cell grid spans the grains, not the box, on bounded axes: a 40 x 25 x 3 mm box (x open,
  // y walls, z periodic) with the grains in its lower corner, as the piles sit in the channel.
  DemSettings s = packed_box_settings();
  s.skin = 0.1e-3;
  s.box_hi = {40e-3, 25e-3, 2.5e-3};
  s.boundary = {GrainBoundary::open, GrainBoundary::wall, GrainBoundary::periodic};
  const HostGrains g = lattice_grains({1e-3, 0, 0}, {4e-3, 1.5e-3, 2.5e-3}, 0.23e-3, 0.075e-3,
                                      0.1e-3, 0.01e-3, 0.2, 5);
  DemEngine engine(s, g);
  const PairSet expected = brute_force_pairs(engine.host_grains(), s);
  REQUIRE(expected.size() > 2 * g.size());
  CHECK(listed(engine) == expected);
  for (int step = 0; step < 1000; ++step) engine.step();
  engine.rebuild(true);
  CHECK(listed(engine) == brute_force_pairs(engine.host_grains(), s));
}

TEST_CASE("a fixed grain never moves yet pushes the grains that hit it", "[dem]") {
  DemSettings s = isolated_settings(0.5, 0.5);
  s.dt = 0.1 * rayleigh_time(0.1e-3, s.material);
  HostGrains g;
  g.add({0, 0, 0}, 0.1e-3, {0, 0, 0}, {0, 0, 0}, 0, /*is_fixed=*/true);
  g.add({0.3e-3, 0.02e-3, 0}, 0.1e-3, {-0.1, 0, 0});  // off-centre: friction spins it
  DemEngine engine(s, g);
  for (int step = 0; step < 3000; ++step) engine.step();
  const HostGrains after = engine.host_grains();
  const int fixed = after.id[0] == 0 ? 0 : 1, moving = 1 - fixed;
  CHECK(after.fixed[fixed] == 1);
  CHECK(after.fixed[moving] == 0);
  for (int k = 0; k < 3; ++k) {
    CHECK(after.x[fixed][k] == g.x[0][k]);
    CHECK(after.v[fixed][k] == 0);
    CHECK(after.omega[fixed][k] == 0);
  }
  CHECK(after.v[moving][0] > 0);  // bounced back
  // Against an immovable partner the rebound keeps e of the normal approach speed (within the
  // tangential share of an oblique hit).
  CHECK(std::hypot(after.v[moving][0], after.v[moving][1]) == Approx(0.05).epsilon(0.05));
  CHECK(std::isfinite(kernels::dem::kinetic_energy(engine.grains())));
}

TEST_CASE("a full Verlet list holds every pair from both sides and gives the half list's forces",
          "[dem]") {
  DemSettings s = packed_box_settings();
  s.skin = 0.1e-3;
  s.restitution = 0.5;
  const HostGrains g = lattice_grains(s.box_lo, s.box_hi, 0.1995e-3, 0.1e-3, 0.1e-3, 0.0, 0.02, 11);
  DemSettings full_settings = s, half_settings = s;
  full_settings.list_kind = NeighbourListKind::full;
  half_settings.list_kind = NeighbourListKind::half;
  DemEngine full(full_settings, g), half_list(half_settings, g);
  REQUIRE(full.full_list());
  REQUIRE_FALSE(half_list.full_list());
  const auto both_orders = [](const PairSet& pairs) {
    PairSet out;
    for (const auto& [a, b] : pairs) out.emplace(a, b), out.emplace(b, a);
    return out;
  };
  PairSet listed_full;
  for (const auto& pair : full.listed_pairs_by_id()) REQUIRE(listed_full.insert(pair).second);
  CHECK(listed_full == both_orders(brute_force_pairs(full.host_grains(), s)));

  // Touching grains with random velocities slide and stick for 200 steps: both lists give the same
  // forces (each pair of the full list is computed from both sides, antisymmetrically).
  for (int step = 0; step < 200; ++step) {
    full.step();
    half_list.step();
  }
  CHECK(relative_force_difference(full, half_list) <= 1e-9);
}

// A force contribution from outside: adds a fixed force to every grain, and counts its calls and
// the layout changes it is told of.
class ConstantPush final : public GrainForceContribution {
 public:
  const char* name() const override { return "push"; }
  void add_forces(const DemForceState& dem) override {
    const auto force = dem.grains.force;
    Kokkos::parallel_for(
        "test::push", RangePolicy(0, dem.grains.count),
        KOKKOS_LAMBDA(const int i) { force(i, 0) += 1e-6; });
    ++calls;
  }
  void before_layout_change(const kernels::dem::GrainViews&, LayoutChange change) override {
    ++before;
    last = change;
  }
  void after_layout_change(const kernels::dem::GrainViews&, LayoutChange change) override {
    ++after;
    CHECK(change == last);
  }
  LayoutChange last = LayoutChange::loaded;
  int calls = 0, before = 0, after = 0;
};

TEST_CASE("a step adds its force contributions in order, an appended one last", "[dem]") {
  DemSettings s = isolated_settings(0.5, 0.5);  // walls on every axis
  s.gravity = {0, -9.81, 0};
  HostGrains g;
  g.add({0, 0, 0}, 0.1e-3);
  g.add({1e-3, 0, 0}, 0.1e-3);
  const std::vector<std::string> dry = {"contacts"};
  CHECK(DemEngine(s, g).force_contribution_names() == dry);

  s.still_water = StillWaterDrag::none;
  DemEngine engine(s, g);
  ConstantPush push;
  engine.add_force_contribution(push);
  CHECK(engine.force_contribution_names().back() == "push");
  for (int step = 0; step < 3; ++step) engine.step();
  CHECK(push.calls == 3);
  // Apart, the grains feel gravity and the push alone: the push came after the integration
  // kernel set the body force.
  const HostGrains h = engine.host_grains();
  const double mass = s.material.density * 4.0 / 3.0 * M_PI * std::pow(0.1e-3, 3);
  CHECK(h.force[0][0] == 1e-6);
  CHECK(h.force[0][1] == Approx(-9.81 * mass));
  engine.rebuild(/*reorder=*/true);
  CHECK(push.before == 1);
  CHECK(push.after == 1);
  CHECK(push.last == LayoutChange::reorder);
}

TEST_CASE("for_each_grain_field names every array of GrainViews once, in order", "[dem]") {
  kernels::dem::GrainViews g;
  std::vector<std::string> names;
  std::set<const void*> members;
  std::size_t member_bytes = 0;
  kernels::dem::for_each_grain_field(
      [&](const char* name, auto& view) {
        names.emplace_back(name);
        members.insert(&view);
        member_bytes += sizeof(view);
        const char* at = reinterpret_cast<const char*>(&view);
        CHECK(at >= reinterpret_cast<const char*>(&g));
        CHECK(at + sizeof(view) <= reinterpret_cast<const char*>(&g + 1));
      },
      g);
  const std::vector<std::string> fields = {"x",           "v",      "omega", "force",
                                           "torque",      "radius", "mass",  "inv_mass",
                                           "inv_inertia", "id",     "tag"};
  CHECK(names == fields);
  CHECK(members.size() == fields.size());  // no member visited twice
  // Nothing in the struct besides the visited arrays and the count: a member added without its
  // line in the list makes it larger.
  const std::size_t align = alignof(kernels::dem::GrainViews);
  CHECK(sizeof(g) == (member_bytes + sizeof(int) + align - 1) / align * align);

  // Device Views and their host mirrors together, as make_grain_views and copy_to_host use it.
  HostGrains host;
  host.add({1e-3, 2e-3, 3e-3}, 0.1e-3, {0.1, 0, 0}, {0, 0, 5}, 7);
  const kernels::dem::GrainViews device = make_grain_views(host, 2500);
  kernels::dem::HostGrainViews mirror;
  int visited = 0;
  kernels::dem::for_each_grain_field(
      [&](const char*, const auto& view, auto& copy) {
        copy = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), view);
        CHECK(copy.extent(0) == 1);
        ++visited;
      },
      device, mirror);
  CHECK(visited == 11);
  CHECK(mirror.x(0, 1) == 2e-3);
  CHECK(mirror.omega(0, 2) == 5);
  CHECK(mirror.tag(0) == 7);
  CHECK(mirror.mass(0) == Approx(2500 * 4.0 / 3.0 * M_PI * std::pow(0.1e-3, 3)));
}

TEST_CASE("the neighbour slots grow instead of dropping pairs", "[dem]") {
  DemSettings s = packed_box_settings();
  s.initial_capacity = 1;
  const HostGrains g =
      lattice_grains(s.box_lo, s.box_hi, 0.27e-3, 0.075e-3, 0.125e-3, 0.01e-3, 0.0, 3);
  DemEngine engine(s, g);
  CHECK(engine.neighbour_capacity() > 1);
  CHECK(listed(engine) == brute_force_pairs(engine.host_grains(), s));
}

TEST_CASE("forces are the same with and without a rebuild and reorder in between", "[dem]") {
  DemSettings s = packed_box_settings();
  s.restitution = 0.5;
  s.reorder_every = 0;
  // Touching grains (spacing below the diameter) with random velocities: contacts slide and stick,
  // so tangential springs carry history.
  const HostGrains g = lattice_grains(s.box_lo, s.box_hi, 0.1995e-3, 0.1e-3, 0.1e-3, 0.0, 0.02, 11);
  DemEngine plain(s, g), rebuilt(s, g);
  for (int step = 0; step < 40; ++step) {
    plain.step();
    rebuilt.step();
    if (step == 20) rebuilt.rebuild(/*reorder=*/true);
  }
  // Only the order of the floating-point sums differs.
  CHECK(relative_force_difference(plain, rebuilt) <= 1e-10);
}

TEST_CASE("an elastic frictionless gas conserves its energy", "[dem]") {
  DemSettings s;
  s.restitution = 1.0;
  s.friction = 0.0;
  s.gravity = {0, 0, 0};
  s.box_lo = {0, 0, 0};
  s.box_hi = {2.4e-3, 2.4e-3, 2.4e-3};
  s.boundary = {GrainBoundary::periodic, GrainBoundary::periodic, GrainBoundary::periodic};
  s.dt = 0.1 * rayleigh_time(0.075e-3, s.material);
  const HostGrains g =
      lattice_grains(s.box_lo, s.box_hi, 0.3e-3, 0.075e-3, 0.125e-3, 0.02e-3, 0.1, 5);
  const auto model = make_contact_model(s.material, s.material, 1.0, 0.0, 0.0);
  const auto energy = [&](const HostGrains& h) {
    double e = 0;
    for (std::size_t i = 0; i < h.size(); ++i) {
      const double m = s.material.density * 4.0 / 3.0 * M_PI * std::pow(h.radius[i], 3);
      for (int k = 0; k < 3; ++k)
        e += 0.5 * m * h.v[i][k] * h.v[i][k] +
             0.5 * 0.4 * m * h.radius[i] * h.radius[i] * h.omega[i][k] * h.omega[i][k];
      for (std::size_t j = i + 1; j < h.size(); ++j) {
        double d2 = 0;
        for (int a = 0; a < 3; ++a) {
          const double d = periodic_delta(h.x[i][a] - h.x[j][a], 2.4e-3, true);
          d2 += d * d;
        }
        const double overlap = h.radius[i] + h.radius[j] - std::sqrt(d2);
        const double r_eff = h.radius[i] * h.radius[j] / (h.radius[i] + h.radius[j]);
        if (overlap > 0)  // Hertz: integral of kn delta = (8/15) Y* sqrt(R*) delta^(5/2)
          e += 8.0 / 15.0 * model.y_eff * std::sqrt(r_eff) * std::pow(overlap, 2.5);
      }
    }
    return e;
  };
  DemEngine engine(s, g);
  const double initial = energy(engine.host_grains());
  double worst = 0;
  for (int block = 0; block < 20; ++block) {
    for (int step = 0; step < 500; ++step) engine.step();
    worst = std::max(worst, std::abs(energy(engine.host_grains()) / initial - 1));
  }
  INFO("largest relative energy error over 1e4 steps: " << worst);
  // Velocity Verlet at dt = 0.1 t_R: bounded O(dt^2) error, no drift (measured 1e-5 here).
  CHECK(worst < 1e-4);
  CHECK(engine.rebuilds() > 5);
}

TEST_CASE("grains leaving an open boundary are removed and counted exactly", "[dem]") {
  DemSettings s;
  s.gravity = {0, 0, 0};
  s.box_lo = {0, 0, 0};
  s.box_hi = {3e-3, 2e-3, 2e-3};
  s.boundary = {GrainBoundary::open, GrainBoundary::wall, GrainBoundary::periodic};
  s.dt = 1e-6;
  HostGrains g;
  // Ten grains moving downstream at 0.1 m/s; in 10 ms they travel 1 mm, so the four starting
  // beyond x = 2 mm leave through x = 3 mm.
  for (int k = 0; k < 10; ++k)
    g.add({0.35e-3 + 0.3e-3 * k, 1e-3, 1e-3}, k % 2 ? 0.1e-3 : 0.08e-3, {0.1, 0, 0});
  DemEngine engine(s, g);
  for (int step = 0; step < 10000; ++step) engine.step();
  CHECK(engine.removed_grains() == 4);
  double mass = 0;
  for (int k = 6; k < 10; ++k)
    mass += s.material.density * 4.0 / 3.0 * M_PI * std::pow(g.radius[k], 3);
  CHECK(engine.removed_mass() == Approx(mass).epsilon(1e-12));
  CHECK(engine.grains().count == 6);
}

TEST_CASE("the time step guard refuses dt above 0.3 Rayleigh times unless allowed", "[dem]") {
  DemSettings s = isolated_settings(0.5, 0.5);
  HostGrains g;
  g.add({0, 0, 0}, 0.075e-3);
  g.add({0.5e-3, 0, 0}, 0.1e-3);
  const double t_r = rayleigh_time(0.075e-3, s.material);
  CHECK(t_r ==
        Approx(9.44e-6).epsilon(0.005));  // docs/physics.md section 2.4: LIGGGHTS reports 9.44e-6 s
  s.dt = 0.31 * t_r;
  CHECK_THROWS_WITH(DemEngine(s, g), Catch::Contains("Rayleigh time") && Catch::Contains("0.310"));
  s.allow_large_dt = true;
  CHECK_NOTHROW(DemEngine(s, g));
}

TEST_CASE("the overlap guard stops the run naming the grain", "[dem]") {
  DemSettings s = isolated_settings(0.5, 0.5);
  s.dt = 1e-6;
  HostGrains g;
  g.add({0, 0, 0}, 0.1e-3);
  g.add({0.18e-3, 0, 0}, 0.1e-3);  // overlap 0.02 mm = 10 % of d
  CHECK_THROWS_WITH(DemEngine(s, g), Catch::Contains("grain 0 overlaps by 10.00 %"));
}
