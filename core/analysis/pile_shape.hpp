// The shape of each pile of a grain set (grains grouped by origin tag, fixed grains left out): its
// grain count, mass centroid, radius and height, as the pile scenes report them in summary.json.
// A pile is assumed not to straddle a periodic boundary (its centroid would be meaningless).
#pragma once

#include "core/dem/grain_set.hpp"

#include <nlohmann/json.hpp>

#include <vector>

namespace barchan {

struct PileShape {
  int tag = 0;
  long long grains = 0;
  double centroid_x = 0, centroid_z = 0;  // of the grain volumes [m]
  // Horizontal distance from the centroid within which 99 % of the grain centres lie, plus the mean
  // grain radius, so a pile's outermost grains count by their edge [m].
  double radius = 0;
  // Highest grain top above the lowest grain bottom of the pile [m].
  double height = 0;
};

// One PileShape per tag that has free grains, ordered by tag.
std::vector<PileShape> pile_shapes(const HostGrains& grains);
// The same as summary.json's results.grains.piles: one object per pile.
nlohmann::ordered_json pile_shapes_report(const HostGrains& grains);

}  // namespace barchan
