// The window averages of [windows] (window_averages.hpp), written into DIR/windows/ at each
// window's end (docs/analyses.md, "Window averages"):
//   window_K.h5          the maps of window K (1-based): m_dot, moving_density, moving_vx,
//                        moving_vz, force_x, force_z and the dune labels, as arrays [cz][cx]
//                        (x fastest), with the grid and the window as attributes;
//   windows.xmf          every window's maps as one series for ParaView (time: the window's
//   middle); profiles.csv         per window and dune the centreline slice: x, x / L, h, m_dot and
//   q; force_histograms.csv per window and dune the histograms of the grains' mean F_x and F_z;
//   flow_K.h5, flow_<dune>.xmf  with a fluid: the water's mean velocity and second moments in a
//                        sub-box around each dune (flow_averages.hpp), sampled every
//                        windows.flow_every steps.
// summary.json's results.windows lists each window's report. It samples every step after the
// motion sample of exchange.hpp, whose moving flags it reads.
#pragma once

#include "core/analysis/flow_averages.hpp"
#include "core/analysis/window_averages.hpp"
#include "core/dem/dem_engine.hpp"
#include "core/io/output_files.hpp"
#include "core/output/dunes.hpp"
#include "core/output/exchange.hpp"
#include "core/output/output.hpp"

#include <array>
#include <memory>
#include <string>
#include <vector>

namespace barchan {

class WindowsOutput final : public Output {
 public:
  // Throws InputError when this build has no HDF5 (`origin`: the scene key, for the message).
  // `fluid`: the flow averaged every `flow_every` steps (null or 0: no flow statistics).
  WindowsOutput(const WindowSettings& settings, const DunesOutput& dunes,
                const ExchangeOutput& exchange, std::int64_t id_capacity, const FluidSolver* fluid,
                long long flow_every, const std::string& origin);

  const char* phase() const override { return "windows"; }
  void start(const Simulation& simulation, const OutputStart& start) override;
  bool due(const Simulation&, const RunMoment&) const override { return true; }
  void write(const Simulation& simulation, const RunMoment& now) override;
  // A window still open at the end is written as it stands, marked incomplete.
  void close(const Simulation& simulation) override;
  void flush() override;
  void serialize(Archive& a) override;
  void report(nlohmann::ordered_json& results) const override;

 private:
  void write_window(const WindowResult& result, int number);
  void write_flow(const std::vector<DuneFlow>& flows, int number, double middle);
  void finish_window(const DemEngine& dem, bool complete);
  std::string xdmf_grid(int number, double time) const;

  const DunesOutput& dunes_;
  const ExchangeOutput& exchange_;
  WindowAverages averages_;
  std::unique_ptr<FlowAverages> flow_;
  long long flow_every_ = 0;
  long long flow_steps_ = 0;  // steps of the open window so far
  bool flow_open_ = false;
  std::vector<std::string> flow_dunes_;  // the dunes with a flow_<dune>.xmf
  // (window, index in flow_dunes_, nx, ny, nz, middle time) of every sub-box written
  std::vector<std::array<double, 6>> flow_written_;
  std::string directory_;
  CsvFile profiles_, histograms_;               // open on rank 0 only
  std::vector<std::array<double, 2>> written_;  // (number, middle time) of each window so far
  std::vector<std::string> reports_;            // results.windows so far, as one-line JSON
};

}  // namespace barchan
