// The DEM step and its bookkeeping (see dem_engine.hpp).
#include "core/dem/dem_engine.hpp"

#include "base/errors.hpp"
#include "core/io/archive.hpp"
#include "core/system/parallel.hpp"
#include "kernels/dem/gather.hpp"
#include "kernels/dem/integrate.hpp"
#include "kernels/dem/open_boundaries.hpp"
#include "kernels/dem/status.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace barchan {

using namespace kernels::dem;
using kernels::Vec3;

namespace {

const char* axis_name(int a) {
  return a == 0 ? "x" : (a == 1 ? "y" : "z");
}

WallPlane plane(int axis, double position, double direction) {
  WallPlane p{{0, 0, 0}, {0, 0, 0}};
  p.point[axis] = position;
  p.normal[axis] = direction;
  return p;
}

// Half lists where memory is the host's (CPU backends: half the contact work, and the atomics are
// cheap or absent), full lists on devices (no atomic contention on the forces).
bool full_list_for(NeighbourListKind kind) {
  if (kind != NeighbourListKind::automatic) return kind == NeighbourListKind::full;
  return !Kokkos::SpaceAccessibility<Kokkos::HostSpace, MemSpace>::accessible;
}

}  // namespace

DemEngine::DemEngine(const DemSettings& settings, const HostGrains& grains) : settings_(settings) {
  if (grains.size() == 0) throw InputError("grains: no grains to simulate");
  if (!(settings.dt > 0)) throw InputError("grains.dt must be positive");
  if (!(settings.skin > 0)) throw InputError("grains.skin must be positive");
  const double r_max = *std::max_element(grains.radius.begin(), grains.radius.end());
  const double r_min = *std::min_element(grains.radius.begin(), grains.radius.end());
  if (!(r_min > 0)) throw InputError("grains: every radius must be positive");

  // Stability guard: the time step against the Rayleigh time of the smallest grain.
  const double t_rayleigh = rayleigh_time(r_min, settings.material);
  if (settings.dt > settings.max_dt_over_rayleigh * t_rayleigh && !settings.allow_large_dt)
    throw InputError(fmt::format(
        "grains.dt = {:g} s is {:.3f} x the Rayleigh time of the smallest grain (t_R = {:g} s "
        "at d = {:g} m); the limit is {:g} t_R (grains.allow_large_dt = true runs anyway)",
        settings.dt, settings.dt / t_rayleigh, t_rayleigh, 2 * r_min,
        settings.max_dt_over_rayleigh));

  const double reach = 2 * r_max + settings.skin;
  for (int a = 0; a < 3; ++a) {
    box_.lo[a] = settings.box_lo[a];
    box_.hi[a] = settings.box_hi[a];
    box_.periodic[a] = settings.boundary[a] == GrainBoundary::periodic;
    if (!(box_.hi[a] > box_.lo[a]))
      throw InputError(fmt::format("grains: the box is empty along {}", axis_name(a)));
    if (box_.periodic[a] && box_.length(a) < 2 * reach)
      throw InputError(fmt::format(
          "grains: periodic {} length {:g} m is less than twice the neighbour reach {:g} m",
          axis_name(a), box_.length(a), reach));
    any_open_ = any_open_ || settings.boundary[a] == GrainBoundary::open;
  }

  std::vector<WallPlane> planes = settings.extra_walls;
  for (int a = 0; a < 3; ++a) {
    if (settings.boundary[a] != GrainBoundary::wall) continue;
    planes.push_back(plane(a, box_.lo[a], +1));
    if (a != 1 || settings.top_wall) planes.push_back(plane(a, box_.hi[a], -1));
  }
  if (planes.size() > static_cast<std::size_t>(WallSet::max_walls))
    throw InputError(fmt::format("grains: {} walls, at most {} are supported", planes.size(),
                                 WallSet::max_walls));
  walls_.count = static_cast<int>(planes.size());
  std::copy(planes.begin(), planes.end(), walls_.planes);

  const bool full = full_list_for(settings.list_kind);
  // The body forces in the integrator, then the force contributions in the order of accumulation.
  const Vec3 gravity(settings.gravity[0], settings.gravity[1], settings.gravity[2]);
  const bool sleep = settings.sleep.enabled;
  integrator_ = make_integrator(gravity, settings.still_water, settings.water, sleep);
  const ContactModel model =
      make_contact_model(settings.material, settings.material, settings.restitution,
                         settings.friction, settings.rolling_friction);
  own_forces_.push_back(
      make_contacts(settings.rolling, full, any_open_, settings.float_history, sleep, model));
  for (const auto& own : own_forces_) forces_.push_back(own.get());
  for (int a = 0; a < 3; ++a) open_.open[a] = settings.boundary[a] == GrainBoundary::open;
  status_ = StatusView(std::string("dem::status"));
  status_host_ = Kokkos::create_mirror(status_);

  grains_ = make_grain_views(grains, settings.material.density);
  reach_ = reach;
  const int n = grains_.count;
  list_.capacity = std::max(1, settings.initial_capacity);
  list_.skin = settings.skin;
  list_.full = full;
  wall_history_.shear = decltype(wall_history_.shear)("dem::wall_shear", n, planes.size());
  wall_history_.roll = decltype(wall_history_.roll)("dem::wall_roll", n, planes.size());
  // The spares that reorders gather into, allocated once (a removal of grains reallocates them).
  const auto spare = [n](const char*, const auto& view, auto& target) {
    target = allocate_like(view, n);
  };
  for_each_grain_field(spare, grains_, spare_grains_);
  for_each_wall_history_field(spare, wall_history_, spare_wall_history_);
  if (sleep) {
    if (!(settings.sleep.quiet_speed > 0) || !(settings.sleep.quiet_time > 0) ||
        !(settings.sleep.wake_force >= 0))
      throw InputError(
          "grains: the sleeping rule needs a positive quiet speed and time and a wake force >= 0");
    // A thrown grain is slower than the quiet speed for 2 v_q / g around its apex: a shorter
    // window would put it to sleep in mid-air.
    const double g = std::hypot(settings.gravity[0], settings.gravity[1], settings.gravity[2]);
    const double apex_time = 2 * settings.sleep.quiet_speed / g;
    if (g > 0 && settings.sleep.quiet_time < 10 * apex_time)
      throw InputError(fmt::format(
          "grains.sleep_time = {:g} s is less than 10 x the {:g} s a thrown grain spends below "
          "grains.sleep_speed = {:g} m/s at its apex (2 v / g): it would fall asleep in mid-air",
          settings.sleep.quiet_time, apex_time, settings.sleep.quiet_speed));
    sleep_.state = IntView("dem::sleep_state", n);
    sleep_.wake = IntView("dem::sleep_wake", n);
    sleep_.rest_force = Vec3View("dem::sleep_rest_force", n);
    for_each_sleep_field(spare, sleep_, spare_sleep_);
    sleep_rule_.quiet_speed2 = settings.sleep.quiet_speed * settings.sleep.quiet_speed;
    sleep_rule_.quiet_steps =
        std::max(1, static_cast<int>(std::ceil(settings.sleep.quiet_time / settings.dt - 1e-9)));
    sleep_rule_.wake_fraction = settings.sleep.wake_force;
    sleep_rule_.wake_acceleration = settings.sleep.wake_force * g;
  }
  if (any_open_) remove_outside_open_axes();
  decomposed_ = settings.distribution == GrainDistribution::spatial && parallel::size() > 1;
  if (decomposed_) {
    if (sleep)
      throw InputError(fmt::format(
          "grains: the DEM's spatial decomposition across {} ranks does not support sleeping "
          "grains (grains.sleep) yet",
          parallel::size()));
    decomposition_ = GrainDecomposition(box_, parallel::size());
    keep_owned_grains();
  }
  rebuild(false);
  // Forces at t = 0 for the first half kick; dt = 0 leaves the contact history as it is.
  clear_status();
  integrator_->set_body_forces(grains_);
  const double dt = settings_.dt;
  settings_.dt = 0;
  compute_forces(0);
  settings_.dt = dt;
  read_status(0);
  max_speed_ = max_speed();
  clear_status();
}

void DemEngine::add_force_contribution(GrainForceContribution& contribution) {
  if (std::find(forces_.begin(), forces_.end(), &contribution) != forces_.end())
    throw std::logic_error(std::string("DemEngine: the force contribution '") +
                           contribution.name() + "' is already in the list");
  forces_.push_back(&contribution);
  // The first contribution that can be fused into the integration kernel is (the still water's
  // body force is for scenes without a fluid, so a fused integrator has the weight alone).
  if (fused_ == nullptr && settings_.still_water == StillWaterDrag::none) {
    const Vec3 gravity(settings_.gravity[0], settings_.gravity[1], settings_.gravity[2]);
    fused_integrator_ = contribution.fused_integrator(gravity, settings_.sleep.enabled);
    if (fused_integrator_) fused_ = &contribution;
  }
}

void DemEngine::remove_force_contribution(const GrainForceContribution& contribution) {
  forces_.erase(std::remove(forces_.begin(), forces_.end(), &contribution), forces_.end());
  if (fused_ == &contribution) {
    fused_ = nullptr;
    fused_integrator_.reset();
  }
}

std::vector<std::string> DemEngine::force_contribution_names() const {
  std::vector<std::string> names;
  for (const GrainForceContribution* contribution : forces_)
    if (contribution != fused_) names.emplace_back(contribution->name());
  if (fused_ != nullptr) names.emplace_back(fused_->name());  // applied at the finish, last
  return names;
}

const GrainIntegrator& DemEngine::integrator() const {
  return fused_integrator_ ? *fused_integrator_ : *integrator_;
}

void DemEngine::permute(const IntView& order, int rows, LayoutChange change) {
  for (GrainForceContribution* contribution : forces_)
    contribution->before_layout_change(grains_, change);
  // The contributions' rows too (a loaded checkpoint's contributions restore their own).
  const GrainColumns columns =
      change == LayoutChange::loaded ? GrainColumns() : contribution_columns();
  const auto gather = [&](const char*, auto& view, auto& spare) {
    gather_rows(view, order, rows, spare);
    std::swap(view, spare);
  };
  for_each_grain_field(gather, grains_, spare_grains_);
  grains_.count = rows;
  with_history([&](auto& history) {
    for_each_contact_history_field(gather, history.current, history.spare);
  });
  for_each_wall_history_field(gather, wall_history_, spare_wall_history_);
  if (settings_.sleep.enabled) for_each_sleep_field(gather, sleep_, spare_sleep_);
  const auto move = [&](auto* column) {
    std::decay_t<decltype(*column)> moved;
    gather_rows(*column, order, rows, moved);
    *column = moved;
  };
  for (RealView* column : columns.scalars) move(column);
  for (Vec3View* column : columns.vectors) move(column);
  for (GrainForceContribution* contribution : forces_)
    contribution->after_layout_change(grains_, change);
}

GrainColumns DemEngine::contribution_columns() {
  GrainColumns all;
  for (GrainForceContribution* contribution : forces_) {
    const GrainColumns c = contribution->grain_columns();
    all.scalars.insert(all.scalars.end(), c.scalars.begin(), c.scalars.end());
    all.vectors.insert(all.vectors.end(), c.vectors.begin(), c.vectors.end());
  }
  const auto check = [this](const auto* column) {  // one row per owned grain, as documented
    if (static_cast<int>(column->extent(0)) != grains_.count)
      throw std::logic_error(
          fmt::format("DemEngine: a force contribution's column '{}' has {} "
                      "rows for {} grains",
                      column->label(), column->extent(0), grains_.count));
  };
  for (const RealView* column : all.scalars) check(column);
  for (const Vec3View* column : all.vectors) check(column);
  return all;
}

void DemEngine::set_added_mass(double coefficient, double fluid_density) {
  const auto mass = grains_.mass, inv_mass = grains_.inv_mass, radius = grains_.radius;
  const real added_per_volume = coefficient * fluid_density;
  sleep_rule_.added_mass_per_volume = added_per_volume;  // a sleeper gets it when it wakes
  Kokkos::parallel_for(
      // The ghosts too: contacts read a partner's inverse mass (they next come from their owners
      // with it at the rebuild).
      "dem::added_mass", RangePolicy(0, grains_.count + grains_.ghosts),
      KOKKOS_LAMBDA(const int i) {
        if (inv_mass(i) > 0)
          inv_mass(i) = inverse_mass_with_added(mass(i), radius(i), added_per_volume);
      });
}

void DemEngine::rebuild(bool reorder) {
  const GrainSpan span = global_span(grain_span(grains_));
  if (decomposed_) redistribute(reorder);
  rebuild_from(span, reorder);
}

// Decomposed, the caller has redistributed the grains first (which sorted the owned rows on a
// reorder).
void DemEngine::rebuild_from(const GrainSpan& span, bool reorder) {
  const CellGrid grid = make_cell_grid(span, box_, reach_);
  bin_grains(grains_, grid, bins_);
  const int n = grains_.count;
  if (reorder && !decomposed_) {
    permute(bins_.sorted, n, LayoutChange::reorder);
    bin_grains(grains_, grid, bins_);
  }
  for (;;) {
    if (static_cast<int>(list_.partner.extent(0)) != n ||
        static_cast<int>(list_.partner.extent(1)) != list_.capacity) {
      list_.partner = Kokkos::View<int**, MemSpace>(
          Kokkos::view_alloc(Kokkos::WithoutInitializing, "dem::partner"), n, list_.capacity);
      list_.count =
          IntView(Kokkos::view_alloc(Kokkos::WithoutInitializing, "dem::partner_count"), n);
      list_.near_walls = decltype(list_.near_walls)(
          Kokkos::view_alloc(Kokkos::WithoutInitializing, "dem::near_walls"), n);
    }
    const int largest = build_neighbour_list(grains_, box_, walls_, bins_, list_);
    if (largest <= list_.capacity) break;
    list_.capacity = largest + largest / 4 + 2;  // overflow: grow and build again
  }
  if (static_cast<int>(x_at_build_.extent(0)) != n)
    x_at_build_ = Vec3View(Kokkos::view_alloc(Kokkos::WithoutInitializing, "dem::x_at_build"), n);
  // The new slots in the spare history, then swapped: allocations only when the list grew.
  with_history([&](auto& history) {
    using History = std::decay_t<decltype(history.current)>;
    if (history.spare.rows() != n || history.spare.capacity() != list_.capacity)
      history.spare = History(n, list_.capacity, settings_.sleep.enabled);
    rematch_history(grains_, list_, history.current, history.spare, x_at_build_);
    std::swap(history.current, history.spare);
  });
  displacement_ = 0;
  pending_rebuild_ = false;
  ++rebuilds_;
}

// Decomposed, every rank takes part (each removes its own departed grains; the counts are global).
void DemEngine::remove_outside_open_axes() {
  const OpenAxes& axes = open_;
  const Departures left = count_departures(grains_, box_, axes);
  const long long leaving = decomposed_ ? parallel::sum(static_cast<long long>(left.count))
                                        : static_cast<long long>(left.count);
  if (leaving == 0) return;
  const int kept = grains_.count - left.count;
  if (total_grains() - leaving == 0) throw RunError("grains: every grain has left the domain");
  // Every rank, with departures or not, so that the contributions hear of it at the same moment.
  grains_.ghosts = 0;  // the rebuild below brings them back
  permute(staying_grains(grains_, box_, axes, kept), kept, LayoutChange::removal);
  removed_grains_ += leaving;
  removed_mass_ += decomposed_ ? parallel::sum(left.mass) : left.mass;
  pending_rebuild_ = true;  // the list still names the removed rows
}

void DemEngine::compute_forces(long long step) {
  ContactGuard guard;
  guard.target = {status_, static_cast<int>(batches_ % 2), step};
  guard.overlap_limit = settings_.overlap_limit;
  guard.open = open_;
  const SleepContacts sleep{sleep_.state, sleep_.wake, sleep_rule_.wake_fraction,
                            sleep_rule_.wake_acceleration};
  const DemForceState state{
      grains_,       box_,         walls_, list_, history_.current, float_history_.current,
      wall_history_, settings_.dt, guard,  sleep};
  for (GrainForceContribution* contribution : forces_) {
    if (contribution != fused_) {
      contribution->add_forces(state);
      continue;
    }
    DemForceState fused_state = state;
    fused_state.applied_by_integration = true;
    contribution->add_forces(fused_state);
  }
}

void DemEngine::clear_status() {
  clear_status_slots(status_);
}

// The Verlet rule read once per batch (docs/numerics.md, "The DEM batch"): within k substeps no
// grain moves farther than k dt (margin v + |g| k dt), v the larger of the grains' largest speed at
// the batch's start and the speeds the force contributions drive them to (the fluid's). The margin
// covers what collisions add (a grain struck by a heavier one leaves with up to twice its speed);
// the overrun guard catches the rest.
constexpr double batch_speed_margin = 2;

void DemEngine::advance(int substeps) {
  const double half_skin = 0.5 * settings_.skin;
  double speed = max_speed_;
  for (const GrainForceContribution* contribution : forces_)
    speed = std::max(speed, contribution->speed_limit());
  const double g = std::hypot(settings_.gravity[0], settings_.gravity[1], settings_.gravity[2]);
  const double dt = settings_.dt;
  const auto reach = [&](int k) { return k * dt * (batch_speed_margin * speed + g * k * dt); };
  while (substeps > 0) {
    int k = substeps;
    // Rebuild first when the list might not last the batch, and shorten the batch when even a
    // fresh list would not.
    const bool rebuild_first = pending_rebuild_ || displacement_ + reach(k) > half_skin;
    if (rebuild_first)
      while (k > 1 && reach(k) > half_skin) k = std::max(1, k / 2);
    run_batch(k, rebuild_first);
    substeps -= k;
    speed = std::max(speed, max_speed_);
  }
}

void DemEngine::run_batch(int substeps, bool rebuild_first) {
  const real dt = settings_.dt;
  const int slot = static_cast<int>(batches_ % 2);
  const real half_skin = real(0.5) * settings_.skin;
  IntegrationChecks checks;
  checks.target = {status_, slot, steps_ + 1};
  checks.x_at_build = x_at_build_;
  checks.half_skin2 = half_skin * half_skin;
  checks.overrun = !rebuild_first;  // the list is rebuilt after this first drift
  checks.open = open_;
  SleepIntegration sleep{sleep_, sleep_rule_};
  // The substeps proper, named for tools (perf/kokkos_counter.hpp counts what happens inside).
  Kokkos::Profiling::pushRegion("barchan::dem_substeps");
  {
    auto phase = timer_.scope("integrate");
    integrator().integrate(grains_, box_, dt, {false, true}, checks, sleep);
  }
  if (rebuild_first) {
    const bool reorder =
        settings_.reorder_every > 0 && (rebuilds_ + 1) % settings_.reorder_every == 0;
    if (decomposed_) {
      auto phase = timer_.scope("migration");  // grains to their new owners, fresh ghosts
      redistribute(reorder);
    }
    auto phase = timer_.scope("neighbours");
    rebuild_from(span_, reorder);
    checks.x_at_build = x_at_build_;  // Views a reorder may have swapped
    sleep.state = sleep_;
  }
  checks.overrun = true;
  for (int s = 0; s < substeps; ++s) {
    const long long step = steps_ + 1 + s;
    if (decomposed_) {
      auto phase = timer_.scope("ghosts");  // the ghosts' motion from their owners
      refresh_ghosts();
    }
    {
      auto phase = timer_.scope("contacts");
      compute_forces(step);
    }
    const bool last = s + 1 == substeps;
    checks.target.step = last ? step : step + 1;
    checks.batch_end = last;
    auto phase = timer_.scope("integrate");
    integrator().integrate(grains_, box_, dt, {true, !last}, checks, sleep);
  }
  Kokkos::Profiling::popRegion();
  steps_ += substeps;
  ++batches_;
  {
    auto phase = timer_.scope("checks");
    read_status(slot);
  }
  const long long departures =
      decomposed_ ? parallel::sum(static_cast<long long>(status_host_(slot).departures))
                  : status_host_(slot).departures;
  if (any_open_ && departures > 0) {
    auto phase = timer_.scope("boundaries");
    remove_outside_open_axes();
  }
}

// The batch's status: its faults stop the run (the earliest first; an overlap before a non-finite
// value it caused), the rest sizes the next batch.
void DemEngine::read_status(int slot) {
  Kokkos::deep_copy(status_host_, status_);
  ++status_reads_;
  const DemStatus& s = status_host_(slot);
  last_overlap_ratio_ = s.worst_overlap;
  const StatusFault* first = nullptr;
  for (const StatusFault* f : {&s.overlap, &s.overrun, &s.non_finite})
    if (f->step >= 0 && (!first || f->step < first->step)) first = f;
  std::string message;
  if (first == &s.overlap)
    message = fmt::format(
        "grains: at DEM step {} (t = {:g} s) grain {} overlaps by {:.2f} % of the smaller "
        "diameter (limit {:g} %): the time step is too large for these grains or they were placed "
        "overlapping",
        first->step, first->step * settings_.dt, first->grain, 100 * first->value,
        100 * settings_.overlap_limit);
  else if (first == &s.overrun)
    message = fmt::format(
        "grains: at DEM step {} (t = {:g} s) grain {} had moved {:.3g} m since the Verlet list "
        "was built, more than half the skin ({:g} m), within a batch: a contact may have been "
        "missed; raise grains.skin",
        first->step, first->step * settings_.dt, first->grain, first->value, 0.5 * settings_.skin);
  else if (first == &s.non_finite)
    message = fmt::format(
        "grains: at DEM step {} (t = {:g} s) grain {} has a non-finite position or "
        "velocity",
        first->step, first->step * settings_.dt, first->grain);
  if (decomposed_) {
    // The earliest fault of any rank stops every rank, with its holder's message.
    const long long mine = first ? first->step : std::numeric_limits<long long>::max();
    const long long earliest = -parallel::max(-mine);
    const int holder = parallel::first_rank_with(first != nullptr && first->step == earliest);
    if (holder >= 0) message = parallel::broadcast(message, holder);
  }
  if (!message.empty()) throw RunError(message);
  if (s.max_displacement2 > 0) displacement_ = std::sqrt(s.max_displacement2);
  if (s.max_speed2 > 0) max_speed_ = std::sqrt(s.max_speed2);
  for (int a = 0; a < 3; ++a) {
    span_.lo[a] = s.span_lo[a];
    span_.hi[a] = s.span_hi[a];
  }
  if (decomposed_) {  // the batches' lengths and the bins' grid are the same on every rank
    last_overlap_ratio_ = parallel::max(last_overlap_ratio_);
    displacement_ = parallel::max(displacement_);
    max_speed_ = parallel::max(max_speed_);
    span_ = global_span(span_);
  }
}

void DemEngine::serialize(Archive& a) {
  // Decomposed, the file holds the gathered state of one rank with every grain; the engine's own
  // comes back however the writing ends.
  struct Restore {
    DemEngine& engine;
    bool swapped;
    ~Restore() {
      if (swapped) engine.swap_gathered();
    }
  } restore{*this, decomposed_ && a.saving()};
  if (restore.swapped) {
    if (!gathered_)
      throw std::logic_error("DemEngine: gather_for_checkpoint() must precede a decomposed save");
    swap_gathered();
  }
  a.value("dem.count", grains_.count);
  a.value("dem.list_capacity", list_.capacity);
  // The Views, saved whole: the grains in their current order, the Verlet list and the positions
  // it was built from, the contact and wall history slots.
  const auto views = [&a](const char* prefix) {
    return [&a, prefix](const char* name, auto& view) { a.view(prefix + std::string(name), view); };
  };
  for_each_grain_field(views("dem."), grains_);
  a.view("dem.list_partner", list_.partner);
  a.view("dem.list_count", list_.count);
  a.view("dem.list_near_walls", list_.near_walls);
  a.view("dem.x_at_build", x_at_build_);
  bool float_history = settings_.float_history;
  a.value("dem.float_history", float_history);
  if (float_history != settings_.float_history)
    throw InputError(
        fmt::format("checkpoint '{}' holds the contact history in {}, the scene asks for {} "
                    "(grains.history_precision)",
                    a.path(), float_history ? "float" : "double",
                    settings_.float_history ? "float" : "double"));
  with_history([&](auto& history) {
    for_each_contact_history_field(views("dem.history_"), history.current);
  });
  bool sleep = settings_.sleep.enabled;
  a.value("dem.sleep", sleep);
  if (sleep != settings_.sleep.enabled)
    throw InputError(
        fmt::format("checkpoint '{}' was written {} sleeping grains, the scene asks for them {} "
                    "(grains.sleep)",
                    a.path(), sleep ? "with" : "without", settings_.sleep.enabled ? "on" : "off"));
  if (sleep) for_each_sleep_field(views("dem.sleep_"), sleep_);
  for_each_wall_history_field(views("dem.wall_"), wall_history_);
  if (a.loading() && (static_cast<int>(grains_.x.extent(0)) != grains_.count ||
                      static_cast<int>(wall_history_.shear.extent(1)) != walls_.count))
    throw InputError(
        fmt::format("checkpoint '{}': its {} grains and {} walls do not fit this "
                    "scene's {} walls",
                    a.path(), grains_.count, wall_history_.shear.extent(1), walls_.count));
  a.value("dem.steps", steps_);
  a.value("dem.rebuilds", rebuilds_);
  a.value("dem.removed_grains", removed_grains_);
  a.value("dem.removed_mass", removed_mass_);
  a.value("dem.last_overlap_ratio", last_overlap_ratio_);
  a.value("dem.batches", batches_);
  a.value("dem.displacement", displacement_);
  a.value("dem.max_speed", max_speed_);
  for (int axis = 0; axis < 3; ++axis) {
    a.value(std::string("dem.span_lo_") + axis_name(axis), span_.lo[axis]);
    a.value(std::string("dem.span_hi_") + axis_name(axis), span_.hi[axis]);
  }
  a.value("dem.pending_rebuild", pending_rebuild_);
  if (a.loading()) clear_status();
  if (a.loading() && decomposed_) {
    // Every grain was read: keep this rank's, with both sides of their springs, and rebuild.
    grains_.ghosts = 0;
    complete_both_sides();
    keep_owned_grains();
    pending_rebuild_ = true;
  }
}

HostGrains DemEngine::host_grains() const {
  if (decomposed_) return copy_to_host(all_grains());  // no sleepers when decomposed
  HostGrains h = copy_to_host(grains_);
  const std::vector<char> asleep = sleeping_flags();  // inverse mass 0, as a fixed grain's
  for (int i = 0; i < grains_.count; ++i)
    if (asleep[i]) h.fixed[i] = 0;
  return h;
}

long long DemEngine::total_grains() const {
  return decomposed_ ? parallel::sum(static_cast<long long>(grains_.count)) : grains_.count;
}

double DemEngine::kinetic_energy() const {
  const double mine = kernels::dem::kinetic_energy(grains_);
  return decomposed_ ? parallel::sum(mine) : mine;
}

double DemEngine::max_speed() const {
  const double mine = kernels::dem::max_speed(grains_);
  return decomposed_ ? parallel::max(mine) : mine;
}

double DemEngine::volume_flux_x() const {
  const double mine = kernels::dem::volume_flux_x(grains_);
  return decomposed_ ? parallel::sum(mine) : mine;
}

std::vector<char> DemEngine::sleeping_flags() const {
  std::vector<char> flags(grains_.count, 0);
  if (!settings_.sleep.enabled) return flags;
  const auto state = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), sleep_.state);
  for (int i = 0; i < grains_.count; ++i) flags[i] = is_sleeping(state(i)) ? 1 : 0;
  return flags;
}

int DemEngine::sleeping_grains() const {
  return settings_.sleep.enabled ? count_sleeping(sleep_, grains_.count) : 0;
}

nlohmann::ordered_json DemEngine::report() const {
  nlohmann::ordered_json r = {{"count", total_grains()},
                              {"removed", removed_grains_},
                              {"removed_mass_kg", removed_mass_},
                              {"dem_dt_s", settings_.dt},
                              {"dem_steps", steps_},
                              {"kinetic_energy_j", kinetic_energy()},
                              {"neighbour_rebuilds", rebuilds_},
                              {"phase_seconds", timer_.seconds_json()}};
  if (settings_.sleep.enabled) r["sleeping_at_end"] = sleeping_grains();
  if (decomposed_)
    r["decomposition"] = {
        {"ranks", decomposition_.ranks()},
        {"grid", {decomposition_.columns(), decomposition_.rows()}},
        {"most_grains_on_a_rank", parallel::max(static_cast<long long>(grains_.count))},
        {"ghosts", parallel::sum(static_cast<long long>(grains_.ghosts))},  // over every rank
        {"imbalance", imbalance_},
        {"rebalances", rebalances_},
        {"migrations_among_neighbours", migrations_among_neighbours_},
        {"migrations_among_all_ranks", migrations_among_all_}};
  return r;
}

double DemEngine::bytes_per_grain() const {
  std::size_t bytes = 0;
  const auto add = [&bytes](const auto& view) {
    bytes += view.span() * sizeof(typename std::decay_t<decltype(view)>::value_type);
  };
  const auto add_field = [&add](const char*, const auto& view) { add(view); };
  for_each_grain_field(add_field, grains_);
  for_each_grain_field(add_field, spare_grains_);
  add(x_at_build_);
  add(list_.partner);
  add(list_.count);
  add(list_.near_walls);
  with_history([&](const auto& history) {
    for_each_contact_history_field(add_field, history.current);
    for_each_contact_history_field(add_field, history.spare);
  });
  for_each_wall_history_field(add_field, wall_history_);
  for_each_wall_history_field(add_field, spare_wall_history_);
  if (settings_.sleep.enabled) {
    for_each_sleep_field(add_field, sleep_);
    for_each_sleep_field(add_field, spare_sleep_);
  }
  add(bins_.cell_of);
  add(bins_.sorted);
  add(bins_.cell_start);
  add(bins_.fill);
  return grains_.count > 0 ? static_cast<double>(bytes) / grains_.count : 0;
}

std::vector<std::pair<std::int64_t, std::int64_t>> DemEngine::listed_pairs_by_id() const {
  const auto partner = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), list_.partner);
  const auto count = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), list_.count);
  const auto id = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), grains_.id);
  std::vector<std::pair<std::int64_t, std::int64_t>> pairs;
  for (int i = 0; i < grains_.count; ++i)
    for (int s = 0; s < std::min(count(i), list_.capacity); ++s)
      pairs.emplace_back(id(i), id(partner(i, s)));
  return pairs;
}

}  // namespace barchan
