// DEM throughput benchmark: a dense settled bed of the paper's grains in a closed box, built the
// way the LIGGGHTS baseline builds it (docs/benchmarks.md, "scripts/bench dem": five diameters
// 0.150-0.250 mm, 20 % each, E = 5 MPa, nu = 0.45, e = 0.5, mu = 0.6, dt = 1.9e-6 s = 0.2 t_R, skin
// 0.05 mm; box L x L wide for a 4 mm bed at solid fraction 0.6; grains inserted in the lower part
// at solid fraction 0.3 moving down at 0.2 m/s, settled for the fall time of the top layer + 15
// ms). Times STEPS steady steps (settling excluded) in batches of BATCH substeps (the DEM status
// read once per batch, as a DEM-only scene reads it once per run step) several times, counts what
// each substep asks of Kokkos (perf/kokkos_counter.hpp) and prints one JSON line last. With
// --write-bed FILE it also writes the settled bed as a LIGGGHTS data file, so that the peer runs
// the very same bed (scripts/bench dem does that); --bed FILE times such a bed without settling,
// so that two builds step the same grains. Under mpiexec the bed is spatially decomposed across the
// ranks (grains.distribution spatial; docs/numerics.md, "Spatial decomposition of the DEM"), the
// time of a repeat is the slowest rank's, and rank 0 prints.
#include "core/dem/dem_engine.hpp"
#include "core/dem/grain_insertion.hpp"
#include "core/system/build_info.hpp"
#include "core/system/parallel.hpp"
#include "perf/kokkos_counter.hpp"

#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <Kokkos_Core.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <unordered_map>
#include <utility>

using namespace barchan;

namespace {

void write_liggghts_data(const HostGrains& g, const DemSettings& s, const std::string& path) {
  std::ofstream out(path);
  out << "barchan settled bed (LIGGGHTS data file, atom_style granular, SI units)\n\n"
      << g.size() << " atoms\n1 atom types\n\n"
      << fmt::format("{:.9e} {:.9e} xlo xhi\n{:.9e} {:.9e} ylo yhi\n{:.9e} {:.9e} zlo zhi\n\n",
                     s.box_lo[0], s.box_hi[0], s.box_lo[1], s.box_hi[1], s.box_lo[2], s.box_hi[2])
      << "Atoms\n\n";
  for (std::size_t i = 0; i < g.size(); ++i)  // id type diameter density x y z
    out << fmt::format("{} 1 {:.12e} {} {:.12e} {:.12e} {:.12e}\n", g.id[i] + 1, 2 * g.radius[i],
                       s.material.density, g.x[i][0], g.x[i][1], g.x[i][2]);
  out << "\nVelocities\n\n";
  for (std::size_t i = 0; i < g.size(); ++i)  // id vx vy vz wx wy wz
    out << fmt::format("{} {:.12e} {:.12e} {:.12e} {:.12e} {:.12e} {:.12e}\n", g.id[i] + 1,
                       g.v[i][0], g.v[i][1], g.v[i][2], g.omega[i][0], g.omega[i][1],
                       g.omega[i][2]);
}

// The bed a --write-bed wrote (positions, velocities, spins, radii and box; the contact springs are
// not in the format and start at zero). Throws std::runtime_error naming the file on a bad line.
HostGrains read_liggghts_data(const std::string& path, DemSettings& s) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(fmt::format("bench_dem: cannot read the bed '{}'", path));
  std::string line;
  long long announced = -1, velocity_lines = 0;
  std::unordered_map<long long, std::size_t> at;
  HostGrains g;
  const auto bad = [&](const std::string& what) {
    return std::runtime_error(fmt::format("bench_dem: bed '{}': {}", path, what));
  };
  enum class Section { header, atoms, velocities } section = Section::header;
  std::vector<std::array<double, 3>> x, v, w;
  std::vector<double> radius;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    if (line.empty()) continue;
    if (line == "Atoms") {
      section = Section::atoms;
      continue;
    }
    if (line == "Velocities") {
      section = Section::velocities;
      v.assign(radius.size(), {});
      w.assign(radius.size(), {});
      continue;
    }
    if (section == Section::header) {
      double lo, hi;
      std::string a, b;
      if (line.find("atoms") != std::string::npos && !(fields >> announced))
        throw bad("unreadable atom count");
      if (std::istringstream(line) >> lo >> hi >> a >> b) {
        const int axis = a == "xlo" ? 0 : (a == "ylo" ? 1 : (a == "zlo" ? 2 : -1));
        if (axis >= 0) s.box_lo[axis] = lo, s.box_hi[axis] = hi;
      }
    } else if (section == Section::atoms) {
      long long id;
      int type;
      double d, density;
      std::array<double, 3> p;
      if (!(fields >> id >> type >> d >> density >> p[0] >> p[1] >> p[2]))
        throw bad("unreadable atom line '" + line + "'");
      at[id] = radius.size();
      radius.push_back(0.5 * d);
      x.push_back(p);
    } else {
      long long id;
      std::array<double, 3> vi, wi;
      if (!(fields >> id >> vi[0] >> vi[1] >> vi[2] >> wi[0] >> wi[1] >> wi[2]) || !at.count(id))
        throw bad("unreadable velocity line '" + line + "'");
      v[at[id]] = vi;
      w[at[id]] = wi;
      ++velocity_lines;
    }
  }
  if (announced < 0 || static_cast<long long>(radius.size()) != announced ||
      velocity_lines != announced)
    throw bad(fmt::format("{} atoms announced, {} read with {} velocities", announced,
                          radius.size(), velocity_lines));
  for (std::size_t i = 0; i < radius.size(); ++i) g.add(x[i], radius[i], v[i], w[i]);
  return g;
}

// Bytes a substep moves per grain, counted from what the two kernels read and write (a model,
// not a measurement: every access counted once, as if nothing stayed in cache). Integration:
// x, v, omega, force, torque read and written, the four per-grain scalars and x_at_build read.
// Contacts: grain i's x, v, omega, radius, mass, inv_mass and list count, force and torque read
// and written; per listed partner its index, x and radius and the slot's spring (3 values of
// `spring_bytes`) read; per touching partner also its v, omega and inv_mass, the spring written,
// and in a half list the partner's force and torque updated.
double modelled_bytes_per_grain_step(double listed, double touching, bool half_list,
                                     double spring_bytes) {
  const double r = sizeof(real), v3 = 3 * sizeof(real), index = sizeof(int);
  const double spring = 3 * spring_bytes;
  const double integrate = 2 * 5 * v3 + 4 * r + v3;
  const double own = 3 * v3 + 3 * r + index + 2 * 2 * v3;
  const double per_listed = index + v3 + r + spring;
  const double per_touching = 2 * v3 + r + spring + (half_list ? 2 * 2 * v3 : 0);
  return integrate + own + listed * per_listed + touching * per_touching;
}

// Every rank's listed pairs as (smaller id, larger id), each once (collective).
std::set<std::pair<std::int64_t, std::int64_t>> listed_pairs(const DemEngine& engine) {
  std::vector<char> mine;
  for (auto [a, b] : engine.listed_pairs_by_id()) {
    const std::int64_t ids[2] = {std::min(a, b), std::max(a, b)};
    const char* p = reinterpret_cast<const char*>(ids);
    mine.insert(mine.end(), p, p + sizeof(ids));
  }
  std::set<std::pair<std::int64_t, std::int64_t>> pairs;
  for (const std::vector<char>& part : parallel::all_gather(mine))
    for (std::size_t at = 0; at + 2 * sizeof(std::int64_t) <= part.size();
         at += 2 * sizeof(std::int64_t)) {
      std::int64_t ids[2];
      std::memcpy(ids, part.data() + at, sizeof(ids));
      pairs.emplace(ids[0], ids[1]);
    }
  return pairs;
}

// Distinct pairs within reach and touching pairs per grain in the current list (host copies).
std::pair<double, double> list_occupancy(const DemEngine& engine) {
  const HostGrains g = engine.host_grains();
  std::unordered_map<std::int64_t, std::size_t> row;
  for (std::size_t i = 0; i < g.size(); ++i) row[g.id[i]] = i;
  const auto pairs = listed_pairs(engine);
  double touching = 0;
  for (const auto& [a, b] : pairs) {
    const auto& xa = g.x[row[a]];
    const auto& xb = g.x[row[b]];
    const double d = std::hypot(xa[0] - xb[0], xa[1] - xb[1], xa[2] - xb[2]);
    if (d < g.radius[row[a]] + g.radius[row[b]]) ++touching;
  }
  const double n = static_cast<double>(g.size());
  return {pairs.size() / n, touching / n};
}

}  // namespace

int main(int argc, char** argv) {
  parallel::MpiSession mpi(argc, argv);
  Kokkos::ScopeGuard kokkos(argc, argv);
  long long particles = 20000;
  int steps = 1000, repeats = 3;
  long long settle_steps = -1;
  std::string bed_file;
  CLI::App app{"DEM throughput on a settled dense bed"};
  app.add_option("--particles", particles, "grains in the bed")
      ->check(CLI::Range(100LL, 100000000LL));
  app.add_option("--steps", steps, "timed steps per repeat")->check(CLI::Range(1, 10000000));
  app.add_option("--repeats", repeats, "timed repeats (median reported)")
      ->check(CLI::Range(1, 100));
  app.add_option("--settle-steps", settle_steps,
                 "settling steps (default: fall time + 15 ms; with --bed, none)");
  app.add_option("--write-bed", bed_file, "write the settled bed as a LIGGGHTS data file");
  std::string read_bed;
  app.add_option("--bed", read_bed,
                 "time this bed (a file --write-bed wrote, springs at zero) instead of settling "
                 "one: the same steps across builds")
      ->check(CLI::ExistingFile);
  int batch = 20;
  app.add_option("--batch", batch, "substeps per batch (one status read each)")
      ->check(CLI::Range(1, 100000));
  std::string history = "double";
  app.add_option("--history", history, "contact springs stored in double or float")
      ->check(CLI::IsMember({"double", "float"}));
  std::string list = "auto";
  app.add_option("--list", list, "Verlet list: half, full, or auto (the backend's default)")
      ->check(CLI::IsMember({"auto", "half", "full"}));
  DemSettings s;
  app.add_flag("--sleep", s.sleep.enabled, "put grains at rest to sleep (grains.sleep)");
  app.add_option("--sleep-speed", s.sleep.quiet_speed, "grains.sleep_speed [m/s]")
      ->check(CLI::PositiveNumber);
  app.add_option("--sleep-time", s.sleep.quiet_time, "grains.sleep_time [s]")
      ->check(CLI::PositiveNumber);
  app.add_option("--wake-force", s.sleep.wake_force, "grains.wake_force")
      ->check(CLI::NonNegativeNumber);
  CLI11_PARSE(app, argc, argv);

  s.restitution = 0.5;
  s.friction = 0.6;
  s.dt = 1.9e-6;
  s.skin = 5e-5;
  s.float_history = history == "float";
  if (parallel::size() > 1) s.distribution = GrainDistribution::spatial;
  s.list_kind = list == "half"   ? NeighbourListKind::half
                : list == "full" ? NeighbourListKind::full
                                 : NeighbourListKind::automatic;
  const double bed_height = 4e-3, packing = 0.6, insertion_fraction = 0.3, v0 = 0.2;
  double mean_d3 = 0;  // five diameters, 20 % of the number each
  for (int k = 0; k < 5; ++k) mean_d3 += std::pow((0.15 + 0.025 * k) * 1e-3, 3) / 5;
  const double solid_volume = particles * M_PI / 6 * mean_d3;
  double width = std::sqrt(solid_volume / (packing * bed_height));
  const double insertion_height = packing * bed_height / insertion_fraction;
  s.box_lo = {0, 0, 0};
  s.box_hi = {width, insertion_height + 1e-3, width};
  s.boundary = {GrainBoundary::wall, GrainBoundary::wall, GrainBoundary::wall};
  const bool settle_given = settle_steps >= 0;
  if (settle_steps < 0) {
    // Top layer falls insertion_height - bed_height: fall = v0 t + g t^2 / 2; then 15 ms more.
    const double fall = insertion_height - bed_height, a = 4.905;
    const double t = (-v0 + std::sqrt(v0 * v0 + 4 * a * fall)) / (2 * a) + 0.015;
    settle_steps = static_cast<long long>(t / s.dt) + 1;
  }

  HostGrains grains;
  const auto wall_clock = [] { return std::chrono::steady_clock::now(); };
  const auto t_insert = wall_clock();
  if (!read_bed.empty()) {
    try {
      grains = read_liggghts_data(read_bed, s);
    } catch (const std::runtime_error& e) {
      std::cerr << e.what() << "\n";
      return 1;
    }
    particles = static_cast<long long>(grains.size());
    width = s.box_hi[0] - s.box_lo[0];
    settle_steps = settle_given ? settle_steps : 0;  // none unless asked (grains falling asleep)
  }
  for (int k = 0; k < 5 && read_bed.empty(); ++k) {  // the five sizes, inserted largest first
    const double d = (0.25 - 0.025 * k) * 1e-3;
    InsertionRequest request{
        particles / 5 + (k < particles % 5 ? 1 : 0), {d, 0, d, d}, {}, {0, -v0, 0}, 0,
        static_cast<std::uint64_t>(k + 1),           20000};
    request.region.lo = {0, 0, 0};
    request.region.hi = {width, insertion_height, width};
    insert_grains(grains, request);
  }
  DemEngine engine(s, grains);
  const auto t_settle = wall_clock();
  for (long long done = 0; done < settle_steps; done += batch)
    engine.advance(static_cast<int>(std::min<long long>(batch, settle_steps - done)));
  const double settle_s = std::chrono::duration<double>(wall_clock() - t_settle).count();
  const double insert_s = std::chrono::duration<double>(t_settle - t_insert).count();
  if (!bed_file.empty()) {
    const HostGrains settled = engine.host_grains();
    if (parallel::is_root()) write_liggghts_data(settled, s, bed_file);
  }
  if (parallel::is_root())
    std::cerr << fmt::format(
        "bench dem: N = {}, box {:.3g} x {:.3g} x {:.3g} mm, settled {} steps "
        "in {:.1f} s\n",
        particles, 1e3 * width, 1e3 * s.box_hi[1], 1e3 * width, settle_steps, settle_s);

  const int sleeping_before = engine.sleeping_grains();
  std::vector<double> rates;
  nlohmann::ordered_json phases;
  const long long rebuilds_before = engine.rebuilds();
  perf::install_kokkos_counter();
  const perf::KokkosCounts counts_before = perf::kokkos_counts();
  for (int r = 0; r < repeats; ++r) {
    const PhaseTimer before = engine.timer();
    parallel::barrier();  // every rank starts the clock together
    const auto start = wall_clock();
    for (int done = 0; done < steps; done += batch) engine.advance(std::min(batch, steps - done));
    const double wall = parallel::max(std::chrono::duration<double>(wall_clock() - start).count());
    rates.push_back(static_cast<double>(particles) * steps / wall);
    if (r == repeats - 1) {
      for (const auto& [name, totals] : engine.timer().phases()) {
        const auto it = before.phases().find(name);
        const double seconds =
            totals.seconds - (it == before.phases().end() ? 0 : it->second.seconds);
        phases[name] = {{"seconds", seconds}, {"fraction", seconds / wall}};
      }
    }
  }
  const perf::KokkosCounts counts = perf::kokkos_counts() - counts_before;
  const double substeps = static_cast<double>(steps) * repeats;
  std::vector<double> sorted = rates;
  std::sort(sorted.begin(), sorted.end());
  const auto [within_reach, touching] = list_occupancy(engine);
  const double slots_per_pair = engine.full_list() ? 2 : 1;  // a full list has both orders
  const double listed = slots_per_pair * within_reach, touching_slots = slots_per_pair * touching;
  nlohmann::ordered_json result = {
      {"bench", "dem"},
      {"particles", particles},
      {"steps", steps},
      {"repeats", repeats},
      {"particle_steps_per_s", sorted[sorted.size() / 2]},
      {"particle_steps_per_s_best", sorted.back()},
      {"neighbors_per_particle", 2 * within_reach},
      {"neighbour_list", engine.full_list() ? "full" : "half"},
      {"history_precision", history},
      {"sleep", s.sleep.enabled},
      {"sleeping_at_start", sleeping_before},
      {"sleeping_at_end", engine.sleeping_grains()},
      {"bytes_per_particle", engine.bytes_per_grain()},
      {"bytes_per_grain_step_modelled",
       modelled_bytes_per_grain_step(listed, touching_slots, !engine.full_list(),
                                     s.float_history ? sizeof(float) : sizeof(double))},
      {"touching_per_particle", 2 * touching},
      {"batch", batch},
      {"launches_per_substep", counts.launches / substeps},
      {"fences_per_substep",
       perf::fences_are_reported() ? nlohmann::ordered_json(counts.fences / substeps) : nullptr},
      {"deep_copies_per_substep", counts.deep_copies / substeps},
      {"allocations_per_substep", counts.allocations / substeps},
      {"reductions_per_substep", counts.reductions / substeps},
      {"rebuilds_per_1000_steps",
       1000.0 * (engine.rebuilds() - rebuilds_before) / (static_cast<double>(steps) * repeats)},
      {"phases", phases},
      {"settle_steps", settle_steps},
      {"settle_s", settle_s},
      {"insert_s", insert_s},
      {"ranks", parallel::size()},
      {"decomposition", engine.report().value("decomposition", nlohmann::ordered_json())},
      {"execution_space", ExecSpace::name()},
      {"build", build_info_json()},
  };
  if (parallel::is_root()) std::cout << result.dump() << std::endl;
  return 0;
}
