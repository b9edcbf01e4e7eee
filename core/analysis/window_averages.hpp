// WindowAverages: the paper's averages over time windows (Lima et al. 2024, "Motion of grains and
// mass exchange" and "Forces"; docs/analyses.md, "Window averages"), accumulated on the device by
// kernels/analysis/windows.hpp on the top-view grid of the dune map, and turned into results at
// each window's end: maps of the mass flow rate m_dot of moving grains, their density and mean
// velocity, and the mean resultant forces <F_x>, <F_z>; per dune its centreline slice (the height
// h(x / L) with the origin at the crest, m_dot and q = m_dot / W_slice along it) and the
// distribution of its grains' mean forces.
#pragma once

#include "core/analysis/dune_morphology.hpp"
#include "kernels/analysis/windows.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace barchan {

class Archive;

struct TimeWindow {
  double start = 0, end = 0;  // [s]
};

struct WindowSettings {
  std::vector<TimeWindow> windows;  // in order, not overlapping
  double slice_width = 1.2e-3;      // the centreline slice's width [m]
  int histogram_bins = 40;
};

// One dune over one window.
struct DuneWindow {
  std::string name;
  double slice_width = 0;  // the slice's actual width: its cells across z times the cell [m]
  // Along the slice, one entry per map column x of the dune: the column centre [m], (x - crest) /
  // L, the height h above the floor [m] (the dune map at the window's end), m_dot [kg/s] and q =
  // m_dot / slice_width [kg/(m s)].
  std::vector<double> x, x_over_L, height, m_dot, q;
  // Its grains (by the map at the window's end) and their mean resultant forces [N].
  long long grains = 0;
  double force_x_mean = 0, force_x_sd = 0, force_z_mean = 0, force_z_sd = 0;
  std::vector<long long> force_x_histogram, force_z_histogram;  // over the window's bin edges
};

struct WindowResult {
  TimeWindow window;     // the end is the last sample's time when the run ended inside it
  bool complete = true;  // false: the run ended before the window's end
  long long samples = 0;
  int cells_x = 0, cells_z = 0;
  double cell = 0, lo_x = 0, lo_z = 0;  // the grid [m]
  // Per cell (index cx * cells_z + cz); NaN where no grain was there to average.
  std::vector<double> m_dot;                 // mass of moving grains passing, per second [kg/s]
  std::vector<double> moving_density;        // moving grains per area, time-averaged [1/m^2]
  std::vector<double> moving_vx, moving_vz;  // their mean velocity [m/s]
  std::vector<double> force_x, force_z;      // mean resultant force on a grain there [N]
  std::vector<double> force_x_edges, force_z_edges;  // histogram bin edges, shared by the dunes [N]
  std::vector<DuneWindow> dunes;
};

class WindowAverages {
 public:
  // `tracker`: the dune map whose grid the windows use (its settings fix the grid);
  // `id_capacity`: one above the largest grain id.
  WindowAverages(const WindowSettings& settings, const DuneTracker& tracker,
                 std::int64_t id_capacity);

  // A sample at `time` of the grains, `moving` by id (GrainMotion::moving(), already sampled at
  // this time): opens the window that starts, adds to the open one (one kernel launch, nothing
  // read back). Returns true when this time ends the open window: call finish() then.
  bool sample(const kernels::dem::GrainViews& grains,
              const Kokkos::View<std::uint8_t*, MemSpace>& moving, double time);
  bool open() const { return open_; }
  // The open window's results, `grains` and the tracker's last map `dunes` placing each grain in
  // its dune; the sums are cleared for the next window. `complete`: false when the run ends first.
  WindowResult finish(const HostGrains& grains, const std::vector<DuneMeasure>& dunes,
                      bool complete = true);

  const WindowSettings& settings() const { return settings_; }
  int windows_done() const { return next_; }

  void serialize(Archive& a);

 private:
  WindowSettings settings_;
  const DuneTracker& tracker_;
  kernels::analysis::TopViewGrid grid_;
  kernels::analysis::WindowCellView cells_;
  kernels::analysis::WindowGrainView per_grain_;
  Kokkos::View<int*, MemSpace> last_cell_;
  int next_ = 0;  // the window open or next to open
  bool open_ = false;
  long long samples_ = 0;
  double last_time_ = 0;
};

// summary.json's results.windows[k]: the window, its samples, per dune the totals and the force
// spreads, and with dunes named up and down the ratio of their F_z standard deviations.
nlohmann::ordered_json window_report(const WindowResult& result);

}  // namespace barchan
