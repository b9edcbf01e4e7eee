// The DEM's guards as the batch reports them (kernels/dem/status.hpp): the kernels of a batch of
// substeps record a fault on the device and the host reads it once, at the batch's end; each fault
// must still stop the run naming the grain and the step it happened at, the Verlet list must be
// rebuilt before any grain can have moved half the skin (no contact missed), and a grain that
// left through an open boundary touches nothing until it is removed.
#include "base/errors.hpp"
#include "tests/dem/dem_test_helpers.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <set>

using namespace barchan;
using namespace barchan::testing;
using Catch::Matchers::Contains;

namespace {

// From its `from_call`-th force evaluation of a step on (1-based), adds `force` to the grain of
// id `target` (NaN poisons it).
class PushOneGrain final : public GrainForceContribution {
 public:
  PushOneGrain(std::int64_t target, long long from_call, double force)
      : target_(target), from_call_(from_call), force_(force) {}
  const char* name() const override { return "push_one"; }
  void add_forces(const DemForceState& dem) override {
    if (dem.dt == 0 || ++calls_ < from_call_) return;
    const auto f = dem.grains.force;
    const auto id = dem.grains.id;
    const std::int64_t target = target_;
    const real push = force_;
    Kokkos::parallel_for(
        "test::push_one", RangePolicy(0, dem.grains.count), KOKKOS_LAMBDA(const int i) {
          if (id(i) == target) f(i, 0) += push;
        });
  }

 private:
  std::int64_t target_;
  long long from_call_, calls_ = 0;
  double force_;
};

// A walled box without gravity for a gas of grains: collisions all along, no settling.
DemSettings gas_settings() {
  DemSettings s;
  s.restitution = 0.9;
  s.friction = 0.3;
  s.gravity = {0, 0, 0};
  s.box_lo = {0, 0, 0};
  s.box_hi = {2e-3, 2e-3, 2e-3};
  s.boundary = {GrainBoundary::wall, GrainBoundary::wall, GrainBoundary::periodic};
  s.skin = 2e-5;
  return s;
}

// Every touching pair (by id, smaller first) by brute force.
std::set<std::pair<std::int64_t, std::int64_t>> touching_pairs(const HostGrains& g,
                                                               const DemSettings& s) {
  std::set<std::pair<std::int64_t, std::int64_t>> pairs;
  const double lz = s.box_hi[2] - s.box_lo[2];
  for (std::size_t i = 0; i < g.size(); ++i)
    for (std::size_t j = i + 1; j < g.size(); ++j) {
      double d2 = 0;
      for (int a = 0; a < 3; ++a) {
        double d = g.x[i][a] - g.x[j][a];
        if (a == 2) d -= lz * std::round(d / lz);
        d2 += d * d;
      }
      const double contact = g.radius[i] + g.radius[j];
      if (d2 < contact * contact)
        pairs.emplace(std::min(g.id[i], g.id[j]), std::max(g.id[i], g.id[j]));
    }
  return pairs;
}

}  // namespace

TEST_CASE("an overlap past the limit stops a batch naming the step and grain it happened at",
          "[dem]") {
  // Two grains closing at 2 m/s: the overlap passes 1 % of d a few steps into the contact.
  DemSettings s = isolated_settings(0.5, 0.5);
  s.overlap_limit = 0.01;
  HostGrains g;
  g.add({0, 0, 0}, 0.1e-3, {1, 0, 0});
  g.add({0.201e-3, 0, 0}, 0.1e-3, {-1, 0, 0});
  std::string one_by_one, batched;
  {
    DemEngine engine(s, g);
    try {
      for (int k = 0; k < 100; ++k) engine.step();
    } catch (const RunError& e) {
      one_by_one = e.what();
    }
  }
  {
    DemEngine engine(s, g);
    try {
      engine.advance(100);
    } catch (const RunError& e) {
      batched = e.what();
    }
  }
  CHECK_THAT(one_by_one, Contains("grain 0 overlaps by"));
  CHECK(batched == one_by_one);  // the same step, grain and overlap, read 100 steps later
  CHECK_THAT(batched, !Contains("at DEM step 100 "));
}

TEST_CASE("a non-finite grain stops the batch naming the step and grain", "[dem]") {
  DemSettings s = isolated_settings(0.5, 0.5);
  HostGrains g;
  g.add({0, 0, 0}, 0.1e-3);
  g.add({0.5e-3, 0, 0}, 0.1e-3);
  DemEngine engine(s, g);
  PushOneGrain poison(1, 7, std::numeric_limits<double>::quiet_NaN());
  engine.add_force_contribution(poison);
  CHECK_THROWS_WITH(
      engine.advance(40),
      Contains("at DEM step 7 (t = ") && Contains("grain 1 has a non-finite position or velocity"));
}

TEST_CASE("a grain pushed past half the skin within a batch stops the run, named", "[dem]") {
  // The force comes from outside the DEM's foresight (a contribution with no speed limit), so the
  // batch is not shortened: the overrun guard is what catches it.
  DemSettings s = isolated_settings(0.5, 0.5);
  s.skin = 1e-5;
  HostGrains g;
  g.add({0, 0, 0}, 0.1e-3);
  g.add({0.5e-3, 0, 0}, 0.1e-3);
  DemEngine engine(s, g);
  const double mass = s.material.density * 4.0 / 3.0 * M_PI * std::pow(0.1e-3, 3);
  PushOneGrain kick(0, 1, 1e5 * mass);  // 1e5 m/s^2: half the skin (5 um) in about 10 us
  engine.add_force_contribution(kick);
  CHECK_THROWS_WITH(engine.advance(200), Contains("grain 0 had moved") &&
                                             Contains("more than half the skin") &&
                                             Contains("raise grains.skin"));
}

TEST_CASE("the Verlet list is rebuilt at the step the batch rule says, before half the skin",
          "[dem]") {
  // One grain coasting at v through an empty periodic box: after m steps it has moved m v dt.
  // A batch of k steps rebuilds first when m v dt + k dt (2 v) would pass half the skin.
  DemSettings s = isolated_settings(0.5, 0.5);
  s.boundary = {GrainBoundary::periodic, GrainBoundary::periodic, GrainBoundary::periodic};
  s.skin = 4.1e-5;  // no batch ends exactly at half the skin
  const double v = 1;
  HostGrains g;
  g.add({0, 0, 0}, 0.1e-3, {v, 0, 0});
  g.add({1e-3, 1e-3, 1e-3}, 0.1e-3);
  for (const int k : {1, 10}) {
    DYNAMIC_SECTION("batches of " << k) {
      DemEngine engine(s, g);
      double moved = 0;  // since the last build, after the batch
      int expected_rebuilds = 1;
      for (int batch = 0; batch < 60; ++batch) {
        if (moved + k * s.dt * 2 * v > 0.5 * s.skin) {
          ++expected_rebuilds;
          moved = (k - 1) * s.dt * v;  // the build follows the batch's first drift
        } else {
          moved += k * s.dt * v;
        }
        engine.advance(k);
        CHECK(moved <= 0.5 * s.skin);
        REQUIRE(engine.rebuilds() == expected_rebuilds);
      }
      CHECK(expected_rebuilds > 3);
    }
  }
}

TEST_CASE("batches of 1, 10 and 50 substeps miss no contact in a colliding gas", "[dem]") {
  const DemSettings s = gas_settings();
  const HostGrains g = lattice_grains(s.box_lo, s.box_hi, 0.22e-3, 0.09e-3, 0.1e-3, 0.0, 0.3, 7);
  for (const int k : {1, 10, 50}) {
    DYNAMIC_SECTION("batches of " << k) {
      DemEngine engine(s, g);
      long long contacts_seen = 0;
      for (int batch = 0; batch < 2000 / k; ++batch) {
        engine.advance(k);  // an overrun would throw
        std::set<std::pair<std::int64_t, std::int64_t>> listed;
        for (const auto& pair : engine.listed_pairs_by_id()) listed.insert(pair);
        for (const auto& pair : touching_pairs(engine.host_grains(), s)) {
          INFO("pair " << pair.first << "-" << pair.second << " after step " << engine.steps());
          REQUIRE(listed.count(pair) == 1);
          ++contacts_seen;
        }
      }
      CHECK(contacts_seen > 100);
      CHECK(engine.rebuilds() > 5);
    }
  }
}

TEST_CASE("a grain that left through an open boundary touches nothing until it is removed",
          "[dem]") {
  DemSettings s = isolated_settings(0.5, 0.5);
  s.boundary = {GrainBoundary::open, GrainBoundary::periodic, GrainBoundary::periodic};
  const double r = 0.1e-3, lx = s.box_hi[0];
  HostGrains g;
  // Grain 0 leaves through x = Lx in the first step; grain 1 follows it, faster, overlapping it by
  // 2.5 % of d: only their contact at t = 0 pushes grain 1, once, and it would catch grain 0.
  g.add({lx - 0.0005 * r, 0, 0}, r, {0.1, 0, 0});
  g.add({lx - 0.0005 * r - 1.95 * r, 0, 0}, r, {0.2, 0, 0});
  DemEngine engine(s, g);
  const HostGrains start = engine.host_grains();
  const double mass = s.material.density * 4.0 / 3.0 * M_PI * r * r * r;
  REQUIRE(start.force[1][0] < 0);
  engine.advance(20);
  CHECK(engine.removed_grains() == 1);
  const HostGrains end = engine.host_grains();
  REQUIRE(end.size() == 1);
  CHECK(end.force[0][0] == 0);
  // Only the first half kick with the force at t = 0.
  CHECK(end.v[0][0] == Approx(0.2 + start.force[1][0] * 0.5 * s.dt / mass).epsilon(1e-12));
  CHECK(end.v[0][0] < 0.2);
}
