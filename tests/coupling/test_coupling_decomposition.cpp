// The coupled run with the DEM decomposed across MPI ranks and the fluid cut into x slabs or
// pencils (ctest runs these at 1 to 4 ranks): a dense bed drifting through a sheared channel
// agrees grain by grain and cell by cell with the same run replicated on every rank, in the
// paper's formulation with an open outlet and in the volume-averaged one with the implicit drag,
// and a patch of it in a longer channel (the transfers between the fluid's blocks then carry only
// the planes near it); every rank holds the same fluid; the momentum balance holds; a checkpoint
// resumes on one rank and on these ranks.
#include <catch2/catch.hpp>

#include "core/io/archive.hpp"
#include "core/io/checkpoint.hpp"
#include "core/system/parallel.hpp"
#include "tests/coupling/coupling_test_helpers.hpp"
#include "tests/dem/dem_test_helpers.hpp"
#include "tests/system/parallel_test_helpers.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

using namespace barchan;
using namespace barchan::testing;

namespace {

constexpr double spacing = 2e-4;  // grains of radius 0.97 to 1.005e-4 m: pressed into their
                                  // neighbours by up to 0.5 % of a diameter

// 30 x 20 spacings of channel, 4 mm high, 12 x 16 x 8 cells, the flow rate held at 0.05 m/s;
// or `lengths` times as long with as many times the cells along x.
FluidSettings channel(bool averaged, int lengths = 1) {
  FluidSettings s = water_box(12 * lengths, 16, 8, 30 * lengths * spacing, 4e-3, 20 * spacing, 1.5);
  s.forcing = FluidForcing::flow_rate;
  s.bulk_velocity = 0.05;
  s.subgrid.model = kernels::fluid::SubgridModel::wale;
  s.volume_averaged = averaged;
  s.implicit_source = averaged;
  return s;
}

// 30 x 4 x 20 grains on the bottom wall, random motion of 0.05 m/s on a drift of 0.5 m/s along x:
// grains cross the cuts between the ranks at the rebuilds. The last column is `gap` spacings
// from x = lx: with an open outlet there, it leaves after 40 (gap 0.1) or 50 (gap 0.25) steps.
HostGrains drifting_bed(double gap) {
  HostGrains g = lattice_grains({(0.5 - gap) * spacing, 0, 0},
                                {(30.5 - gap) * spacing, 4.5 * spacing, 20.5 * spacing}, spacing,
                                0.97e-4, 1.005e-4, 1e-7, 0.05, 11);
  for (auto& v : g.v) v[0] += 0.5;
  return g;
}

// A coupled run: its fluid, grains and coupling (built in that order on every rank).
struct CoupledRun {
  std::unique_ptr<FluidSolver> fluid;
  std::unique_ptr<DemEngine> dem;
  std::unique_ptr<Coupling> coupling;

  CoupledRun(const FluidSettings& fs, const DemSettings& ds, const CouplingSettings& cs,
             const HostGrains& grains) {
    fluid = std::make_unique<FluidSolver>(fs);
    fluid->set_laminar_perturbed(0.2, 5);
    dem = std::make_unique<DemEngine>(ds, grains);
    coupling = std::make_unique<Coupling>(cs, *fluid, *dem);
    dem->add_force_contribution(*coupling);
  }
  void steps(int count, double dt, int substeps) {
    for (int k = 0; k < count; ++k) coupled_step(*coupling, *fluid, *dem, dt, substeps);
  }
  void gather_for_checkpoint() {  // Simulation's order
    dem->gather_for_checkpoint();
    coupling->gather_for_checkpoint();
    fluid->gather_for_checkpoint();
  }
  void serialize(Archive& a) {  // Simulation's order
    dem->serialize(a);
    fluid->serialize(a);
    coupling->serialize(a);
  }
};

// The largest difference of the grains' positions (periodic x and z), matched by id (collective).
double largest_position_difference(const DemEngine& a, const DemEngine& b) {
  const HostGrains ga = a.host_grains(), gb = b.host_grains();
  REQUIRE(ga.size() == gb.size());
  std::map<std::int64_t, std::size_t> at;
  for (std::size_t i = 0; i < ga.size(); ++i) at[ga.id[i]] = i;
  const double length[3] = {a.settings().box_hi[0], 0, a.settings().box_hi[2]};
  double worst = 0;
  for (std::size_t i = 0; i < gb.size(); ++i) {
    const std::size_t r = at.at(gb.id[i]);
    for (int k = 0; k < 3; ++k) {
      double d = gb.x[i][k] - ga.x[r][k];
      if (length[k] > 0) d -= length[k] * std::round(d / length[k]);
      worst = std::max(worst, std::abs(d));
    }
  }
  return worst;
}

// The largest difference of two fluids' velocities over the largest speed.
double relative_velocity_difference(const FluidSolver& a, const FluidSolver& b) {
  const kernels::fluid::HostVelocity ha = a.host_velocity(), hb = b.host_velocity();
  double worst = 0, largest = 0;
  for (const auto& [x, y] : {std::pair{ha.u, hb.u}, std::pair{ha.v, hb.v}, std::pair{ha.w, hb.w}})
    for (std::size_t n = 0; n < x.span(); ++n) {
      worst = std::max(worst, std::abs(x.data()[n] - y.data()[n]));
      largest = std::max(largest, std::abs(x.data()[n]));
    }
  return largest > 0 ? worst / largest : worst;
}

// True when every rank's fluid velocity is rank 0's, bit for bit (collective).
bool same_fluid_on_every_rank(const FluidSolver& fluid) {
  const kernels::fluid::HostVelocity h = fluid.host_velocity();
  std::string bytes;
  for (const auto* f : {&h.u, &h.v, &h.w})
    bytes.append(reinterpret_cast<const char*>(f->data()), f->span() * sizeof(real));
  return !parallel::any(parallel::broadcast(bytes, 0) != bytes);
}

// The same fluid cut over the ranks: into x slabs, or with z_ranks ranks across z.
FluidSettings on_slabs(FluidSettings s, int z_ranks = 0) {
  s.decompose = true;
  s.z_ranks = z_ranks;
  return s;
}

// The fluid's cuts to test at this rank count: slabs, and pencils (2 x 2 on 4 ranks, else every
// rank across z).
std::vector<int> fluid_cuts() {
  const int ranks = parallel::size();
  if (ranks == 1) return {0};
  return {0, ranks == 4 ? 2 : ranks};
}

// A patch of 10 x 4 x 20 grains from x = 40 to 50 spacings of a channel 90 long, drifting as
// the bed above: the coupling's transfers between the slabs carry only the planes near it.
HostGrains drifting_patch() {
  HostGrains g = lattice_grains({40 * spacing, 0, 0}, {50 * spacing, 4.5 * spacing, 20.5 * spacing},
                                spacing, 0.97e-4, 1.005e-4, 1e-7, 0.05, 13);
  for (auto& v : g.v) v[0] += 0.5;
  return g;
}

struct Variant {
  const char* name;
  bool averaged;       // volume-averaged with the implicit drag; else the paper's form, open in x
  bool patch = false;  // drifting_patch() in a channel 3 times as long, else drifting_bed()
};

}  // namespace

TEST_CASE("a coupled run with the DEM decomposed steps as the replicated one does",
          "[decomposition]") {
  const int ranks = parallel::size();
  for (const Variant variant :
       {Variant{"paper, open outlet", false}, Variant{"volume-averaged, implicit drag", true},
        Variant{"volume-averaged, a patch in a long channel", true, true}}) {
    for (const int z_ranks : fluid_cuts()) {
      INFO(variant.name << " on " << ranks << " ranks, fluid.z_ranks = " << z_ranks);
      const FluidSettings fs = channel(variant.averaged, variant.patch ? 3 : 1);
      CouplingSettings cs;  // every force on
      cs.volume_averaged = cs.implicit_drag = variant.averaged;
      DemSettings replicated = grains_in(fs, 2e-6);
      replicated.reorder_every = 3;  // the replicated run reorders too: the state follows the ids
      if (!variant.averaged) replicated.boundary[0] = GrainBoundary::open;
      DemSettings spatial = replicated;
      spatial.distribution = GrainDistribution::spatial;
      const HostGrains bed = variant.patch ? drifting_patch() : drifting_bed(0.1);

      CoupledRun reference(fs, replicated, cs, bed),
          decomposed(on_slabs(fs, z_ranks), spatial, cs, bed);
      CHECK(decomposed.dem->decomposed() == (ranks > 1));
      CHECK(decomposed.fluid->slabs().decomposed() == (ranks > 1));
      CHECK(decomposed.fluid->slabs().pencils() == (z_ranks > 1));
      const auto owned_ids = [&decomposed]() {
        const auto id =
            Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), decomposed.dem->grains().id);
        std::vector<std::int64_t> ids(id.data(), id.data() + decomposed.dem->grains().count);
        std::sort(ids.begin(), ids.end());
        return ids;
      };
      const std::vector<std::int64_t> owned_at_start = owned_ids();
      // 100 DEM steps in 5 fluid steps.
      reference.steps(5, 4e-5, 20);
      decomposed.steps(5, 4e-5, 20);
      CHECK(reference.dem->rebuilds() >= 3);
      if (!variant.averaged) CHECK(reference.dem->removed_grains() > 0);
      // Grains moved between the ranks (besides those removed).
      if (ranks > 1) CHECK(parallel::any(owned_ids() != owned_at_start));

      // The grains, counted and matched by id, and the fluid.
      CHECK(decomposed.dem->total_grains() == reference.dem->total_grains());
      CHECK(decomposed.dem->removed_grains() == reference.dem->removed_grains());
      const double grains = largest_position_difference(*reference.dem, *decomposed.dem);
      const double cells = relative_velocity_difference(*reference.fluid, *decomposed.fluid);
      INFO("largest position difference " << grains << " m, fluid velocity " << cells);
      CHECK(grains <= 1e-10 * fs.grid.lx);
      CHECK(cells <= 1e-12);
      CHECK(same_fluid_on_every_rank(*decomposed.fluid));
      // The exchange, summed over the ranks: the same force, balanced by the fluid's.
      const auto& f = decomposed.coupling->grain_force();
      const auto& f_reference = reference.coupling->grain_force();
      const double size = std::hypot(f_reference[0], f_reference[1], f_reference[2]);
      REQUIRE(size > 0);
      for (int a = 0; a < 3; ++a) CHECK(std::abs(f[a] - f_reference[a]) <= 1e-10 * size);
      CHECK(decomposed.coupling->worst_balance_error() <= 1e-12);
      CHECK(decomposed.coupling->stable_dt() ==
            Approx(reference.coupling->stable_dt()).epsilon(1e-10));
    }
  }
}

TEST_CASE("a coupled run's checkpoint with the DEM decomposed resumes on one rank and on its own",
          "[decomposition]") {
  namespace fs = std::filesystem;
  const int ranks = parallel::size();
  const fs::path dir =
      fs::temp_directory_path() / ("barchan_test_coupled_decomposition_" + std::to_string(ranks));
  if (parallel::is_root()) fs::create_directories(dir);
  const FluidSettings fluid = channel(false);
  CouplingSettings cs;
  DemSettings replicated = grains_in(fluid, 2e-6);
  replicated.boundary[0] = GrainBoundary::open;
  DemSettings spatial = replicated;
  spatial.distribution = GrainDistribution::spatial;
  // Grains leave in the third fluid step, the last before the checkpoint: the ranks hold parts of
  // the sums the next feed gives the fluid.
  const HostGrains bed = drifting_bed(0.25);
  const double dt = 4e-5;  // 20 DEM steps a fluid step: 3 before the checkpoint, 2 after

  CoupledRun reference(fluid, replicated, cs, bed), decomposed(on_slabs(fluid), spatial, cs, bed);
  reference.steps(2, dt, 20);
  const long long removed_before = reference.dem->removed_grains();
  reference.steps(1, dt, 20);
  CHECK(removed_before == 0);
  CHECK(reference.dem->removed_grains() > 0);
  decomposed.steps(3, dt, 20);
  const fs::path file = dir / "coupled.ckpt";
  save_checkpoint_on_root(
      file, [&]() { decomposed.gather_for_checkpoint(); },
      [&](Archive& a) { decomposed.serialize(a); });
  CoupledRun on_one(fluid, replicated, cs, bed), on_these(on_slabs(fluid), spatial, cs, bed),
      fresh(fluid, replicated, cs, bed);
  for (CoupledRun* run : {&on_one, &on_these, &fresh}) {
    CheckpointReader in(file.string());
    Archive a(in);
    run->serialize(a);
  }
  // A control that the comparison can fail: resumed, then the coupling's per-grain samples taken
  // afresh where the grains are and the sums since the last feed dropped (what a resample at a
  // change of the rows would do).
  fresh.coupling->sample_fluid(dt);
  for (CoupledRun* run : {&reference, &decomposed, &on_one, &on_these, &fresh})
    run->steps(2, dt, 20);
  CHECK(largest_position_difference(*reference.dem, *fresh.dem) > 1e-10 * fluid.grid.lx);
  for (const CoupledRun* run : {&decomposed, &on_one, &on_these}) {
    const double grains = largest_position_difference(*reference.dem, *run->dem);
    const double cells = relative_velocity_difference(*reference.fluid, *run->fluid);
    INFO("ranks " << ranks << ": largest position difference " << grains << " m, fluid " << cells);
    CHECK(grains <= 1e-10 * fluid.grid.lx);
    CHECK(cells <= 1e-12);
    CHECK(run->dem->total_grains() == reference.dem->total_grains());
  }
  if (parallel::is_root()) fs::remove_all(dir);
}
