// timeseries.csv: one row of the run's diagnostics every output.timeseries_every steps and at the
// last step of a finished run: step, time, dt, then the columns of each module the scene has
// (grains, fluid, coupling; docs/outputs.md lists them).
#pragma once

#include "core/io/output_files.hpp"
#include "core/output/output.hpp"

#include <string>
#include <vector>

namespace barchan {

class TimeseriesOutput final : public Output {
 public:
  explicit TimeseriesOutput(long long every) : cadence_(Cadence::steps(every)) {}

  const char* phase() const override { return "output"; }
  void start(const Simulation& simulation, const OutputStart& start) override;
  bool due(const Simulation& simulation, const RunMoment& now) const override;
  void write(const Simulation& simulation, const RunMoment& now) override;
  void close(const Simulation&) override { file_.flush(); }
  void flush() override { file_.flush(); }

  static std::vector<std::string> columns(const Simulation& simulation);
  static std::vector<double> row(const Simulation& simulation);

 private:
  Cadence cadence_;
  TimeSeriesWriter file_;  // open on rank 0 only
};

}  // namespace barchan
