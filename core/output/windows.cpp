// The window averages' output (see windows.hpp).
#include "core/output/windows.hpp"

#include "base/errors.hpp"
#include "core/io/hdf5_file.hpp"
#include "core/io/run_log.hpp"
#include "core/output/xdmf.hpp"
#include "core/simulation/simulation.hpp"
#include "core/system/parallel.hpp"

#include <fmt/format.h>

#include <filesystem>

namespace fs = std::filesystem;

namespace barchan {

namespace {

const char* const profiles_header =
    "window_end_s,window,dune,x_m,x_over_L,h_m,m_dot_kg_s,q_kg_m_s\n";
const char* const histograms_header =
    "window_end_s,window,dune,component,bin_lo_n,bin_hi_n,grains\n";

std::string window_file(int number) {
  return fmt::format("window_{}.h5", number);
}

// A per-cell list (index cx * cells_z + cz) as [cz][cx], x fastest, XDMF's order.
template <class T>
std::vector<T> x_fastest(const std::vector<T>& cells, int cells_x, int cells_z) {
  std::vector<T> out(cells.size());
  for (int cx = 0; cx < cells_x; ++cx)
    for (int cz = 0; cz < cells_z; ++cz)
      out[static_cast<std::size_t>(cz) * static_cast<std::size_t>(cells_x) +
          static_cast<std::size_t>(cx)] =
          cells[static_cast<std::size_t>(cx) * static_cast<std::size_t>(cells_z) +
                static_cast<std::size_t>(cz)];
  return out;
}

using CellList = std::vector<double> WindowResult::*;  // which map of a result
struct MapField {
  const char* name;
  const char* unit;
  const char* description;
  CellList cells;
};
const MapField map_fields[] = {
    {"m_dot", "kg/s",
     "mass of moving grains passing through the cell per second (each once per passage)",
     &WindowResult::m_dot},
    {"moving_density", "1/m^2", "moving grains per area, averaged over the samples",
     &WindowResult::moving_density},
    {"moving_vx", "m/s", "mean streamwise velocity of the moving grains (NaN: none)",
     &WindowResult::moving_vx},
    {"moving_vz", "m/s", "mean spanwise velocity of the moving grains (NaN: none)",
     &WindowResult::moving_vz},
    {"force_x", "N",
     "mean streamwise resultant force m_p a on a free grain in the cell (NaN: none)",
     &WindowResult::force_x},
    {"force_z", "N", "mean spanwise resultant force m_p a on a free grain in the cell (NaN: none)",
     &WindowResult::force_z},
};

}  // namespace

WindowsOutput::WindowsOutput(const WindowSettings& settings, const DunesOutput& dunes,
                             const ExchangeOutput& exchange, std::int64_t id_capacity,
                             const FluidSolver* fluid, long long flow_every,
                             const std::string& origin)
    : dunes_(dunes),
      exchange_(exchange),
      averages_(settings, dunes.tracker(), id_capacity),
      flow_every_(fluid ? flow_every : 0) {
  if (flow_every_ > 0) flow_ = std::make_unique<FlowAverages>(fluid->grid());
  if (!hdf5_available())
    throw InputError(fmt::format(
        "{}: [windows] writes its maps as HDF5, and this build has no HDF5 (configured with "
        "BARCHAN_ENABLE_HDF5=OFF)",
        origin));
}

void WindowsOutput::start(const Simulation&, const OutputStart& start) {
  directory_ = (fs::path(start.dir) / "windows").string();
  if (!parallel::is_root()) return;
  fs::create_directories(directory_);
  const std::string profiles = (fs::path(directory_) / "profiles.csv").string();
  const std::string histograms = (fs::path(directory_) / "force_histograms.csv").string();
  if (!start.same_directory) {
    profiles_.open(profiles, profiles_header);
    histograms_.open(histograms, histograms_header);
    return;
  }
  // A window that ended after the checkpoint is written again.
  const double after = start.time * (1 + 1e-10);
  const long long dropped = profiles_.open_after(profiles, profiles_header, after) +
                            histograms_.open_after(histograms, histograms_header, after);
  if (dropped > 0)
    start.log->line(fmt::format("windows: {} rows after step {} dropped (they are computed again)",
                                dropped, start.step));
}

void WindowsOutput::write(const Simulation& simulation, const RunMoment& now) {
  const DemEngine& dem = *simulation.dem();
  const auto& moving = exchange_.motion().moving();
  const kernels::dem::GrainViews grains = dem.all_grains();  // every rank's, as [motion] reads
  if (averages_.sample(grains, moving, now.time)) {
    finish_window(dem, true);
    averages_.sample(grains, moving, now.time);  // the next window may open now
  }
  if (!flow_ || !averages_.open()) return;
  if (!flow_open_) {
    flow_->reset();
    flow_open_ = true;
    flow_steps_ = 0;
  }
  if (flow_steps_++ % flow_every_ == 0) flow_->sample(*simulation.fluid());
}

void WindowsOutput::finish_window(const DemEngine& dem, bool complete) {
  const int number = averages_.windows_done() + 1;
  const WindowResult result = averages_.finish(dem.host_grains(), dunes_.last(), complete);
  write_window(result, number);
  if (flow_open_) {
    write_flow(flow_->finish(dunes_.last()), number,
               0.5 * (result.window.start + result.window.end));
    flow_open_ = false;
  }
}

void WindowsOutput::close(const Simulation& simulation) {
  if (averages_.open()) finish_window(*simulation.dem(), false);
  flush();
}

void WindowsOutput::flush() {
  profiles_.flush();
  histograms_.flush();
}

std::string WindowsOutput::xdmf_grid(int number, double time) const {
  const std::string file = window_file(number);
  const DuneMapSettings& map = dunes_.tracker().settings();
  const int nx = dunes_.tracker().cells_x(), nz = dunes_.tracker().cells_z();
  // One layer of cells on the floor, so that ParaView places the map in the x-z plane.
  const std::string cells = fmt::format("{} 1 {}", nz, nx);
  std::string grid = fmt::format(
      "      <Grid Name=\"window_{}\" GridType=\"Uniform\">\n        <Time Value=\"{}\"/>\n"
      "        <Topology TopologyType=\"3DCoRectMesh\" Dimensions=\"{} 2 {}\"/>\n"
      "        <Geometry GeometryType=\"ORIGIN_DXDYDZ\">\n"
      "          <DataItem Dimensions=\"3\" NumberType=\"Float\" Precision=\"8\" "
      "Format=\"XML\">{} {} {}</DataItem>\n"
      "          <DataItem Dimensions=\"3\" NumberType=\"Float\" Precision=\"8\" "
      "Format=\"XML\">{} {} {}</DataItem>\n        </Geometry>\n",
      number, time, nz + 1, nx + 1, map.box_lo[2], map.floor, map.box_lo[0], map.cell, map.cell,
      map.cell);
  for (const MapField& f : map_fields)
    grid +=
        xdmf::attribute(f.name, "Scalar", "Cell", xdmf::data_item(cells, "Float", 8, file, f.name));
  grid += xdmf::attribute("dune", "Scalar", "Cell", xdmf::data_item(cells, "Int", 4, file, "dune"));
  return grid + "      </Grid>\n";
}

void WindowsOutput::write_window(const WindowResult& r, int number) {
  const double middle = 0.5 * (r.window.start + r.window.end);
  written_.push_back({static_cast<double>(number), middle});
  reports_.push_back(window_report(r).dump());
  if (!parallel::is_root()) return;
  Hdf5File file((fs::path(directory_) / window_file(number)).string());
  file.attribute("format", std::string("barchan window averages 1"));
  file.attribute("window", static_cast<std::int64_t>(number));
  file.attribute("start", r.window.start);
  file.attribute("end", r.window.end);
  file.attribute("complete", static_cast<std::int64_t>(r.complete));
  file.attribute("samples", static_cast<std::int64_t>(r.samples));
  file.attribute("cell", r.cell);
  file.attribute("origin_xz", std::vector<double>{r.lo_x, r.lo_z});
  file.attribute("layout",
                 std::string("cell arrays are [cz][cx] (z, x), x fastest, as XDMF reads them"));
  const std::vector<std::size_t> shape{static_cast<std::size_t>(r.cells_z),
                                       static_cast<std::size_t>(r.cells_x)};
  for (const MapField& f : map_fields)
    file.write(f.name, x_fastest(r.*(f.cells), r.cells_x, r.cells_z), shape, f.unit, f.description);
  std::vector<std::int32_t> labels(dunes_.tracker().cell_dunes().begin(),
                                   dunes_.tracker().cell_dunes().end());
  labels.resize(static_cast<std::size_t>(r.cells_x) * static_cast<std::size_t>(r.cells_z), -1);
  file.write(
      "dune", x_fastest(labels, r.cells_x, r.cells_z), shape, "",
      "index of the dune in the dune map at the window's end (-1: none); names in summary.json");
  file.commit();

  std::string grids;
  for (const auto& [n, t] : written_) grids += xdmf_grid(static_cast<int>(n), t);
  write_file_atomically((fs::path(directory_) / "windows.xmf").string(),
                        xdmf::series("windows", grids));

  std::string profiles, histograms;
  for (const DuneWindow& d : r.dunes) {
    for (std::size_t k = 0; k < d.x.size(); ++k)
      profiles +=
          fmt::format("{:.12g},{},{},{:.9g},{:.6g},{:.9g},{:.9g},{:.9g}\n", r.window.end, number,
                      d.name, d.x[k], d.x_over_L[k], d.height[k], d.m_dot[k], d.q[k]);
    auto rows = [&](const char* component, const std::vector<double>& edges,
                    const std::vector<long long>& counts) {
      for (std::size_t b = 0; b < counts.size(); ++b)
        histograms += fmt::format("{:.12g},{},{},{},{:.9g},{:.9g},{}\n", r.window.end, number,
                                  d.name, component, edges[b], edges[b + 1], counts[b]);
    };
    rows("x", r.force_x_edges, d.force_x_histogram);
    rows("z", r.force_z_edges, d.force_z_histogram);
  }
  profiles_.append(profiles);
  histograms_.append(histograms);
}

// One dune's sub-box of window `number` in its flow_<dune>.xmf.
std::string flow_grid(const std::string& dune, int number, double time, int nx, int ny, int nz) {
  const std::string file = fmt::format("flow_{}.h5", number);
  const std::string cells = fmt::format("{} {} {}", nz, ny, nx);
  std::string grid = fmt::format(
      "      <Grid Name=\"{}_{}\" GridType=\"Uniform\">\n        <Time Value=\"{}\"/>\n"
      "        <Topology TopologyType=\"3DRectMesh\" Dimensions=\"{} {} {}\"/>\n"
      "        <Geometry GeometryType=\"VXVYVZ\">\n{}{}{}        </Geometry>\n",
      dune, number, time, nz + 1, ny + 1, nx + 1,
      xdmf::data_item(fmt::format("{}", nx + 1), "Float", 8, file, (dune + "_x_nodes").c_str()),
      xdmf::data_item(fmt::format("{}", ny + 1), "Float", 8, file, (dune + "_y_nodes").c_str()),
      xdmf::data_item(fmt::format("{}", nz + 1), "Float", 8, file, (dune + "_z_nodes").c_str()));
  for (const char* field : {"U", "V", "W", "uu", "vv", "ww", "uv"})
    grid += xdmf::attribute(field, "Scalar", "Cell",
                            xdmf::data_item(cells, "Float", 8, file, (dune + "_" + field).c_str()));
  return grid + "      </Grid>\n";
}

void WindowsOutput::write_flow(const std::vector<DuneFlow>& flows, int number, double middle) {
  for (const DuneFlow& f : flows) {
    auto known = std::find(flow_dunes_.begin(), flow_dunes_.end(), f.name);
    if (known == flow_dunes_.end()) known = flow_dunes_.insert(flow_dunes_.end(), f.name);
    flow_written_.push_back(
        {static_cast<double>(number), static_cast<double>(known - flow_dunes_.begin()),
         static_cast<double>(f.nx), static_cast<double>(f.ny), static_cast<double>(f.nz), middle});
  }
  if (!parallel::is_root() || flows.empty()) return;
  Hdf5File file((fs::path(directory_) / fmt::format("flow_{}.h5", number)).string());
  file.attribute("format", std::string("barchan window flow 1"));
  file.attribute("window", static_cast<std::int64_t>(number));
  file.attribute("samples", static_cast<std::int64_t>(flow_->samples()));
  file.attribute("layout", std::string("per dune: cell arrays [k][j][i] (z, y, x), x fastest; "
                                       "nodes are the cell faces, x and z unwrapped"));
  for (const DuneFlow& f : flows) {
    const std::vector<std::size_t> shape{static_cast<std::size_t>(f.nz),
                                         static_cast<std::size_t>(f.ny),
                                         static_cast<std::size_t>(f.nx)};
    file.write(f.name + "_x_nodes", f.x_nodes, {f.x_nodes.size()}, "m", "cell faces along x");
    file.write(f.name + "_y_nodes", f.y_nodes, {f.y_nodes.size()}, "m", "cell faces along y");
    file.write(f.name + "_z_nodes", f.z_nodes, {f.z_nodes.size()}, "m", "cell faces along z");
    const std::pair<const char*, const std::vector<double>*> fields[] = {
        {"U", &f.U},   {"V", &f.V},   {"W", &f.W},  {"uu", &f.uu},
        {"vv", &f.vv}, {"ww", &f.ww}, {"uv", &f.uv}};
    for (const auto& [name, values] : fields) {
      const bool moment = name[1] != '\0';
      file.write(f.name + "_" + name, *values, shape, moment ? "m^2/s^2" : "m/s",
                 moment ? "covariance of the cell-centred velocity over the window"
                        : "mean of the cell-centred velocity over the window");
    }
  }
  file.commit();
  // One series per dune: its sub-box in every window written so far.
  for (std::size_t d = 0; d < flow_dunes_.size(); ++d) {
    std::string grids;
    for (const auto& [n, dune, nx, ny, nz, t] : flow_written_)
      if (static_cast<std::size_t>(dune) == d)
        grids += flow_grid(flow_dunes_[d], static_cast<int>(n), t, static_cast<int>(nx),
                           static_cast<int>(ny), static_cast<int>(nz));
    write_file_atomically((fs::path(directory_) / ("flow_" + flow_dunes_[d] + ".xmf")).string(),
                          xdmf::series(("flow_" + flow_dunes_[d]).c_str(), grids));
  }
}

void WindowsOutput::serialize(Archive& a) {
  averages_.serialize(a);
  if (flow_) flow_->serialize(a);
  a.value("windows.flow_steps", flow_steps_);
  a.value("windows.flow_open", flow_open_);
  a.lines("windows.flow_dunes", flow_dunes_);
  a.values("windows.flow_written", flow_written_);
  a.values("windows.written", written_);
  a.lines("windows.reports", reports_);
}

void WindowsOutput::report(nlohmann::ordered_json& results) const {
  nlohmann::ordered_json windows = nlohmann::ordered_json::array();
  for (const std::string& r : reports_) windows.push_back(nlohmann::ordered_json::parse(r));
  results["windows"] = windows;
  results["modules"].push_back("windows");
}

}  // namespace barchan
