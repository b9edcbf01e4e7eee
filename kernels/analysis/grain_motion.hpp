// Moving grains and the grains exchanged between dunes, sampled on the device (docs/analyses.md,
// "Moving grains and exchange"). Once per run step every grain's speed is compared with the motion
// threshold. Each grain's motion state is kept by its global id, so the DEM's reorders and the
// removals at an open outlet leave it intact. A motion starts at the first sample above the
// threshold; it ends at the first sample below it that the next `debounce` seconds of samples
// confirm (a shorter dip does not end it). At its start the motion records the dune under the grain
// (the dune cell of the tracker's latest top-view map) and that dune's centroid. A grain that
// leaves a dune keeps that departure through any motions that start on the bare floor, until one
// ends in a dune's cells: if that dune is another, the grain appends one ExchangeEvent to a buffer
// through an atomic index (its start is the departure, its end that last motion's). At the track
// cadence a second kernel appends a point (position, velocity, force) for every moving grain with
// an open departure. No value travels to the host here: the host reads both buffers at the
// tracker's cadence.
#pragma once

#include "base/kokkos_compat.hpp"
#include "kernels/dem/grains.hpp"

#include <cstdint>

namespace barchan::kernels::analysis {

// The tracker's top-view map on the device: the dune index of each cell, -1 where there is no
// followed dune, and per dune its centroid (x, z) and the x of its crest (the highest grain top).
struct DuneLabelMap {
  Kokkos::View<int*, MemSpace> label;               // index cx * cells_z + cz
  Kokkos::View<real* [3], MemSpace> dune;           // centroid x, centroid z, crest x [m]
  real lo_x = 0, lo_z = 0, cell = 1, length_x = 1;  // map origin, cell edge, box length in x [m]
  int cells_x = 1, cells_z = 1;
  bool periodic_x = false;

  // The dune under (x, z), -1 for none; positions beyond the map take its edge cells, as the
  // tracker's binning does.
  KOKKOS_INLINE_FUNCTION int dune_at(real x, real z) const {
    int cx = static_cast<int>(compat::math::floor((x - lo_x) / cell));
    int cz = static_cast<int>(compat::math::floor((z - lo_z) / cell));
    cx = cx < 0 ? 0 : (cx >= cells_x ? cells_x - 1 : cx);
    cz = cz < 0 ? 0 : (cz >= cells_z ? cells_z - 1 : cz);
    return label(cx * cells_z + cz);
  }
  // Whether x lies upstream of dune d's crest (the shorter way round a periodic x).
  KOKKOS_INLINE_FUNCTION bool upstream_of_crest(int d, real x) const {
    real dx = x - dune(d, 2);
    if (periodic_x && dx > real(0.5) * length_x) dx -= length_x;  // both lie in the box
    if (periodic_x && dx < real(-0.5) * length_x) dx += length_x;
    return dx < 0;
  }
};

// One grain that left dune `from` and stopped in dune `to` (indices of the tracker's names).
struct ExchangeEvent {
  std::int64_t id = -1;
  int from = -1, to = -1;
  real start_time = 0, start_x = 0, start_z = 0;  // where and when it left `from`
  real centroid_x = 0, centroid_z = 0;            // the source dune's centroid then
  real end_time = 0, end_x = 0, end_z = 0;        // its last motion's first sample below
  real recorded = 0;                              // the sample that confirmed the end
  int on_stoss = 0;                               // 1: it stopped upstream of the target's crest
};

// Per global id (extent: one above the largest id).
struct MotionState {
  Kokkos::View<std::uint8_t*, MemSpace> moving;
  Kokkos::View<real*, MemSpace> below_since;   // first sample below the threshold (-1: above)
  Kokkos::View<real* [2], MemSpace> below_at;  // (x, z) there
  Kokkos::View<real*, MemSpace> start_time;
  Kokkos::View<real* [2], MemSpace> start_at;        // (x, z)
  Kokkos::View<real* [2], MemSpace> start_centroid;  // the source dune's centroid (x, z)
  Kokkos::View<int*, MemSpace> start_dune;           // the open departure's dune, -1: none
};

// Counters on the device: events appended since the last read (may pass the buffer's extent, which
// the host then reports), and motions started and ended since the run began.
struct MotionCounters {
  Kokkos::View<long long*, MemSpace> count;  // extent 3
  static constexpr int events = 0, started = 1, ended = 2;
};

// One sample of every grain at `time` (the functor of a RangePolicy over the grains).
struct SampleMotion {
  dem::GrainViews grains;
  MotionState state;
  DuneLabelMap map;
  Kokkos::View<ExchangeEvent*, MemSpace> events;
  MotionCounters counters;
  real threshold2 = 0;  // squared threshold speed [m^2/s^2]
  real debounce = 0;    // [s]
  real time = 0;        // [s]

  KOKKOS_INLINE_FUNCTION void operator()(const int i) const {
    const std::int64_t id = grains.id(i);
    if (id < 0 || id >= static_cast<std::int64_t>(state.moving.extent(0))) return;
    const real vx = grains.v(i, 0), vy = grains.v(i, 1), vz = grains.v(i, 2);
    const bool above = vx * vx + vy * vy + vz * vz > threshold2;
    const real x = grains.x(i, 0), z = grains.x(i, 2);
    if (!state.moving(id)) {
      if (!above) return;
      state.moving(id) = 1;
      state.below_since(id) = -1;
      Kokkos::atomic_increment(&counters.count(MotionCounters::started));
      const int d = map.dune_at(x, z);
      // A grain on its way from a dune that rested on the floor keeps its departure.
      if (d < 0 && state.start_dune(id) >= 0) return;
      state.start_time(id) = time;
      state.start_at(id, 0) = x;
      state.start_at(id, 1) = z;
      state.start_dune(id) = d;
      state.start_centroid(id, 0) = d >= 0 ? map.dune(d, 0) : real(0);
      state.start_centroid(id, 1) = d >= 0 ? map.dune(d, 1) : real(0);
      return;
    }
    if (above) {
      state.below_since(id) = -1;
      return;
    }
    if (state.below_since(id) < 0) {
      state.below_since(id) = time;
      state.below_at(id, 0) = x;
      state.below_at(id, 1) = z;
    }
    if (time - state.below_since(id) < debounce) return;
    state.moving(id) = 0;
    Kokkos::atomic_increment(&counters.count(MotionCounters::ended));
    const int from = state.start_dune(id);
    const real end_x = state.below_at(id, 0), end_z = state.below_at(id, 1);
    const int to = map.dune_at(end_x, end_z);
    if (to < 0) return;         // on the floor: a departure stays open until it stops in a dune
    state.start_dune(id) = -1;  // it stopped in a dune: its next motion is a new departure
    if (from < 0 || from == to) return;
    const long long slot = Kokkos::atomic_fetch_add(&counters.count(MotionCounters::events), 1LL);
    if (slot >= static_cast<long long>(events.extent(0))) return;  // the host reports the overflow
    ExchangeEvent e;
    e.id = id;
    e.from = from;
    e.to = to;
    e.start_time = state.start_time(id);
    e.start_x = state.start_at(id, 0);
    e.start_z = state.start_at(id, 1);
    e.centroid_x = state.start_centroid(id, 0);
    e.centroid_z = state.start_centroid(id, 1);
    e.end_time = state.below_since(id);
    e.end_x = end_x;
    e.end_z = end_z;
    e.recorded = time;
    e.on_stoss = map.upstream_of_crest(to, end_x) ? 1 : 0;
    events(slot) = e;
  }
};

// One point of an exchange track: a grain on its way from a dune (an open departure) while it
// moves, with its resultant force m_p a.
struct TrackSample {
  std::int64_t id = -1;
  real departure = 0;  // when the open departure began [s]: which trip the point belongs to
  real time = 0;
  real x[3] = {0, 0, 0}, v[3] = {0, 0, 0}, force[3] = {0, 0, 0};
};

// One track sample of every moving grain with an open departure, after SampleMotion at the same
// time (the functor of a RangePolicy over the grains), appended through an atomic index.
struct SampleTracks {
  dem::GrainViews grains;
  MotionState state;
  Kokkos::View<TrackSample*, MemSpace> samples;
  Kokkos::View<long long, MemSpace> count;  // appended since the last read (may pass the extent)
  real time = 0;

  KOKKOS_INLINE_FUNCTION void operator()(const int i) const {
    const std::int64_t id = grains.id(i);
    if (id < 0 || id >= static_cast<std::int64_t>(state.moving.extent(0))) return;
    if (!state.moving(id) || state.start_dune(id) < 0) return;
    const long long slot = Kokkos::atomic_fetch_add(&count(), 1LL);
    if (slot >= static_cast<long long>(samples.extent(0))) return;  // the host reports it
    TrackSample s;
    s.id = id;
    s.departure = state.start_time(id);
    s.time = time;
    // The resultant m_p a = m_p F / (m_p + C_vm rho_f V) (inv_mass holds the added mass).
    const real share = grains.mass(i) * grains.inv_mass(i);
    for (int a = 0; a < 3; ++a) {
      s.x[a] = grains.x(i, a);
      s.v[a] = grains.v(i, a);
      s.force[a] = share * grains.force(i, a);
    }
    samples(slot) = s;
  }
};

}  // namespace barchan::kernels::analysis
