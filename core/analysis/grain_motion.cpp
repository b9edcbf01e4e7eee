// GrainMotion (see grain_motion.hpp).
#include "core/analysis/grain_motion.hpp"

#include "base/errors.hpp"
#include "core/io/archive.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace barchan {

using kernels::analysis::ExchangeEvent;
using kernels::analysis::MotionCounters;
using kernels::analysis::TrackSample;

namespace {

constexpr double pi = 3.14159265358979323846;

// The first `n` entries of a device buffer, on the host. A buffer that was asked to hold more
// (its atomic index passed the extent) is a RunError: `overflow` with the count and the extent.
template <class T>
std::vector<T> read_first(const Kokkos::View<T*, MemSpace>& buffer, long long n,
                          const char* overflow) {
  const auto capacity = static_cast<long long>(buffer.extent(0));
  if (n > capacity) throw RunError(fmt::format(fmt::runtime(overflow), n, capacity));
  std::vector<T> out(static_cast<std::size_t>(n));
  if (n == 0) return out;
  const auto host = Kokkos::create_mirror_view_and_copy(
      HostSpace(), Kokkos::subview(buffer, std::make_pair(0LL, n)));
  for (long long k = 0; k < n; ++k) out[static_cast<std::size_t>(k)] = host(k);
  return out;
}

}  // namespace

ExchangePolar exchange_polar(const ExchangeEvent& e, const DuneTracker& tracker) {
  const DuneMapSettings& s = tracker.settings();
  const double lx = s.box_hi[0] - s.box_lo[0], lz = s.box_hi[2] - s.box_lo[2];
  const double dx = minimal_image(e.start_x - e.centroid_x, lx, s.periodic_x);
  const double dz = minimal_image(e.start_z - e.centroid_z, lz, s.periodic_z);
  const auto& origin = tracker.origin(e.from);
  ExchangePolar p;
  p.angle_deg = std::atan2(dz, dx) * 180 / pi;
  p.r_over_R = std::hypot(dx, dz) / tracker.initial_radius(e.from);
  p.source_displacement_x = minimal_image(e.centroid_x - origin[0], lx, s.periodic_x);
  p.source_displacement_z = minimal_image(e.centroid_z - origin[1], lz, s.periodic_z);
  return p;
}

GrainMotion::GrainMotion(const MotionSettings& settings, std::int64_t id_capacity,
                         std::int64_t event_capacity, std::int64_t track_capacity)
    : settings_(settings) {
  const auto n = static_cast<std::size_t>(std::max<std::int64_t>(id_capacity, 0));
  state_.moving = decltype(state_.moving)("motion.moving", n);
  state_.below_since = decltype(state_.below_since)("motion.below_since", n);
  state_.below_at = decltype(state_.below_at)("motion.below_at", n);
  state_.start_time = decltype(state_.start_time)("motion.start_time", n);
  state_.start_at = decltype(state_.start_at)("motion.start_at", n);
  state_.start_centroid = decltype(state_.start_centroid)("motion.start_centroid", n);
  state_.start_dune = decltype(state_.start_dune)("motion.start_dune", n);
  Kokkos::deep_copy(state_.below_since, -1.0);
  Kokkos::deep_copy(state_.start_dune, -1);
  counters_.count = decltype(counters_.count)("motion.counters", 3);
  events_ = decltype(events_)("motion.events",
                              static_cast<std::size_t>(std::max<std::int64_t>(event_capacity, 1)));
  const bool tracks = settings.track_every > 0;
  tracks_ = decltype(tracks_)(
      "motion.tracks",
      tracks ? static_cast<std::size_t>(std::max<std::int64_t>(track_capacity, 1)) : 0);
  track_count_ = decltype(track_count_)("motion.track_count");
  map_.label = decltype(map_.label)("motion.map_label", 1);
  map_.dune = decltype(map_.dune)("motion.map_dunes", 1);
  Kokkos::deep_copy(map_.label, -1);
}

void GrainMotion::set_dune_map(const DuneTracker& tracker, const std::vector<DuneMeasure>& dunes) {
  const DuneMapSettings& s = tracker.settings();
  const std::vector<int>& cells = tracker.cell_dunes();
  if (cells.empty()) return;  // nothing measured yet
  map_.lo_x = s.box_lo[0];
  map_.lo_z = s.box_lo[2];
  map_.cell = s.cell;
  map_.length_x = s.box_hi[0] - s.box_lo[0];
  map_.periodic_x = s.periodic_x;
  map_.cells_x = tracker.cells_x();
  map_.cells_z = tracker.cells_z();
  if (map_.label.extent(0) != cells.size())
    map_.label = decltype(map_.label)("motion.map_label", cells.size());
  const auto label = Kokkos::create_mirror_view(map_.label);
  for (std::size_t c = 0; c < cells.size(); ++c) label(c) = cells[c];
  Kokkos::deep_copy(map_.label, label);
  // An absent dune holds no cell, so its row is never read; it is kept finite for checkpoints.
  const std::size_t n = std::max<std::size_t>(dunes.size(), 1);
  if (map_.dune.extent(0) != n) map_.dune = decltype(map_.dune)("motion.map_dunes", n);
  const auto table = Kokkos::create_mirror_view(map_.dune);
  for (std::size_t d = 0; d < dunes.size(); ++d) {
    const bool present = dunes[d].grains > 0;
    table(d, 0) = present ? dunes[d].centroid_x : 0.0;
    table(d, 1) = present ? dunes[d].centroid_z : 0.0;
    table(d, 2) = present ? dunes[d].crest_x : 0.0;
  }
  Kokkos::deep_copy(map_.dune, table);
}

void GrainMotion::sample(const kernels::dem::GrainViews& grains, double time) {
  kernels::analysis::SampleMotion sample{grains, state_, map_, events_, counters_};
  sample.threshold2 = settings_.threshold_speed * settings_.threshold_speed;
  sample.debounce = settings_.debounce;
  sample.time = time;
  Kokkos::parallel_for("analysis::sample_motion", RangePolicy(0, grains.count), sample);
  if (!(settings_.track_every > 0)) return;
  // One point per cadence tick: at the first run step at or past it.
  const auto tick = static_cast<long long>(std::floor(time / settings_.track_every + 1e-9));
  if (tick <= track_tick_) return;
  track_tick_ = tick;
  kernels::analysis::SampleTracks points{grains, state_, tracks_, track_count_};
  points.time = time;
  Kokkos::parallel_for("analysis::sample_tracks", RangePolicy(0, grains.count), points);
}

std::vector<TrackSample> GrainMotion::take_tracks() {
  if (tracks_.extent(0) == 0) return {};
  long long recorded = 0;
  Kokkos::deep_copy(recorded, track_count_);
  std::vector<TrackSample> out = read_first(
      tracks_, recorded,
      "exchange tracks: {} points since the last dune map, more than the {} the buffer holds; "
      "make dunes.every shorter or motion.track_every longer");
  Kokkos::deep_copy(track_count_, 0LL);
  return out;
}

std::vector<double> GrainMotion::open_departures() const {
  const auto dune = Kokkos::create_mirror_view_and_copy(HostSpace(), state_.start_dune);
  const auto time = Kokkos::create_mirror_view_and_copy(HostSpace(), state_.start_time);
  std::vector<double> out(dune.extent(0));
  for (std::size_t id = 0; id < out.size(); ++id) out[id] = dune(id) >= 0 ? time(id) : -1.0;
  return out;
}

std::vector<ExchangeEvent> GrainMotion::take_events() {
  const auto counts = Kokkos::create_mirror_view_and_copy(HostSpace(), counters_.count);
  const long long recorded = counts(MotionCounters::events);
  std::vector<ExchangeEvent> out = read_first(
      events_, recorded,
      "exchange analysis: {} grains changed dunes since the last dune map, more than the {} the "
      "buffer holds; make dunes.every shorter");
  Kokkos::deep_copy(Kokkos::subview(counters_.count, MotionCounters::events), 0LL);
  // The atomic slots' order depends on the threads; the file's does not.
  std::sort(out.begin(), out.end(), [](const ExchangeEvent& a, const ExchangeEvent& b) {
    return a.recorded != b.recorded ? a.recorded < b.recorded : a.id < b.id;
  });
  return out;
}

long long GrainMotion::motions_started() const {
  const auto counts = Kokkos::create_mirror_view_and_copy(HostSpace(), counters_.count);
  return counts(MotionCounters::started);
}

long long GrainMotion::motions_ended() const {
  const auto counts = Kokkos::create_mirror_view_and_copy(HostSpace(), counters_.count);
  return counts(MotionCounters::ended);
}

void GrainMotion::serialize(Archive& a) {
  a.value("motion.threshold_speed", settings_.threshold_speed);
  a.value("motion.debounce", settings_.debounce);
  a.value("motion.track_tick", track_tick_);
  a.view("motion.moving", state_.moving);
  a.view("motion.below_since", state_.below_since);
  a.view("motion.below_at", state_.below_at);
  a.view("motion.start_time", state_.start_time);
  a.view("motion.start_at", state_.start_at);
  a.view("motion.start_centroid", state_.start_centroid);
  a.view("motion.start_dune", state_.start_dune);
  a.view("motion.counters", counters_.count, Archive::Extents::fixed);
  a.view("motion.map_label", map_.label);
  a.view("motion.map_dunes", map_.dune);
  a.value("motion.map_lo_x", map_.lo_x);
  a.value("motion.map_lo_z", map_.lo_z);
  a.value("motion.map_cell", map_.cell);
  a.value("motion.map_length_x", map_.length_x);
  a.value("motion.map_cells_x", map_.cells_x);
  a.value("motion.map_cells_z", map_.cells_z);
  a.value("motion.map_periodic_x", map_.periodic_x);
}

}  // namespace barchan
