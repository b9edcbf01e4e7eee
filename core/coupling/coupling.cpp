// Coupling (see coupling.hpp).
#include "core/coupling/coupling.hpp"

#include "base/dispatch.hpp"
#include "base/errors.hpp"
#include "core/io/archive.hpp"
#include "core/system/parallel.hpp"
#include "kernels/coupling/sampling.hpp"
#include "kernels/fluid/momentum.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <type_traits>
#include <vector>

namespace barchan {

using kernels::Vec3;
using namespace kernels::coupling;
namespace fluid = kernels::fluid;

namespace {

// Calls each(OnGrain*) with a null pointer typed as the FluidForceOnGrain of the settings' drag
// law and switches (32 instances) and returns its result: the one place the switches pick it.
template <class Each>
auto with_fluid_force_type(const CouplingSettings& s, Each&& each) {
  return dispatch(
      [&](auto drag, auto with_voidage, auto virtual_mass, auto buoyancy, auto implicit) {
        using Drag = std::conditional_t<decltype(drag)::value == DragLaw::di_felice, DiFeliceDrag,
                                        SchillerNaumannDrag>;
        using OnGrain =
            FluidForceOnGrain<Drag, decltype(with_voidage)::value, decltype(virtual_mass)::value,
                              decltype(buoyancy)::value, decltype(implicit)::value>;
        return each(static_cast<OnGrain*>(nullptr));
      },
      one_of<DragLaw::di_felice, DragLaw::schiller_naumann>{s.drag}, s.voidage, s.virtual_mass,
      s.buoyancy, s.implicit_drag);
}

// The most control volumes a kernel of half width h covers on a uniform axis of spacing d.
int uniform_span(double h, double d) {
  return static_cast<int>(std::floor(2 * h / d)) + 2;
}

// ... and on the y axis with control-volume edges `edges`: the most volumes any window of width
// 2h overlaps.
int edges_span(double h, const std::vector<double>& edges) {
  int most = 0;
  for (std::size_t m = 0; m + 1 < edges.size(); ++m) {
    std::size_t last = m;
    while (last + 1 < edges.size() && edges[last] < edges[m] + 2 * h) ++last;
    most = std::max(most, static_cast<int>(last - m) + 1);
  }
  return most;
}

}  // namespace

FilterGrid make_filter_grid(const FluidGrid& grid, double half_width) {
  // The v faces' control-volume edges (projection.hpp): 0, y_centre(2), ..., y_centre(ny-1), ly.
  const fluid::GridViews& g = grid.views();
  const std::vector<double>& yc = grid.y_centre();
  FilterGrid f;
  f.g = g;
  f.half_width = half_width;
  f.v_edges = View1D<real>("coupling::v_edges", g.ny);
  auto edges = Kokkos::create_mirror_view(f.v_edges);
  edges(0) = 0;
  for (int m = 1; m <= g.ny - 2; ++m) edges(m) = yc[m + 1];
  edges(g.ny - 1) = g.ly;
  Kokkos::deep_copy(f.v_edges, edges);
  return f;
}

Coupling::Coupling(const CouplingSettings& settings, FluidSolver& fluid, DemEngine& dem)
    : settings_(settings), fluid_(fluid), dem_(dem) {
  if (settings.two_way && !fluid.settings().momentum_source)
    throw std::logic_error("Coupling needs a FluidSolver built with a momentum source");
  if (settings.two_way && settings.implicit_drag && !fluid.settings().implicit_source)
    throw std::logic_error("Coupling's implicit drag needs a FluidSolver with an implicit source");
  if (settings.two_way && settings.volume_averaged != fluid.settings().volume_averaged)
    throw std::logic_error("Coupling's formulation differs from its FluidSolver's");
  feeds_fraction_ = settings.two_way && settings.volume_averaged;
  const fluid::GridViews& g = fluid.grid().views();
  const DemSettings& ds = dem.settings();
  const double extent[3] = {g.lx, g.ly, g.lz};
  for (int a = 0; a < 3; ++a)
    if (std::abs(ds.box_lo[a]) > 1e-12 * extent[a] ||
        std::abs(ds.box_hi[a] - extent[a]) > 1e-12 * extent[a])
      throw InputError(
          fmt::format("coupling: the grains' box [{:g}, {:g}] differs from the "
                      "fluid's [0, {:g}] along {}",
                      ds.box_lo[a], ds.box_hi[a], extent[a], "xyz"[a]));
  if (g.ny < 3) throw InputError("coupling: fluid.ny must be at least 3");
  if (!(settings.filter_half_width > 0))
    throw InputError("coupling.filter_half_width must be positive");

  filter_ = make_filter_grid(fluid.grid(), settings.filter_half_width);
  const auto v_edges_host =
      Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), filter_.v_edges);
  const std::vector<double> v_edges(v_edges_host.data(), v_edges_host.data() + v_edges_host.size());

  // The filter must fit the grid: below the channel height, and within max_filter_span volumes.
  const HostGrains grains = dem.host_grains();
  const double d_max = 2 * *std::max_element(grains.radius.begin(), grains.radius.end());
  const double h = settings.filter_half_width * d_max;
  const int span = std::max({uniform_span(h, g.dx), uniform_span(h, g.dz),
                             edges_span(h, fluid.grid().y_face()), edges_span(h, v_edges)});
  if (h >= g.ly || span > max_filter_span)
    throw InputError(fmt::format(
        "coupling.filter_half_width = {:g} diameters (h = {:g} m for the largest grain) covers {} "
        "control volumes along an axis (at most {}) or exceeds the channel height {:g} m; use a "
        "smaller filter or a coarser grid",
        settings.filter_half_width, h, span, max_filter_span, g.ly));

  parameters_.density = fluid.settings().density;
  parameters_.viscosity = fluid.settings().viscosity;
  parameters_.added_mass = settings.added_mass_coefficient;
  parameters_.gravity = Vec3(ds.gravity[0], ds.gravity[1], ds.gravity[2]);
  settings_.implicit_drag = settings.implicit_drag && settings.two_way;
  const bool voidage = settings.voidage && settings.drag == DragLaw::di_felice;
  settings_.voidage = voidage;
  // The force kernel for this drag law and these switches (chosen once).
  force_kernel_ = with_fluid_force_type(settings_, [](auto* on_grain) -> ForceKernel {
    return add_fluid_forces<std::remove_pointer_t<decltype(on_grain)>>;
  });

  if (fluid.slabs().decomposed()) {
    if (settings.two_way) source_whole_ = fluid::make_velocity("coupling::source_whole", g);
    if (settings_.implicit_drag)
      coefficient_whole_ = fluid::make_field("coupling::source_coefficient_whole", g);
    velocity_whole_ = fluid::make_velocity("coupling::velocity_whole", g);
    pressure_whole_ = fluid::make_field("coupling::pressure_whole", g);
    if (fluid.settings().subgrid.model != fluid::SubgridModel::none)
      viscosity_whole_ = fluid::make_field("coupling::subgrid_viscosity_whole", g);
  } else {
    source_whole_ = fluid.source();
    coefficient_whole_ = fluid.source_coefficient();
    velocity_whole_ = fluid.velocity();
    pressure_whole_ = fluid.pressure();
    viscosity_whole_ = fluid.subgrid_viscosity();
  }
  if (voidage || feeds_fraction_) solid_ = fluid::make_field("coupling::solid_fraction", g);
  if (settings.viscous_force || settings.virtual_mass) {
    stress_ = fluid::make_velocity("coupling::stress_divergence", g);
    scratch_ = fluid::make_velocity("coupling::advection", g);
  }
  if (settings.virtual_mass) {
    acceleration_ = fluid::make_velocity("coupling::fluid_acceleration", g);
    previous_velocity_ = fluid::make_velocity("coupling::previous_velocity", g);
    dem.set_added_mass(settings.added_mass_coefficient, parameters_.density);
  }
  if (voidage || feeds_fraction_) {
    add_solid_fraction(dem.grains(), filter_, solid_);  // before the first fluid step
    sum_over_ranks(solid_);
  }
  if (feeds_fraction_) fluid.set_solid_fraction(solid_);
  gather_fluid(FluidSlabs::Region());  // all of it: the grains' first sample
  sample_grains(dem.grains());
}

View3D<real> Coupling::current_solid_fraction() const {
  const View3D<real> solid = fluid::make_field("coupling::current_solid_fraction", filter_.g);
  add_solid_fraction(dem_.grains(), filter_, solid);
  sum_over_ranks(solid);
  return solid;
}

void Coupling::sum_over_ranks(const View3D<real>& field) const {
  if (!dem_.decomposed()) return;
  // A field projected afresh from the grains as they are: zero above the rows they reach.
  const FluidSlabs& slabs = fluid_.slabs();
  slabs.sum_over_ranks(field,
                       slabs.decomposed() ? projected_region(grain_reach()) : FluidSlabs::Region());
}

void Coupling::GrainReach::merge(const GrainReach& other) {
  top = std::max(top, other.top);
  radius = std::max(radius, other.radius);
  x_lo = std::min(x_lo, other.x_lo);
  x_hi = std::max(x_hi, other.x_hi);
}

Coupling::GrainReach Coupling::grain_reach() const {
  const kernels::dem::GrainViews& grains = dem_.grains();
  const GrainSpan span = grain_x_span(grains);
  return reduced({highest_grain_top(grains), largest_radius(grains), span.lo, span.hi});
}

Coupling::GrainReach Coupling::reduced(GrainReach r) const {
  if (dem_.decomposed()) {
    r.top = parallel::max(r.top);
    r.radius = parallel::max(r.radius);
    r.x_lo = -parallel::max(-r.x_lo);
    r.x_hi = parallel::max(r.x_hi);
  }
  return r;
}

FluidSlabs::Region Coupling::region_near(const GrainReach& reach, double above,
                                         double aside) const {
  const fluid::GridViews& g = fluid_.grid().views();
  const std::vector<double>& y_face = fluid_.grid().y_face();
  FluidSlabs::Region region;
  int j = 1;  // the first cell wholly above the reach, and the v face under it
  while (j <= g.ny && y_face[j - 1] <= reach.top + above) ++j;
  region.rows = std::min(g.ny + 2, j + 3);  // the stencils' rows above
  const double lo = reach.x_lo - aside, hi = reach.x_hi + aside;
  if (lo > 0 && hi < g.lx) {  // else every plane (the reach wraps, or no grain is left)
    region.first = std::max(1, static_cast<int>(std::floor(lo / g.dx)));  // a plane to spare
    region.last = std::min(g.nx, static_cast<int>(std::floor(hi / g.dx)) + 2);
  }
  return region;
}

FluidSlabs::Region Coupling::projected_region(const GrainReach& reach) const {
  const double h = settings_.filter_half_width * 2 * reach.radius;
  return region_near(reach, h, h);
}

FluidSlabs::Region Coupling::sampled_region(const GrainReach& reach) const {
  const double around = 10 * 2 * reach.radius;
  FluidSlabs::Region region = region_near(reach, around, around);
  region.rows = std::min(fluid_.grid().views().ny + 2, region.rows + 2);  // the stress's rows + 2
  return region;
}

void Coupling::give_sums_to_fluid() {
  const FluidSlabs& slabs = fluid_.slabs();
  const bool over_ranks = dem_.decomposed();
  // On slabs only the part the flushed grains reached; a whole grid replicated over the ranks
  // holds sums a checkpoint kept on rank 0 wherever they are, and sums all of it.
  const FluidSlabs::Region region =
      slabs.decomposed() ? projected_region(reduced(flushed_)) : FluidSlabs::Region();
  const fluid::Velocity& source = fluid_.source();
  slabs.add_into_slab(source_whole_.u, source.u, over_ranks, region);
  slabs.add_into_slab(source_whole_.v, source.v, over_ranks, region);
  slabs.add_into_slab(source_whole_.w, source.w, over_ranks, region);
  if (settings_.implicit_drag)
    slabs.add_into_slab(coefficient_whole_, fluid_.source_coefficient(), over_ranks, region);
  if (!slabs.decomposed()) return;  // the fields are the fluid's own
  zero_fields(source_whole_);
  if (settings_.implicit_drag) Kokkos::deep_copy(coefficient_whole_, 0.0);
}

void Coupling::gather_fluid(const FluidSlabs::Region& region) {
  const FluidSlabs& slabs = fluid_.slabs();
  if (!slabs.decomposed()) return;
  const fluid::Velocity& v = fluid_.velocity();
  slabs.gather(v.u, velocity_whole_.u, region);
  slabs.gather(v.v, velocity_whole_.v, region);
  slabs.gather(v.w, velocity_whole_.w, region);
  slabs.gather(fluid_.pressure(), pressure_whole_, region);
  if (viscosity_whole_.extent(0) > 0)
    slabs.gather(fluid_.subgrid_viscosity(), viscosity_whole_, region);
}

void Coupling::flush(const kernels::dem::GrainViews& grains, bool with_solid) {
  if (!settings_.two_way) return;  // (a rank of a decomposed DEM may hold no grains: it adds 0)
  if (state_.unexchanged.extent(0) > 0) {
    const Vec3 removed = remove_unexchanged(state_, substeps_in_exchanged_, grains.count);
    pending_unexchanged_[0] += removed.x;
    pending_unexchanged_[1] += removed.y;
    pending_unexchanged_[2] += removed.z;
  }
  substeps_in_exchanged_ = 0;
  if (fluid_.slabs().decomposed()) {  // the part these grains' sums reach (give_sums_to_fluid)
    const GrainSpan span = grain_x_span(grains);
    flushed_.merge({highest_grain_top(grains), largest_radius(grains), span.lo, span.hi});
  }
  const Vec3 sum = grain_sum(state_.exchanged, grains.count);
  pending_grain_force_[0] += sum.x;
  pending_grain_force_[1] += sum.y;
  pending_grain_force_[2] += sum.z;
  if (with_solid) Kokkos::deep_copy(solid_, 0.0);
  const View3D<real> solid = with_solid ? solid_ : View3D<real>();
  if (settings_.implicit_drag) {
    add_face_forces(grains, state_.exchanged, 1, filter_, source_whole_, scatters_,
                    state_.drag_coefficient_sum, 1, coefficient_whole_, solid);
    Kokkos::deep_copy(state_.drag_coefficient_sum, 0.0);
  } else {
    add_face_forces(grains, state_.exchanged, 1, filter_, source_whole_, scatters_, {}, 0, {},
                    solid);
  }
  Kokkos::deep_copy(state_.exchanged, 0.0);
  solid_current_ = with_solid;
}

void Coupling::feed_fluid() {
  if (!settings_.two_way) {  // one-way: the fluid gets nothing
    substeps_ = 0;
    return;
  }
  if (substeps_ == 0) return;  // nothing exchanged yet (the first step)
  const fluid::Velocity& source = fluid_.source();
  {
    auto phase = timer_.scope("projection");
    // The grains do not move during the fluid step: their volume fraction for the next sample is
    // projected in the same pass.
    const bool with_solid = settings_.voidage || feeds_fraction_;
    flush(dem_.grains(), with_solid);
    give_sums_to_fluid();
    flushed_ = GrainReach();  // the sums start afresh
    if (with_solid) sum_over_ranks(solid_);
    if (feeds_fraction_) fluid_.set_solid_fraction(solid_);
    // The summed force densities of every substep -> the mean momentum source per unit mass.
    scale_fields(source, -1 / (parameters_.density * substeps_));
    if (settings_.implicit_drag)  // summed beta -> the mean B = beta / (rho_f V) per cell
      scale_field(fluid_.source_coefficient(), 1 / (parameters_.density * substeps_));
  }
  auto phase = timer_.scope("balance");
  const FluidSlabs& slabs = fluid_.slabs();
  const Vec3 fluid = face_integral(source, slabs.local()) * parameters_.density;
  fluid_force_ = {slabs.sum(fluid.x), slabs.sum(fluid.y), slabs.sum(fluid.z)};
  if (dem_.decomposed()) {  // each rank summed its own grains' forces
    std::vector<double> pending{pending_grain_force_[0], pending_grain_force_[1],
                                pending_grain_force_[2], pending_unexchanged_[0],
                                pending_unexchanged_[1], pending_unexchanged_[2]};
    parallel::sum_in_place(pending);
    for (int a = 0; a < 3; ++a) {
      pending_grain_force_[a] = pending[a];
      pending_unexchanged_[a] = pending[3 + a];
    }
  }
  double imbalance = 0, magnitude = 0;
  for (int a = 0; a < 3; ++a) {
    unexchanged_force_[a] = pending_unexchanged_[a] / substeps_;
    grain_force_[a] = pending_grain_force_[a] / substeps_;
    imbalance += std::pow(grain_force_[a] + fluid_force_[a], 2);
    magnitude += std::pow(grain_force_[a], 2);
  }
  if (magnitude > 0) worst_balance_ = std::max(worst_balance_, std::sqrt(imbalance / magnitude));
  pending_grain_force_ = pending_unexchanged_ = {0, 0, 0};
  substeps_ = 0;
}

void Coupling::compute_stress_and_acceleration(double dt_fluid) {
  // Only the rows the grains can sample before the next fluid step: up to ten largest diameters
  // above the highest grain (grains rise far less than that in one fluid step), plus the
  // interpolation stencil. A bed in a deep channel pays for its own layer, not for the channel.
  const kernels::dem::GrainViews& grains = dem_.grains();
  double top = highest_grain_top(grains), radius = largest_radius(grains);
  if (dem_.decomposed()) {  // every rank computes the same rows of the replicated fluid
    top = parallel::max(top);
    radius = parallel::max(radius);
  }
  const double reach = top + 10 * 2 * radius;
  const std::vector<double>& yc = fluid_.grid().y_centre();
  fluid::GridViews g = fluid_.grid().views();
  int rows = 1;
  while (rows < g.ny && yc[rows] <= reach) ++rows;
  g.ny = std::min(fluid_.grid().views().ny, rows + 2);
  const fluid::Velocity& vel = velocity_whole_;
  const fluid::RK3Coefficients plain{1, 0, 0, 0};  // the stage then writes H(u) itself
  // The momentum stage's own discretisation, so that the grains see the fluid's terms: once
  // without viscosity (H = -advection), once with it (H = -advection + div(2 nu_eff S)). Passing
  // one View as both `previous` and `delta` leaves H in it. (With g.ny lowered the stage masks v
  // on face g.ny, above every grain's stencil.)
  fluid::MomentumStage<false, false, false> advection{
      g, vel, View3D<real>(), fluid::Velocity(), scratch_, scratch_, 0, {}, plain, 1, {}, {}};
  fluid::run_momentum_stage(advection);
  dispatch(
      [&](auto subgrid) {  // nu_sgs is read only with a subgrid model
        fluid::MomentumStage<false, decltype(subgrid)::value, false> full{
            g,
            vel,
            viscosity_whole_,
            fluid::Velocity(),
            stress_,
            stress_,
            fluid_.settings().viscosity,
            fluid::BodyForce(),
            plain,
            1,
            View3D<real>(),
            fluid::Velocity()};
        fluid::run_momentum_stage(full);
      },
      fluid_.settings().subgrid.model != fluid::SubgridModel::none);
  // Du/Dt = du/dt + (u . grad) u, du/dt over the fluid step just taken (0 at the first sample).
  const bool virtual_mass = settings_.virtual_mass;
  const real inv_dt = have_previous_velocity_ && dt_fluid > 0 ? 1 / dt_fluid : 0;
  finish_stress_and_acceleration(g, vel, scratch_, stress_, acceleration_, previous_velocity_,
                                 inv_dt, virtual_mass);
  if (virtual_mass) {  // every row, so that rows the grains reach later have the right du/dt
    Kokkos::deep_copy(previous_velocity_.u, vel.u);
    Kokkos::deep_copy(previous_velocity_.v, vel.v);
    Kokkos::deep_copy(previous_velocity_.w, vel.w);
  }
  have_previous_velocity_ = virtual_mass;
}

void Coupling::sample_fluid(double dt_fluid) {
  {
    auto phase = timer_.scope("projection");
    if (settings_.two_way) zero_fields(fluid_.source());  // consumed by the fluid step just taken
    if (settings_.implicit_drag) {
      // What the implicit part added: -rho_f B (u^{n+1} - u^n) over the faces.
      const FluidSlabs& slabs = fluid_.slabs();
      Vec3 f = implicit_source_integral(fluid_.source_coefficient(), fluid_.velocity(),
                                        fluid_.step_start_velocity(), slabs.local()) *
               (-parameters_.density);
      f = Vec3(slabs.sum(f.x), slabs.sum(f.y), slabs.sum(f.z));
      implicit_force_ = {f.x, f.y, f.z};
      const double grain = std::hypot(grain_force_[0], grain_force_[1], grain_force_[2]);
      if (grain > 0)
        worst_implicit_ratio_ = std::max(worst_implicit_ratio_, std::hypot(f.x, f.y, f.z) / grain);
      Kokkos::deep_copy(fluid_.source_coefficient(), 0.0);
    }
    if (settings_.voidage &&
        !solid_current_) {  // not projected by feed_fluid (first step, one-way)
      Kokkos::deep_copy(solid_, 0.0);
      add_solid_fraction(dem_.grains(), filter_, solid_, scatters_.solid);
      sum_over_ranks(solid_);
    }
    solid_current_ = false;
  }
  auto phase = timer_.scope("interpolation");
  gather_fluid(fluid_.slabs().decomposed() ? sampled_region(grain_reach()) : FluidSlabs::Region());
  if (settings_.viscous_force || settings_.virtual_mass) compute_stress_and_acceleration(dt_fluid);
  sample_grains(dem_.grains());
}

void Coupling::sample_grains(const kernels::dem::GrainViews& grains) {
  if (static_cast<int>(state_.u_fluid.extent(0)) != grains.count)
    allocate_grain_state(grains.count);
  FrozenFluid frozen{filter_.g,
                     velocity_whole_,
                     stress_,
                     acceleration_,
                     pressure_whole_,
                     solid_,
                     fluid_.mean_pressure_gradient() / parameters_.density};
  ForceSwitches on{settings_.drag == DragLaw::di_felice, settings_.voidage,
                   settings_.pressure_force, settings_.viscous_force, settings_.virtual_mass};
  sample_frozen_fluid(grains, frozen, on, parameters_, state_);
  substeps_in_exchanged_ = 0;
  DragTimeScales t = drag_time_scales(grains, state_, on, parameters_, feeds_fraction_);
  if (dem_.decomposed()) {  // the fluid step they set is the same on every rank
    const double none = std::numeric_limits<double>::infinity();  // 0 stands for none
    const double shortest = parallel::min(t.shortest_response > 0 ? t.shortest_response : none);
    t.shortest_response = shortest < none ? shortest : 0;
    t.largest_fluid_rate = parallel::max(t.largest_fluid_rate);
    t.largest_added_mass_ratio = parallel::max(t.largest_added_mass_ratio);
    t.largest_fluid_speed = parallel::max(t.largest_fluid_speed);
    t.smallest_voidage = parallel::min(t.smallest_voidage);
  }
  if (t.shortest_response > 0 &&
      (shortest_drag_time_ == 0 || t.shortest_response < shortest_drag_time_))
    shortest_drag_time_ = t.shortest_response;
  fluid_drag_rate_ = t.largest_fluid_rate;
  added_mass_ratio_ = t.largest_added_mass_ratio;
  if (settings_.two_way && !settings_.implicit_drag && added_mass_ratio_ >= 1)
    throw RunError(fmt::format(
        "coupling: after fluid step {} (t = {:g} s) the virtual mass's share C_vm phi / eps "
        "reaches {:.3g} at a grain (eps = {:.3g}); the explicit exchange is then unstable at any "
        "fluid step: use the paper formulation or a smaller coupling.added_mass_coefficient",
        fluid_.steps(), fluid_.time(), added_mass_ratio_, t.smallest_voidage));
  largest_fluid_speed_ = t.largest_fluid_speed;
  smallest_voidage_ = std::min(smallest_voidage_, static_cast<double>(t.smallest_voidage));
}

double Coupling::stable_dt() const {
  return settings_.two_way && !settings_.implicit_drag && fluid_drag_rate_ > 0
             ? settings_.drag_number * (1 - added_mass_ratio_) / fluid_drag_rate_
             : std::numeric_limits<double>::infinity();
}

nlohmann::ordered_json Coupling::report() const {
  const CouplingSettings& cs = settings_;
  const PhaseTimer& ct = timer_;
  // The DEM's phases include the coupling's force kernel and its layout-change work.
  const double inside_dem = ct.seconds("forces") + ct.seconds("layout_change");
  const double coupling_s = ct.total_seconds(), dem_s = dem_.timer().total_seconds() - inside_dem;
  const double fluid_s = fluid_.timer().total_seconds();
  const double step_s = coupling_s + dem_s + fluid_s;
  nlohmann::ordered_json r = {
      {"formulation", cs.volume_averaged ? "volume_averaged" : "paper"},
      {"drag", cs.drag == DragLaw::di_felice ? "di_felice" : "schiller_naumann"},
      {"voidage", cs.voidage},
      {"pressure_force", cs.pressure_force},
      {"viscous_force", cs.viscous_force},
      {"virtual_mass", cs.virtual_mass},
      {"buoyancy", cs.buoyancy},
      {"filter_half_width_diameters", cs.filter_half_width},
      {"two_way", cs.two_way},
      {"dem_substeps_per_fluid_step",  // the mean: the adaptive fluid step varies
       fluid_.steps() > 0 ? static_cast<double>(dem_.steps()) / fluid_.steps() : 0.0},
      {"fluid_force_on_grains_n", grain_force()},
      {"worst_momentum_balance_error", worst_balance_error()},
      {"smallest_voidage", smallest_voidage()},
      {"implicit_drag", cs.implicit_drag},
      {"implicit_drag_force_n", implicit_drag_force()},
      {"worst_implicit_drag_ratio", worst_implicit_drag_ratio()},
      {"shortest_drag_time_s", shortest_drag_time()},
      {"drag_number", cs.drag_number},
      {"fluid_drag_rate_per_s", fluid_drag_rate()},
      {"added_mass_ratio", added_mass_ratio()},
      {"fluid_dt_limit_of_drag_exchange_s",
       std::isfinite(stable_dt()) ? nlohmann::ordered_json(stable_dt()) : nullptr},
      {"dem_dt_over_shortest_drag_time",
       shortest_drag_time() > 0 ? dem_.settings().dt / shortest_drag_time() : 0.0},
      {"phase_seconds", ct.seconds_json()},
      {"cost_split_s",
       {{"dem", dem_s},
        {"fluid", fluid_s},
        {"projection", ct.seconds("projection") + ct.seconds("layout_change")},
        {"interpolation", ct.seconds("interpolation")},
        {"forces", ct.seconds("forces")},
        {"balance_check", ct.seconds("balance")}}},
      {"coupling_fraction_of_step", step_s > 0 ? coupling_s / step_s : 0.0},
      // Applied by the DEM's integration kernel: their cost is then in "dem", and "forces" is 0.
      {"fluid_forces_in_dem_integration", forces_fused_}};
  if (fluid_.settings().volume_averaged) {
    // The grains' pressure and viscous forces, which the volume-averaged fluid carries itself,
    // and its variable-coefficient pressure solves (three per fluid step).
    const PressureSolveStatistics& p = fluid_.pressure_solves();
    r["unexchanged_force_on_grains_n"] = grain_unexchanged_force();
    r["pressure_solve"] = {
        {"solves", p.solves},
        {"mean_iterations", p.solves > 0 ? static_cast<double>(p.iterations) / p.solves : 0.0},
        {"most_iterations", p.most_iterations},
        {"worst_relative_residual", p.worst_residual},
        {"tolerance", fluid_.settings().pressure_tolerance}};
  }
  return r;
}

void Coupling::serialize(Archive& a) {
  // The per-grain state by grain id: this rank's rows, or, decomposed, every rank's as
  // gather_for_checkpoint() collected them (the DEM's file holds every grain too).
  const bool gathered = a.saving() && dem_.decomposed();
  if (gathered && gathered_.width == 0)
    throw std::logic_error("Coupling: gather_for_checkpoint() must precede a decomposed save");
  GrainStateRows rows =
      a.saving() && !gathered ? grain_state_rows(dem_.grains()) : GrainStateRows();
  GrainStateRows& saved = gathered ? gathered_ : rows;
  const int width = grain_state_width();
  a.value("coupling.grain_state_width", saved.width);
  a.values("coupling.grain_ids", saved.ids);
  a.values("coupling.grain_state", saved.values);
  if (a.loading()) {
    if (saved.width != width || saved.values.size() != saved.ids.size() * width)
      throw InputError(fmt::format(
          "checkpoint '{}' holds {} coupling values per grain, this scene's coupling keeps {} "
          "(its forces and formulation differ from the run that wrote it)",
          a.path(), saved.width, width));
    // The DEM was restored first: its rows (on this rank) name the grains to take.
    try {
      restore_grain_state(dem_.grains(), saved);
    } catch (const std::logic_error&) {
      throw InputError(
          fmt::format("checkpoint '{}': its coupling state lacks grains its DEM "
                      "state holds",
                      a.path()));
    }
  }
  gathered_ = {};
  if (a.loading() && dem_.decomposed()) hold_partial_sums_on_root(false);
  a.velocity("coupling.stress", stress_);
  a.velocity("coupling.acceleration", acceleration_);
  a.velocity("coupling.advection", scratch_);
  a.velocity("coupling.previous_velocity", previous_velocity_);
  a.view("coupling.solid_fraction", solid_, Archive::Extents::fixed);
  a.value("coupling.have_previous_velocity", have_previous_velocity_);
  a.value("coupling.solid_current", solid_current_);
  a.value("coupling.substeps", substeps_);
  a.value("coupling.pending_grain_force", pending_grain_force_);
  a.value("coupling.grain_force", grain_force_);
  a.value("coupling.fluid_force", fluid_force_);
  a.value("coupling.worst_balance", worst_balance_);
  a.value("coupling.implicit_force", implicit_force_);
  a.value("coupling.worst_implicit_ratio", worst_implicit_ratio_);
  a.value("coupling.shortest_drag_time", shortest_drag_time_);
  a.value("coupling.fluid_drag_rate", fluid_drag_rate_);
  a.value("coupling.added_mass_ratio", added_mass_ratio_);
  a.value("coupling.largest_fluid_speed", largest_fluid_speed_);
  a.value("coupling.smallest_voidage", smallest_voidage_);
  a.value("coupling.substeps_in_exchanged", substeps_in_exchanged_);
  a.value("coupling.pending_unexchanged", pending_unexchanged_);
  a.value("coupling.unexchanged_force", unexchanged_force_);
}

void Coupling::add_forces(const DemForceState& dem) {
  ++substeps_;
  ++substeps_in_exchanged_;
  forces_fused_ = dem.applied_by_integration;
  if (forces_fused_) return;  // the integration kernel adds them (fused_integrator)
  auto phase = timer_.scope("forces");
  force_kernel_(dem.grains, state_, parameters_);
}

std::unique_ptr<GrainIntegrator> Coupling::fused_integrator(const Vec3& gravity, bool sleep) const {
  return with_fluid_force_type(settings_, [&](auto* on_grain) -> std::unique_ptr<GrainIntegrator> {
    using OnGrain = std::remove_pointer_t<decltype(on_grain)>;
    // Made afresh at every integration: the grains' and the samples' Views move with reorders.
    return make_integrator_with_finish_force(
        gravity, sleep, [this]() { return OnGrain(dem_.grains(), state_, parameters_); });
  });
}

void Coupling::before_layout_change(const kernels::dem::GrainViews& grains, LayoutChange change) {
  // The departing grains' reaction so far reaches the fluid (the others' with it: a flush at the
  // same moment on every rank count). The DEM then moves the per-grain state (grain_columns).
  if (change != LayoutChange::removal) return;
  auto phase = timer_.scope("layout_change");
  flush(grains, false);
}

GrainColumns Coupling::grain_columns() {
  GrainColumns columns;
  for_each_grain_state([&](const char*, auto& view, bool kept) {
    if (!kept) return;
    if constexpr (std::decay_t<decltype(view)>::rank == 1)
      columns.scalars.push_back(&view);
    else
      columns.vectors.push_back(&view);
  });
  return columns;
}

template <class Each>
void Coupling::for_each_grain_state(Each&& each) {
  const bool voidage = settings_.voidage;
  each("coupling::u_fluid", state_.u_fluid, true);
  each("coupling::fixed_force", state_.fixed, true);
  each("coupling::exchanged_force", state_.exchanged, true);
  each("coupling::drag_coefficient_sum", state_.drag_coefficient_sum, settings_.implicit_drag);
  each("coupling::unexchanged_force", state_.unexchanged,
       feeds_fraction_ && (settings_.pressure_force || settings_.viscous_force));
  each("coupling::voidage", state_.voidage, voidage);
  each("coupling::drag_root", state_.drag_root, voidage);
  each("coupling::drag_scale", state_.drag_scale, voidage);
}

void Coupling::allocate_grain_state(int n) {
  for_each_grain_state([n](const char* label, auto& view, bool kept) {
    if (kept) view = std::decay_t<decltype(view)>(std::string(label), n);
  });
}

int Coupling::grain_state_width() {
  int width = 0;
  for_each_grain_state([&](const char*, const auto& view, bool kept) {
    if (kept) width += std::decay_t<decltype(view)>::rank == 1 ? 1 : 3;
  });
  return width;
}

Coupling::GrainStateRows Coupling::grain_state_rows(const kernels::dem::GrainViews& grains) {
  const int n = grains.count;
  GrainStateRows rows;
  rows.width = grain_state_width();
  if (n == 0) return rows;
  const auto id = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), grains.id);
  rows.ids.assign(id.data(), id.data() + n);
  rows.values.resize(static_cast<std::size_t>(n) * rows.width);
  int offset = 0;
  for_each_grain_state([&](const char*, const auto& view, bool kept) {
    if (!kept) return;
    const auto h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), view);
    for (int i = 0; i < n; ++i) {
      double* row = &rows.values[static_cast<std::size_t>(i) * rows.width + offset];
      if constexpr (std::decay_t<decltype(view)>::rank == 1)
        row[0] = h(i);
      else
        for (int k = 0; k < 3; ++k) row[k] = h(i, k);
    }
    offset += std::decay_t<decltype(view)>::rank == 1 ? 1 : 3;
  });
  return rows;
}

void Coupling::restore_grain_state(const kernels::dem::GrainViews& grains,
                                   const GrainStateRows& rows) {
  const int n = grains.count;
  const auto id = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), grains.id);
  std::int64_t largest = -1;
  for (const std::int64_t i : rows.ids) largest = std::max(largest, i);
  std::vector<int> row_of_id(static_cast<std::size_t>(largest + 1), -1);
  for (std::size_t r = 0; r < rows.ids.size(); ++r) row_of_id[rows.ids[r]] = static_cast<int>(r);
  std::vector<int> source(n);
  for (int i = 0; i < n; ++i) {
    source[i] = id(i) >= 0 && id(i) <= largest ? row_of_id[id(i)] : -1;
    if (source[i] < 0)
      throw std::logic_error(fmt::format("Coupling: no state for grain {}", id(i)));
  }
  if (static_cast<int>(state_.u_fluid.extent(0)) != n) allocate_grain_state(n);
  int offset = 0;
  for_each_grain_state([&](const char*, auto& view, bool kept) {
    if (!kept) return;
    const auto h = Kokkos::create_mirror_view(view);
    for (int i = 0; i < n; ++i) {
      const double* row = &rows.values[static_cast<std::size_t>(source[i]) * rows.width + offset];
      if constexpr (std::decay_t<decltype(view)>::rank == 1)
        h(i) = row[0];
      else
        for (int k = 0; k < 3; ++k) h(i, k) = row[k];
    }
    Kokkos::deep_copy(view, h);
    offset += std::decay_t<decltype(view)>::rank == 1 ? 1 : 3;
  });
}

Coupling::GrainStateRows Coupling::all_ranks_rows(const GrainStateRows& mine) const {
  // A record: the id, then the values.
  std::vector<char> bytes(mine.ids.size() * (sizeof(std::int64_t) + mine.width * sizeof(double)));
  char* p = bytes.data();
  for (std::size_t r = 0; r < mine.ids.size(); ++r) {
    std::memcpy(p, &mine.ids[r], sizeof(std::int64_t));
    p += sizeof(std::int64_t);
    std::memcpy(p, &mine.values[r * mine.width], mine.width * sizeof(double));
    p += mine.width * sizeof(double);
  }
  GrainStateRows all;
  all.width = mine.width;
  for (const std::vector<char>& part : parallel::all_gather(bytes))
    for (const char* q = part.data(); q < part.data() + part.size();) {
      std::int64_t id = 0;
      std::memcpy(&id, q, sizeof(id));
      q += sizeof(id);
      all.ids.push_back(id);
      const std::size_t at = all.values.size();
      all.values.resize(at + mine.width);
      std::memcpy(&all.values[at], q, mine.width * sizeof(double));
      q += mine.width * sizeof(double);
    }
  return all;
}

void Coupling::gather_for_checkpoint() {
  if (settings_.two_way && fluid_.slabs().decomposed()) give_sums_to_fluid();
  if (!dem_.decomposed()) return;
  // The state of one rank holding every grain, in id order.
  GrainStateRows all = all_ranks_rows(grain_state_rows(dem_.grains()));
  std::vector<std::size_t> order(all.ids.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&all](auto a, auto b) { return all.ids[a] < all.ids[b]; });
  gathered_.width = all.width;
  gathered_.ids.clear();
  gathered_.values.clear();
  for (const std::size_t r : order) {
    gathered_.ids.push_back(all.ids[r]);
    const auto row = all.values.begin() + r * all.width;
    gathered_.values.insert(gathered_.values.end(), row, row + all.width);
  }
  hold_partial_sums_on_root(true);
}

void Coupling::hold_partial_sums_on_root(bool sum_first) {
  if (!settings_.two_way) return;
  const bool whole_fluid = !fluid_.slabs().decomposed();  // else each slab holds its own part
  if (sum_first && whole_fluid) give_sums_to_fluid();
  std::vector<double> pending{pending_grain_force_[0], pending_grain_force_[1],
                              pending_grain_force_[2], pending_unexchanged_[0],
                              pending_unexchanged_[1], pending_unexchanged_[2]};
  if (sum_first) parallel::sum_in_place(pending);
  if (!parallel::is_root()) {
    if (whole_fluid) zero_fields(fluid_.source());
    if (whole_fluid && settings_.implicit_drag) Kokkos::deep_copy(fluid_.source_coefficient(), 0.0);
    pending.assign(pending.size(), 0.0);
  }
  for (int a = 0; a < 3; ++a) {
    pending_grain_force_[a] = pending[a];
    pending_unexchanged_[a] = pending[3 + a];
  }
}

}  // namespace barchan
