// Run time against error of the DEM time step: for dt from 0.05 to 0.4 Rayleigh times (of the
// smallest grain, d = 0.15 mm, E = 5 MPa), (1) the restitution two equal d = 0.2 mm spheres rebound
// with in a head-on impact at 0.1 m/s (elastic Hertz contact time 40.5 us, so about 21 steps per
// contact at 0.2 t_R, the resolution of the LIGGGHTS reference numbers in issue 3) for target
// e = 0.1 and 0.5, and (2) the height and
// radius of a settled pile of the paper's grains (a 1000-grain cone falling onto a flat wall, e =
// 0.1, mu = 0.6, EPSD2 mu_r = 0.1, as the pile scenes), with the wall time of each settling. The
// pile's reference is the smallest dt. Prints one CSV row per dt to --csv and one JSON line last.
#include "core/analysis/pile_shape.hpp"
#include "core/dem/dem_engine.hpp"
#include "core/dem/grain_insertion.hpp"
#include "kernels/dem/integrate.hpp"

#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <Kokkos_Core.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>

using namespace barchan;

namespace {

const DiameterDistribution paper{0.2e-3, 0.025e-3, 0.15e-3, 0.25e-3};  // docs/physics.md section 1
const GrainMaterial glass{5e6, 0.45, 2500};

double rayleigh_of_smallest() {
  return rayleigh_time(0.5 * paper.min, glass);
}

struct Rebound {
  double restitution;
  int contact_steps;
};

// Two d = 0.2 mm spheres closing at `speed` along x, no gravity: the relative velocity after they
// separate over the one before.
Rebound pair_rebound(double e, double dt, double speed) {
  DemSettings s;
  s.material = glass;
  s.restitution = e;
  s.gravity = {0, 0, 0};
  s.box_lo = {-2e-3, -2e-3, -2e-3};
  s.box_hi = {2e-3, 2e-3, 2e-3};
  s.boundary = {GrainBoundary::wall, GrainBoundary::wall, GrainBoundary::wall};
  s.dt = dt;
  s.allow_large_dt = true;
  const double r = 0.1e-3;
  HostGrains g;
  g.add({-r - 0.5 * speed * dt, 0, 0}, r, {speed / 2, 0, 0});
  g.add({r + 0.5 * speed * dt, 0, 0}, r, {-speed / 2, 0, 0});
  DemEngine engine(s, g);
  int in_contact = 0;
  for (int step = 0; step < 100000; ++step) {
    engine.step();
    const HostGrains h = engine.host_grains();
    const double dist = std::abs(h.x[1][0] - h.x[0][0]);
    if (dist < 2 * r) ++in_contact;
    if (in_contact > 0 && dist > 2 * r) return {(h.v[1][0] - h.v[0][0]) / speed, in_contact};
  }
  return {NAN, in_contact};
}

struct Pile {
  double height, radius, settle_time, wall_s;
  long long steps;
};

// A cone of `grains` paper grains (R = 3 mm, 2.5 mm high) falls onto a flat wall and settles:
// every grain slower than 1 mm/s for 10 ms, or 0.5 s.
Pile settled_pile(double dt, int grains) {
  DemSettings s;
  s.material = glass;
  s.restitution = 0.1;
  s.friction = 0.6;
  s.rolling = kernels::dem::RollingResistance::epsd2;
  s.rolling_friction = 0.1;
  s.box_lo = {0, 0, 0};
  s.box_hi = {12e-3, 6e-3, 12e-3};
  s.boundary = {GrainBoundary::wall, GrainBoundary::wall, GrainBoundary::wall};
  s.top_wall = false;
  s.dt = dt;
  s.allow_large_dt = true;
  HostGrains g;
  InsertionRequest cone{grains, paper, {}, {0, 0, 0}, 0, 7};
  cone.region.shape = InsertionRegion::Shape::cone;
  cone.region.center_x = cone.region.center_z = 6e-3;
  cone.region.radius = 3e-3;
  cone.region.height = 2.5e-3;
  insert_grains(g, cone);
  const auto start = std::chrono::steady_clock::now();
  DemEngine engine(s, g);
  const int chunk = std::max(1, static_cast<int>(std::lround(1e-3 / dt)));  // ~1 ms
  double t = 0, slow_since = -1;
  while (t < 0.5) {
    for (int k = 0; k < chunk; ++k) engine.step();
    t += chunk * dt;
    if (kernels::dem::max_speed(engine.grains()) >= 1e-3)
      slow_since = -1;
    else if (slow_since < 0)
      slow_since = t;
    if (slow_since >= 0 && t - slow_since >= 0.01) break;
  }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const PileShape shape = pile_shapes(engine.host_grains()).at(0);
  return {shape.height, shape.radius, slow_since >= 0 ? slow_since : NAN, wall, engine.steps()};
}

}  // namespace

int main(int argc, char** argv) {
  Kokkos::ScopeGuard kokkos(argc, argv);
  std::vector<double> fractions{0.05, 0.1, 0.15, 0.2, 0.3, 0.4};
  int grains = 1000;
  double speed = 0.1;
  std::string csv_path;
  CLI::App app{"DEM run time against error of the time step"};
  app.add_option("--fractions", fractions, "DEM steps as fractions of the Rayleigh time")
      ->check(CLI::Range(0.001, 1.0));
  app.add_option("--grains", grains, "grains in the settled pile")->check(CLI::Range(50, 1000000));
  app.add_option("--speed", speed, "impact speed of the restitution test [m/s]")
      ->check(CLI::Range(1e-4, 10.0));
  app.add_option("--csv", csv_path, "write the table here too");
  CLI11_PARSE(app, argc, argv);
  std::sort(fractions.begin(), fractions.end());

  const double t_r = rayleigh_of_smallest();
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  std::ostringstream csv;
  csv << "dt_over_rayleigh,dt_s,steps_per_contact,e_0.1,e_0.5,pile_height_m,pile_radius_m,"
         "settle_time_s,settle_wall_s,particle_steps_per_s\n";
  double reference_height = NAN;
  for (const double f : fractions) {
    const double dt = f * t_r;
    const Rebound low = pair_rebound(0.1, dt, speed), mid = pair_rebound(0.5, dt, speed);
    const Pile pile = settled_pile(dt, grains);
    if (std::isnan(reference_height)) reference_height = pile.height;
    const double rate =
        pile.wall_s > 0 ? grains * static_cast<double>(pile.steps) / pile.wall_s : 0;
    csv << fmt::format("{},{},{},{},{},{},{},{},{},{}\n", f, dt, low.contact_steps, low.restitution,
                       mid.restitution, pile.height, pile.radius, pile.settle_time, pile.wall_s,
                       rate);
    rows.push_back({{"dt_over_rayleigh", f},
                    {"dt_s", dt},
                    {"steps_per_contact", low.contact_steps},
                    {"restitution_0.1", low.restitution},
                    {"restitution_0.5", mid.restitution},
                    {"restitution_error_0.1", low.restitution / 0.1 - 1},
                    {"restitution_error_0.5", mid.restitution / 0.5 - 1},
                    {"pile_height_m", pile.height},
                    {"pile_radius_m", pile.radius},
                    {"pile_height_error", pile.height / reference_height - 1},
                    {"settle_time_s", pile.settle_time},
                    {"settle_wall_s", pile.wall_s}});
    std::cerr << fmt::format(
        "dt = {:.2f} t_R: e = {:.4f} / {:.4f} ({} steps per contact), pile h = "
        "{:.3f} mm, R = {:.3f} mm, settled at {:.3f} s in {:.1f} s wall\n",
        f, low.restitution, mid.restitution, low.contact_steps, pile.height * 1e3,
        pile.radius * 1e3, pile.settle_time, pile.wall_s);
  }
  if (!csv_path.empty()) {
    std::ofstream out(csv_path);
    out << csv.str();
    if (!out) {
      std::cerr << "bench_dem_dt: cannot write " << csv_path << "\n";
      return 1;
    }
  }
  const nlohmann::ordered_json result = {
      {"bench", "dem-dt"},
      {"rayleigh_time_s", t_r},
      {"impact_speed_m_per_s", speed},
      {"pile_grains", grains},
      {"peer", "liggghts 3.8.0 at 0.2 t_R: e = 0.093 (0.1), 0.508 (0.5)"},
      {"rows", rows}};
  std::cout << result.dump() << std::endl;
  return 0;
}
