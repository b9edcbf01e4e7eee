// Run time against error of the DEM time step and of the contact history's precision: for dt from
// 0.05 to 0.4 Rayleigh times (of the smallest grain, d = 0.15 mm, E = 5 MPa), with the springs in
// double and in float, (1) the restitution two equal d = 0.2 mm spheres rebound with in a head-on
// impact at 0.1 m/s (elastic Hertz contact time 40.5 us, so about 21 steps per contact at 0.2 t_R)
// for target e = 0.1 and 0.5, (2) the normal and tangential restitution of an oblique impact (30
// degrees, e = 0.5, mu = 0.6: the tangential spring at work) and (3) the height and radius of a
// settled pile of the paper's grains (a 1000-grain cone falling onto a flat wall, e = 0.1, mu =
// 0.6, EPSD2 mu_r = 0.1, as the pile scenes), with the wall time of each settling. The pile's
// reference is the smallest dt; with both precisions a second double pile from another seed gives
// the settling's own scatter. Prints one CSV row per run to --csv and one JSON line last.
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
#include <sstream>
#include <string>
#include <vector>

using namespace barchan;

namespace {

const DiameterDistribution paper{0.2e-3, 0.025e-3, 0.15e-3, 0.25e-3};  // docs/physics.md section 1
const GrainMaterial glass{5e6, 0.45, 2500};

double rayleigh_of_smallest() {
  return rayleigh_time(0.5 * paper.min, glass);
}

struct Rebound {
  double restitution;  // normal: -(v_n after) / (v_n before)
  double tangential;   // at the contact point: -(v_t after) / (v_t before); NaN head-on
  int contact_steps;
};

// Two d = 0.2 mm spheres closing at `speed`, `angle` radians off the line of their centres
// (along x), no gravity: the normal and tangential restitution once they separate. The
// tangential one is that of the contact points' relative velocity along the initial tangential
// direction (y), spins included, so it measures the tangential spring (Hertz-Mindlin's sticking).
Rebound pair_rebound(double e, double dt, double speed, double angle, bool float_history) {
  DemSettings s;
  s.material = glass;
  s.restitution = e;
  s.gravity = {0, 0, 0};
  s.box_lo = {-2e-3, -2e-3, -2e-3};
  s.box_hi = {2e-3, 2e-3, 2e-3};
  s.boundary = {GrainBoundary::wall, GrainBoundary::wall, GrainBoundary::wall};
  s.dt = dt;
  s.allow_large_dt = true;
  s.float_history = float_history;
  const double r = 0.1e-3;
  const double vn = speed * std::cos(angle), vt = speed * std::sin(angle);
  HostGrains g;
  g.add({-r - 0.5 * vn * dt, 0, 0}, r, {vn / 2, vt / 2, 0});
  g.add({r + 0.5 * vn * dt, 0, 0}, r, {-vn / 2, -vt / 2, 0});
  DemEngine engine(s, g);
  int in_contact = 0;
  for (int step = 0; step < 100000; ++step) {
    engine.step();
    const HostGrains h = engine.host_grains();
    double d[3], dist2 = 0;
    for (int a = 0; a < 3; ++a) {
      d[a] = h.x[1][a] - h.x[0][a];
      dist2 += d[a] * d[a];
    }
    const double dist = std::sqrt(dist2);
    if (dist < 2 * r) ++in_contact;
    if (in_contact == 0 || dist <= 2 * r) continue;
    double n[3], v_rel[3];
    for (int a = 0; a < 3; ++a) {
      n[a] = d[a] / dist;  // 0 -> 1
      v_rel[a] = h.v[0][a] - h.v[1][a];
    }
    // Grain 0's surface point at +r n moves at v0 + w0 x (r n), grain 1's at -r n at v1 - w1 x
    // (r n): the y component of their difference (the tangential direction of the approach).
    const auto& w0 = h.omega[0];
    const auto& w1 = h.omega[1];
    const double spin_y = r * ((w0[2] * n[0] - w0[0] * n[2]) + (w1[2] * n[0] - w1[0] * n[2]));
    const double v_n = v_rel[0] * n[0] + v_rel[1] * n[1] + v_rel[2] * n[2];
    const double v_t = v_rel[1] - v_n * n[1] + spin_y;
    return {-v_n / vn, vt > 0 ? -v_t / vt : NAN, in_contact};
  }
  return {NAN, NAN, in_contact};
}

struct Pile {
  double height, radius, settle_time, wall_s;
  long long steps;
};

// A cone of `grains` paper grains (R = 3 mm, 2.5 mm high) falls onto a flat wall and settles:
// every grain slower than 1 mm/s for 10 ms, or 0.5 s.
Pile settled_pile(double dt, int grains, bool float_history, unsigned seed) {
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
  s.float_history = float_history;
  HostGrains g;
  InsertionRequest cone{grains, paper, {}, {0, 0, 0}, 0, seed};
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

// One configuration of the study: the step, where the springs are stored, the pile's seed.
struct Variant {
  double fraction;
  bool float_history;
  unsigned seed;
};

const char* springs_name(bool float_history) {
  return float_history ? "float" : "double";
}

}  // namespace

int main(int argc, char** argv) {
  Kokkos::ScopeGuard kokkos(argc, argv);
  std::vector<double> fractions{0.05, 0.1, 0.15, 0.2, 0.3, 0.4};
  std::vector<std::string> histories{"double", "float"};
  int grains = 1000;
  double speed = 0.1;
  double oblique_deg = 30;
  std::string csv_path;
  CLI::App app{"DEM run time against error of the time step and of the springs' precision"};
  app.add_option("--fractions", fractions, "DEM steps as fractions of the Rayleigh time")
      ->check(CLI::Range(0.001, 1.0));
  app.add_option("--history", histories, "contact history precisions to run")
      ->check(CLI::IsMember({"double", "float"}));
  app.add_option("--grains", grains, "grains in the settled pile")->check(CLI::Range(50, 1000000));
  app.add_option("--speed", speed, "impact speed of the restitution tests [m/s]")
      ->check(CLI::Range(1e-4, 10.0));
  app.add_option("--oblique", oblique_deg,
                 "angle of the oblique impact off the centres' line [deg]")
      ->check(CLI::Range(1.0, 89.0));
  app.add_option("--csv", csv_path, "write the table here too");
  CLI11_PARSE(app, argc, argv);
  std::sort(fractions.begin(), fractions.end());
  const bool both = std::count(histories.begin(), histories.end(), "double") > 0 &&
                    std::count(histories.begin(), histories.end(), "float") > 0;
  // Double and float on the pile of seed 7, and with both a second double pile (seed 8): the
  // run-to-run scatter of the settling that float's difference is to be read against.
  std::vector<Variant> variants;
  for (const double f : fractions)
    if (both) {  // in this order: float_against_double below reads them so
      variants.push_back({f, false, 7});
      variants.push_back({f, true, 7});
      variants.push_back({f, false, 8});
    } else {
      variants.push_back({f, histories.front() == "float", 7});
    }

  const double t_r = rayleigh_of_smallest();
  const double oblique = oblique_deg * M_PI / 180;
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  std::ostringstream csv;
  csv << "dt_over_rayleigh,history,pile_seed,dt_s,steps_per_contact,e_0.1,e_0.5,"
         "oblique_normal_0.5,oblique_tangential_0.5,pile_height_m,pile_radius_m,settle_time_s,"
         "settle_wall_s,particle_steps_per_s\n";
  double reference_height = NAN;
  for (const Variant& variant : variants) {
    const double f = variant.fraction, dt = f * t_r;
    const bool narrow = variant.float_history;
    const Rebound low = pair_rebound(0.1, dt, speed, 0, narrow);
    const Rebound mid = pair_rebound(0.5, dt, speed, 0, narrow);
    const Rebound slant = pair_rebound(0.5, dt, speed, oblique, narrow);
    const Pile pile = settled_pile(dt, grains, narrow, variant.seed);
    if (std::isnan(reference_height)) reference_height = pile.height;
    const double rate =
        pile.wall_s > 0 ? grains * static_cast<double>(pile.steps) / pile.wall_s : 0;
    csv << fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", f, springs_name(narrow),
                       variant.seed, dt, low.contact_steps, low.restitution, mid.restitution,
                       slant.restitution, slant.tangential, pile.height, pile.radius,
                       pile.settle_time, pile.wall_s, rate);
    rows.push_back({{"dt_over_rayleigh", f},
                    {"history", springs_name(narrow)},
                    {"pile_seed", variant.seed},
                    {"dt_s", dt},
                    {"steps_per_contact", low.contact_steps},
                    {"restitution_0.1", low.restitution},
                    {"restitution_0.5", mid.restitution},
                    {"restitution_error_0.1", low.restitution / 0.1 - 1},
                    {"restitution_error_0.5", mid.restitution / 0.5 - 1},
                    {"oblique_normal_0.5", slant.restitution},
                    {"oblique_tangential_0.5", slant.tangential},
                    {"pile_height_m", pile.height},
                    {"pile_radius_m", pile.radius},
                    {"pile_height_error", pile.height / reference_height - 1},
                    {"settle_time_s", pile.settle_time},
                    {"settle_wall_s", pile.wall_s}});
    std::cerr << fmt::format(
        "dt = {:.2f} t_R, {} springs, pile seed {}: e = {:.4f} / {:.4f} ({} steps per contact), "
        "oblique {:g} deg e_n = {:.4f} e_t = {:.4f}, pile h = {:.3f} mm, R = {:.3f} mm, settled "
        "at {:.3f} s in {:.1f} s wall\n",
        f, springs_name(narrow), variant.seed, low.restitution, mid.restitution, low.contact_steps,
        oblique_deg, slant.restitution, slant.tangential, pile.height * 1e3, pile.radius * 1e3,
        pile.settle_time, pile.wall_s);
  }
  if (!csv_path.empty()) {
    std::ofstream out(csv_path);
    out << csv.str();
    if (!out) {
      std::cerr << "bench_dem_dt: cannot write " << csv_path << "\n";
      return 1;
    }
  }
  // Float against double at each step: the differences, beside the seed scatter of the pile.
  nlohmann::ordered_json float_cost = nlohmann::ordered_json::array();
  if (both)
    for (std::size_t k = 0; k + 2 < rows.size(); k += 3) {
      const auto &wide = rows[k], &narrow = rows[k + 1], &other_seed = rows[k + 2];
      const auto relative = [](const nlohmann::ordered_json& a, const nlohmann::ordered_json& b,
                               const char* key) {
        return a[key].get<double>() / b[key].get<double>() - 1;
      };
      float_cost.push_back(
          {{"dt_over_rayleigh", wide["dt_over_rayleigh"]},
           {"restitution_0.1", relative(narrow, wide, "restitution_0.1")},
           {"restitution_0.5", relative(narrow, wide, "restitution_0.5")},
           {"oblique_normal_0.5", relative(narrow, wide, "oblique_normal_0.5")},
           {"oblique_tangential_0.5", relative(narrow, wide, "oblique_tangential_0.5")},
           {"pile_height", relative(narrow, wide, "pile_height_m")},
           {"pile_radius", relative(narrow, wide, "pile_radius_m")},
           {"pile_height_seed_scatter", relative(other_seed, wide, "pile_height_m")},
           {"pile_radius_seed_scatter", relative(other_seed, wide, "pile_radius_m")}});
    }
  const nlohmann::ordered_json result = {
      {"bench", "dem-dt"},
      {"rayleigh_time_s", t_r},
      {"impact_speed_m_per_s", speed},
      {"oblique_angle_deg", oblique_deg},
      {"pile_grains", grains},
      {"peer", "liggghts 3.8.0 at 0.2 t_R: e = 0.093 (0.1), 0.508 (0.5)"},
      {"rows", rows},
      {"float_against_double", float_cost}};
  std::cout << result.dump() << std::endl;
  return 0;
}
