// GrainMotion on grains whose motions are set by hand: one grain pushed above and below the
// threshold, and grains carried from one block-shaped dune to another (DuneTracker's map), directly
// or with a rest on the floor between.
#include "core/analysis/exchange_tracks.hpp"
#include "core/analysis/flow_averages.hpp"
#include "core/analysis/grain_motion.hpp"
#include "core/analysis/window_averages.hpp"
#include "tests/analysis/dune_test_helpers.hpp"

#include "base/errors.hpp"
#include "core/dem/grain_set.hpp"
#include "core/io/archive.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>

using namespace barchan;
using kernels::analysis::ExchangeEvent;

namespace {

using namespace dune_test;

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

  for (std::size_t k = 0; k < 4; ++k) g.force[first + k] = {1e-6 * double(k + 1), 0, -2e-6};
  kernels::dem::GrainViews grains = make_grain_views(g, 2500);
  // Track points every 10 ms, assembled by ExchangeTracks as the exchange output does.
  GrainMotion motion({0.01, 0, 0.01}, static_cast<std::int64_t>(g.size()), 64, 64);
  ExchangeTracks tracks(TrackSettings{200, 1000});
  motion.set_dune_map(tracker, dunes);
  motion.sample(grains, 0.05);  // all at rest
  for (std::size_t k = 0; k < 4; ++k) g.v[first + k] = {0.05, 0, 0};
  upload(g, grains);
  motion.sample(grains, 0.06);  // the four start on up
  // They land: on down's stoss side, on down past its crest, on the bare floor, back on up.
  const std::array<double, 3> landing[4] = {
      {0.0210, top, 0.0100}, {0.0228, top, 0.0100}, {0.0350, r, 0.0100}, {0.0140, top, 0.0050}};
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

  // One track point each, at 0.06, of the four on their way (0.05: at rest; 0.07: stopped), with
  // the resultant force.
  const std::vector<kernels::analysis::TrackSample> points = motion.take_tracks();
  REQUIRE(points.size() == 4);
  for (const auto& p : points) {
    CHECK(p.time == 0.06);
    CHECK(p.departure == 0.06);
    CHECK(p.v[0] == 0.05);
    const auto k = static_cast<std::size_t>(p.id - g.id[first]);
    CHECK(p.force[0] == Approx(1e-6 * double(k + 1)).epsilon(1e-12));
    CHECK(p.force[2] == Approx(-2e-6).epsilon(1e-12));
  }
  tracks.add(points);
  REQUIRE(tracks.take(events).size() == 2);
  // The trip back to up closed; the one resting on the floor stays open.
  tracks.release_closed(motion.open_departures());
  CHECK(tracks.trips() == 1);

  // The grain on the floor goes on and stops on down: it left up at 0.06 from 1 mm downstream of
  // (cx - a, cz) (up having moved 1 mm). The grain back on up leaves it again at 0.08, rests on the
  // floor, and stops on down at 0.11.
  const std::size_t on_floor = first + 2, back_on_up = first + 3;
  const auto step = [&](double time, std::size_t k, std::array<double, 3> at, double speed) {
    g.x[k] = at;
    g.v[k] = {speed, 0, 0};
    upload(g, grains);
    motion.sample(grains, time);
  };
  step(0.08, on_floor, landing[2], 0.05);
  step(0.08, back_on_up, landing[3], 0.05);
  step(0.09, on_floor, {0.0212, top, 0.0095}, 0);
  step(0.09, back_on_up, {0.0350, r, 0.0060}, 0);
  step(0.10, back_on_up, {0.0350, r, 0.0060}, 0.05);
  step(0.11, back_on_up, {0.0214, top, 0.0090}, 0);
  const std::vector<ExchangeEvent> later = motion.take_events();
  CHECK(motion.motions_started() == 7);
  CHECK(motion.motions_ended() == 7);
  REQUIRE(later.size() == 2);
  CHECK(later[0].id == g.id[on_floor]);
  CHECK(later[0].start_time == 0.06);
  CHECK(later[0].start_x == cx + 1e-3 - a);
  CHECK(later[0].end_time == 0.09);
  CHECK(later[0].on_stoss == 1);
  CHECK(std::abs(exchange_polar(later[0], tracker).angle_deg) == Approx(180).epsilon(1e-9));
  CHECK(later[1].id == g.id[back_on_up]);
  CHECK(later[1].start_time == 0.08);
  CHECK(later[1].start_x == landing[3][0]);
  CHECK(later[1].end_time == 0.11);

  // Their tracks: the floor grain's points at 0.06 and 0.08; the other's of its second trip only,
  // at 0.09 (still moving) and 0.10 (off the floor again), not its first trip's at 0.06.
  tracks.add(motion.take_tracks());
  const std::vector<ExchangeTrack> traced = tracks.take(later);
  REQUIRE(traced.size() == 2);
  const auto times = [](const ExchangeTrack& t) {
    std::vector<double> out;
    for (const TrackPoint& p : t.points) out.push_back(p.time);
    return out;
  };
  CHECK(traced[0].event.id == g.id[on_floor]);
  CHECK(times(traced[0]) == std::vector<double>{0.06, 0.08});
  CHECK(traced[0].points[1].x[0] == landing[2][0]);
  CHECK(traced[1].event.id == g.id[back_on_up]);
  CHECK(times(traced[1]) == std::vector<double>{0.09, 0.10});
  CHECK(tracks.trips() == 0);
  CHECK(tracks.taken() == 4);
}

TEST_CASE("A long trip's track keeps evenly spaced points, and tracks stop at track_max",
          "[motion]") {
  ExchangeTracks tracks(TrackSettings{4, 2});
  std::vector<kernels::analysis::TrackSample> samples;
  for (int n = 0; n < 13; ++n) {
    kernels::analysis::TrackSample s;
    s.id = 7;
    s.departure = 0.5;
    s.time = 0.5 + 0.01 * n;
    s.x[0] = n;
    samples.push_back(s);
  }
  // In two reads and out of order, as the device's threads leave them.
  std::reverse(samples.begin(), samples.begin() + 6);
  tracks.add({samples.begin(), samples.begin() + 6});
  tracks.add({samples.begin() + 6, samples.begin() + 10});
  // Through a checkpoint, then the last three samples.
  const std::string path =
      (std::filesystem::temp_directory_path() / "barchan_exchange_tracks.bin").string();
  {
    CheckpointWriter out(path);
    Archive a(out);
    tracks.serialize(a);
    out.commit();
  }
  ExchangeTracks loaded(TrackSettings{4, 2});
  {
    CheckpointReader in(path);
    Archive a(in);
    loaded.serialize(a);
    in.finish();
  }
  std::filesystem::remove(path);
  loaded.add({samples.begin() + 10, samples.end()});
  ExchangeEvent e;
  e.id = 7;
  e.start_time = 0.5;
  const std::vector<ExchangeTrack> one = loaded.take({e});
  REQUIRE(one.size() == 1);
  // Four points at most: 0-3, then 0, 2, 4, 6, then 0, 4, 8, 12.
  std::vector<double> x;
  for (const TrackPoint& p : one[0].points) x.push_back(p.x[0]);
  CHECK(x == std::vector<double>{0, 4, 8, 12});
  tracks = loaded;
  // A trip of another departure than the event's is no track of it.
  kernels::analysis::TrackSample s = samples[0];
  s.id = 8;
  tracks.add({s});
  e.id = 8;
  e.start_time = 0.25;
  CHECK(tracks.take({e}).empty());
  // Two tracks at most: the third exchange is counted, not traced.
  for (const std::int64_t id : {9, 10}) {
    s.id = id;
    tracks.add({s});
    e.id = id;
    e.start_time = s.departure;
    tracks.take({e});
  }
  CHECK(tracks.taken() == 2);
  CHECK(tracks.not_taken() == 1);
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

namespace {

// The up and down blocks of the exchange test, measured once: the dune map the windows use.
struct TwoDunes {
  HostGrains g;
  DuneTracker tracker{map_settings()};
  std::vector<DuneMeasure> dunes;
  TwoDunes() {
    add_block(g, 0.010, 0.004, 20, 3, 10, 0);  // up
    add_block(g, 0.020, 0.008, 15, 3, 12, 1);  // down
    dunes = tracker.measure(g, 0.0);
  }
};

void upload_forces(const HostGrains& host, kernels::dem::GrainViews& grains) {
  const auto f = Kokkos::create_mirror_view(grains.force);
  for (std::size_t i = 0; i < host.size(); ++i)
    for (int a = 0; a < 3; ++a) f(i, a) = host.force[i][a];
  Kokkos::deep_copy(grains.force, f);
}

std::size_t cell_index(const DuneTracker& t, double x, double z) {
  const double c = t.settings().cell;
  return static_cast<std::size_t>(std::floor(x / c)) * static_cast<std::size_t>(t.cells_z()) +
         static_cast<std::size_t>(std::floor(z / c));
}

}  // namespace

TEST_CASE("m_dot and q of prescribed moving grains equal their hand-computed values", "[windows]") {
  TwoDunes two;
  HostGrains& g = two.g;
  const double mass = 2500 * 4.0 / 3.0 * M_PI * r * r * r;
  const double cell = two.tracker.settings().cell;  // 0.4 mm
  // Three grains of up move through the window; the rest rest. Grain a stays in one cell, grain
  // b crosses into the next cell downstream and back, grain c stops half way.
  const std::size_t a = 0, b = 1, c = 2;
  WindowSettings settings;
  settings.windows = {{0.1, 0.5}};
  settings.slice_width = cell;  // one cell across
  GrainMotion motion({0.01, 0}, static_cast<std::int64_t>(g.size()), 16);
  WindowAverages windows(settings, two.tracker, static_cast<std::int64_t>(g.size()));
  kernels::dem::GrainViews grains = make_grain_views(g, 2500);
  motion.set_dune_map(two.tracker, two.dunes);
  const double xa = 0.0121, za = 0.0061;        // in one cell of up
  const double xb[] = {xa, xa + cell, xa, xa};  // cell, next cell, back, stays
  bool ended = false;
  for (int n = 0; n < 4; ++n) {
    const double t = 0.1 * (n + 1);  // 0.1 .. 0.4: all inside the window
    g.x[a] = {xa, 3 * d, za};
    g.v[a] = {0.05, 0, 0};
    g.x[b] = {xb[n], 3 * d, za};
    g.v[b] = {0.05, 0, 0};
    g.x[c] = {xa, 3 * d, za};
    g.v[c] = {n < 2 ? 0.05 : 0.0, 0, 0};
    upload(g, grains);
    motion.sample(grains, t);
    ended = windows.sample(grains, motion.moving(), t) || ended;
  }
  CHECK_FALSE(ended);
  CHECK(windows.sample(grains, motion.moving(), 0.5));  // 0.5 s ends it
  const WindowResult w = windows.finish(g, two.dunes);
  CHECK(w.complete);
  CHECK(w.samples == 4);
  const std::size_t home = cell_index(two.tracker, xa, za),
                    next = cell_index(two.tracker, xa + cell, za);
  REQUIRE(next == home + static_cast<std::size_t>(two.tracker.cells_z()));
  // Passages: a once, b twice into home and once into next, c once: 4 m in home, 1 m in next.
  CHECK(w.m_dot[home] == Approx(4 * mass / 0.4).epsilon(1e-12));
  CHECK(w.m_dot[next] == Approx(1 * mass / 0.4).epsilon(1e-12));
  // Moving grains per sample in home: 3, 2, 2, 2 (b away at the second sample, c stopped later).
  CHECK(w.moving_density[home] == Approx(9.0 / (4 * cell * cell)).epsilon(1e-12));
  CHECK(w.moving_vx[home] == Approx(0.05).epsilon(1e-12));
  // q on up's centreline slice (one cell across, through its centroid z = 5 mm): the column of
  // home does not lie on it (z = 6.1 mm), so choose the slice that does.
  const DuneWindow& up = w.dunes[0];
  REQUIRE(up.name == "up");
  CHECK(up.slice_width == Approx(cell).epsilon(1e-12));
  for (const double q : up.q) CHECK(q == 0.0);  // nothing moved on the centreline
  // The same grains moved along the centreline give q = m_dot / W there.
  WindowAverages centreline(settings, two.tracker, static_cast<std::int64_t>(g.size()));
  GrainMotion motion2({0.01, 0}, static_cast<std::int64_t>(g.size()), 16);
  motion2.set_dune_map(two.tracker, two.dunes);
  for (int n = 0; n < 4; ++n) {
    g.x[a] = {xa, 3 * d, 0.0051};
    g.x[b] = {xb[n], 3 * d, 0.0051};
    g.x[c] = {xa, 3 * d, 0.0051};
    g.v[c] = {n < 2 ? 0.05 : 0.0, 0, 0};
    upload(g, grains);
    motion2.sample(grains, 0.1 * (n + 1));
    centreline.sample(grains, motion2.moving(), 0.1 * (n + 1));
  }
  const WindowResult w2 = centreline.finish(g, two.dunes, false);
  CHECK_FALSE(w2.complete);
  CHECK(w2.window.end == 0.4);  // the last sample
  const DuneWindow& up2 = w2.dunes[0];
  double q_home = -1, q_next = -1;
  for (std::size_t k = 0; k < up2.x.size(); ++k) {
    if (std::abs(up2.x[k] - (std::floor(xa / cell) + 0.5) * cell) < 1e-9) q_home = up2.q[k];
    if (std::abs(up2.x[k] - (std::floor(xa / cell) + 1.5) * cell) < 1e-9) q_next = up2.q[k];
  }
  CHECK(q_home == Approx(4 * mass / 0.3 / cell).epsilon(1e-12));
  CHECK(q_next == Approx(1 * mass / 0.3 / cell).epsilon(1e-12));
  // Heights along the slice: the block's top, 3 d (the map of t = 0). x / L from the crest, the
  // first grain of the top layer at x = 10.1 mm, for the column centres 10.2 .. 13.8 mm; L = 4 mm.
  for (const double h : up2.height) CHECK(h == Approx(3 * d).epsilon(1e-12));
  REQUIRE(up2.x.size() == 10);
  CHECK(up2.x_over_L.front() == Approx((25.5 * cell - 0.0101) / 0.004).epsilon(1e-9));
  CHECK(up2.x_over_L.back() == Approx((34.5 * cell - 0.0101) / 0.004).epsilon(1e-9));
}

TEST_CASE("Force maps and histograms of prescribed forces", "[windows]") {
  TwoDunes two;
  HostGrains& g = two.g;
  // Every grain of up pushed by (1, 0, 2) uN but one by (5, 0, 6) uN; those of down by (3, 0, 0)
  // and (3, 0, -2) uN in turn, so down's F_z has mean -1 uN and standard deviation 1 uN.
  for (std::size_t i = 0; i < g.size(); ++i)
    g.force[i] = g.tag[i] == 0 ? std::array<double, 3>{1e-6, 0, 2e-6}
                               : std::array<double, 3>{3e-6, 0, i % 2 ? 0.0 : -2e-6};
  g.force[5] = {5e-6, 0, 6e-6};
  WindowSettings settings;
  settings.windows = {{0.0, 1.0}};
  settings.histogram_bins = 8;
  kernels::dem::GrainViews grains = make_grain_views(g, 2500);
  upload_forces(g, grains);
  GrainMotion motion({0.01, 0}, static_cast<std::int64_t>(g.size()), 16);
  WindowAverages windows(settings, two.tracker, static_cast<std::int64_t>(g.size()));
  for (int n = 0; n < 3; ++n) {
    motion.sample(grains, 0.25 * n);
    windows.sample(grains, motion.moving(), 0.25 * n);
  }
  const WindowResult w = windows.finish(g, two.dunes);
  const DuneWindow& up = w.dunes[0];
  const DuneWindow& down = w.dunes[1];
  CHECK(up.grains == 600);
  CHECK(down.grains == 540);
  CHECK(up.force_x_mean == Approx((599 * 1e-6 + 5e-6) / 600).epsilon(1e-12));
  CHECK(down.force_z_mean == Approx(-1e-6).epsilon(1e-12));
  CHECK(down.force_z_sd == Approx(1e-6).epsilon(1e-9));
  CHECK(up.force_z_sd == Approx(4e-6 * std::sqrt(599.0) / 600).epsilon(1e-9));
  // The histograms count every grain of the dune once.
  long long up_x = 0, down_z = 0;
  for (const long long n : up.force_x_histogram) up_x += n;
  for (const long long n : down.force_z_histogram) down_z += n;
  CHECK(up_x == up.grains);
  CHECK(down_z == down.grains);
  CHECK(w.force_x_edges.size() == 9);
  // The map: the cell of grain 5 averages its force with its neighbours' in that cell.
  const std::size_t c = cell_index(two.tracker, g.x[5][0], g.x[5][2]);
  long long in_cell = 0;
  double sum = 0;
  for (std::size_t i = 0; i < g.size(); ++i)
    if (cell_index(two.tracker, g.x[i][0], g.x[i][2]) == c) ++in_cell, sum += g.force[i][0];
  CHECK(w.force_x[c] == Approx(sum / static_cast<double>(in_cell)).epsilon(1e-12));
  const nlohmann::ordered_json report = window_report(w);
  CHECK(report["fz_sd_ratio_up_over_down"].get<double>() ==
        Approx(up.force_z_sd / 1e-6).epsilon(1e-9));
}

TEST_CASE(
    "The flow's window averages give the mean and covariance of prescribed fields in each "
    "dune's sub-box",
    "[windows]") {
  FluidSettings s;
  s.grid.nx = 16;
  s.grid.ny = 6;
  s.grid.nz = 8;
  s.grid.lx = 0.16;
  s.grid.ly = 0.02;
  s.grid.lz = 0.08;
  s.viscosity = 1e-6;
  s.density = 1000;
  s.subgrid.model = kernels::fluid::SubgridModel::none;
  s.forcing = FluidForcing::none;
  FluidSolver solver(s);
  FlowAverages flow(solver.grid());
  // Two samples: u = 1 and u = 3 m/s everywhere, v = w = 0: U = 2, u'u' = 1, the rest 0.
  flow.reset();
  for (const double u : {1.0, 3.0}) {
    Kokkos::deep_copy(solver.velocity().u, u);
    Kokkos::deep_copy(solver.velocity().v, 0.0);
    Kokkos::deep_copy(solver.velocity().w, 0.0);
    flow.sample(solver);
  }
  CHECK(flow.samples() == 2);
  // A dune 20 mm long and 10 mm wide at (15 mm, 75 mm): its box runs from 20 mm upstream to 40 mm
  // downstream, wrapped across x = 0 (cells of 10 mm), and 10 mm either side, wrapped across z.
  DuneMeasure dune;
  dune.name = "up";
  dune.grains = 1;
  dune.centroid_x = 0.015;
  dune.centroid_z = 0.075;
  dune.length = 0.02;
  dune.width = 0.01;
  const std::vector<DuneFlow> boxes = flow.finish({dune});
  REQUIRE(boxes.size() == 1);
  const DuneFlow& f = boxes[0];
  CHECK(f.nx == 7);  // cells -1 .. 5 of x: from -5 mm to 55 mm covers -10 .. 60 mm
  CHECK(f.x_nodes.front() == Approx(-0.01).margin(1e-12));
  CHECK(f.x_nodes.back() == Approx(0.06).margin(1e-12));
  CHECK(f.nz == 3);  // 65 .. 85 mm: cells 6, 7, 0 (wrapped)
  CHECK(f.z_nodes.front() == Approx(0.06).margin(1e-12));
  CHECK(f.ny == 6);
  REQUIRE(f.U.size() == static_cast<std::size_t>(f.nx * f.ny * f.nz));
  for (std::size_t c = 0; c < f.U.size(); ++c) {
    CHECK(f.U[c] == Approx(2.0).epsilon(1e-14));
    CHECK(f.uu[c] == Approx(1.0).epsilon(1e-14));
    CHECK(f.vv[c] == 0.0);
    CHECK(f.uv[c] == 0.0);
  }
}
