// GrainMotion: the moving grains of a run and the grains they carry from one dune to another
// (docs/analyses.md, "Moving grains and exchange"). It owns the device state of
// kernels/analysis/grain_motion.hpp: each grain's motion by global id, the tracker's top-view map
// as last uploaded, and the buffers of exchange events and track points. sample() launches its
// kernels and reads nothing back; take_events() and take_tracks() are the host reads, at the
// tracker's cadence.
#pragma once

#include "core/analysis/dune_morphology.hpp"
#include "kernels/analysis/grain_motion.hpp"

#include <cstdint>
#include <vector>

namespace barchan {

class Archive;

struct MotionSettings {
  double threshold_speed = 0;  // a grain moves while |v| exceeds it [m/s]
  double debounce = 0;         // a motion ends only after this long below the threshold [s]
  double track_every = 0;      // cadence of the exchange tracks' points [s] (0: none)
};

// An exchange event as exchange.csv gives it: the start in polar coordinates about the source
// dune's centroid at the start (angle from the flow direction +x, towards +z; radius over the
// source pile's initial radius R), and that centroid's displacement from the initial pile's.
struct ExchangePolar {
  double angle_deg = 0;  // in (-180, 180]
  double r_over_R = 0;
  double source_displacement_x = 0, source_displacement_z = 0;  // r_c - r_0 [m]
};
ExchangePolar exchange_polar(const kernels::analysis::ExchangeEvent& event,
                             const DuneTracker& tracker);

class GrainMotion {
 public:
  // `id_capacity`: one above the largest grain id; `event_capacity`: exchange events the buffer
  // holds between two reads; `track_capacity`: track points it holds between two reads (used
  // when settings.track_every > 0).
  GrainMotion(const MotionSettings& settings, std::int64_t id_capacity, std::int64_t event_capacity,
              std::int64_t track_capacity = 0);

  // Puts the tracker's last map and its dunes' centroids and crests on the device.
  void set_dune_map(const DuneTracker& tracker, const std::vector<DuneMeasure>& dunes);
  // One sample of every grain at `time` [s] (one kernel launch, a second at the track cadence;
  // nothing read back).
  void sample(const kernels::dem::GrainViews& grains, double time);
  // The events recorded since the last call, ordered by the time they were recorded and grain
  // id, and the buffer emptied. Throws RunError when more were recorded than it holds.
  std::vector<kernels::analysis::ExchangeEvent> take_events();
  // The track points recorded since the last call (in the device's order), and the buffer
  // emptied. Throws RunError when more were recorded than it holds.
  std::vector<kernels::analysis::TrackSample> take_tracks();
  // Per grain id: the time its open departure began, negative for none.
  std::vector<double> open_departures() const;
  // Motions started and ended since the run began (read from the device).
  long long motions_started() const;
  long long motions_ended() const;
  const MotionSettings& settings() const { return settings_; }
  // Per grain id: 1 while it moves (as of the last sample).
  const Kokkos::View<std::uint8_t*, MemSpace>& moving() const { return state_.moving; }
  std::int64_t id_capacity() const { return static_cast<std::int64_t>(state_.moving.extent(0)); }

  // The grains' motion states, the map and the counters (the buffer is empty after take_events,
  // which the output calls before every checkpoint).
  void serialize(Archive& a);

 private:
  MotionSettings settings_;
  kernels::analysis::MotionState state_;
  kernels::analysis::DuneLabelMap map_;
  kernels::analysis::MotionCounters counters_;
  Kokkos::View<kernels::analysis::ExchangeEvent*, MemSpace> events_;
  Kokkos::View<kernels::analysis::TrackSample*, MemSpace> tracks_;
  Kokkos::View<long long, MemSpace> track_count_;
  long long track_tick_ = -1;  // the last track cadence tick sampled
};

}  // namespace barchan
