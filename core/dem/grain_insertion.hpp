// Creating grains: diameters from a truncated Gaussian (seeded, so the same seed gives the same
// grains) and random sequential insertion without overlaps into a region (box, cylinder, cone;
// the cylinder and cone stand on the plane y = y0 with their axis along y).
#pragma once

#include "core/dem/grain_set.hpp"

#include <array>
#include <cstdint>
#include <random>
#include <string>

namespace barchan {

struct DiameterDistribution {
  double mean, sd, min, max;  // [m]; the Gaussian N(mean, sd) truncated to [min, max]
};

// Draws one diameter by rejection from the truncated Gaussian.
double draw_diameter(const DiameterDistribution& dist, std::mt19937_64& rng);

struct InsertionRegion {
  enum class Shape { box, cylinder, cone } shape = Shape::box;
  std::array<double, 3> lo{0, 0, 0}, hi{0, 0, 0};  // box
  double center_x = 0, center_z = 0;               // cylinder and cone axis
  double base_y = 0, height = 0, radius = 0;       // cylinder and cone (radius at the base)
  bool contains_sphere(const std::array<double, 3>& p, double r) const;
  std::array<double, 3> bounding_lo() const;
  std::array<double, 3> bounding_hi() const;
  std::string describe() const;
};

struct InsertionRequest {
  long long count;
  DiameterDistribution diameters;
  InsertionRegion region;
  std::array<double, 3> velocity{0, 0, 0};  // given to every grain [m/s]
  int tag = 0;                              // origin tag of the new grains
  std::uint64_t seed = 1;
  int attempts_per_grain = 2000;
  bool fixed = false;  // the new grains never move
};

// Adds request.count grains to `grains` inside the region without overlapping each other or the
// grains already there. Throws InputError when the region cannot take them.
void insert_grains(HostGrains& grains, const InsertionRequest& request);

}  // namespace barchan
