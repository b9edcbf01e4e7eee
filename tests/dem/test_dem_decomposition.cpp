// The DEM's spatial decomposition across MPI ranks (ctest runs these at 1 to 4 ranks): a
// compressed, drifting bed stepped decomposed agrees grain by grain with the same bed stepped
// replicated on every rank, through rebuilds that move grains between ranks and rebalances; count,
// mass and momentum are kept; a sub-domain's neighbours are the sub-domains within reach of it,
// and a long bed cut into columns trades its grains with its neighbours alone; a checkpoint
// resumes on another rank count; a guard's fault stops every rank naming the grain and the step.
#include <catch2/catch.hpp>

#include "base/errors.hpp"
#include "core/io/archive.hpp"
#include "core/io/checkpoint.hpp"
#include "core/system/parallel.hpp"
#include "tests/dem/dem_test_helpers.hpp"
#include "tests/system/parallel_test_helpers.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <regex>
#include <string>

using namespace barchan;
using namespace barchan::testing;

namespace {

constexpr double spacing = 1.99e-4;  // lattice of grains of radius up to 1e-4 m: every neighbour
                                     // pressed in by up to 0.5 % of a diameter

// x and z periodic (12 spacings each), walls in y well clear of the grains.
DemSettings bed_settings() {
  DemSettings s;
  s.gravity = {0, 0, 0};
  s.box_lo = {0, 0, 0};
  s.box_hi = {12 * spacing, 8 * spacing, 12 * spacing};
  s.boundary = {GrainBoundary::periodic, GrainBoundary::wall, GrainBoundary::periodic};
  s.dt = 1e-6;
  s.skin = 2e-5;
  return s;
}

// 12 x 6 x 12 grains, random motion of 0.05 m/s on a drift of 0.5 m/s along x: within 200 steps
// the list is rebuilt 29 times and the grains near every cut cross it.
HostGrains drifting_bed() {
  HostGrains g = lattice_grains({0, spacing, 0}, {12 * spacing, 7 * spacing, 12 * spacing}, spacing,
                                0.97e-4, 1e-4, 1e-7, 0.05, 7);
  for (auto& v : g.v) v[0] += 0.5;
  return g;
}

std::map<std::int64_t, std::size_t> index_by_id(const HostGrains& g) {
  std::map<std::int64_t, std::size_t> at;
  for (std::size_t i = 0; i < g.size(); ++i) at[g.id[i]] = i;
  return at;
}

std::array<double, 3> momentum(const HostGrains& g, double density) {
  std::array<double, 3> p{0, 0, 0};
  for (std::size_t i = 0; i < g.size(); ++i) {
    const double m = density * 4.0 / 3.0 * M_PI * std::pow(g.radius[i], 3);
    for (int a = 0; a < 3; ++a) p[a] += m * g.v[i][a];
  }
  return p;
}

}  // namespace

TEST_CASE("a spatially decomposed DEM steps a bed as the replicated one does", "[decomposition]") {
  const DemSettings replicated_settings = bed_settings();
  DemSettings spatial = replicated_settings;
  spatial.distribution = GrainDistribution::spatial;
  DemSettings rebalancing = spatial;
  rebalancing.rebalance_imbalance = 1 + 1e-12;  // new cuts at every rebuild
  const HostGrains bed = drifting_bed();
  const long long n = static_cast<long long>(bed.size());
  const int ranks = parallel::size();

  DemEngine replicated(replicated_settings, bed);
  DemEngine decomposed(spatial, bed);
  DemEngine rebalanced(rebalancing, bed);
  CHECK(decomposed.decomposed() == (ranks > 1));
  CHECK(decomposed.total_grains() == n);
  if (ranks > 1) {
    CHECK(decomposed.grains().count < n);
    CHECK(decomposed.grains().ghosts > 0);
    CHECK(decomposed.decomposition().ranks() == ranks);
  }
  const double density = replicated_settings.material.density;
  const std::array<double, 3> p0 = momentum(bed, density);

  for (int k = 0; k < 4; ++k) {
    replicated.advance(50);
    decomposed.advance(50);
    rebalanced.advance(50);
  }
  CHECK(replicated.rebuilds() >= 10);
  if (ranks > 1) CHECK(rebalanced.rebalances() > 0);

  // The sums over every rank, as the outputs read them.
  for (const DemEngine* engine : {&decomposed, &rebalanced}) {
    CHECK(engine->kinetic_energy() == Approx(replicated.kinetic_energy()).epsilon(1e-12));
    CHECK(engine->max_speed() == Approx(replicated.max_speed()).epsilon(1e-12));
    CHECK(engine->volume_flux_x() == Approx(replicated.volume_flux_x()).epsilon(1e-12));
    CHECK(engine->report()["count"] == n);
  }
  const HostGrains reference = replicated.host_grains();
  const auto reference_at = index_by_id(reference);
  const double length = replicated_settings.box_hi[0];
  for (const DemEngine* engine : {&decomposed, &rebalanced}) {
    const HostGrains g = engine->host_grains();  // every rank's, in id order
    REQUIRE(static_cast<long long>(g.size()) == n);
    CHECK(engine->total_grains() == n);
    double worst_x = 0, worst_v = 0, mass = 0, reference_mass = 0;
    for (std::size_t i = 0; i < g.size(); ++i) {
      const std::size_t r = reference_at.at(g.id[i]);
      for (int a = 0; a < 3; ++a) {
        double dx = g.x[i][a] - reference.x[r][a];
        if (a != 1) dx -= length * std::round(dx / length);  // periodic x and z
        worst_x = std::max(worst_x, std::abs(dx));
        worst_v = std::max(worst_v, std::abs(g.v[i][a] - reference.v[r][a]));
      }
      mass += std::pow(g.radius[i], 3);
      reference_mass += std::pow(reference.radius[r], 3);
    }
    INFO("ranks " << ranks << ": largest position difference " << worst_x << " m, velocity "
                  << worst_v << " m/s");
    CHECK(worst_x <= 1e-10 * length);
    CHECK(worst_v <= 1e-10 * 0.5);
    CHECK(mass == reference_mass);  // the same radii, summed in the same (id) order
    // No walls or gravity touch the bed: the momentum is that of the start, to round-off.
    const std::array<double, 3> p = momentum(g, density);
    for (int a = 0; a < 3; ++a) CHECK(std::abs(p[a] - p0[a]) <= 1e-12 * std::abs(p0[0]));
  }
}

TEST_CASE("a sub-domain's neighbours are the other sub-domains within reach of it",
          "[decomposition]") {
  // 9 sub-domains of a square box, from points uniform over it (rank 0 passes them all): 3 x 3
  // of side 1/3, rank = column x 3 + row.
  for (const bool periodic : {false, true}) {
    INFO("periodic in x and z: " << periodic);
    kernels::dem::Box box;
    box.periodic[0] = box.periodic[2] = periodic;
    GrainDecomposition d(box, 9);
    std::vector<double> x, z;
    if (parallel::is_root())
      for (int i = 0; i < 90; ++i)
        for (int k = 0; k < 90; ++k) {
          x.push_back((i + 0.5) / 90);
          z.push_back((k + 0.5) / 90);
        }
    d.balance(x, z);
    REQUIRE(d.columns() == 3);
    REQUIRE(d.rows() == 3);
    // A corner touches its edge and diagonal neighbours; with periodic seams every other one.
    const std::vector<int> corner = d.neighbours(0, 0.05), centre = d.neighbours(4, 0.05);
    CHECK(corner ==
          (periodic ? std::vector<int>{1, 2, 3, 4, 5, 6, 7, 8} : std::vector<int>{1, 3, 4}));
    CHECK(centre == std::vector<int>{0, 1, 2, 3, 5, 6, 7, 8});
    // Symmetric, and every point near() a rank lies in a neighbour's reach.
    for (int r = 0; r < 9; ++r)
      for (const int s : d.neighbours(r, 0.05)) {
        const std::vector<int> back = d.neighbours(s, 0.05);
        CHECK(std::find(back.begin(), back.end(), r) != back.end());
      }
    int missed = 0;
    for (int i = 0; i < 90; ++i)
      for (int k = 0; k < 90; ++k) {
        const double px = (i + 0.5) / 90, pz = (k + 0.5) / 90;
        const int owner = d.owner(px, pz);
        const std::vector<int> near_owner = d.neighbours(owner, 0.05);
        for (int r = 0; r < 9; ++r)
          missed += r != owner && d.near(r, px, pz, 0.05) &&
                    std::find(near_owner.begin(), near_owner.end(), r) == near_owner.end();
      }
    CHECK(missed == 0);
  }
}

TEST_CASE("a long bed cut into columns trades grains with its neighbours alone, as replicated",
          "[decomposition]") {
  // 48 x 6 x 12 grains drifting along a periodic x four times the z width: cut into 4 columns
  // on 4 ranks, each of which is the neighbour of two only.
  DemSettings replicated_settings = bed_settings();
  replicated_settings.box_hi[0] = 48 * spacing;
  DemSettings spatial = replicated_settings;
  spatial.distribution = GrainDistribution::spatial;
  HostGrains bed = lattice_grains({0, spacing, 0}, {48 * spacing, 7 * spacing, 12 * spacing},
                                  spacing, 0.97e-4, 1e-4, 1e-7, 0.05, 9);
  for (auto& v : bed.v) v[0] += 0.5;
  DemEngine replicated(replicated_settings, bed), decomposed(spatial, bed);
  const int ranks = parallel::size();
  for (int k = 0; k < 4; ++k) {
    replicated.advance(50);
    decomposed.advance(50);
  }
  if (ranks > 1) {
    CHECK(decomposed.migrations_among_neighbours() >= 10);
    CHECK(decomposed.migrations_among_all() == 0);
  }
  if (ranks == 4) {
    CHECK(decomposed.decomposition().columns() == 4);
    const int me = parallel::rank();
    CHECK(decomposed.decomposition().neighbours(me, 1e-3) ==
          (me == 0   ? std::vector<int>{1, 3}
           : me == 3 ? std::vector<int>{0, 2}
                     : std::vector<int>{me - 1, me + 1}));
  }
  CHECK(decomposed.total_grains() == static_cast<long long>(bed.size()));
  CHECK(decomposed.kinetic_energy() == Approx(replicated.kinetic_energy()).epsilon(1e-12));
  const HostGrains a = replicated.host_grains(), b = decomposed.host_grains();
  const auto at = index_by_id(a);
  REQUIRE(a.size() == b.size());
  const double length = replicated_settings.box_hi[0];
  double worst = 0;
  for (std::size_t i = 0; i < b.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      double dx = b.x[i][c] - a.x[at.at(b.id[i])][c];
      if (c == 0) dx -= length * std::round(dx / length);
      if (c == 2) dx -= 12 * spacing * std::round(dx / (12 * spacing));
      worst = std::max(worst, std::abs(dx));
    }
  CHECK(worst <= 1e-10 * length);
}

// The largest position difference between two engines' grains, matched by id (collective).
double largest_difference(const DemEngine& a, const DemEngine& b, double length) {
  const HostGrains ga = a.host_grains(), gb = b.host_grains();
  const auto at = index_by_id(ga);
  REQUIRE(ga.size() == gb.size());
  double worst = 0;
  for (std::size_t i = 0; i < gb.size(); ++i) {
    const std::size_t r = at.at(gb.id[i]);
    for (int k = 0; k < 3; ++k) {
      double dx = gb.x[i][k] - ga.x[r][k];
      if (k != 1) dx -= length * std::round(dx / length);
      worst = std::max(worst, std::abs(dx));
    }
  }
  return worst;
}

TEST_CASE("a spatially decomposed DEM's checkpoint resumes on one rank and on its own ranks",
          "[decomposition]") {
  namespace fs = std::filesystem;
  const DemSettings replicated_settings = bed_settings();
  DemSettings spatial = replicated_settings;
  spatial.distribution = GrainDistribution::spatial;
  const HostGrains bed = drifting_bed();
  const double length = replicated_settings.box_hi[0];
  const int ranks = parallel::size();
  const fs::path dir =
      fs::temp_directory_path() / ("barchan_test_decomposition_" + std::to_string(ranks));
  if (parallel::is_root()) fs::create_directories(dir);
  const auto save = [&](DemEngine& engine, const fs::path& path) {
    save_checkpoint_on_root(
        path, [&]() { engine.gather_for_checkpoint(); }, [&](Archive& a) { engine.serialize(a); });
  };
  const auto load = [](DemEngine& engine, const fs::path& path) {
    CheckpointReader in(path.string());
    Archive a(in);
    engine.serialize(a);
  };

  DemEngine reference(replicated_settings, bed), decomposed(spatial, bed);
  reference.advance(100);
  decomposed.advance(100);
  save(decomposed, dir / "decomposed.ckpt");
  save(reference, dir / "replicated.ckpt");
  // Resumed from the decomposed run's file on one rank's engine and on these ranks; and from the
  // replicated run's file (one side of each pair's springs) on these ranks.
  DemEngine on_one(replicated_settings, bed), on_these(spatial, bed), from_one(spatial, bed);
  load(on_one, dir / "decomposed.ckpt");
  load(on_these, dir / "decomposed.ckpt");
  load(from_one, dir / "replicated.ckpt");
  CHECK(on_these.total_grains() == static_cast<long long>(bed.size()));
  CHECK(on_one.steps() == 100);
  // A control that the comparison can fail: the same grains restarted without their springs.
  DemEngine springless(replicated_settings, reference.host_grains());
  for (DemEngine* engine : {&reference, &decomposed, &on_one, &on_these, &from_one, &springless})
    engine->advance(100);
  CHECK(largest_difference(reference, springless, length) > 1e-10 * length);
  for (const DemEngine* engine : {&decomposed, &on_one, &on_these, &from_one}) {
    const double worst = largest_difference(reference, *engine, length);
    INFO("ranks " << ranks << ": largest position difference " << worst << " m");
    CHECK(worst <= 1e-10 * length);
  }
  CHECK(reference.steps() == 200);
  if (parallel::is_root()) fs::remove_all(dir);
}

TEST_CASE("a spatially decomposed DEM's guard stops every rank naming the grain and the step",
          "[decomposition]") {
  DemSettings s = bed_settings();
  s.distribution = GrainDistribution::spatial;
  // Two grains fired at each other at 20 m/s: the overlap guard fires within a few steps, on
  // whichever rank owns them (at 3 ranks, one rank owns none).
  HostGrains pair;
  pair.add({5.5 * spacing, 4 * spacing, 6 * spacing}, 1e-4, {20, 0, 0});
  pair.add({6.5 * spacing + 1e-6, 4 * spacing, 6 * spacing}, 1e-4, {-20, 0, 0});
  DemSettings replicated = s;
  replicated.distribution = GrainDistribution::replicated;
  const auto fault = [&pair](const DemSettings& settings) {
    DemEngine engine(settings, pair);
    try {
      engine.advance(200);
    } catch (const RunError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const std::string expected = fault(replicated);
  const std::string message = fault(s);
  INFO(message);
  REQUIRE(!message.empty());
  const std::regex step("at DEM step ([0-9]+) .* grain ([01]) overlaps");
  std::smatch found, reference;
  REQUIRE(std::regex_search(message, found, step));
  REQUIRE(std::regex_search(expected, reference, step));
  CHECK(found[1] == reference[1]);  // the same step as without the decomposition
  // The same message on every rank: rank 0's length and text against each rank's own.
  CHECK(parallel::broadcast(message, 0) == message);
}

TEST_CASE("a spatially decomposed DEM refuses sleeping grains, in one line", "[decomposition]") {
  if (parallel::size() == 1) return;  // one rank never decomposes
  DemSettings s = bed_settings();
  s.distribution = GrainDistribution::spatial;
  const HostGrains bed = drifting_bed();
  DemSettings sleeping = s;
  sleeping.sleep.enabled = true;
  CHECK_THROWS_WITH(DemEngine(sleeping, bed),
                    Catch::Contains("does not support sleeping grains (grains.sleep) yet"));
}

TEST_CASE("a spatially decomposed DEM removes grains at an open outlet as the replicated one does",
          "[decomposition]") {
  DemSettings replicated_settings = bed_settings();
  replicated_settings.boundary[0] = GrainBoundary::open;
  DemSettings spatial = replicated_settings;
  spatial.distribution = GrainDistribution::spatial;
  HostGrains bed = drifting_bed();
  for (auto& v : bed.v) v[0] += 1.5;  // 2 m/s: two layers leave through x = lx in 200 steps
  DemEngine replicated(replicated_settings, bed), decomposed(spatial, bed);
  for (int k = 0; k < 4; ++k) {
    replicated.advance(50);
    decomposed.advance(50);
  }
  CHECK(replicated.removed_grains() >= 24);
  CHECK(decomposed.removed_grains() == replicated.removed_grains());
  CHECK(decomposed.removed_mass() == Approx(replicated.removed_mass()).epsilon(1e-12));
  CHECK(decomposed.total_grains() == replicated.total_grains());
  CHECK(largest_difference(replicated, decomposed, replicated_settings.box_hi[0]) <=
        1e-10 * replicated_settings.box_hi[0]);
}
