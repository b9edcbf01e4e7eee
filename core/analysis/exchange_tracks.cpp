// ExchangeTracks (see exchange_tracks.hpp).
#include "core/analysis/exchange_tracks.hpp"

#include "core/io/archive.hpp"

#include <algorithm>
#include <iterator>

namespace barchan {

using kernels::analysis::ExchangeEvent;
using kernels::analysis::TrackSample;

ExchangeTracks::ExchangeTracks(const TrackSettings& settings) : settings_(settings) {}

void ExchangeTracks::add(const std::vector<TrackSample>& samples) {
  std::vector<TrackSample> sorted = samples;  // the device's order depends on its threads
  std::sort(sorted.begin(), sorted.end(), [](const TrackSample& a, const TrackSample& b) {
    return a.id != b.id ? a.id < b.id : a.time < b.time;
  });
  for (const TrackSample& s : sorted) {
    auto found = trips_.find(s.id);
    if (found == trips_.end() || found->second.departure != s.departure) {
      Trip fresh;  // a new departure: an earlier trip of this grain closed without an exchange
      fresh.departure = s.departure;
      found = trips_.insert_or_assign(s.id, std::move(fresh)).first;
    }
    Trip& trip = found->second;
    const long long index = trip.seen++;
    if (index % trip.stride != 0) continue;
    if (static_cast<int>(trip.points.size()) >= settings_.points) {
      std::vector<TrackPoint> thinned;
      for (std::size_t k = 0; k < trip.points.size(); k += 2) thinned.push_back(trip.points[k]);
      trip.points = std::move(thinned);
      trip.stride *= 2;
      if (index % trip.stride != 0) continue;
    }
    TrackPoint p;
    p.time = s.time;
    std::copy(std::begin(s.x), std::end(s.x), p.x);
    std::copy(std::begin(s.v), std::end(s.v), p.v);
    std::copy(std::begin(s.force), std::end(s.force), p.force);
    trip.points.push_back(p);
  }
}

std::vector<ExchangeTrack> ExchangeTracks::take(const std::vector<ExchangeEvent>& events) {
  std::vector<ExchangeTrack> out;
  for (const ExchangeEvent& e : events) {
    const auto found = trips_.find(e.id);
    if (found == trips_.end() || found->second.departure != e.start_time) continue;  // no point
    if (taken_ < settings_.max_tracks) {
      out.push_back({e, std::move(found->second.points)});
      ++taken_;
    } else {
      ++not_taken_;
    }
    trips_.erase(found);
  }
  return out;
}

void ExchangeTracks::release_closed(const std::vector<double>& departure) {
  for (auto it = trips_.begin(); it != trips_.end();) {
    const auto id = static_cast<std::size_t>(it->first);
    const bool open = id < departure.size() && departure[id] == it->second.departure;
    it = open ? std::next(it) : trips_.erase(it);
  }
}

void ExchangeTracks::serialize(Archive& a) {
  // The trips flattened: per trip its id, departure, counters and number of points, then all
  // points in trip order.
  std::vector<std::int64_t> ids;
  std::vector<double> departures;
  std::vector<long long> seen, stride, counts;
  std::vector<TrackPoint> points;
  if (a.saving())
    for (const auto& [id, trip] : trips_) {
      ids.push_back(id);
      departures.push_back(trip.departure);
      seen.push_back(trip.seen);
      stride.push_back(trip.stride);
      counts.push_back(static_cast<long long>(trip.points.size()));
      points.insert(points.end(), trip.points.begin(), trip.points.end());
    }
  a.values("tracks.ids", ids);
  a.values("tracks.departures", departures);
  a.values("tracks.seen", seen);
  a.values("tracks.stride", stride);
  a.values("tracks.counts", counts);
  a.values("tracks.points", points);
  a.value("tracks.taken", taken_);
  a.value("tracks.not_taken", not_taken_);
  if (!a.loading()) return;
  trips_.clear();
  std::size_t at = 0;
  for (std::size_t k = 0; k < ids.size(); ++k) {
    Trip trip;
    trip.departure = departures[k];
    trip.seen = seen[k];
    trip.stride = stride[k];
    const auto n = static_cast<std::size_t>(counts[k]);
    trip.points.assign(points.begin() + static_cast<std::ptrdiff_t>(at),
                       points.begin() + static_cast<std::ptrdiff_t>(at + n));
    at += n;
    trips_.emplace(ids[k], std::move(trip));
  }
}

}  // namespace barchan
