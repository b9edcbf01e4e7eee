// Truncated-Gaussian diameters and overlap-free random insertion (see grain_insertion.hpp).
#include "core/dem/grain_insertion.hpp"

#include "base/errors.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <unordered_map>
#include <vector>

namespace barchan {

double draw_diameter(const DiameterDistribution& dist, std::mt19937_64& rng) {
  if (dist.sd <= 0) return std::clamp(dist.mean, dist.min, dist.max);
  // Box-Muller from our own uniform draws, so the sequence does not depend on the standard
  // library's normal_distribution.
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int tries = 0; tries < 100000; ++tries) {
    const double u1 = 1.0 - unit(rng), u2 = unit(rng);
    const double z = std::sqrt(-2 * std::log(u1)) * std::cos(2 * M_PI * u2);
    const double d = dist.mean + dist.sd * z;
    if (d >= dist.min && d <= dist.max) return d;
  }
  throw InputError(fmt::format(
      "grains: the diameter distribution N({:g}, {:g}) truncated to [{:g}, {:g}] m is (almost) "
      "empty",
      dist.mean, dist.sd, dist.min, dist.max));
}

bool InsertionRegion::contains_sphere(const std::array<double, 3>& p, double r) const {
  switch (shape) {
    case Shape::box:
      for (int a = 0; a < 3; ++a)
        if (p[a] - r < lo[a] || p[a] + r > hi[a]) return false;
      return true;
    case Shape::cylinder: {
      if (p[1] - r < base_y || p[1] + r > base_y + height) return false;
      return std::hypot(p[0] - center_x, p[2] - center_z) + r <= radius;
    }
    case Shape::cone: {
      // Inside the cone y <= base_y + height (1 - rho / radius) with a margin r measured normal to
      // the slanted surface, and above the base.
      if (p[1] - r < base_y) return false;
      const double rho = std::hypot(p[0] - center_x, p[2] - center_z);
      const double slant = std::hypot(radius, height);
      const double distance_inside = (height * (radius - rho) - radius * (p[1] - base_y)) / slant;
      return distance_inside >= r;
    }
  }
  return false;
}

std::array<double, 3> InsertionRegion::bounding_lo() const {
  if (shape == Shape::box) return lo;
  return {center_x - radius, base_y, center_z - radius};
}

std::array<double, 3> InsertionRegion::bounding_hi() const {
  if (shape == Shape::box) return hi;
  return {center_x + radius, base_y + height, center_z + radius};
}

std::string InsertionRegion::describe() const {
  switch (shape) {
    case Shape::box:
      return fmt::format("box [{:g}, {:g}] x [{:g}, {:g}] x [{:g}, {:g}] m", lo[0], hi[0], lo[1],
                         hi[1], lo[2], hi[2]);
    case Shape::cylinder:
      return fmt::format("cylinder r = {:g} m, h = {:g} m at (x, z) = ({:g}, {:g}) m", radius,
                         height, center_x, center_z);
    case Shape::cone:
      return fmt::format("cone R = {:g} m, h = {:g} m at (x, z) = ({:g}, {:g}) m", radius, height,
                         center_x, center_z);
  }
  return "?";
}

namespace {

// A hash grid of grain spheres for overlap queries during insertion.
class SphereHash {
 public:
  explicit SphereHash(double cell) : cell_(cell) {}
  void add(const std::array<double, 3>& p, double r) {
    cells_[key(cell_of(p))].push_back(spheres_.size());
    spheres_.push_back({p[0], p[1], p[2], r});
    max_radius_ = std::max(max_radius_, r);
  }
  bool overlaps(const std::array<double, 3>& p, double r) const {
    const auto c = cell_of(p);
    const int reach = static_cast<int>(std::ceil((r + max_radius_) / cell_));
    for (int dx = -reach; dx <= reach; ++dx)
      for (int dy = -reach; dy <= reach; ++dy)
        for (int dz = -reach; dz <= reach; ++dz) {
          const auto it = cells_.find(key({c[0] + dx, c[1] + dy, c[2] + dz}));
          if (it == cells_.end()) continue;
          for (const std::size_t k : it->second) {
            const auto& s = spheres_[k];
            const double d2 = (s[0] - p[0]) * (s[0] - p[0]) + (s[1] - p[1]) * (s[1] - p[1]) +
                              (s[2] - p[2]) * (s[2] - p[2]);
            if (d2 < (s[3] + r) * (s[3] + r)) return true;
          }
        }
    return false;
  }

 private:
  std::array<long long, 3> cell_of(const std::array<double, 3>& p) const {
    return {static_cast<long long>(std::floor(p[0] / cell_)),
            static_cast<long long>(std::floor(p[1] / cell_)),
            static_cast<long long>(std::floor(p[2] / cell_))};
  }
  static long long key(const std::array<long long, 3>& c) {
    return (c[0] * 73856093LL) ^ (c[1] * 19349663LL) ^ (c[2] * 83492791LL);
  }
  double cell_;
  double max_radius_ = 0;
  std::vector<std::array<double, 4>> spheres_;
  std::unordered_map<long long, std::vector<std::size_t>> cells_;
};

}  // namespace

void insert_grains(HostGrains& grains, const InsertionRequest& request) {
  const auto& dist = request.diameters;
  if (!(dist.min > 0 && dist.min <= dist.mean && dist.mean <= dist.max))
    throw InputError(
        fmt::format("grains: diameters need 0 < min <= mean <= max (got {:g}, {:g}, "
                    "{:g} m)",
                    dist.min, dist.mean, dist.max));
  std::mt19937_64 rng(request.seed);
  SphereHash hash(dist.max);
  for (std::size_t i = 0; i < grains.size(); ++i) hash.add(grains.x[i], grains.radius[i]);
  const auto lo = request.region.bounding_lo(), hi = request.region.bounding_hi();
  std::uniform_real_distribution<double> ux(lo[0], hi[0]), uy(lo[1], hi[1]), uz(lo[2], hi[2]);
  for (long long placed = 0; placed < request.count; ++placed) {
    const double r = 0.5 * draw_diameter(dist, rng);
    bool done = false;
    for (int attempt = 0; attempt < request.attempts_per_grain && !done; ++attempt) {
      const std::array<double, 3> p{ux(rng), uy(rng), uz(rng)};
      if (!request.region.contains_sphere(p, r) || hash.overlaps(p, r)) continue;
      hash.add(p, r);
      grains.add(p, r, request.fixed ? std::array<double, 3>{} : request.velocity, {0, 0, 0},
                 request.tag, request.fixed);
      done = true;
    }
    if (!done)
      throw InputError(fmt::format(
          "grains: could place only {} of {} grains without overlap in the {}; enlarge the "
          "region or insert fewer grains",
          placed, request.count, request.region.describe()));
  }
}

}  // namespace barchan
