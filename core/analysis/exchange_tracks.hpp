// ExchangeTracks: the paths of the grains exchanged between dunes, put together on the host
// (docs/analyses.md, "Exchange tracks"). The device appends a point for every moving grain with an
// open departure at the track cadence (kernels/analysis/grain_motion.hpp, SampleTracks); at each
// read the points join their grain's trip, a trip that ends in an exchange becomes a track, and
// trips that closed without one are dropped. A trip keeps at most `points` points: when it would
// hold more, every second one is dropped and it takes every second sample from then on, so its
// points stay evenly spaced over the whole trip.
#pragma once

#include "kernels/analysis/grain_motion.hpp"

#include <cstdint>
#include <map>
#include <vector>

namespace barchan {

class Archive;

// The cadence is MotionSettings::track_every: the device samples, this class only assembles.
struct TrackSettings {
  int points = 200;             // the most points a track keeps
  long long max_tracks = 1000;  // the most tracks written in a run
};

struct TrackPoint {
  double time = 0;
  double x[3] = {0, 0, 0}, v[3] = {0, 0, 0}, force[3] = {0, 0, 0};
};

// The track of one exchange: its event and the points of its trip, in time order.
struct ExchangeTrack {
  kernels::analysis::ExchangeEvent event;
  std::vector<TrackPoint> points;
};

class ExchangeTracks {
 public:
  explicit ExchangeTracks(const TrackSettings& settings);

  // Points read from the device, in any order.
  void add(const std::vector<kernels::analysis::TrackSample>& samples);
  // The tracks of these exchanges (in their order) while fewer than max_tracks have been taken;
  // the others are counted in not_taken(). Their trips are released.
  std::vector<ExchangeTrack> take(const std::vector<kernels::analysis::ExchangeEvent>& events);
  // Releases the trips that are no longer open: `departure[id]` is the grain's open departure
  // time, negative for none.
  void release_closed(const std::vector<double>& departure);

  long long taken() const { return taken_; }
  long long not_taken() const { return not_taken_; }
  std::size_t trips() const { return trips_.size(); }
  const TrackSettings& settings() const { return settings_; }
  void serialize(Archive& a);

 private:
  struct Trip {
    double departure = 0;
    long long seen = 0;    // samples since the departure
    long long stride = 1;  // one point kept per this many samples
    std::vector<TrackPoint> points;
  };

  TrackSettings settings_;
  std::map<std::int64_t, Trip> trips_;  // by grain id
  long long taken_ = 0, not_taken_ = 0;
};

}  // namespace barchan
