// GrainMotion on grains whose motions are set by hand: one grain pushed above and below the
// threshold, and grains carried from one block-shaped dune to another (DuneTracker's map).
#include "core/analysis/grain_motion.hpp"

#include "base/errors.hpp"
#include "core/dem/grain_set.hpp"

#include <catch2/catch.hpp>

#include <cmath>

using namespace barchan;
using kernels::analysis::ExchangeEvent;

namespace {

constexpr double r = 1e-4;  // grain radius [m]
constexpr double d = 2 * r;

DuneMapSettings map_settings() {
  DuneMapSettings s;
  s.cell = 2 * d;
  s.min_height = 1.5 * d;
  s.min_grains = 20;
  s.box_lo = {0, 0, 0};
  s.box_hi = {0.04, 0.01, 0.02};
  s.periodic_z = true;
  s.density = 2500;
  return s;
}

// A block of nx x ny x nz touching grains with its lower corner at (x0, 0, z0), origin tag `tag`.
void add_block(HostGrains& g, double x0, double z0, int nx, int ny, int nz, int tag) {
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      for (int k = 0; k < nz; ++k)
        g.add({x0 + r + i * d, r + j * d, z0 + r + k * d}, r, {}, {}, tag);
}

// The host grains onto the device grains (same rows).
void upload(const HostGrains& host, kernels::dem::GrainViews& grains) {
  const auto x = Kokkos::create_mirror_view(grains.x);
  const auto v = Kokkos::create_mirror_view(grains.v);
  for (std::size_t i = 0; i < host.size(); ++i)
    for (int a = 0; a < 3; ++a) {
      x(i, a) = host.x[i][a];
      v(i, a) = host.v[i][a];
    }
  Kokkos::deep_copy(grains.x, x);
  Kokkos::deep_copy(grains.v, v);
}

}  // namespace

TEST_CASE("A grain pushed above and then below the threshold makes exactly one motion",
          "[motion]") {
  HostGrains g;
  g.add({0.01, r, 0.01}, r);
  kernels::dem::GrainViews grains = make_grain_views(g, 2500);
  // Speeds at t = 0, 1, 2, ... ms against a threshold of 1 cm/s: rest, a push, a dip below for
  // 0.5 ms, a second push, then rest.
  const double speeds[] = {0, 0.02, 0.005, 0.02, 0.0, 0.0, 0.0, 0.0};
  const double times[] = {0, 1e-3, 2e-3, 2.5e-3, 3e-3, 4e-3, 5e-3, 6e-3};
  auto run = [&](double debounce) {
    GrainMotion motion({0.01, debounce}, 1, 16);
    for (int n = 0; n < 8; ++n) {
      g.v[0] = {speeds[n], 0, 0};
      upload(g, grains);
      motion.sample(grains, times[n]);
    }
    return std::array<long long, 2>{motion.motions_started(), motion.motions_ended()};
  };
  // With a 1 ms debounce the 0.5 ms dip does not end the motion: one motion, ended at 3 ms and
  // confirmed at 4 ms.
  CHECK(run(1e-3) == std::array<long long, 2>{1, 1});
  // Without one the dip ends it and the second push starts another.
  CHECK(run(0) == std::array<long long, 2>{2, 2});
  // A debounce longer than the rest that follows leaves the motion open.
  CHECK(run(5e-3) == std::array<long long, 2>{1, 0});
}

TEST_CASE("Grains carried from one dune to the other give the expected exchange events",
          "[motion]") {
  HostGrains g;
  add_block(g, 0.010, 0.004, 20, 3, 10, 0);  // up: centre (0.012, 0.005)
  add_block(g, 0.020, 0.008, 15, 3, 12, 1);  // down
  // The down dune's crest: a grain standing on its middle.
  g.add({0.0225, 3 * d + r, 0.0092}, r, {}, {}, 1);
  // Four grains on top of up, symmetric about its centre, a = 1.2 mm from it.
  const double a = 1.2e-3, cx = 0.012, cz = 0.005, top = 3 * d + r;
  const std::size_t first = g.size();
  g.add({cx + a, top, cz}, r, {}, {}, 0);
  g.add({cx, top, cz + a}, r, {}, {}, 0);
  g.add({cx - a, top, cz}, r, {}, {}, 0);
  g.add({cx, top, cz - a}, r, {}, {}, 0);

  DuneTracker tracker(map_settings());
  tracker.measure(g, 0.0);  // fixes the piles' centroids and radii
  // Up moves 1 mm downstream before the grains start: their source displacement is (1 mm, 0).
  for (std::size_t i = 0; i < g.size(); ++i)
    if (g.tag[i] == 0) g.x[i][0] += 1e-3;
  const std::vector<DuneMeasure> dunes = tracker.measure(g, 0.05);
  REQUIRE(tracker.names() == std::vector<std::string>{"up", "down"});
  REQUIRE(dunes[0].centroid_x == Approx(cx + 1e-3).epsilon(1e-12));
  REQUIRE(dunes[1].crest_x == Approx(0.0225).epsilon(1e-12));

  kernels::dem::GrainViews grains = make_grain_views(g, 2500);
  GrainMotion motion({0.01, 0}, static_cast<std::int64_t>(g.size()), 64);
  motion.set_dune_map(tracker, dunes);
  motion.sample(grains, 0.05);  // all at rest
  for (std::size_t k = 0; k < 4; ++k) g.v[first + k] = {0.05, 0, 0};
  upload(g, grains);
  motion.sample(grains, 0.06);  // the four start on up
  // They land: on down's stoss side, on down past its crest, on the bare floor, back on up.
  const std::array<double, 3> landing[4] = {
      {0.0210, top, 0.0100}, {0.0228, top, 0.0100}, {0.0350, r, 0.0100}, {0.0140, top, 0.0060}};
  for (std::size_t k = 0; k < 4; ++k) {
    g.x[first + k] = landing[k];
    g.v[first + k] = {0, 0, 0};
  }
  upload(g, grains);
  motion.sample(grains, 0.07);

  const std::vector<ExchangeEvent> events = motion.take_events();
  CHECK(motion.motions_started() == 4);
  CHECK(motion.motions_ended() == 4);
  REQUIRE(events.size() == 2);  // the floor and the return to up are no exchange
  const double expected_angle[2] = {0.0, 90.0};
  for (std::size_t k = 0; k < 2; ++k) {
    const ExchangeEvent& e = events[k];
    CHECK(e.id == g.id[first + k]);
    CHECK(e.from == 0);
    CHECK(e.to == 1);
    CHECK(e.start_time == 0.06);
    CHECK(e.end_time == 0.07);
    CHECK(e.end_x == landing[k][0]);
    CHECK(e.on_stoss == (k == 0 ? 1 : 0));
    const ExchangePolar p = exchange_polar(e, tracker);
    CHECK(p.angle_deg == Approx(expected_angle[k]).margin(1e-9));
    CHECK(p.r_over_R * tracker.initial_radius(0) == Approx(a).epsilon(1e-9));
    CHECK(p.source_displacement_x == Approx(1e-3).epsilon(1e-9));
    CHECK(p.source_displacement_z == Approx(0).margin(1e-12));
  }
  CHECK(motion.take_events().empty());  // the buffer was emptied
}

TEST_CASE("More exchange events than the buffer holds stop the run instead of being lost",
          "[motion]") {
  HostGrains g;
  add_block(g, 0.010, 0.004, 10, 3, 10, 0);
  add_block(g, 0.020, 0.008, 10, 3, 10, 1);
  DuneTracker tracker(map_settings());
  const std::vector<DuneMeasure> dunes = tracker.measure(g, 0.0);
  kernels::dem::GrainViews grains = make_grain_views(g, 2500);
  GrainMotion motion({0.01, 0}, static_cast<std::int64_t>(g.size()), 2);
  motion.set_dune_map(tracker, dunes);
  // Three grains of up start, and stop on down.
  for (std::size_t i = 0; i < 3; ++i) g.v[i] = {0.05, 0, 0};
  upload(g, grains);
  motion.sample(grains, 0.01);
  for (std::size_t i = 0; i < 3; ++i) {
    g.x[i] = {0.021 + i * d, 3 * d, 0.009};
    g.v[i] = {0, 0, 0};
  }
  upload(g, grains);
  motion.sample(grains, 0.02);
  CHECK_THROWS_AS(motion.take_events(), RunError);
}
