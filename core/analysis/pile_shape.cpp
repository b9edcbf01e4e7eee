// Pile shapes from the grains (see pile_shape.hpp).
#include "core/analysis/pile_shape.hpp"

#include <algorithm>
#include <cmath>
#include <map>

namespace barchan {

std::vector<PileShape> pile_shapes(const HostGrains& g) {
  std::map<int, std::vector<std::size_t>> by_tag;
  for (std::size_t i = 0; i < g.size(); ++i)
    if (!g.fixed[i]) by_tag[g.tag[i]].push_back(i);
  std::vector<PileShape> shapes;
  for (const auto& [tag, members] : by_tag) {
    PileShape p;
    p.tag = tag;
    p.grains = static_cast<long long>(members.size());
    double volume = 0, mean_radius = 0, top = -INFINITY, bottom = INFINITY;
    for (const std::size_t i : members) {
      const double r = g.radius[i], w = r * r * r;
      volume += w;
      p.centroid_x += w * g.x[i][0];
      p.centroid_z += w * g.x[i][2];
      mean_radius += r;
      top = std::max(top, g.x[i][1] + r);
      bottom = std::min(bottom, g.x[i][1] - r);
    }
    p.centroid_x /= volume;
    p.centroid_z /= volume;
    mean_radius /= static_cast<double>(members.size());
    std::vector<double> distance;
    distance.reserve(members.size());
    for (const std::size_t i : members)
      distance.push_back(std::hypot(g.x[i][0] - p.centroid_x, g.x[i][2] - p.centroid_z));
    const auto q99 = distance.begin() + static_cast<std::ptrdiff_t>(0.99 * (distance.size() - 1));
    std::nth_element(distance.begin(), q99, distance.end());
    p.radius = *q99 + mean_radius;
    p.height = top - bottom;
    shapes.push_back(p);
  }
  return shapes;
}

nlohmann::ordered_json pile_shapes_report(const HostGrains& grains) {
  nlohmann::ordered_json piles = nlohmann::ordered_json::array();
  for (const PileShape& p : pile_shapes(grains))
    piles.push_back({{"tag", p.tag},
                     {"grains", p.grains},
                     {"centroid_x_m", p.centroid_x},
                     {"centroid_z_m", p.centroid_z},
                     {"radius_m", p.radius},
                     {"height_m", p.height}});
  return piles;
}

}  // namespace barchan
