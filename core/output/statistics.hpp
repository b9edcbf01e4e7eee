// The channel statistics (channel_statistics.hpp) as an output: sampled every
// fluid.statistics_every steps from fluid.statistics_from on, written as fluid_statistics.csv at
// the end (when it has samples), and the time-averaged wall units added to results.fluid.
#pragma once

#include "core/analysis/channel_statistics.hpp"
#include "core/output/output.hpp"

#include <string>

namespace barchan {

class StatisticsOutput final : public Output {
 public:
  StatisticsOutput(const FluidSolver& fluid, double from, long long every)
      : fluid_(fluid), statistics_(fluid.grid()), from_(from), cadence_(Cadence::steps(every)) {}

  const char* phase() const override { return "statistics"; }
  void start(const Simulation&, const OutputStart& start) override { dir_ = start.dir; }
  bool due(const Simulation&, const RunMoment& now) const override {
    return cadence_.due(now) && now.time >= from_;
  }
  void write(const Simulation&, const RunMoment&) override { statistics_.sample(fluid_); }
  void close(const Simulation&) override;  // fluid_statistics.csv
  void serialize(Archive& a) override { statistics_.serialize(a); }
  void report(nlohmann::ordered_json& results) const override;

 private:
  const FluidSolver& fluid_;  // the Simulation's, which outlives the outputs
  ChannelStatistics statistics_;
  double from_;
  Cadence cadence_;
  std::string dir_;
};

}  // namespace barchan
