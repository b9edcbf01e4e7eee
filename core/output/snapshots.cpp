// Snapshot files and their XDMF series (see snapshots.hpp).
#include "core/output/snapshots.hpp"

#include "base/errors.hpp"
#include "core/coupling/coupling.hpp"
#include "core/io/hdf5_file.hpp"
#include "core/io/output_files.hpp"
#include "core/io/run_log.hpp"
#include "core/output/xdmf.hpp"
#include "core/simulation/simulation.hpp"
#include "core/system/parallel.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <system_error>
#include <type_traits>
#include <utility>

namespace fs = std::filesystem;

namespace barchan {

namespace {

std::string file_name(const char* kind, int index) {
  return fmt::format("{}_{:06d}.h5", kind, index);
}

// The attributes every snapshot file carries.
void write_header(Hdf5File& file, const char* format, double time, long long step, int index) {
  file.attribute("format", std::string(format));
  file.attribute("time", time);
  file.attribute("time_unit", std::string("s"));
  file.attribute("step", static_cast<std::int64_t>(step));
  file.attribute("snapshot", static_cast<std::int64_t>(index));
}

// What a grains snapshot holds of each grain field (kernels/dem/grains.hpp's list): its dataset,
// unit and description; no dataset leaves the field out (torque, and the masses and inertias,
// which follow from radius and density). The writer refuses a field this table does not name, so
// a new grain field is a decision here, not a silent omission.
struct GrainSnapshotField {
  const char* field;
  const char* dataset;  // nullptr: not written
  const char* unit;
  const char* description;
};
constexpr GrainSnapshotField grain_snapshot_fields[] = {
    {"x", "position", "m", "grain centre (x, y, z)"},
    {"v", "velocity", "m/s", "grain velocity"},
    {"omega", "angular_velocity", "rad/s", "grain angular velocity"},
    {"force", "applied_force", "N",
     "the forces the integrator divides by the inertia m + C_vm rho_f V at the last DEM step: "
     "gravity, contacts and, when coupled, the fluid's, without the virtual mass's -C_vm rho_f V "
     "a (the implicit part)"},
    {"torque", nullptr, "", ""},
    {"radius", "radius", "m", "grain radius"},
    {"mass", nullptr, "", ""},
    {"inv_mass", nullptr, "", ""},
    {"inv_inertia", nullptr, "", ""},
    {"id", "id", "", "global grain id, never reused"},
    {"tag", "tag", "",
     "origin tag: the insertion region (or the initial_state's tag) the grain came from"},
};

const GrainSnapshotField& grain_snapshot_field(const std::string& field) {
  for (const GrainSnapshotField& f : grain_snapshot_fields)
    if (field == f.field) return f;
  throw std::logic_error("snapshots: the grain field '" + field +
                         "' is not in grain_snapshot_fields (written or not: say which)");
}

// The XDMF number type and precision of a dataset's values.
template <class T>
std::pair<const char*, int> xdmf_number_type() {
  if constexpr (std::is_floating_point_v<T>) return {"Float", static_cast<int>(sizeof(T))};
  if constexpr (std::is_same_v<T, std::uint8_t>) return {"UChar", 1};
  return {"Int", static_cast<int>(sizeof(T))};
}

// A host View of n rows (and 3 columns) as a row-major vector, whatever its layout.
template <class HostView>
std::vector<typename HostView::non_const_value_type> rows_of(const HostView& v, std::size_t n) {
  std::vector<typename HostView::non_const_value_type> flat;
  for (std::size_t i = 0; i < n; ++i) {
    if constexpr (HostView::rank == 2)
      for (std::size_t k = 0; k < v.extent(1); ++k) flat.push_back(v(i, k));
    else
      flat.push_back(v(i));
  }
  return flat;
}

// Where this rank's `count` rows start among every rank's (in rank order), and all the rows.
std::pair<std::size_t, std::size_t> rows_before_and_total(std::size_t count) {
  std::vector<char> mine(sizeof(count));
  std::memcpy(mine.data(), &count, sizeof(count));
  std::size_t before = 0, total = 0;
  const std::vector<std::vector<char>> all = parallel::all_gather(mine);
  for (int r = 0; r < static_cast<int>(all.size()); ++r) {
    std::size_t n = 0;
    std::memcpy(&n, all[r].data(), sizeof(n));
    if (r < parallel::rank()) before += n;
    total += n;
  }
  return {before, total};
}

// The grains this rank writes: its own where the DEM is decomposed, every grain on rank 0 where
// it is replicated. Their rows follow each other in rank order; returns every rank's rows.
long long write_grains(const std::string& path, const DemEngine& dem, double time, long long step,
                       int index) {
  const bool mine = dem.decomposed() || parallel::is_root();
  const kernels::dem::HostGrainViews g = host_mirror(dem.grains());
  const std::size_t n = mine ? static_cast<std::size_t>(g.count) : 0;
  const auto [first, total] = rows_before_and_total(n);
  Hdf5File file = Hdf5File::every_rank(path);
  write_header(file, "barchan grains snapshot 1", time, step, index);
  const DemSettings& s = dem.settings();
  file.attribute("box_lo", std::vector<double>(s.box_lo.begin(), s.box_lo.end()));
  file.attribute("box_hi", std::vector<double>(s.box_hi.begin(), s.box_hi.end()));
  // This rank's rows of a dataset of `columns` values a row (0: one value, not a vector).
  const std::size_t first_row = first, rows_in_all = total;
  const auto rows = [&](const char* name, const auto& values, std::size_t columns, const char* unit,
                        const char* description) {
    std::vector<std::size_t> shape{rows_in_all}, offset{first_row}, count{n};
    if (columns > 0) {
      shape.push_back(columns);
      offset.push_back(0);
      count.push_back(columns);
    }
    file.write_part(name, values, shape, offset, count, unit, description);
  };
  kernels::dem::for_each_grain_field(
      [&](const char* name, const auto& view) {
        const GrainSnapshotField& f = grain_snapshot_field(name);
        if (!f.dataset) return;
        rows(f.dataset, rows_of(view, n), view.rank == 2 ? view.extent(1) : 0, f.unit,
             f.description);
      },
      g);
  std::vector<std::uint8_t> fixed(n);
  std::vector<std::int64_t> vertices(n);
  // The resultant m_p a = m_p F / (m_p + C_vm rho_f V) (Newton's second law, the virtual mass
  // whole; docs/outputs.md): inv_mass holds 1 / (m_p + C_vm rho_f V), 1 / m_p without it. A
  // fixed grain (inv_mass 0) does not accelerate; its force is the applied one. A sleeping grain
  // (inv_mass 0 while it sleeps, docs/numerics.md) is held at rest: its resultant is 0.
  // (A decomposed engine has no sleeping grains.)
  const std::vector<char> asleep =
      dem.decomposed() || n == 0 ? std::vector<char>(n, 0) : dem.sleeping_flags();
  std::vector<double> resultant(3 * n);
  for (std::size_t i = 0; i < n; ++i) {
    fixed[i] = g.inv_mass(i) == 0 && !asleep[i] ? 1 : 0;
    vertices[i] = static_cast<std::int64_t>(first_row + i);
    const double share = fixed[i] ? 1.0 : g.mass(i) * g.inv_mass(i);
    for (int k = 0; k < 3; ++k) resultant[3 * i + k] = share * g.force(i, k);
  }
  rows("force", resultant, 3, "N",
       "resultant force m_p a on the grain at the last DEM step (the applied forces and the "
       "whole virtual mass); a fixed grain's is the applied force, a sleeping grain's 0");
  rows("fixed", fixed, 0, "", "1: an immovable grain");
  rows("vertices", vertices, 0, "", "0..N-1: the point indices of XDMF's Polyvertex topology");
  file.commit();
  return static_cast<long long>(rows_in_all);
}

// `solid_fraction`: the coupling's over the whole grid (empty without one). Each rank writes its
// block of cells where the fluid is decomposed, rank 0 all of them where it is whole.
void write_fluid(const std::string& path, const FluidSolver& fluid,
                 const View3D<real>& solid_fraction, double time, long long step, int index) {
  const bool coupling = solid_fraction.is_allocated();
  const FluidGrid& grid = fluid.grid();
  const auto& s = grid.spec();
  const kernels::fluid::GridViews& b = fluid.slabs().local();
  const bool mine = fluid.slabs().decomposed() || parallel::is_root();
  const int nx = mine ? b.nx : 0, ny = s.ny, nz = mine ? b.nz : 0;
  const auto host = [](const View3D<real>& f) {
    return Kokkos::create_mirror_view_and_copy(HostSpace(), f);
  };
  const kernels::fluid::Velocity& velocity = fluid.velocity();
  const auto hu = host(velocity.u), hv = host(velocity.v), hw = host(velocity.w);
  const auto phi = host(fluid.pressure()), nu_sgs = host(fluid.subgrid_viscosity());
  View3D<real>::HostMirror solid;
  if (coupling) solid = host(solid_fraction);

  const std::size_t cells = static_cast<std::size_t>(nx) * ny * nz;
  std::vector<double> u(cells), v(cells), w(cells), p(cells), fraction(cells, 1.0), nu(cells);
  const double density = fluid.settings().density;
  std::size_t c = 0;
  // Cell (i, j, k) has u on its faces i - 1 and i, v on y faces j - 1 and j (walls at 0 and ny),
  // w on z faces k - 1 and k; faces 0 are ghosts (the periodic images, or the neighbouring
  // block's faces). x runs fastest.
  for (int k = 1; k <= nz; ++k)
    for (int j = 1; j <= ny; ++j)
      for (int i = 1; i <= nx; ++i, ++c) {
        u[c] = 0.5 * (hu(i - 1, j, k) + hu(i, j, k));
        v[c] = 0.5 * (hv(i, j - 1, k) + hv(i, j, k));
        w[c] = 0.5 * (hw(i, j, k - 1) + hw(i, j, k));
        p[c] = density * phi(i, j, k);
        nu[c] = nu_sgs(i, j, k);
        if (coupling) fraction[c] = 1 - solid(i + b.i_offset, j, k + b.k_offset);
      }
  std::vector<double> x_nodes(s.nx + 1), z_nodes(s.nz + 1);
  for (int i = 0; i <= s.nx; ++i) x_nodes[i] = s.lx * i / s.nx;
  for (int k = 0; k <= s.nz; ++k) z_nodes[k] = s.lz * k / s.nz;

  Hdf5File file = Hdf5File::every_rank(path);
  write_header(file, "barchan fluid snapshot 1", time, step, index);
  file.attribute("layout", std::string("cell arrays are [k][j][i] = (z, y, x), x fastest, as "
                                       "XDMF's 3DRectMesh reads them; nodes are the cell faces"));
  file.attribute("density", density);
  file.attribute("viscosity", fluid.settings().viscosity);
  file.attribute("mean_pressure_gradient", fluid.mean_pressure_gradient());
  const auto size = [](int n) { return static_cast<std::size_t>(n); };
  const std::vector<std::size_t> shape{size(s.nz), size(s.ny), size(s.nx)};
  const std::vector<std::size_t> offset{size(b.k_offset), 0, size(b.i_offset)};
  const std::vector<std::size_t> count{size(nz), size(ny), size(nx)};
  const auto cells_of = [&](const char* name, const std::vector<double>& values, const char* unit,
                            const char* description) {
    file.write_part(name, values, shape, offset, count, unit, description);
  };
  file.write("x_nodes", x_nodes, {x_nodes.size()}, "m", "cell faces along x (uniform)");
  file.write("y_nodes", grid.y_face(), {grid.y_face().size()}, "m",
             "cell faces along y (stretched towards the no-slip walls)");
  file.write("z_nodes", z_nodes, {z_nodes.size()}, "m", "cell faces along z (uniform)");
  cells_of("u", u, "m/s", "streamwise velocity at the cell centre (mean of its two x faces)");
  cells_of("v", v, "m/s", "wall-normal velocity at the cell centre (mean of its two y faces)");
  cells_of("w", w, "m/s", "spanwise velocity at the cell centre (mean of its two z faces)");
  cells_of("p", p, "Pa",
           "pressure (rho_f times the kinematic pressure of the last projection, defined up to a "
           "constant; 0 before the first step), without the mean driving gradient "
           "(attribute mean_pressure_gradient, -dP/dx in Pa/m)");
  cells_of("fluid_fraction", fraction, "1",
           coupling ? "fluid volume fraction 1 - phi_s, phi_s the grains' solid fraction through "
                      "the coupling's filter (coupling.filter_half_width)"
                    : "fluid volume fraction: 1, the scene has no coupling (no grains in the "
                      "water)");
  cells_of("nu_sgs", nu, "m^2/s", "subgrid eddy viscosity (0 without a subgrid model)");
  file.commit();
}

std::string grains_grid(int index, double time, long long n) {
  const std::string file = file_name("grains", index), rows = fmt::format("{} 3", n),
                    column = fmt::format("{}", n);
  std::string grid = fmt::format(
      "      <Grid Name=\"grains_{:06d}\" GridType=\"Uniform\">\n        <Time Value=\"{}\"/>\n"
      "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"{}\" "
      "NodesPerElement=\"1\">\n"
      "{}        </Topology>\n"
      "        <Geometry GeometryType=\"XYZ\">\n{}        </Geometry>\n",
      index, time, n, xdmf::data_item(column, "Int", 8, file, "vertices"),
      xdmf::data_item(rows, "Float", 8, file, "position"));
  // The written grain fields after position (the geometry), as the HDF5 file holds them.
  kernels::dem::HostGrainViews types;  // unallocated: only its View types are read
  kernels::dem::for_each_grain_field(
      [&](const char* name, const auto& view) {
        const GrainSnapshotField& f = grain_snapshot_field(name);
        if (!f.dataset || std::string(f.dataset) == "position") return;
        using View = std::decay_t<decltype(view)>;
        const auto [number, precision] = xdmf_number_type<typename View::non_const_value_type>();
        const bool vector = View::rank == 2;
        grid += xdmf::attribute(
            f.dataset, vector ? "Vector" : "Scalar", "Node",
            xdmf::data_item(vector ? rows : column, number, precision, file, f.dataset));
      },
      types);
  grid +=
      xdmf::attribute("force", "Vector", "Node", xdmf::data_item(rows, "Float", 8, file, "force"));
  grid += xdmf::attribute("fixed", "Scalar", "Node",
                          xdmf::data_item(column, "UChar", 1, file, "fixed"));
  return grid + "      </Grid>\n";
}

std::string fluid_grid(int index, double time, const std::vector<int>& n) {
  const std::string file = file_name("fluid", index);
  const std::string cells = fmt::format("{} {} {}", n[2], n[1], n[0]);
  std::string grid = fmt::format(
      "      <Grid Name=\"fluid_{:06d}\" GridType=\"Uniform\">\n        <Time Value=\"{}\"/>\n"
      "        <Topology TopologyType=\"3DRectMesh\" Dimensions=\"{} {} {}\"/>\n"
      "        <Geometry GeometryType=\"VXVYVZ\">\n{}{}{}        </Geometry>\n",
      index, time, n[2] + 1, n[1] + 1, n[0] + 1,
      xdmf::data_item(fmt::format("{}", n[0] + 1), "Float", 8, file, "x_nodes"),
      xdmf::data_item(fmt::format("{}", n[1] + 1), "Float", 8, file, "y_nodes"),
      xdmf::data_item(fmt::format("{}", n[2] + 1), "Float", 8, file, "z_nodes"));
  for (const char* field : {"u", "v", "w", "p", "fluid_fraction", "nu_sgs"})
    grid +=
        xdmf::attribute(field, "Scalar", "Cell", xdmf::data_item(cells, "Float", 8, file, field));
  return grid + "      </Grid>\n";
}

}  // namespace

SnapshotsOutput::SnapshotsOutput(double every, const std::string& origin)
    : cadence_(Cadence::simulated_time(every)) {
  if (cadence_.enabled() && !hdf5_available())
    throw InputError(
        fmt::format("{}: output.snapshot_every asks for HDF5 snapshots, but this build has no HDF5 "
                    "(configured with BARCHAN_ENABLE_HDF5=OFF): set it to 0 or rebuild with HDF5",
                    origin));
}

void SnapshotsOutput::serialize(Archive& a) {
  cadence_.serialize(a, "snapshots");
  a.value("snapshots.written", written_);
  a.values("snapshots.series", series_);
  a.values("snapshots.fluid_shape", fluid_shape_);
}

void SnapshotsOutput::start(const Simulation&, const OutputStart& start) {
  directory_ = (fs::path(start.dir) / "snapshots").string();
  log_ = start.log;
  if (!start.resumed) return;
  if (!start.same_directory) {
    series_.clear();
    return;
  }
  // In place, the files a run wrote after this checkpoint (resumed from an earlier one, or after a
  // crash) are not of this run's future: removed, so the series on disk is the one being written.
  if (!parallel::is_root()) return;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(directory_, ec)) {
    const std::string name = entry.path().filename().string();
    for (const std::string prefix : {"grains_", "fluid_"}) {
      if (name.size() != prefix.size() + 9 || name.compare(0, prefix.size(), prefix) != 0 ||
          entry.path().extension() != ".h5")
        continue;
      const std::string digits = name.substr(prefix.size(), 6);
      if (digits.find_first_not_of("0123456789") == std::string::npos &&
          std::stoi(digits) >= written_)
        fs::remove(entry.path(), ec);
    }
  }
}

void SnapshotsOutput::write(const Simulation& simulation, const RunMoment& now) {
  const int index = written_;
  const fs::path dir(directory_);
  std::string failure;
  if (series_.empty() && parallel::is_root()) {  // the first here (a run resumed elsewhere
    std::error_code ec;                          // continues the numbering)
    fs::create_directories(directory_, ec);
    if (ec)
      failure =
          fmt::format("cannot create the snapshot directory '{}': {}", directory_, ec.message());
  }
  if (parallel::any(!failure.empty()))
    throw RunError(failure.empty() ? "creating the snapshot directory failed on rank 0" : failure);
  // Every rank writes its own grains and its own cells into the same files (collective); the
  // grains' solid fraction is summed over the ranks first.
  const double time = simulation.time();
  const long long step = simulation.steps();
  long long grains = -1;
  if (const DemEngine* dem = simulation.dem())
    grains = write_grains((dir / file_name("grains", index)).string(), *dem, time, step, index);
  if (const FluidSolver* fluid = simulation.fluid()) {
    const View3D<real> solid_fraction =
        simulation.coupling() ? simulation.coupling()->current_solid_fraction() : View3D<real>();
    write_fluid((dir / file_name("fluid", index)).string(), *fluid, solid_fraction, time, step,
                index);
    const auto& s = fluid->grid().spec();
    fluid_shape_ = {s.nx, s.ny, s.nz};
  }
  if (parallel::is_root()) {
    try {
      write_series(index, time, grains);
    } catch (const std::exception& e) {  // any failure reaches every rank
      failure = e.what();
    }
  }
  if (parallel::any(!failure.empty()))
    throw RunError(failure.empty() ? "writing the snapshot series failed on rank 0" : failure);
  ++written_;
  if (cadence_.due(now)) cadence_.passed(now);  // the end's extra snapshot keeps the grid
}

void SnapshotsOutput::close(const Simulation&) {
  if (written_ > 0)
    log_->line(fmt::format("{} snapshots in {} (its .xmf files open the series in ParaView)",
                           written_, directory_));
}

void SnapshotsOutput::write_series(int index, double time, long long grains) {
  const fs::path dir(directory_);
  series_.push_back({index, time, grains});
  std::string grains_grids, fluid_grids;
  for (const Entry& e : series_) {
    if (e.grains >= 0) grains_grids += grains_grid(static_cast<int>(e.index), e.time, e.grains);
    if (!fluid_shape_.empty())
      fluid_grids += fluid_grid(static_cast<int>(e.index), e.time, fluid_shape_);
  }
  if (grains >= 0)
    write_file_atomically((dir / "grains.xmf").string(), xdmf::series("grains", grains_grids));
  if (!fluid_shape_.empty())
    write_file_atomically((dir / "fluid.xmf").string(), xdmf::series("fluid", fluid_grids));
}

}  // namespace barchan
