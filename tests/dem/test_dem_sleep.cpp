// Sleeping grains (kernels/dem/sleep.hpp, docs/numerics.md "Sleeping grains"): a settled pile
// falls asleep and stays put, through a reorder; a grain dropped on it wakes the grains it hits and
// leaves the far ones asleep; a collision with a sleeper keeps the momentum up to the one contact
// step the sleeper misses while it wakes; masses come back exactly; a thrown grain is not put to
// sleep at its apex.
#include <catch2/catch.hpp>

#include "base/errors.hpp"
#include "core/dem/grain_insertion.hpp"
#include "tests/dem/dem_test_helpers.hpp"

#include <cmath>
#include <map>
#include <set>

using namespace barchan;
using namespace barchan::testing;
using Catch::Matchers::Contains;

namespace {

constexpr double g = 9.81;

// About 600 grains (d = 0.18 to 0.22 mm) dropped in still water (Di Felice drag, buoyancy) from a
// lattice onto the floor of a box periodic in x and z, with the sleeping rule's defaults; the pile
// sleeps within 250 ms. A last grain, released 6 mm above the pile's centre, lands on it at its
// settling speed (about 2 cm/s) after about 290 ms.
struct Pile {
  DemSettings settings;
  HostGrains grains;
  std::int64_t dropped_id = -1;
};

Pile sleepy_pile() {
  Pile p;
  DemSettings& s = p.settings;
  s.restitution = 0.1;
  s.friction = 0.6;
  s.box_lo = {0, 0, 0};
  s.box_hi = {3e-3, 30e-3, 1.6e-3};
  s.boundary = {GrainBoundary::periodic, GrainBoundary::wall, GrainBoundary::periodic};
  s.top_wall = false;
  s.dt = 0.2 * rayleigh_time(0.09e-3, s.material);
  s.still_water = StillWaterDrag::di_felice;
  s.reorder_every = 1;  // every rebuild reorders the rows under the sleeping state
  s.sleep.enabled = true;
  p.grains = lattice_grains({0, 0.1e-3, 0}, {3e-3, 2.5e-3, 1.6e-3}, 0.26e-3, 0.09e-3, 0.11e-3,
                            0.02e-3, 0, 7);
  p.dropped_id = p.grains.next_id;
  p.grains.add({1.5e-3, 7e-3, 0.8e-3}, 0.1e-3, {0, 0, 0});
  return p;
}

void run_for(DemEngine& engine, double seconds) {
  const long long steps = std::llround(seconds / engine.settings().dt);
  for (long long done = 0; done < steps; done += 50)
    engine.advance(static_cast<int>(std::min<long long>(50, steps - done)));
}

// Grains whose sleeping flag disagrees with their inverse mass (a sleeper's is 0, an awake free
// grain's is not): the sleeping state must move with the rows through every reorder.
int inconsistent_sleepers(const DemEngine& engine) {
  const std::vector<char> asleep = engine.sleeping_flags();
  const auto inv_mass =
      Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), engine.grains().inv_mass);
  int wrong = 0;
  for (std::size_t i = 0; i < asleep.size(); ++i)
    if ((asleep[i] != 0) != (inv_mass(i) == 0)) ++wrong;
  return wrong;
}

std::map<std::int64_t, std::size_t> rows_by_id(const HostGrains& h) {
  std::map<std::int64_t, std::size_t> rows;
  for (std::size_t i = 0; i < h.size(); ++i) rows[h.id[i]] = i;
  return rows;
}

double distance(const std::array<double, 3>& a, const std::array<double, 3>& b, double lx,
                double lz) {
  double dx = std::abs(a[0] - b[0]), dz = std::abs(a[2] - b[2]);
  dx = std::min(dx, lx - dx);
  dz = std::min(dz, lz - dz);
  return std::sqrt(dx * dx + (a[1] - b[1]) * (a[1] - b[1]) + dz * dz);
}

}  // namespace

TEST_CASE("a settled pile falls asleep and stays put, through a reorder", "[dem][sleep]") {
  const Pile p = sleepy_pile();
  DemEngine engine(p.settings, p.grains);
  run_for(engine, 0.25);
  const HostGrains before = engine.host_grains();
  const std::vector<char> asleep = engine.sleeping_flags();
  const int pile = static_cast<int>(before.size()) - 1;  // the last grain is still falling
  const int sleeping = engine.sleeping_grains();
  INFO(sleeping << " of " << pile << " pile grains asleep at 250 ms");
  CHECK(sleeping >= 0.9 * pile);
  for (std::size_t i = 0; i < before.size(); ++i)
    if (asleep[i]) CHECK(before.fixed[i] == 0);  // a sleeper is not written out as fixed

  engine.rebuild(true);  // a spatial reorder moves every row
  CHECK(engine.sleeping_grains() == sleeping);
  run_for(engine, 0.01);
  const HostGrains after = engine.host_grains();
  const std::vector<char> still = engine.sleeping_flags();
  const auto row = rows_by_id(after);
  double most_moved = 0;
  int kept_asleep = 0, unmoved_sleepers = 0;
  for (std::size_t i = 0; i < before.size(); ++i) {
    if (before.id[i] == p.dropped_id) continue;
    const std::size_t k = row.at(before.id[i]);
    const double moved = distance(before.x[i], after.x[k], 3e-3, 1.6e-3);
    most_moved = std::max(most_moved, moved);
    if (asleep[i] && still[k]) {
      ++kept_asleep;
      if (moved == 0) ++unmoved_sleepers;
    }
  }
  INFO(kept_asleep << " stayed asleep over 10 ms; the most any pile grain moved: " << most_moved
                   << " m");
  CHECK(kept_asleep >= 0.9 * sleeping);
  // A sleeper is held exactly where it is (one may have woken and slept again), and nothing in
  // the pile rearranges.
  CHECK(unmoved_sleepers >= 0.98 * kept_asleep);
  CHECK(most_moved < 0.05 * 0.2e-3);
  CHECK(after.size() == before.size());
}

TEST_CASE("a grain dropped on a sleeping pile wakes the grains it hits, not the far ones",
          "[dem][sleep]") {
  const Pile p = sleepy_pile();
  DemEngine engine(p.settings, p.grains);
  run_for(engine, 0.25);  // the pile asleep, the last grain on its way down
  const std::vector<char> asleep_before = engine.sleeping_flags();
  const HostGrains before = engine.host_grains();
  const auto row_before = rows_by_id(before);
  REQUIRE(before.v[row_before.at(p.dropped_id)][1] < -0.01);

  std::set<std::int64_t> woke, hit;
  std::array<double, 3> impact{};
  bool landed = false;
  int inconsistent = 0;
  const long long rebuilds_before = engine.rebuilds();
  for (int chunk = 0; chunk < 80; ++chunk) {  // 80 ms in chunks of 1 ms
    run_for(engine, 1e-3);
    inconsistent += inconsistent_sleepers(engine);
    const HostGrains now = engine.host_grains();
    const std::vector<char> asleep = engine.sleeping_flags();
    const auto row = rows_by_id(now);
    const std::size_t t = row.at(p.dropped_id);
    for (std::size_t i = 0; i < now.size(); ++i) {
      if (now.id[i] == p.dropped_id) continue;
      if (asleep_before[row_before.at(now.id[i])] && !asleep[i]) woke.insert(now.id[i]);
      if (distance(now.x[i], now.x[t], 3e-3, 1.6e-3) < now.radius[i] + now.radius[t] + 1e-7) {
        if (!landed) impact = now.x[t];
        landed = true;
        hit.insert(now.id[i]);
      }
    }
  }
  REQUIRE(landed);
  CHECK(engine.rebuilds() > rebuilds_before);  // with reorders (sleepy_pile), while grains sleep
  CHECK(inconsistent == 0);
  int hit_sleepers = 0, hit_woken = 0, far = 0, far_woken = 0;
  for (std::size_t i = 0; i < before.size(); ++i) {
    if (before.id[i] == p.dropped_id || !asleep_before[i]) continue;
    if (hit.count(before.id[i])) {
      ++hit_sleepers;
      if (woke.count(before.id[i])) ++hit_woken;
    }
    if (distance(before.x[i], impact, 3e-3, 1.6e-3) > 1e-3) {
      ++far;
      if (woke.count(before.id[i])) ++far_woken;
    }
  }
  INFO(hit_sleepers << " sleepers touched, " << hit_woken << " of them woke; " << far_woken
                    << " of " << far << " sleepers farther than 1 mm woke; " << woke.size()
                    << " woke in all");
  CHECK(hit_sleepers >= 1);
  CHECK(hit_woken == hit_sleepers);
  CHECK(far > 100);
  CHECK(far_woken <= 0.1 * far);
}

TEST_CASE("a collision with a sleeper keeps momentum but for the sleeper's first contact step",
          "[dem][sleep]") {
  // Zero gravity: grain A at rest falls asleep after 1 ms; grain B, 0.1 m/s, reaches it at 8 ms.
  const double r = 0.1e-3, speed = 0.1;
  DemSettings s = isolated_settings(0.5, 0.6);
  s.dt = 0.2 * rayleigh_time(r, s.material);
  HostGrains grains;
  grains.add({0, 0, 0}, r, {0, 0, 0});
  grains.add({-1e-3, 0.02e-3, 0}, r, {speed, 0, 0});  // slightly off-centre: friction acts too
  const auto momentum = [](const DemEngine& e) {
    const HostGrains h = e.host_grains();
    std::array<double, 3> p{};
    for (std::size_t i = 0; i < h.size(); ++i)
      for (int a = 0; a < 3; ++a) p[a] += std::pow(h.radius[i], 3) * h.v[i][a];  // ~ mass
    return p;
  };
  DemSettings awake = s;
  awake.sleep.enabled = false;
  s.sleep.enabled = true;
  DemEngine sleeping(s, grains), plain(awake, grains);
  run_for(sleeping, 5e-3);
  REQUIRE(sleeping.sleeping_grains() == 1);  // A, not the moving B
  run_for(sleeping, 7e-3);
  run_for(plain, 12e-3);
  CHECK(sleeping.sleeping_grains() == 0);  // B hit A and moved on
  const std::array<double, 3> p0{std::pow(r, 3) * speed, 0, 0};
  const std::array<double, 3> p_sleep = momentum(sleeping), p_plain = momentum(plain);
  CHECK(std::abs(p_plain[0] - p0[0]) < 1e-12 * p0[0]);

  // The impulse A misses is the pair's force in the step it wakes, at an overlap of at most
  // speed x dt (Hertz-Mindlin, docs/physics.md section 2.1: elastic plus normal and tangential
  // damping at the full speed, m* = m_B as A counts as fixed), over one step; as a momentum per
  // unit 4/3 pi rho.
  const kernels::dem::ContactModel m = make_contact_model(s.material, s.material, 0.5, 0.6, 0);
  const double delta = speed * s.dt, r_eff = r / 2, mass = 4.0 / 3 * M_PI * r * r * r * 2500;
  const double elastic = 4.0 / 3 * m.y_eff * std::sqrt(r_eff) * std::pow(delta, 1.5);
  const double damping = (std::abs(m.damping_normal) + std::abs(m.damping_tangential)) *
                         std::pow(r_eff * delta, 0.25) * std::sqrt(mass) * speed;
  const double bound = (elastic + damping) * s.dt / (4.0 / 3 * M_PI * 2500);
  const double lost = std::hypot(p_sleep[0] - p0[0], p_sleep[1], p_sleep[2]);
  INFO("momentum lost " << lost / p0[0] << " of the initial, bound " << bound / p0[0]);
  CHECK(lost > 0);  // A did sleep through the first contact step
  CHECK(lost <= bound);
  // Both grains come back as they would have without sleeping, up to that impulse.
  const HostGrains hs = sleeping.host_grains(), hp = plain.host_grains();
  for (std::size_t i = 0; i < hs.size(); ++i)
    for (int a = 0; a < 3; ++a)
      CHECK(std::abs(hs.v[i][a] - hp.v[i][a]) < 2 * bound / std::pow(r, 3));
}

TEST_CASE(
    "a woken grain gets its masses back exactly; a thrown grain is not put to sleep in "
    "mid-air",
    "[dem][sleep]") {
  DemSettings s = isolated_settings(0.5, 0.6);
  s.dt = 0.2 * rayleigh_time(0.1e-3, s.material);
  s.sleep.enabled = true;
  HostGrains grains;
  grains.add({0, 0, 0}, 0.1e-3, {0, 0, 0});
  grains.add({-0.5e-3, 0, 0}, 0.09e-3, {0.1, 0, 0});
  DemEngine engine(s, grains);
  engine.set_added_mass(0.5, 1000);
  const auto host_inverse_masses = [&] {  // by grain id
    const auto inv =
        Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), engine.grains().inv_mass);
    const auto id = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), engine.grains().id);
    std::vector<double> by_id(2);
    for (int i = 0; i < 2; ++i) by_id[id(i)] = inv(i);
    return by_id;
  };
  const std::vector<double> awake = host_inverse_masses();
  run_for(engine, 2e-3);
  REQUIRE(engine.sleeping_grains() == 1);
  CHECK(host_inverse_masses()[0] == 0);
  run_for(engine, 8e-3);  // the collision woke it
  REQUIRE(engine.sleeping_grains() == 0);
  CHECK(host_inverse_masses() == awake);

  DemSettings gravity = s;
  gravity.gravity = {0, -g, 0};
  gravity.sleep.quiet_speed = 0.01;  // 2 v / g = 2 ms at the apex
  gravity.sleep.quiet_time = 5e-3;
  CHECK_THROWS_WITH(DemEngine(gravity, grains),
                    Contains("grains.sleep_time = 0.005 s is less than 10 x the 0.00203874 s a "
                             "thrown grain spends below grains.sleep_speed = 0.01 m/s"));
}
