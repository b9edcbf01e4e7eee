// FluidSolver (see fluid_solver.hpp).
#include "core/fluid/fluid_solver.hpp"

#include "base/dispatch.hpp"
#include "base/errors.hpp"
#include "core/io/archive.hpp"
#include "kernels/fluid/boundaries.hpp"
#include "kernels/fluid/diagnostics.hpp"
#include "kernels/fluid/fluid_fraction.hpp"
#include "kernels/fluid/implicit_diffusion.hpp"
#include "kernels/fluid/projection.hpp"
#include "kernels/fluid/weighted_laplacian.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace barchan {

using namespace kernels::fluid;

FluidSolver::FluidSolver(const FluidSettings& settings)
    : settings_(settings),
      grid_(settings.grid),
      slabs_(grid_.views(), settings.decompose, decomposed_poisson_unavailable(), settings.z_ranks),
      poisson_(make_poisson_solver(grid_, settings.fft_threads, &slabs_)),
      poisson_name_(poisson_->name()) {
  const GridViews& g = slabs_.local();
  velocity_ = make_velocity("fluid::velocity", g);
  previous_ = make_velocity("fluid::rhs_previous", g);
  delta_ = make_velocity("fluid::increment", g);
  if (settings.momentum_source) source_ = make_velocity("fluid::momentum_source", g);
  if (settings.implicit_source) {
    if (!settings.momentum_source)
      throw std::invalid_argument("an implicit source needs the momentum source");
    source_coefficient_ = make_field("fluid::source_coefficient", g);
    step_start_ = make_velocity("fluid::step_start", g);
  }
  phi_ = make_field("fluid::pressure", g);
  rhs_ = make_field("fluid::poisson_rhs", g);
  nu_sgs_ = make_field("fluid::nu_sgs", g);
  subgrid_length2_ = View1D<real>("fluid::subgrid_length2", g.ny + 2);
  if (settings.implicit_diffusion) scratch_ = make_field("fluid::thomas_scratch", g);
  if (settings.volume_averaged) {  // clear water (eps = 1) until set_solid_fraction
    fraction_ = make_field("fluid::fluid_fraction", g);
    previous_fraction_ = make_field("fluid::previous_fluid_fraction", g);
    fraction_rate_ = make_field("fluid::fluid_fraction_rate", g);
    face_fraction_ = make_velocity("fluid::face_fraction", g);
    Kokkos::deep_copy(fraction_, 1.0);
    for (const View3D<real>* f : {&face_fraction_.u, &face_fraction_.v, &face_fraction_.w})
      Kokkos::deep_copy(*f, 1.0);
    weighted_poisson_ = std::make_unique<WeightedPoissonSolver>(grid_, slabs_);
    solid_slab_ = make_field("fluid::solid_fraction_slab", g);
  }
  if (settings.grid.top_velocity != 0 && settings.grid.top != WallType::no_slip)
    throw std::invalid_argument("a top wall velocity needs a no-slip top");
}

void FluidSolver::project(double factor, double u_shift) {
  const GridViews& g = slabs_.local();
  if (settings_.volume_averaged) {
    // u_shift (the flow-rate forcing, a uniform G dt on u, i.e. eps G dt on eps u) does change
    // div(eps u) where eps varies: it goes in before the solve.
    {
      auto phase = timer_.scope("projection");
      if (u_shift != 0) {
        add_constant(velocity_.u, u_shift, g);
        slabs_.fill_velocity_ghosts(velocity_);
      }
      flux_divergence(velocity_, face_fraction_, fraction_rate_, g, 1 / factor, rhs_);
    }
    {
      auto phase = timer_.scope("poisson");
      WeightedPoissonResult r;
      try {  // phi starts from the last solve's pressure
        r = weighted_poisson_->solve(face_fraction_, rhs_, phi_, settings_.pressure_tolerance,
                                     settings_.pressure_max_iterations);
      } catch (const RunError& e) {
        throw RunError(
            fmt::format("{} at fluid step {} (t = {:g} s); raise "
                        "coupling.pressure_max_iterations or coupling.pressure_tolerance",
                        e.what(), steps_ + 1, time_));
      }
      ++pressure_solves_.solves;
      pressure_solves_.iterations += r.iterations;
      pressure_solves_.most_iterations = std::max(pressure_solves_.most_iterations, r.iterations);
      pressure_solves_.worst_residual =
          std::max(pressure_solves_.worst_residual, r.relative_residual);
    }
    auto phase = timer_.scope("projection");
    subtract_gradient(velocity_, phi_, g, factor, 0);
    slabs_.fill_velocity_ghosts(velocity_);
    return;
  }
  {
    auto phase = timer_.scope("projection");
    divergence(velocity_, g, 1 / factor, rhs_);
  }
  {
    auto phase = timer_.scope("poisson");
    poisson_->solve(rhs_, phi_);
  }
  auto phase = timer_.scope("projection");
  slabs_.fill_scalar_ghosts(phi_);
  subtract_gradient(velocity_, phi_, g, factor, u_shift);
  slabs_.fill_velocity_ghosts(velocity_);
}

HostVelocity FluidSolver::host_velocity() const {
  return {slabs_.gather(velocity_.u), slabs_.gather(velocity_.v), slabs_.gather(velocity_.w)};
}

void FluidSolver::set_velocity(const HostVelocity& host) {
  slabs_.extract(host.u, velocity_.u);
  slabs_.extract(host.v, velocity_.v);
  slabs_.extract(host.w, velocity_.w);
  slabs_.fill_velocity_ghosts(velocity_);
  project(1.0, 0.0);
  Kokkos::deep_copy(phi_, 0.0);  // the projection's phi is not a pressure
  update_subgrid_viscosity();
}

void FluidSolver::set_laminar_perturbed(double amplitude, unsigned seed, double floor) {
  const GridViews& g = slabs_.whole();  // every rank draws the whole field, then keeps its slab
  const auto& spec = grid_.spec();
  const bool closed = spec.top == WallType::no_slip && spec.bottom == WallType::no_slip;
  if (!(floor >= 0 && floor < spec.ly))
    throw std::invalid_argument("the laminar floor must lie in [0, ly)");
  const double ub = settings_.bulk_velocity, pi = std::acos(-1.0);
  const double ly = spec.ly - floor;  // the profile spans [floor, spec.ly]
  HostVelocity h = host_velocity();
  Kokkos::deep_copy(h.u, 0.0);
  Kokkos::deep_copy(h.v, 0.0);
  Kokkos::deep_copy(h.w, 0.0);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> noise(-1, 1);
  const auto& yc = grid_.y_centre();
  const auto& yf = grid_.y_face();
  // Laminar profile with bulk velocity ub: 3/2 ub (1 - s^2) across a closed channel, 3/2 ub
  // (2 e - e^2) under a free surface (e = y / ly); perturbations vanish at no-slip walls. Heights
  // count from the floor, below which the fluid is at rest.
  auto laminar = [&](double y_above) {
    const double y = y_above - floor;
    if (y <= 0) return 0.0;
    if (closed) {
      const double s = 2 * y / ly - 1;
      return 1.5 * ub * (1 - s * s);
    }
    const double e = y / ly;
    return 1.5 * ub * (2 * e - e * e);
  };
  auto envelope = [&](double y_above) {
    const double y = y_above - floor;
    if (y <= 0) return 0.0;
    return closed ? std::sin(pi * y / ly) : std::sin(0.5 * pi * y / ly);
  };
  // Streamwise rolls: v = A ub sin(pi y / ly)-like in y times cos(2 pi m z / lz) cos(2 pi x / lx),
  // four rolls across the span; the projection makes the whole field divergence free.
  const int rolls = 4;
  for (int i = 1; i <= g.nx; ++i)
    for (int j = 1; j <= g.ny; ++j)
      for (int k = 1; k <= g.nz; ++k) {
        const double x = (i - 0.5) * g.dx, z = (k - 0.5) * g.dz;
        const double xu = i * g.dx, zw = k * g.dz;
        h.u(i, j, k) = laminar(yc[j]) + amplitude * ub * envelope(yc[j]) *
                                            (std::cos(2 * pi * rolls * z / spec.lz) + noise(rng));
        if (j < g.ny)
          h.v(i, j, k) = amplitude * ub * envelope(yf[j]) *
                         (std::sin(2 * pi * rolls * z / spec.lz) * std::cos(2 * pi * xu / spec.lx) +
                          noise(rng));
        h.w(i, j, k) =
            amplitude * ub * envelope(yc[j]) *
            (std::cos(2 * pi * rolls * zw / spec.lz) * std::sin(2 * pi * x / spec.lx) + noise(rng));
      }
  set_velocity(h);
}

void FluidSolver::update_subgrid_viscosity() {
  if (settings_.subgrid.model == SubgridModel::none) return;
  auto phase = timer_.scope("subgrid");
  const GridViews& g = slabs_.local();
  SubgridParameters p = settings_.subgrid;
  p.nu = settings_.viscosity;
  if (p.model == SubgridModel::smagorinsky) p.u_tau = friction_velocity();
  kernels::fluid::subgrid_viscosity(velocity_, g, p, subgrid_length2_, nu_sgs_);
  slabs_.fill_viscosity_ghosts(nu_sgs_);
}

template <bool ImplicitY, bool Subgrid, bool Source, bool Weighted>
void FluidSolver::substep(const RK3Coefficients& rk, double dt) {
  const GridViews& g = slabs_.local();
  BodyForce body;
  if (settings_.forcing == FluidForcing::pressure_gradient)
    body.x = settings_.pressure_gradient / settings_.density;
  MomentumStage<ImplicitY, Subgrid, Source, Weighted> stage{
      g,    velocity_, nu_sgs_, source_,   previous_,     delta_, settings_.viscosity,
      body, rk,        dt,      fraction_, face_fraction_};
  {
    auto phase = timer_.scope("momentum");
    run_momentum_stage(stage);
  }
  if constexpr (ImplicitY) {
    auto phase = timer_.scope("implicit_diffusion");
    const WallMirror bottom = tangential_mirror(g.bottom, 0), top = tangential_mirror(g.top, 0);
    ImplicitDiffusion<Subgrid, Weighted> solve{
        g,           nu_sgs_,  delta_,    scratch_,      settings_.viscosity, rk.beta * dt,
        bottom.sign, top.sign, fraction_, face_fraction_};
    run_implicit_diffusion(solve);
  }
  double shift = 0;
  {
    auto phase = timer_.scope("momentum");
    // With implicit diffusion its solve already turned the increment of eps u into one of u.
    add_increment<Weighted && !ImplicitY>(velocity_, delta_, g, face_fraction_);
    if (settings_.implicit_source)
      apply_implicit_source<Weighted>(velocity_, step_start_, source_coefficient_, g,
                                      (rk.alpha + rk.beta) * dt, face_fraction_);
    slabs_.fill_velocity_ghosts(velocity_);
  }
  if (settings_.forcing == FluidForcing::flow_rate) {
    auto phase = timer_.scope("forcing");
    // Weighted: the uniform shift s of u raises the superficial bulk by s mean(eps) (the flow rate
    // is what a flume holds; it is the plain bulk when eps = 1).
    shift = (settings_.bulk_velocity - bulk_velocity()) / (Weighted ? mean_u_face_fraction_ : 1);
  }
  step_shift_ += shift;
  project((rk.alpha + rk.beta) * dt, shift);
}

void FluidSolver::step(double dt) {
  step_shift_ = 0;
  // The eddy viscosity is updated once per step and held over its three substeps, as OpenFOAM
  // corrects its turbulence model once per time step.
  update_subgrid_viscosity();
  if (settings_.implicit_source) {
    slabs_.fill_periodic_ghosts(source_coefficient_);
    Kokkos::deep_copy(step_start_.u, velocity_.u);
    Kokkos::deep_copy(step_start_.v, velocity_.v);
    Kokkos::deep_copy(step_start_.w, velocity_.w);
  }
  if (settings_.volume_averaged) {
    if (have_previous_fraction_)
      fraction_rate(fraction_, previous_fraction_, dt, slabs_.local(), fraction_rate_);
    Kokkos::deep_copy(previous_fraction_, fraction_);
    have_previous_fraction_ = true;
    mean_u_face_fraction_ = slabs_.mean(volume_mean(face_fraction_.u, slabs_.local()));
  }
  for (const RK3Coefficients& rk : rk3_substeps)
    dispatch(
        [&](auto implicit_y, auto subgrid, auto source, auto weighted) {
          substep<decltype(implicit_y)::value, decltype(subgrid)::value, decltype(source)::value,
                  decltype(weighted)::value>(rk, dt);
        },
        settings_.implicit_diffusion, settings_.subgrid.model != SubgridModel::none,
        settings_.momentum_source, settings_.volume_averaged);
  time_ += dt;
  ++steps_;
  mean_pressure_gradient_ = settings_.forcing == FluidForcing::pressure_gradient
                                ? settings_.pressure_gradient
                                : settings_.density * step_shift_ / dt;
  if (settings_.divergence_every > 0 && steps_ % settings_.divergence_every == 0) {
    last_divergence_ = dt * max_divergence_now();
    if (!(last_divergence_ <= settings_.divergence_limit))
      throw RunError(fmt::format(
          "fluid: after the projection of step {} (t = {:g} s) dt max|{}| = {:.3g} exceeds "
          "fluid.divergence_limit = {:.3g}",
          steps_, time_, settings_.volume_averaged ? "div(eps u) + d eps/dt" : "div u",
          last_divergence_, settings_.divergence_limit));
  }
}

void FluidSolver::serialize_field(Archive& a, const std::string& name, const View3D<real>& slab) {
  if (!slabs_.decomposed()) {
    View3D<real> field = slab;
    a.view(name, field, Archive::Extents::fixed);
    return;
  }
  if (a.saving()) {
    if (next_gathered_ >= gathered_.size())
      throw std::logic_error("FluidSolver: gather_for_checkpoint() must precede a decomposed save");
    a.view(name, gathered_[next_gathered_++]);
    return;
  }
  const GridViews& whole = slabs_.whole();
  FluidSlabs::HostField field("fluid::checkpoint_field", whole.nx + 2, whole.ny + 2, whole.nz + 2);
  a.view(name, field, Archive::Extents::fixed);
  slabs_.extract(field, slab);
}

// The fields in the order serialize() visits them: those of every form (`fractions` false), then
// those of the volume-averaged form.
template <class Each>
void FluidSolver::each_saved_field(bool fractions, Each&& each) {
  if (fractions) {
    if (settings_.volume_averaged) {
      each("fluid.previous_fraction", previous_fraction_);
      each("fluid.fraction_rate", fraction_rate_);
    }
    return;
  }
  auto velocity = [&](const std::string& name, const Velocity& v) {
    each(name + ".u", v.u);
    each(name + ".v", v.v);
    each(name + ".w", v.w);
  };
  velocity("fluid.velocity", velocity_);
  velocity("fluid.rhs_previous", previous_);
  if (settings_.momentum_source) velocity("fluid.source", source_);
  if (settings_.implicit_source) {
    velocity("fluid.step_start", step_start_);
    each("fluid.source_coefficient", source_coefficient_);
  }
  each("fluid.pressure", phi_);
  each("fluid.nu_sgs", nu_sgs_);
}

void FluidSolver::gather_for_checkpoint() {
  gathered_.clear();
  next_gathered_ = 0;
  if (!slabs_.decomposed()) return;
  for (const bool fractions : {false, true})
    each_saved_field(fractions, [&](const std::string&, const View3D<real>& f) {
      gathered_.push_back(slabs_.gather(f));  // every rank takes part; only the root saves
    });
}

void FluidSolver::serialize(Archive& a) {
  const auto field = [&](const std::string& name, const View3D<real>& f) {
    serialize_field(a, name, f);
  };
  each_saved_field(false, field);
  a.value("fluid.time", time_);
  a.value("fluid.steps", steps_);
  a.value("fluid.mean_pressure_gradient", mean_pressure_gradient_);
  a.value("fluid.last_divergence", last_divergence_);
  each_saved_field(true, field);
  if (settings_.volume_averaged) {
    a.value("fluid.have_previous_fraction", have_previous_fraction_);
    a.value("fluid.pressure_solves", pressure_solves_);
  }
  if (a.saving()) {  // the gathered copies are not kept between checkpoints
    gathered_.clear();
    next_gathered_ = 0;
  }
}

nlohmann::ordered_json FluidSolver::report() const {
  const auto& g = settings_.grid;
  const bool closed = g.top == kernels::fluid::WallType::no_slip;
  return {{"grid", {g.nx, g.ny, g.nz}},
          {"top", closed ? "no_slip" : "free_slip"},
          {"cells", grid_.cells()},
          {"steps", steps_},
          {"first_cell_y_plus", grid_.y_face()[1] * friction_velocity() / settings_.viscosity},
          {"bulk_velocity_m_s", bulk_velocity()},
          {"mean_pressure_gradient_pa_m", mean_pressure_gradient_},
          {"friction_velocity_now_m_s", friction_velocity()},
          {"re_bulk", bulk_velocity() * 2 * half_height() / settings_.viscosity},
          {"last_divergence", last_divergence_},
          {"poisson", poisson_name()},
          {"ranks", slabs_.ranks()},
          {"x_parts", slabs_.x_parts()},
          {"z_parts", slabs_.z_parts()},
          {"communication_seconds", slabs_.communication_seconds()},
          {"phase_seconds", timer_.seconds_json()}};
}

double FluidSolver::stable_dt(double dt_max) const {
  const GridViews& g = slabs_.local();
  const double rate = slabs_.max(advective_rate(velocity_, g));
  if (!std::isfinite(rate))
    throw RunError(
        fmt::format("fluid: the velocity is not finite at step {} (t = {:g} s)", steps_, time_));
  double dt = dt_max;
  if (rate > 0) dt = std::min(dt, settings_.cfl / rate);
  const double nu_max =
      settings_.viscosity +
      (settings_.subgrid.model == SubgridModel::none ? 0.0 : slabs_.max(max_interior(nu_sgs_, g)));
  double inverse_squares = g.inv_dx * g.inv_dx + g.inv_dz * g.inv_dz;
  if (!settings_.implicit_diffusion) {
    double largest = 0;
    for (int j = 1; j <= g.ny; ++j)
      largest = std::max(largest, 1 / (grid_.dy_cell()[j] * grid_.dy_cell()[j]));
    inverse_squares += largest;
  }
  return std::min(dt, settings_.diffusion_number / (nu_max * inverse_squares));
}

void FluidSolver::set_solid_fraction(const View3D<real>& solid) {
  if (!settings_.volume_averaged)
    throw std::logic_error("set_solid_fraction needs a FluidSolver built with volume_averaged");
  const GridViews& g = slabs_.local();
  View3D<real> slab = solid;
  if (slabs_.decomposed()) {
    slabs_.extract(solid, solid_slab_);
    slab = solid_slab_;
  }
  fluid_fraction_at_centres(slab, g, fraction_);
  slabs_.fill_scalar_ghosts(fraction_);
  face_fractions(fraction_, g, face_fraction_);
  for (const View3D<real>* f : {&face_fraction_.u, &face_fraction_.v, &face_fraction_.w})
    slabs_.fill_scalar_ghosts(*f);
  const double least = slabs_.min(smallest_interior(fraction_, g));
  if (!(least > 0))  // the momentum divides by eps
    throw RunError(fmt::format(
        "fluid: the grains' filtered solid fraction reaches {:.3g} in a cell before fluid step {} "
        "(t = {:g} s); the volume-averaged formulation needs fluid in every cell: widen "
        "coupling.filter_half_width",
        1 - least, steps_ + 1, time_));
}

double FluidSolver::bulk_velocity() const {
  const GridViews& g = slabs_.local();
  return slabs_.mean(settings_.volume_averaged
                         ? superficial_bulk_velocity(velocity_, face_fraction_, g)
                         : kernels::fluid::bulk_velocity(velocity_, g));
}
double FluidSolver::kinetic_energy() const {
  return slabs_.sum(kernels::fluid::kinetic_energy(velocity_, slabs_.local()));
}
double FluidSolver::cfl(double dt) const {
  return dt * slabs_.max(advective_rate(velocity_, slabs_.local()));
}
double FluidSolver::max_divergence_now() const {
  const GridViews& g = slabs_.local();
  return slabs_.max(settings_.volume_averaged
                        ? max_abs_continuity(velocity_, face_fraction_, fraction_rate_, g)
                        : max_abs_divergence(velocity_, g));
}

double FluidSolver::friction_velocity() const {
  return std::sqrt(settings_.viscosity *
                   std::abs(slabs_.mean(mean_wall_gradients(velocity_, slabs_.local()).bottom)));
}

}  // namespace barchan
