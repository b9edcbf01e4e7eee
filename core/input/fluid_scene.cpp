// Scene -> FluidSettings and the initial fluid field (see fluid_scene.hpp).
#include "core/input/fluid_scene.hpp"

#include "base/errors.hpp"
#include "core/fluid/fluid_field.hpp"

#include <fmt/format.h>

namespace barchan {

using kernels::fluid::SubgridModel;
using kernels::fluid::WallType;

namespace {
WallType wall_type(const std::string& name) {
  return name == "no_slip" ? WallType::no_slip : WallType::free_slip;
}
}  // namespace

FluidSettings fluid_settings_from_scene(const Scene& scene) {
  FluidSettings s;
  s.grid.nx = static_cast<int>(scene.integer("fluid.nx"));
  s.grid.ny = static_cast<int>(scene.integer("fluid.ny"));
  s.grid.nz = static_cast<int>(scene.integer("fluid.nz"));
  s.grid.lx = scene.real("domain.lx");
  s.grid.ly = scene.real("domain.ly");
  s.grid.lz = scene.real("domain.lz");
  s.grid.stretching = scene.real("fluid.stretching");
  s.grid.bottom = wall_type(scene.text("fluid.bottom"));
  s.grid.top = wall_type(scene.text("fluid.top"));
  s.grid.top_velocity = scene.real("fluid.top_velocity");
  s.viscosity = scene.real("fluid.viscosity");
  s.density = scene.real("fluid.density");
  const std::string& model = scene.text("fluid.subgrid_model");
  s.subgrid.model = model == "wale"          ? SubgridModel::wale
                    : model == "smagorinsky" ? SubgridModel::smagorinsky
                                             : SubgridModel::none;
  s.subgrid.wale_constant = scene.real("fluid.wale_constant");
  s.subgrid.smagorinsky_constant = scene.real("fluid.smagorinsky_constant");
  s.subgrid.van_driest_a_plus = scene.real("fluid.van_driest_a_plus");
  s.subgrid.nu = s.viscosity;
  const std::string& forcing = scene.text("fluid.forcing");
  s.forcing = forcing == "flow_rate"           ? FluidForcing::flow_rate
              : forcing == "pressure_gradient" ? FluidForcing::pressure_gradient
                                               : FluidForcing::none;
  s.bulk_velocity = scene.real("fluid.bulk_velocity");
  s.pressure_gradient = scene.real("fluid.pressure_gradient");
  // The RK3 step with central advection is stable to CFL sqrt(3) for advection along one axis
  // (docs/numerics.md, "Time stepping"); 1.5 keeps a margin that a scene crosses only by asking.
  s.cfl = scene.guarded_real("fluid.cfl", 1.5, "fluid.allow_large_cfl",
                             "linear theory bounds the RK3 step with central advection along one "
                             "axis by sqrt(3) = 1.73");
  s.diffusion_number = scene.real("fluid.diffusion_number");
  s.implicit_diffusion = scene.boolean("fluid.implicit_diffusion");
  s.divergence_every = static_cast<int>(scene.integer("fluid.divergence_every"));
  s.divergence_limit = scene.real("fluid.divergence_limit");
  // The grains' reaction, when the coupling is two-way.
  s.momentum_source = scene.enabled("coupling") && scene.boolean("coupling.two_way");
  s.implicit_source = s.momentum_source && scene.boolean("coupling.implicit_drag");
  // The volume-averaged form needs the grains' volume, which only a two-way coupling gives.
  s.volume_averaged = s.momentum_source && scene.text("coupling.formulation") == "volume_averaged";
  if (s.volume_averaged) {
    s.pressure_tolerance = scene.real("coupling.pressure_tolerance");
    s.pressure_max_iterations = static_cast<int>(scene.integer("coupling.pressure_max_iterations"));
  }
  // On several ranks the grid is cut into x slabs, one per rank, or past them into pencils
  // (docs/numerics.md, "The fluid on several ranks"); one rank, or a grid too small for any cut,
  // keeps it whole.
  s.decompose = true;
  s.z_ranks = static_cast<int>(scene.integer("fluid.z_ranks"));
  return s;
}

std::unique_ptr<FluidSolver> fluid_solver_from_scene(const Scene& scene) {
  std::unique_ptr<FluidSolver> solver;
  try {
    solver = std::make_unique<FluidSolver>(fluid_settings_from_scene(scene));
  } catch (const InputError& e) {  // a cut that does not fit (fluid.z_ranks)
    throw InputError(fmt::format("{}: {}", scene.origin("fluid.z_ranks"), e.what()));
  }
  const double floor = scene.real("fluid.laminar_floor");
  if (floor >= scene.real("domain.ly"))
    throw InputError(fmt::format("{}: fluid.laminar_floor = {:g} m is not below domain.ly = {:g} m",
                                 scene.origin("fluid.laminar_floor"), floor,
                                 scene.real("domain.ly")));
  if (const auto file = scene.path("fluid.initial_field"))
    load_fluid_field(*file, *solver);
  else
    solver->set_laminar_perturbed(scene.real("fluid.perturbation"),
                                  static_cast<unsigned>(scene.integer("fluid.seed")), floor);
  return solver;
}

}  // namespace barchan
