// The cuts of the DEM's spatial decomposition (see grain_decomposition.hpp).
#include "core/dem/grain_decomposition.hpp"

#include "core/system/parallel.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace barchan {

namespace {

constexpr int histogram_bins = 4096;
constexpr int axis_x = 0, axis_z = 2;

int bin_of(double c, double lo, double hi) {
  const int b = static_cast<int>(std::floor((c - lo) / (hi - lo) * histogram_bins));
  return std::clamp(b, 0, histogram_bins - 1);
}

// parts + 1 planes that split the counts h (histogram_bins bins over [lo, hi]) into parts of equal
// count, interpolating within a bin; the ends are lo and hi.
std::vector<double> equal_count_cuts(const double* h, int parts, double lo, double hi) {
  std::vector<double> cuts(parts + 1, lo);
  cuts[parts] = hi;
  double total = 0;
  for (int b = 0; b < histogram_bins; ++b) total += h[b];
  const double width = (hi - lo) / histogram_bins;
  double below = 0;
  int b = 0;
  for (int k = 1; k < parts; ++k) {
    const double target = total * k / parts;
    while (b < histogram_bins - 1 && below + h[b] < target) below += h[b++];
    const double inside = h[b] > 0 ? std::clamp((target - below) / h[b], 0.0, 1.0) : 0.0;
    cuts[k] = std::max(cuts[k - 1], lo + (b + inside) * width);
  }
  return cuts;
}

// Distance from c to [a, b] along an axis of the box (a circle of the box's length when periodic).
double axis_distance(const kernels::dem::Box& box, int axis, double c, double a, double b) {
  if (c >= a && c <= b) return 0;
  if (!box.periodic[axis]) return c < a ? a - c : c - b;
  const double length = box.length(axis);
  if (b - a >= length) return 0;
  const auto wrap = [length](double d) { return d - length * std::floor(d / length); };
  return std::min(wrap(a - c), wrap(c - b));
}

// The index k with cuts[k] <= c < cuts[k + 1], the end parts taking what lies beyond the ends.
int part_of(const std::vector<double>& cuts, double c) {
  const auto above = std::upper_bound(cuts.begin() + 1, cuts.end() - 1, c);
  return static_cast<int>(above - (cuts.begin() + 1));
}

}  // namespace

GrainDecomposition::GrainDecomposition(const kernels::dem::Box& box, int ranks)
    : box_(box), columns_(ranks), rows_(1) {
  if (ranks < 1) throw std::logic_error("GrainDecomposition: at least one rank");
}

void GrainDecomposition::balance(const std::vector<double>& x, const std::vector<double>& z) {
  const int ranks = columns_ * rows_;
  const double lo_x = box_.lo[axis_x], hi_x = box_.hi[axis_x];
  const double lo_z = box_.lo[axis_z], hi_z = box_.hi[axis_z];
  if (!balanced()) {
    // The grid: columns x rows = ranks with the least cut area, (columns - 1) planes across the
    // grains' z extent and (rows - 1) across their x extent, per unit of height.
    double x_min = std::numeric_limits<double>::max(), x_max = -x_min;
    double z_min = x_min, z_max = -x_min;
    for (std::size_t i = 0; i < x.size(); ++i) {
      x_min = std::min(x_min, x[i]);
      x_max = std::max(x_max, x[i]);
      z_min = std::min(z_min, z[i]);
      z_max = std::max(z_max, z[i]);
    }
    const double extent_x = parallel::max(x_max) + parallel::max(-x_min);
    const double extent_z = parallel::max(z_max) + parallel::max(-z_min);
    double best = std::numeric_limits<double>::max();
    for (int c = 1; c <= ranks; ++c) {
      if (ranks % c != 0) continue;
      const int r = ranks / c;
      const double area = (c - 1) * extent_z + (r - 1) * extent_x;
      if (area < best - 1e-12 * (extent_x + extent_z)) {
        best = area;
        columns_ = c;
        rows_ = r;
      }
    }
  }
  std::vector<double> histogram(histogram_bins, 0.0);
  for (double c : x) histogram[bin_of(c, lo_x, hi_x)] += 1;
  parallel::sum_in_place(histogram);
  x_cuts_ = equal_count_cuts(histogram.data(), columns_, lo_x, hi_x);
  std::vector<double> per_column(static_cast<std::size_t>(columns_) * histogram_bins, 0.0);
  for (std::size_t i = 0; i < x.size(); ++i)
    per_column[static_cast<std::size_t>(part_of(x_cuts_, x[i])) * histogram_bins +
               bin_of(z[i], lo_z, hi_z)] += 1;
  parallel::sum_in_place(per_column);
  z_cuts_.clear();
  for (int c = 0; c < columns_; ++c)
    z_cuts_.push_back(equal_count_cuts(
        per_column.data() + static_cast<std::size_t>(c) * histogram_bins, rows_, lo_z, hi_z));
}

int GrainDecomposition::owner(double x, double z) const {
  const int column = part_of(x_cuts_, x);
  return column * rows_ + part_of(z_cuts_[column], z);
}

bool GrainDecomposition::near(int r, double x, double z, double reach) const {
  const int column = r / rows_, row = r % rows_;
  // The outer sub-domains of a bounded axis reach to infinity (they own what lies beyond).
  const double inf = std::numeric_limits<double>::infinity();
  const auto bound = [&](const std::vector<double>& cuts, int k, int axis, bool upper) {
    const int last = static_cast<int>(cuts.size()) - 1;
    if (!box_.periodic[axis] && (upper ? k + 1 == last : k == 0)) return upper ? inf : -inf;
    return cuts[upper ? k + 1 : k];
  };
  const double dx = axis_distance(box_, axis_x, x, bound(x_cuts_, column, axis_x, false),
                                  bound(x_cuts_, column, axis_x, true));
  if (dx >= reach) return false;
  const std::vector<double>& zc = z_cuts_[column];
  return axis_distance(box_, axis_z, z, bound(zc, row, axis_z, false),
                       bound(zc, row, axis_z, true)) < reach;
}

std::vector<int> GrainDecomposition::neighbours(int r, double reach) const {
  std::vector<int> near_ranks;
  if (!balanced()) {  // no cuts yet: every other rank
    for (int s = 0; s < ranks(); ++s)
      if (s != r) near_ranks.push_back(s);
    return near_ranks;
  }
  const double inf = std::numeric_limits<double>::infinity();
  // Rank s's extent along an axis: its cuts, the outer ones of a bounded axis to infinity.
  const auto extent = [&](const std::vector<double>& cuts, int k, int axis) {
    const int last = static_cast<int>(cuts.size()) - 1;
    const bool bounded = !box_.periodic[axis];
    return std::pair{bounded && k == 0 ? -inf : cuts[k],
                     bounded && k + 1 == last ? inf : cuts[k + 1]};
  };
  // The gap between two extents along an axis, the shorter way round a periodic one.
  const auto gap = [&](std::pair<double, double> a, std::pair<double, double> b, int axis) {
    double g = std::max({0.0, b.first - a.second, a.first - b.second});
    if (box_.periodic[axis]) {
      const double length = box_.hi[axis] - box_.lo[axis];
      for (const double shift : {-length, length})
        g = std::min(g, std::max({0.0, b.first + shift - a.second, a.first - b.second - shift}));
    }
    return g;
  };
  const int column = r / rows_, row = r % rows_;
  const auto rx = extent(x_cuts_, column, axis_x), rz = extent(z_cuts_[column], row, axis_z);
  for (int s = 0; s < ranks(); ++s) {
    if (s == r) continue;
    const int c = s / rows_, w = s % rows_;
    if (gap(rx, extent(x_cuts_, c, axis_x), axis_x) < reach &&
        gap(rz, extent(z_cuts_[c], w, axis_z), axis_z) < reach)
      near_ranks.push_back(s);
  }
  return near_ranks;
}

std::vector<double> GrainDecomposition::sub_domain(int r) const {
  const int column = r / rows_, row = r % rows_;
  return {x_cuts_[column], x_cuts_[column + 1], z_cuts_[column][row], z_cuts_[column][row + 1]};
}

std::vector<std::string> GrainDecomposition::describe(
    const std::vector<std::string>& per_rank) const {
  std::vector<std::string> lines{fmt::format("{} x {} sub-domains (x, z)", columns_, rows_)};
  if (!balanced()) return lines;
  for (int r = 0; r < ranks(); ++r) {
    const std::vector<double> d = sub_domain(r);
    lines.push_back(fmt::format("rank {}: x [{:.4g}, {:.4g}) z [{:.4g}, {:.4g}) m{}", r, d[0], d[1],
                                d[2], d[3],
                                r < static_cast<int>(per_rank.size()) ? per_rank[r] : ""));
  }
  return lines;
}

double grain_imbalance(long long owned) {
  const long long most = parallel::max(owned);
  const long long total = parallel::sum(owned);
  return total > 0 ? static_cast<double>(most) * parallel::size() / static_cast<double>(total) : 1;
}

}  // namespace barchan
