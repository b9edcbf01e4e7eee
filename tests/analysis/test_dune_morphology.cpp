// DuneTracker on grain sets whose dunes are known by construction: rectangular blocks of grains on
// a lattice, moved, split, exchanged and wrapped across the periodic boundary.
#include "base/errors.hpp"
#include "core/analysis/dune_morphology.hpp"
#include "tests/analysis/dune_test_helpers.hpp"

#include <catch2/catch.hpp>

#include <cmath>

using namespace barchan;

namespace {

using namespace dune_test;

const DuneMeasure& named(const std::vector<DuneMeasure>& m, const std::string& name) {
  for (const DuneMeasure& x : m)
    if (x.name == name) return x;
  FAIL("no dune named " << name);
  return m.front();
}

}  // namespace

TEST_CASE("Two blocks are the up and down dunes with their exact sizes", "[dunes]") {
  HostGrains g;
  add_block(g, 0.010, 0.004, 20, 3, 10, 0);  // up: 4 mm x 0.6 mm x 2 mm
  add_block(g, 0.020, 0.008, 15, 4, 12, 1);  // down: 3 mm x 0.8 mm x 2.4 mm
  g.add({0.030, r, 0.010}, r, {}, {}, 1);    // a loose grain on the floor: in no dune
  DuneTracker tracker(map_settings());
  const auto m = tracker.measure(g, 1.0);
  REQUIRE(m.size() == 2);
  const DuneMeasure& up = named(m, "up");
  const DuneMeasure& down = named(m, "down");
  CHECK(up.pile_tag == 0);
  CHECK(down.pile_tag == 1);
  CHECK(up.grains == 600);
  CHECK(down.grains == 720);
  CHECK(up.length == Approx(20 * d).epsilon(1e-12));
  CHECK(up.width == Approx(10 * d).epsilon(1e-12));
  CHECK(up.height == Approx(3 * d).epsilon(1e-12));
  CHECK(down.length == Approx(15 * d).epsilon(1e-12));
  CHECK(down.width == Approx(12 * d).epsilon(1e-12));
  CHECK(down.height == Approx(4 * d).epsilon(1e-12));
  CHECK(up.mass == Approx(600 * 2500 * 4.0 / 3.0 * M_PI * r * r * r).epsilon(1e-12));
  CHECK(up.centroid_x == Approx(0.010 + 10 * d).epsilon(1e-12));
  CHECK(up.centroid_z == Approx(0.004 + 5 * d).epsilon(1e-12));
  // The initial pile centroid includes every grain of the tag (the loose one too).
  CHECK(std::abs(up.displacement_x) < 1e-15);
  CHECK(down.displacement_x < 0);  // the loose grain pulled down's pile centroid downstream
  CHECK(up.lost_at_outlet == 0);
  CHECK(up.received_from_other_piles == 0);
}

TEST_CASE("A dune keeps its name as it moves past the other, and exchanges are counted",
          "[dunes]") {
  HostGrains g;
  add_block(g, 0.010, 0.004, 10, 3, 10, 0);
  add_block(g, 0.020, 0.012, 10, 3, 10, 1);
  DuneTracker tracker(map_settings());
  tracker.measure(g, 2.0);

  // Up moves 15 mm downstream (past down's x, at another z); 30 of its grains are lost at the
  // outlet (removed), and a column of 3 x 3 x 3 of down's grains moves onto up.
  HostGrains later;
  later.next_id = g.next_id;
  for (std::size_t i = 0; i < g.size(); ++i) {
    auto x = g.x[i];
    if (g.tag[i] == 0) {
      if (g.id[i] < 30) continue;  // left at the outlet
      x[0] += 0.015;
    }
    later.x.push_back(x);
    later.v.push_back({});
    later.omega.push_back({});
    later.force.push_back({});
    later.torque.push_back({});
    later.radius.push_back(g.radius[i]);
    later.id.push_back(g.id[i]);
    later.tag.push_back(g.tag[i]);
    later.fixed.push_back(0);
  }
  // 27 grains of down (its last ids) placed as a 3 x 3 x 3 block on top of up's block.
  int moved = 0;
  for (std::size_t i = later.size(); i-- > 0 && moved < 27;) {
    if (later.tag[i] != 1) continue;
    const int a = moved % 3, b = (moved / 3) % 3, c = moved / 9;
    later.x[i] = {0.025 + r + a * d, r + (3 + c) * d, 0.004 + r + b * d};
    ++moved;
  }
  const auto m = tracker.measure(later, 3.0);
  const DuneMeasure& up = named(m, "up");
  const DuneMeasure& down = named(m, "down");
  CHECK(up.displacement_x == Approx(0.015).margin(2 * d));
  CHECK(up.centroid_x > down.centroid_x);  // the names follow the grains, not the x order
  CHECK(up.lost_at_outlet == 30);
  CHECK(up.received_from_other_piles == 27);
  CHECK(down.lost_to_other_dunes == 27);
  CHECK(down.grains == 300 - 27);
  CHECK(up.height == Approx(6 * d).epsilon(1e-12));
}

TEST_CASE("Dunes report their centroid separation and a celerity fitted over the window",
          "[dunes]") {
  // Two rigid blocks in a box periodic along x, at different z: up moves 6 mm/s past down, so its
  // C_x passes half the box (20 mm) and wraps; down moves 1 mm/s until t = 2 s and 3 mm/s after.
  // Over a window of 2.5 s the fit at t = 4 s sees the rows of t = 2, 3, 4: exactly 6 and 3 mm/s.
  DuneMapSettings s = map_settings();
  s.periodic_x = true;
  s.celerity_window = 2.5;
  const double lx = s.box_hi[0];
  const auto at = [&](double t) {
    const double up_x = 0.010 + 0.006 * t;
    const double down_x = 0.020 + (t <= 2 ? 0.001 * t : 0.002 + 0.003 * (t - 2));
    HostGrains g;
    add_block(g, up_x, 0.004, 20, 3, 10, 0);
    add_block(g, down_x, 0.008, 15, 4, 12, 1);
    for (auto& x : g.x) x[0] = std::fmod(x[0], lx);
    return g;
  };
  DuneTracker tracker(s);
  const auto first = tracker.measure(at(0), 0);
  // Centroids (0.010 + 10 d, 0.004 + 5 d) and (0.020 + 7.5 d, 0.008 + 6 d).
  const double separation = std::hypot(0.010 - 2.5 * d, 0.004 + d);
  CHECK(named(first, "up").separation == Approx(separation).epsilon(1e-9));
  CHECK(named(first, "down").separation == Approx(separation).epsilon(1e-9));
  CHECK(std::isnan(named(first, "up").celerity));  // one row: no slope yet
  std::vector<DuneMeasure> last;
  for (int t = 1; t <= 4; ++t) last = tracker.measure(at(t), t);
  const DuneMeasure& up = named(last, "up");
  CHECK(up.displacement_x == Approx(0.024 - lx).epsilon(1e-9));  // C_x wrapped at half the box
  CHECK(up.celerity == Approx(0.006).epsilon(1e-9));
  CHECK(named(last, "down").celerity == Approx(0.003).epsilon(1e-9));
  // Down gone (a lone sheet of its grains): it is absent, with no celerity; up has no neighbour.
  HostGrains alone;
  add_block(alone, 0.010 + 0.006 * 5, 0.004, 20, 3, 10, 0);
  add_block(alone, 0.002, 0.012, 15, 1, 12, 1);
  for (auto& x : alone.x) x[0] = std::fmod(x[0], lx);
  const auto gone = tracker.measure(alone, 5);
  CHECK(named(gone, "down").grains == 0);
  CHECK(std::isnan(named(gone, "down").celerity));
  CHECK(std::isnan(named(gone, "up").separation));
  CHECK(named(gone, "up").celerity == Approx(0.006).epsilon(1e-9));
  // Without a window the fit takes every row: down's five rows (0, 1, 2, 5, 8 mm) give 2 mm/s.
  s.celerity_window = 0;
  DuneTracker all_rows(s);
  for (int t = 0; t <= 4; ++t) last = all_rows.measure(at(t), t);
  CHECK(named(last, "down").celerity == Approx(0.002).epsilon(1e-9));
  CHECK(named(last, "up").celerity == Approx(0.006).epsilon(1e-9));
}

TEST_CASE("Two dunes that touch for a while and part get both their names back", "[dunes]") {
  HostGrains apart;
  add_block(apart, 0.010, 0.004, 10, 3, 10, 0);
  add_block(apart, 0.020, 0.004, 8, 3, 10, 1);
  HostGrains touching = apart;
  add_block(touching, 0.010 + 10 * d, 0.004, 40, 3, 10, 0);  // a bridge of up's grains between them
  DuneTracker tracker(map_settings());
  tracker.measure(apart, 4.0);
  const auto merged = tracker.measure(touching, 5.0);
  CHECK(named(merged, "up").grains == 300 + 240 + 1200);  // one component: most of it was up
  CHECK(named(merged, "down").grains == 0);
  const auto parted = tracker.measure(apart, 6.0);
  CHECK(named(parted, "up").grains == 300);
  CHECK(named(parted, "down").grains == 240);
  CHECK(named(parted, "down").pile_tag == 1);
}

TEST_CASE("A dune across the periodic spanwise boundary stays whole", "[dunes]") {
  HostGrains g;
  const DuneMapSettings s = map_settings();
  // 10 grains wide in z, 5 on each side of z = 0 (the upper half placed just below z = lz).
  add_block(g, 0.010, 0.0, 10, 3, 5, 0);
  add_block(g, 0.010, s.box_hi[2] - 5 * d, 10, 3, 5, 0);
  DuneTracker tracker(s);
  const auto m = tracker.measure(g, 7.0);
  REQUIRE(m.size() == 1);
  CHECK(m[0].name == "dune");
  CHECK(m[0].grains == 300);
  CHECK(m[0].width == Approx(10 * d).epsilon(1e-9));
  // The centroid is on the boundary: z = 0 or z = lz.
  const double to_boundary = std::min(m[0].centroid_z, s.box_hi[2] - m[0].centroid_z);
  CHECK(to_boundary < 1e-12);

  // Wider than half the span, away from the boundary: 60 grains (12 mm of the 20 mm span).
  HostGrains wide;
  add_block(wide, 0.010, 0.002, 10, 3, 60, 0);
  const auto w = DuneTracker(s).measure(wide, 8.0);
  CHECK(w[0].width == Approx(60 * d).epsilon(1e-9));
  CHECK(w[0].centroid_z == Approx(0.002 + 30 * d).epsilon(1e-9));
}

TEST_CASE("Single layers and small patches are not dunes; a vanished dune is absent", "[dunes]") {
  HostGrains g;
  add_block(g, 0.010, 0.004, 30, 1, 30, 0);  // a sheet one grain thick
  add_block(g, 0.025, 0.004, 2, 3, 2, 1);    // 12 grains: below min_grains
  DuneTracker tracker(map_settings());
  const auto m = tracker.measure(g, 9.0);
  REQUIRE(m.size() == 2);
  for (const DuneMeasure& x : m) {
    CHECK(x.grains == 0);
    CHECK(std::isnan(x.length));
  }
  CHECK(DuneTracker::csv_rows(1.5, m).find("1.5,up,0,0,") == 0);
}

TEST_CASE("The dune map refuses a cell or height that is not positive", "[dunes]") {
  DuneMapSettings s = map_settings();
  s.cell = 0;
  CHECK_THROWS_AS(DuneTracker(s), InputError);
}
