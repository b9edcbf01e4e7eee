// exchange.csv: one row per grain that left one dune and stopped in another (grain_motion.hpp),
// with where and when its motion started, in polar coordinates about the source dune's centroid,
// and where and when it ended; summary.json's results.exchange counts them per pair of dunes
// (docs/outputs.md). With motion.track_every, tracks.csv holds the paths of the exchanged grains
// (core/analysis/exchange_tracks.hpp). Every step samples the grains on the device; the rows are
// read at each new dune map of dunes.csv, before each checkpoint and at the end.
#pragma once

#include "core/analysis/exchange_tracks.hpp"
#include "core/analysis/grain_motion.hpp"
#include "core/io/output_files.hpp"
#include "core/output/dunes.hpp"
#include "core/output/output.hpp"

#include <vector>

namespace barchan {

class ExchangeOutput final : public Output {
 public:
  ExchangeOutput(const DunesOutput& dunes, const MotionSettings& motion,
                 const TrackSettings& tracks, std::int64_t id_capacity, std::int64_t event_capacity,
                 std::int64_t track_capacity)
      : dunes_(dunes),
        motion_(motion, id_capacity, event_capacity, track_capacity),
        tracks_(tracks) {}

  const char* phase() const override { return "exchange"; }
  void start(const Simulation& simulation, const OutputStart& start) override;
  bool due(const Simulation&, const RunMoment&) const override { return true; }
  void write(const Simulation& simulation, const RunMoment& now) override;
  void close(const Simulation&) override;
  void flush() override;
  void serialize(Archive& a) override;
  void report(nlohmann::ordered_json& results) const override;

  static std::string csv_header();
  static std::string tracks_header();
  const GrainMotion& motion() const { return motion_; }

 private:
  void write_events();  // the recorded events to exchange.csv and the counts, tracks to tracks.csv
  void write_tracks(const std::vector<kernels::analysis::ExchangeEvent>& events);
  bool tracking() const { return motion_.settings().track_every > 0; }

  const DunesOutput& dunes_;
  GrainMotion motion_;
  ExchangeTracks tracks_;
  long long mapped_measures_ = 0;  // the tracker's measure whose map is on the device
  // Exchanged grains and those of them that stopped on the target's stoss side, per (from, to)
  // as from * dunes + to.
  std::vector<long long> exchanged_, on_stoss_;
  CsvFile file_, tracks_file_;  // open on rank 0 only
};

}  // namespace barchan
