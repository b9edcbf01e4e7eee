// WindowAverages (see window_averages.hpp).
#include "core/analysis/window_averages.hpp"

#include "core/io/archive.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace barchan {

namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

double mean(const std::vector<double>& v) {
  return v.empty() ? nan : std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

// Population standard deviation.
double standard_deviation(const std::vector<double>& v) {
  if (v.empty()) return nan;
  const double m = mean(v);
  double s = 0;
  for (const double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size()));
}

// `bins` equal bins from the smallest to the largest value of every list (widened when they are
// all equal).
std::vector<double> bin_edges(const std::vector<std::vector<double>>& lists, int bins) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& list : lists)
    for (const double x : list) lo = std::min(lo, x), hi = std::max(hi, x);
  if (!(lo <= hi)) return {};
  if (lo == hi) {
    const double pad = std::max(std::abs(lo), 1e-30) * 0.5;
    lo -= pad;
    hi += pad;
  }
  std::vector<double> edges(static_cast<std::size_t>(bins) + 1);
  for (int b = 0; b <= bins; ++b) edges[static_cast<std::size_t>(b)] = lo + (hi - lo) * b / bins;
  return edges;
}

std::vector<long long> histogram(const std::vector<double>& values,
                                 const std::vector<double>& edges) {
  if (edges.size() < 2) return {};
  const std::size_t bins = edges.size() - 1;
  std::vector<long long> counts(bins, 0);
  const double lo = edges.front(), width = (edges.back() - lo) / static_cast<double>(bins);
  for (const double x : values) {
    const auto b =
        static_cast<std::size_t>(std::clamp((x - lo) / width, 0.0, static_cast<double>(bins - 1)));
    ++counts[b];
  }
  return counts;
}

}  // namespace

WindowAverages::WindowAverages(const WindowSettings& settings, const DuneTracker& tracker,
                               std::int64_t id_capacity)
    : settings_(settings), tracker_(tracker) {
  const DuneMapSettings& s = tracker.settings();
  grid_.lo_x = s.box_lo[0];
  grid_.lo_z = s.box_lo[2];
  grid_.cell = s.cell;
  grid_.cells_x = tracker.cells_x();
  grid_.cells_z = tracker.cells_z();
  cells_ = kernels::analysis::WindowCellView(
      "windows.cells",
      static_cast<std::size_t>(grid_.cells_x) * static_cast<std::size_t>(grid_.cells_z));
  const auto ids = static_cast<std::size_t>(std::max<std::int64_t>(id_capacity, 0));
  per_grain_ = kernels::analysis::WindowGrainView("windows.per_grain", ids);
  last_cell_ = Kokkos::View<int*, MemSpace>("windows.last_cell", ids);
  Kokkos::deep_copy(last_cell_, -1);
}

bool WindowAverages::sample(const kernels::dem::GrainViews& grains,
                            const Kokkos::View<std::uint8_t*, MemSpace>& moving, double time) {
  const std::vector<TimeWindow>& w = settings_.windows;
  if (open_ && time >= w[static_cast<std::size_t>(next_)].end) return true;
  // Windows that passed between two samples without one inside them are skipped.
  while (!open_ && next_ < static_cast<int>(w.size()) &&
         time >= w[static_cast<std::size_t>(next_)].end)
    ++next_;
  if (next_ >= static_cast<int>(w.size())) return false;
  if (!open_ && time >= w[static_cast<std::size_t>(next_)].start) {
    Kokkos::deep_copy(cells_, 0.0);
    Kokkos::deep_copy(per_grain_, 0.0);
    Kokkos::deep_copy(last_cell_, -1);
    samples_ = 0;
    open_ = true;
  }
  if (!open_) return false;
  kernels::analysis::SampleWindow sample{grains, moving, last_cell_, cells_, per_grain_, grid_};
  Kokkos::parallel_for("analysis::sample_window", RangePolicy(0, grains.count), sample);
  ++samples_;
  last_time_ = time;
  return false;
}

WindowResult WindowAverages::finish(const HostGrains& g, const std::vector<DuneMeasure>& dunes,
                                    bool complete) {
  using Sums = kernels::analysis::WindowCellSums;
  WindowResult r;
  r.window = settings_.windows[static_cast<std::size_t>(next_)];
  r.complete = complete;
  if (!complete) r.window.end = last_time_;
  r.samples = samples_;
  r.cells_x = grid_.cells_x;
  r.cells_z = grid_.cells_z;
  r.cell = grid_.cell;
  r.lo_x = grid_.lo_x;
  r.lo_z = grid_.lo_z;
  const auto cells = Kokkos::create_mirror_view_and_copy(HostSpace(), cells_);
  const auto per_grain = Kokkos::create_mirror_view_and_copy(HostSpace(), per_grain_);
  const std::size_t n = cells.extent(0);
  const double duration = r.window.end - r.window.start;
  const double area = grid_.cell * grid_.cell;
  auto ratio = [](double a, double b) { return b > 0 ? a / b : nan; };
  for (std::size_t c = 0; c < n; ++c) {
    r.m_dot.push_back(duration > 0 ? cells(c, Sums::passing_mass) / duration : nan);
    r.moving_density.push_back(
        ratio(cells(c, Sums::moving_samples), static_cast<double>(samples_) * area));
    r.moving_vx.push_back(ratio(cells(c, Sums::moving_vx), cells(c, Sums::moving_samples)));
    r.moving_vz.push_back(ratio(cells(c, Sums::moving_vz), cells(c, Sums::moving_samples)));
    r.force_x.push_back(ratio(cells(c, Sums::force_x), cells(c, Sums::grain_samples)));
    r.force_z.push_back(ratio(cells(c, Sums::force_z), cells(c, Sums::grain_samples)));
  }

  const DuneMapSettings& s = tracker_.settings();
  const double lx = s.box_hi[0] - s.box_lo[0], lz = s.box_hi[2] - s.box_lo[2];
  const std::vector<int>& label = tracker_.cell_dunes();
  const std::vector<double>& top = tracker_.cell_tops();
  // Each grain's mean resultant force, in the dune of its cell.
  std::vector<std::vector<double>> fx(dunes.size()), fz(dunes.size());
  for (std::size_t i = 0; i < g.size() && !label.empty(); ++i) {
    const auto id = static_cast<std::size_t>(g.id[i]);
    if (g.fixed[i] || id >= per_grain.extent(0) || per_grain(id, 2) == 0) continue;
    const int d = label[static_cast<std::size_t>(grid_.cell_of(g.x[i][0], g.x[i][2]))];
    if (d < 0 || d >= static_cast<int>(dunes.size())) continue;
    fx[static_cast<std::size_t>(d)].push_back(per_grain(id, 0) / per_grain(id, 2));
    fz[static_cast<std::size_t>(d)].push_back(per_grain(id, 1) / per_grain(id, 2));
  }
  r.force_x_edges = bin_edges(fx, settings_.histogram_bins);
  r.force_z_edges = bin_edges(fz, settings_.histogram_bins);

  for (std::size_t d = 0; d < dunes.size(); ++d) {
    const DuneMeasure& m = dunes[d];
    DuneWindow w;
    w.name = m.name;
    w.grains = static_cast<long long>(fx[d].size());
    w.force_x_mean = mean(fx[d]);
    w.force_x_sd = standard_deviation(fx[d]);
    w.force_z_mean = mean(fz[d]);
    w.force_z_sd = standard_deviation(fz[d]);
    w.force_x_histogram = histogram(fx[d], r.force_x_edges);
    w.force_z_histogram = histogram(fz[d], r.force_z_edges);
    if (m.grains > 0 && !label.empty()) {
      // The slice: the cells across z whose centres lie within half its width of the centroid
      // (at least the cell of the centroid itself).
      std::vector<int> slice;
      for (int cz = 0; cz < grid_.cells_z; ++cz) {
        const double zc = grid_.lo_z + (cz + 0.5) * grid_.cell;
        if (std::abs(minimal_image(zc - m.centroid_z, lz, s.periodic_z)) <=
            0.5 * settings_.slice_width)
          slice.push_back(cz);
      }
      if (slice.empty()) slice.push_back(grid_.cell_of(grid_.lo_x, m.centroid_z) % grid_.cells_z);
      w.slice_width = static_cast<double>(slice.size()) * grid_.cell;
      std::vector<std::array<double, 4>> columns;  // x / L, x, h, m_dot
      for (int cx = 0; cx < grid_.cells_x; ++cx) {
        double h = -1, m_dot = 0;
        for (const int cz : slice) {
          const std::size_t c =
              static_cast<std::size_t>(cx) * static_cast<std::size_t>(grid_.cells_z) +
              static_cast<std::size_t>(cz);
          m_dot += r.m_dot[c];
          if (label[c] == static_cast<int>(d)) h = std::max(h, top[c]);
        }
        if (h < 0) continue;  // the column is not the dune's
        const double x = grid_.lo_x + (cx + 0.5) * grid_.cell;
        columns.push_back({minimal_image(x - m.crest_x, lx, s.periodic_x) / m.length, x, h, m_dot});
      }
      std::sort(columns.begin(), columns.end());
      for (const auto& c : columns) {
        w.x_over_L.push_back(c[0]);
        w.x.push_back(c[1]);
        w.height.push_back(c[2]);
        w.m_dot.push_back(c[3]);
        w.q.push_back(c[3] / w.slice_width);
      }
    }
    r.dunes.push_back(std::move(w));
  }

  Kokkos::deep_copy(cells_, 0.0);
  Kokkos::deep_copy(per_grain_, 0.0);
  open_ = false;
  ++next_;
  return r;
}

void WindowAverages::serialize(Archive& a) {
  a.view("windows.cells", cells_, Archive::Extents::fixed);
  a.view("windows.per_grain", per_grain_);
  a.view("windows.last_cell", last_cell_);
  a.value("windows.next", next_);
  a.value("windows.open", open_);
  a.value("windows.samples", samples_);
  a.value("windows.last_time", last_time_);
}

nlohmann::ordered_json window_report(const WindowResult& r) {
  auto number = [](double v) { return std::isfinite(v) ? nlohmann::ordered_json(v) : nullptr; };
  nlohmann::ordered_json dunes = nlohmann::ordered_json::array();
  double up_sd = nan, down_sd = nan;
  for (const DuneWindow& w : r.dunes) {
    dunes.push_back({{"dune", w.name},
                     {"grains", w.grains},
                     {"slice_width_m", w.slice_width},
                     {"centreline_q_max_kg_m_s",
                      w.q.empty() ? nlohmann::ordered_json(nullptr)
                                  : number(*std::max_element(w.q.begin(), w.q.end()))},
                     {"force_x_mean_n", number(w.force_x_mean)},
                     {"force_x_sd_n", number(w.force_x_sd)},
                     {"force_z_mean_n", number(w.force_z_mean)},
                     {"force_z_sd_n", number(w.force_z_sd)}});
    if (w.name == "up") up_sd = w.force_z_sd;
    if (w.name == "down") down_sd = w.force_z_sd;
  }
  nlohmann::ordered_json out{{"start_s", r.window.start},
                             {"end_s", r.window.end},
                             {"complete", r.complete},
                             {"samples", r.samples},
                             {"dunes", dunes}};
  if (std::isfinite(up_sd) && std::isfinite(down_sd) && down_sd > 0)
    out["fz_sd_ratio_up_over_down"] = up_sd / down_sd;
  return out;
}

}  // namespace barchan
