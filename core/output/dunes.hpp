// dunes.csv: the dunes found and measured from the grains (dune_morphology.hpp) at t = 0, every
// dunes.every of simulated time and at the last step of a finished run; the last rows also go to
// summary.json's results.dunes.
#pragma once

#include "core/analysis/dune_morphology.hpp"
#include "core/io/output_files.hpp"
#include "core/output/output.hpp"

#include <vector>

namespace barchan {

class DunesOutput final : public Output {
 public:
  DunesOutput(const DuneMapSettings& map, double every)
      : tracker_(map), cadence_(Cadence::simulated_time(every)) {}

  const char* phase() const override { return "dunes"; }
  void start(const Simulation& simulation, const OutputStart& start) override;
  bool due(const Simulation& simulation, const RunMoment& now) const override;
  void write(const Simulation& simulation, const RunMoment& now) override;
  void close(const Simulation&) override { file_.flush(); }
  void serialize(Archive& a) override;
  void report(nlohmann::ordered_json& results) const override;

  // The tracker and its last measures (exchange.hpp reads its map).
  const DuneTracker& tracker() const { return tracker_; }
  const std::vector<DuneMeasure>& last() const { return last_; }

 private:
  DuneTracker tracker_;
  Cadence cadence_;
  CsvFile file_;  // open on rank 0 only
  std::vector<DuneMeasure> last_;
};

}  // namespace barchan
