// The fluid cut across MPI ranks into x slabs and into pencils (ctest runs these at 1 to 4 ranks,
// each cut the rank count allows: slabs, and every x-by-z process grid with z parts): the blocks'
// halos, gathers and sums against the whole field; a WALE channel, a volume-averaged one with a
// bed of solid fraction and the implicit source, stepped on the blocks and on the whole grid,
// agreeing to round-off; a checkpoint of the blocks resumed on the whole grid, on the same blocks
// and on slabs.
#include <catch2/catch.hpp>

#include "core/fluid/fluid_slabs.hpp"
#include "core/fluid/fluid_solver.hpp"
#include "core/system/parallel.hpp"
#include "kernels/fluid/boundaries.hpp"
#include "tests/coupling/coupling_test_helpers.hpp"
#include "tests/system/parallel_test_helpers.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>

using namespace barchan;
using namespace barchan::testing;
namespace fluid = barchan::kernels::fluid;

namespace {

// A field of the whole grid whose every value (ghosts included) names its cell, as on every rank.
FluidSlabs::HostField numbered_field(const fluid::GridViews& g) {
  FluidSlabs::HostField f("numbered", g.nx + 2, g.ny + 2, g.nz + 2);
  for (int i = 0; i < g.nx + 2; ++i)
    for (int j = 0; j < g.ny + 2; ++j)
      for (int k = 0; k < g.nz + 2; ++k) f(i, j, k) = 1e4 * i + 1e2 * j + k + 0.5;
  return f;
}

// The largest difference between two host fields of the whole grid, over the interior cells.
double largest_difference(const FluidSlabs::HostField& a, const FluidSlabs::HostField& b) {
  double most = 0;
  for (std::size_t i = 1; i + 1 < a.extent(0); ++i)
    for (std::size_t j = 1; j + 1 < a.extent(1); ++j)
      for (std::size_t k = 1; k + 1 < a.extent(2); ++k)
        most = std::max(most, std::abs(a(i, j, k) - b(i, j, k)));
  return most;
}

double largest_velocity_difference(const FluidSolver& a, const FluidSolver& b) {
  const fluid::HostVelocity va = a.host_velocity(), vb = b.host_velocity();
  return std::max({largest_difference(va.u, vb.u), largest_difference(va.v, vb.v),
                   largest_difference(va.w, vb.w)});
}

double largest_speed(const FluidSolver& s) {
  const fluid::HostVelocity v = s.host_velocity();
  double most = 0;
  for (const auto* f : {&v.u, &v.v, &v.w})
    for (std::size_t n = 0; n < f->span(); ++n) most = std::max(most, std::abs(f->data()[n]));
  return most;
}

// A channel of 12 x 16 x 8 cells with WALE at a held flow rate (the coupled tests' channel), cut
// with z_ranks ranks across z (0: slabs).
FluidSettings channel(bool decompose, int z_ranks = 0) {
  FluidSettings s = sheared_channel();
  s.decompose = decompose;
  s.z_ranks = z_ranks;
  return s;
}

// The cuts to test at this rank count: slabs (0), and each count of z parts that divides the
// ranks (pencils, or with every rank across z a single x part).
std::vector<int> cuts() {
  std::vector<int> z_ranks{0};
  for (int z = 2; z <= parallel::size(); ++z)
    if (parallel::size() % z == 0) z_ranks.push_back(z);
  return z_ranks;
}

// The whole field with its x then z ghosts as periodic copies (its y ghosts as they were).
FluidSlabs::HostField periodic_copy(const FluidSlabs::HostField& f, const fluid::GridViews& g) {
  FluidSlabs::HostField p("periodic", f.extent(0), f.extent(1), f.extent(2));
  Kokkos::deep_copy(p, f);
  for (int j = 0; j < g.ny + 2; ++j)
    for (int k = 0; k < g.nz + 2; ++k) {
      p(0, j, k) = f(g.nx, j, k);
      p(g.nx + 1, j, k) = f(1, j, k);
    }
  for (int i = 0; i < g.nx + 2; ++i)
    for (int j = 0; j < g.ny + 2; ++j) {
      p(i, j, 0) = p(i, j, g.nz);
      p(i, j, g.nz + 1) = p(i, j, 1);
    }
  return p;
}

// A solid fraction of the whole grid: a bed of 0.4 below y = 1 mm with a bump along x.
View3D<real> bed_fraction(const FluidSolver& solver) {
  const fluid::GridViews& g = solver.slabs().whole();
  const auto& yc = solver.grid().y_centre();
  View3D<real> solid = fluid::make_field("bed", g);
  auto h = Kokkos::create_mirror_view(solid);
  for (int i = 1; i <= g.nx; ++i)
    for (int j = 1; j <= g.ny; ++j)
      for (int k = 1; k <= g.nz; ++k) {
        const double top = 1e-3 * (1 + 0.5 * std::sin(2 * M_PI * (i - 0.5) / g.nx));
        h(i, j, k) = yc[j] < top ? 0.4 * (1 + 0.1 * std::cos(2 * M_PI * k / g.nz)) : 0;
      }
  Kokkos::deep_copy(solid, h);
  fluid::fill_periodic_ghosts(solid, g);
  return solid;
}

}  // namespace

TEST_CASE("slabs and pencils exchange, gather and sum their blocks", "[decomposition]") {
  for (const int z_ranks : cuts()) {
    INFO("fluid.z_ranks = " << z_ranks);
    const FluidSolver solver(channel(true, z_ranks));
    const FluidSlabs& slabs = solver.slabs();
    const fluid::GridViews& whole = slabs.whole();
    const int ranks = parallel::size();
    CHECK(slabs.decomposed() == (ranks > 1));
    CHECK(slabs.pencils() == (z_ranks > 1));
    CHECK(slabs.z_parts() == std::max(1, z_ranks));
    int planes = 0, cells = 0;
    for (int p = 0; p < slabs.x_parts(); ++p) {
      CHECK(slabs.first_plane(p) == planes);
      planes += slabs.planes(p);
    }
    for (int q = 0; q < slabs.z_parts(); ++q) {
      CHECK(slabs.first_cell(q) == cells);
      cells += slabs.depth(q);
    }
    CHECK(planes == whole.nx);
    CHECK(cells == whole.nz);

    // A block cut out of the numbered field, its x and z ghosts spoiled, then filled: every value
    // of the block, ghosts and corners included, is the whole field's with periodic ghosts.
    const FluidSlabs::HostField numbered = numbered_field(whole);
    const FluidSlabs::HostField periodic = periodic_copy(numbered, whole);
    const fluid::GridViews& g = slabs.local();
    View3D<real> slab = fluid::make_field("slab", g);
    slabs.extract(numbered, slab);
    auto spoiled = Kokkos::create_mirror_view_and_copy(HostSpace(), slab);
    for (int i = 0; i < g.nx + 2; ++i)
      for (int j = 0; j < g.ny + 2; ++j)
        for (int k = 0; k < g.nz + 2; ++k)
          if (i == 0 || i == g.nx + 1 || k == 0 || k == g.nz + 1) spoiled(i, j, k) = -1;
    Kokkos::deep_copy(slab, spoiled);
    slabs.fill_periodic_ghosts(slab);
    const auto filled = Kokkos::create_mirror_view_and_copy(HostSpace(), slab);
    int wrong = 0;
    for (int i = 0; i < g.nx + 2; ++i)
      for (int j = 0; j < g.ny + 2; ++j)
        for (int k = 0; k < g.nz + 2; ++k)
          wrong += filled(i, j, k) != periodic(g.i_offset + i, j, g.k_offset + k);
    CHECK(wrong == 0);

    // Gathered, the blocks are the whole field again, its ghosts periodic.
    const FluidSlabs::HostField gathered = slabs.gather(slab);
    wrong = 0;
    for (std::size_t n = 0; n < gathered.span(); ++n)
      wrong += gathered.data()[n] != periodic.data()[n];
    CHECK(wrong == 0);
    // Only the rows and planes of a region: the rest of the field is left as it was.
    View3D<real> part_whole = fluid::make_field("part_whole", whole);
    Kokkos::deep_copy(part_whole, -1.0);
    const FluidSlabs::Region region{5, 3, 8};
    slabs.gather(slab, part_whole, region);
    const auto part_h = Kokkos::create_mirror_view_and_copy(HostSpace(), part_whole);
    wrong = 0;
    for (int i = 0; i < whole.nx + 2; ++i)
      for (int j = 0; j < whole.ny + 2; ++j)
        for (int k = 0; k < whole.nz + 2; ++k) {
          const bool inside = i >= 3 && i <= 8 && j < 5;
          wrong += part_h(i, j, k) != (inside || !slabs.decomposed() ? periodic(i, j, k) : -1.0);
        }
    CHECK(wrong == 0);

    // Each rank's whole field times (rank + 1), added to the blocks holding the field once: 1 +
    // (1 + ... + ranks) times it; without the sum over the ranks 1 + (rank + 1) times it. A block
    // takes its own z cells, and the z ghosts where it ends the grid.
    const int k_lo = slabs.z_part(parallel::rank()) == 0 ? 0 : 1;
    const int k_hi = slabs.z_part(parallel::rank()) == slabs.z_parts() - 1 ? g.nz + 1 : g.nz;
    for (const bool over_ranks : {true, false}) {
      View3D<real> part = fluid::make_field("part", whole);
      auto part_host = Kokkos::create_mirror_view(part);
      for (std::size_t n = 0; n < part_host.span(); ++n)
        part_host.data()[n] = numbered.data()[n] * (parallel::rank() + 1);
      Kokkos::deep_copy(part, part_host);
      View3D<real> summed = slabs.decomposed() ? fluid::make_field("summed", g) : part;
      if (slabs.decomposed()) slabs.extract(numbered, summed);
      slabs.add_into_slab(part, summed, over_ranks);
      const auto summed_h = Kokkos::create_mirror_view_and_copy(HostSpace(), summed);
      double factor = over_ranks ? 0.5 * ranks * (ranks + 1) : parallel::rank() + 1.0;
      if (slabs.decomposed()) factor += 1;
      wrong = 0;
      for (int i = 1; i <= g.nx; ++i)
        for (int j = 0; j < g.ny + 2; ++j)
          for (int k = k_lo; k <= k_hi; ++k)
            wrong += summed_h(i, j, k) != factor * numbered(g.i_offset + i, j, g.k_offset + k);
      CHECK(wrong == 0);
    }
    CHECK(slabs.mean(1.5) == Approx(1.5).epsilon(1e-15));
    std::vector<double> plane_means{1.5, 2.5};
    slabs.plane_means_in_place(plane_means);
    CHECK(plane_means[0] == Approx(1.5).epsilon(1e-15));
    CHECK(plane_means[1] == Approx(2.5).epsilon(1e-15));
    // A NaN on one rank reaches every rank's checks (MPI_MAX and MPI_MIN may pass over it).
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const bool last = parallel::rank() == ranks - 1;
    CHECK(!std::isfinite(slabs.max(last ? nan : 1.0)));
    CHECK(!(slabs.min(last ? nan : 1.0) > 0));
    CHECK(slabs.sum(1.0) == static_cast<double>(slabs.decomposed() ? ranks : 1));
  }
}

TEST_CASE("a z_ranks that does not fit the ranks and the grid is refused", "[decomposition]") {
  if (parallel::size() == 1) return;  // nothing to cut
  CHECK_THROWS_WITH(FluidSolver(channel(true, parallel::size() + 1)),
                    Catch::Contains("fluid.z_ranks = " + std::to_string(parallel::size() + 1)));
}

TEST_CASE("a WALE channel on slabs and pencils steps as on the whole grid", "[decomposition]") {
  for (const int z_ranks : cuts()) {
    INFO("fluid.z_ranks = " << z_ranks);
    FluidSolver slabs(channel(true, z_ranks)), whole(channel(false));
    CHECK(slabs.slabs().decomposed() ==
          (slabs.poisson_name().find(z_ranks > 1 ? " pencils" : " x slabs") != std::string::npos));
    for (FluidSolver* s : {&slabs, &whole}) s->set_laminar_perturbed(0.3, 7);
    const double scale = largest_speed(whole);
    CHECK(largest_velocity_difference(slabs, whole) <= 1e-14 * scale);
    for (int step = 0; step < 20; ++step) {
      const double dt = whole.stable_dt(1e-3);
      CHECK(slabs.stable_dt(1e-3) == Approx(dt).epsilon(1e-12));
      slabs.step(dt);
      whole.step(dt);
    }
    CHECK(largest_velocity_difference(slabs, whole) <= 1e-12 * scale);
    CHECK(slabs.bulk_velocity() == Approx(whole.bulk_velocity()).epsilon(1e-12));
    CHECK(slabs.kinetic_energy() == Approx(whole.kinetic_energy()).epsilon(1e-12));
    CHECK(slabs.friction_velocity() == Approx(whole.friction_velocity()).epsilon(1e-12));
    CHECK(slabs.mean_pressure_gradient() == Approx(whole.mean_pressure_gradient()).epsilon(1e-10));
    CHECK(slabs.last_divergence() < 1e-10);
    CHECK(largest_difference(slabs.host_field(slabs.pressure()),
                             whole.host_field(whole.pressure())) <= 1e-10 * scale * scale);
    CHECK(largest_difference(slabs.host_field(slabs.subgrid_viscosity()),
                             whole.host_field(whole.subgrid_viscosity())) <= 1e-12 * 1e-6 * 10);
  }
}

TEST_CASE("a volume-averaged channel over a bed on slabs and pencils steps as on the whole grid",
          "[decomposition]") {
  for (const int z_ranks : cuts()) {
    INFO("fluid.z_ranks = " << z_ranks);
    auto settings = [&](bool decompose) {
      FluidSettings s = channel(decompose, z_ranks);
      s.volume_averaged = true;
      s.implicit_source = true;
      return s;
    };
    FluidSolver slabs(settings(true)), whole(settings(false));
    for (FluidSolver* s : {&slabs, &whole}) {
      s->set_laminar_perturbed(0.3, 7);
      s->set_solid_fraction(bed_fraction(*s));
    }
    const double scale = largest_speed(whole);
    for (int step = 0; step < 10; ++step) {
      const double dt = whole.stable_dt(1e-3);
      slabs.step(dt);
      whole.step(dt);
    }
    CHECK(whole.pressure_solves().iterations > whole.pressure_solves().solves);  // not one each
    CHECK(slabs.pressure_solves().iterations == whole.pressure_solves().iterations);
    CHECK(largest_velocity_difference(slabs, whole) <= 1e-12 * scale);
    CHECK(slabs.bulk_velocity() == Approx(whole.bulk_velocity()).epsilon(1e-12));
    CHECK(slabs.max_divergence_now() < 1e-9);
  }
}

TEST_CASE("a checkpoint of slabs or pencils resumes on the whole grid, the same blocks and slabs",
          "[decomposition]") {
  for (const int z_ranks : cuts()) {
    INFO("fluid.z_ranks = " << z_ranks);
    const auto path = std::filesystem::temp_directory_path() / "barchan_fluid_slabs.ckpt";
    FluidSolver slabs(channel(true, z_ranks)), control(channel(false));
    for (FluidSolver* s : {&slabs, &control}) s->set_laminar_perturbed(0.3, 7);
    for (int step = 0; step < 5; ++step) {
      const double dt = control.stable_dt(1e-3);
      slabs.step(dt);
      control.step(dt);
    }
    save_checkpoint_on_root(
        path, [&] { slabs.gather_for_checkpoint(); }, [&](Archive& a) { slabs.serialize(a); });
    FluidSolver on_slabs(channel(true, z_ranks)), on_whole(channel(false)),
        on_others(channel(true));
    for (FluidSolver* s : {&on_slabs, &on_whole, &on_others}) {
      CheckpointReader in(path.string());
      Archive a(in);
      s->serialize(a);
      in.finish();
    }
    CHECK(largest_velocity_difference(on_slabs, slabs) == 0);
    CHECK(on_whole.steps() == slabs.steps());
    const double scale = largest_speed(control);
    for (int step = 0; step < 5; ++step) {
      const double dt = control.stable_dt(1e-3);
      for (FluidSolver* s : {&slabs, &control, &on_slabs, &on_whole, &on_others}) s->step(dt);
    }
    CHECK(largest_velocity_difference(on_slabs, slabs) == 0);  // the same blocks, bit for bit
    CHECK(largest_velocity_difference(on_whole, control) <= 1e-12 * scale);
    CHECK(largest_velocity_difference(on_others, control) <= 1e-12 * scale);  // pencils -> slabs
    parallel::barrier();
    if (parallel::is_root()) std::filesystem::remove(path);
  }
}
