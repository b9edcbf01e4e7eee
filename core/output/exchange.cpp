// The exchange.csv output (see exchange.hpp).
#include "core/output/exchange.hpp"

#include "core/io/run_log.hpp"
#include "core/simulation/simulation.hpp"
#include "core/system/parallel.hpp"

#include <fmt/format.h>

#include <filesystem>

namespace barchan {

std::string ExchangeOutput::csv_header() {
  return "time_s,grain_id,from_dune,to_dune,start_time_s,start_x_m,start_z_m,start_angle_deg,"
         "start_r_over_R,source_displacement_x_m,source_displacement_z_m,end_time_s,end_x_m,"
         "end_z_m,end_on_stoss\n";
}

std::string ExchangeOutput::tracks_header() {
  return "time_s,grain_id,from_dune,to_dune,point_time_s,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s,fx_N,"
         "fy_N,fz_N\n";
}

void ExchangeOutput::start(const Simulation&, const OutputStart& start) {
  if (!parallel::is_root()) return;
  const auto open = [&](CsvFile& file, const char* name, const std::string& header) {
    const std::string path = (std::filesystem::path(start.dir) / name).string();
    if (!start.same_directory) {
      file.open(path, header);
      return;
    }
    const long long dropped = file.open_after(path, header, start.time * (1 + 1e-10));
    if (dropped > 0)
      start.log->line(fmt::format("{}: {} rows after step {} dropped (they are computed again)",
                                  name, dropped, start.step));
  };
  open(file_, "exchange.csv", csv_header());
  if (tracking()) open(tracks_file_, "tracks.csv", tracks_header());
}

void ExchangeOutput::write(const Simulation& simulation, const RunMoment& now) {
  // Events so far were classified on the map they were recorded with; then the new map goes up.
  if (dunes_.tracker().measures() != mapped_measures_) {
    write_events();
    motion_.set_dune_map(dunes_.tracker(), dunes_.last());
    mapped_measures_ = dunes_.tracker().measures();
  }
  // Every grain (decomposed: gathered on every rank, so that each holds every grain's motion by
  // id and the same events; docs/numerics.md, "Spatial decomposition of the DEM").
  motion_.sample(simulation.dem()->all_grains(), now.time);
}

void ExchangeOutput::write_events() {
  const std::vector<kernels::analysis::ExchangeEvent> events = motion_.take_events();
  if (tracking()) write_tracks(events);
  if (events.empty()) return;
  const DuneTracker& tracker = dunes_.tracker();
  const std::size_t dunes = tracker.names().size();
  exchanged_.resize(dunes * dunes, 0);
  on_stoss_.resize(dunes * dunes, 0);
  std::string rows;
  for (const auto& e : events) {
    const auto from = static_cast<std::size_t>(e.from), to = static_cast<std::size_t>(e.to);
    ++exchanged_[from * dunes + to];
    on_stoss_[from * dunes + to] += e.on_stoss;
    const ExchangePolar p = exchange_polar(e, tracker);
    rows += fmt::format(
        "{:.12g},{},{},{},{:.12g},{:.9g},{:.9g},{:.6g},{:.6g},{:.9g},{:.9g},{:.12g},{:.9g},{:.9g},{"
        "}\n",
        e.recorded, e.id, tracker.names()[from], tracker.names()[to], e.start_time, e.start_x,
        e.start_z, p.angle_deg, p.r_over_R, p.source_displacement_x, p.source_displacement_z,
        e.end_time, e.end_x, e.end_z, e.on_stoss);
  }
  file_.append(rows);
}

void ExchangeOutput::write_tracks(const std::vector<kernels::analysis::ExchangeEvent>& events) {
  tracks_.add(motion_.take_tracks());
  const std::vector<ExchangeTrack> tracks = tracks_.take(events);
  tracks_.release_closed(motion_.open_departures());
  const std::vector<std::string>& names = dunes_.tracker().names();
  std::string rows;
  for (const ExchangeTrack& t : tracks)
    for (const TrackPoint& p : t.points)
      rows += fmt::format(
          "{:.12g},{},{},{},{:.12g},{:.9g},{:.9g},{:.9g},{:.6g},{:.6g},{:.6g},{:.6g},"
          "{:.6g},{:.6g}\n",
          t.event.recorded, t.event.id, names[static_cast<std::size_t>(t.event.from)],
          names[static_cast<std::size_t>(t.event.to)], p.time, p.x[0], p.x[1], p.x[2], p.v[0],
          p.v[1], p.v[2], p.force[0], p.force[1], p.force[2]);
  if (!rows.empty()) tracks_file_.append(rows);
}

void ExchangeOutput::flush() {
  write_events();
  file_.flush();
  if (tracking()) tracks_file_.flush();
}

void ExchangeOutput::close(const Simulation&) {
  flush();
}

void ExchangeOutput::serialize(Archive& a) {
  motion_.serialize(a);
  a.value("exchange.mapped_measures", mapped_measures_);
  a.values("exchange.exchanged", exchanged_);
  a.values("exchange.on_stoss", on_stoss_);
  if (tracking()) tracks_.serialize(a);
}

void ExchangeOutput::report(nlohmann::ordered_json& results) const {
  const std::vector<std::string>& names = dunes_.tracker().names();
  const std::size_t dunes = names.size();
  nlohmann::ordered_json out{{"threshold_speed_m_s", motion_.settings().threshold_speed},
                             {"debounce_s", motion_.settings().debounce},
                             {"motions_started", motion_.motions_started()},
                             {"motions_ended", motion_.motions_ended()}};
  if (tracking())
    out["tracks"] = {{"every_s", motion_.settings().track_every},
                     {"written", tracks_.taken()},
                     {"not_written", tracks_.not_taken()}};
  auto count = [&](const std::vector<long long>& v, std::size_t from, std::size_t to) {
    return from * dunes + to < v.size() ? v[from * dunes + to] : 0LL;
  };
  nlohmann::ordered_json pairs = nlohmann::ordered_json::array();
  for (std::size_t from = 0; from < dunes; ++from)
    for (std::size_t to = 0; to < dunes; ++to)
      if (from != to)
        pairs.push_back({{"from", names[from]},
                         {"to", names[to]},
                         {"grains", count(exchanged_, from, to)},
                         {"on_stoss", count(on_stoss_, from, to)}});
  out["pairs"] = pairs;
  // The initial piles the start positions are measured from (exchange.csv's r / R and r_c - r_0).
  nlohmann::ordered_json piles = nlohmann::ordered_json::array();
  for (std::size_t d = 0; d < dunes; ++d)
    piles.push_back({{"dune", names[d]},
                     {"centroid_x_m", dunes_.tracker().origin(static_cast<int>(d))[0]},
                     {"centroid_z_m", dunes_.tracker().origin(static_cast<int>(d))[1]},
                     {"radius_m", dunes_.tracker().initial_radius(static_cast<int>(d))}});
  out["piles"] = piles;
  if (dunes == 2 && names[0] == "up" && names[1] == "down") {
    const long long up_to_down = count(exchanged_, 0, 1);
    out["up_to_down"] = up_to_down;
    out["down_to_up"] = count(exchanged_, 1, 0);
    out["stoss_share_up_to_down"] =
        up_to_down > 0 ? nlohmann::ordered_json(static_cast<double>(count(on_stoss_, 0, 1)) /
                                                static_cast<double>(up_to_down))
                       : nlohmann::ordered_json(nullptr);
  }
  results["exchange"] = out;
  results["modules"].push_back("exchange");
}

}  // namespace barchan
