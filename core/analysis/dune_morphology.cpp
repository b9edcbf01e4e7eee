// Dune detection, tracking and measures (see dune_morphology.hpp).
#include "core/analysis/dune_morphology.hpp"

#include "base/errors.hpp"
#include "core/analysis/pile_shape.hpp"
#include "core/io/archive.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>

namespace barchan {

namespace {

constexpr double pi = 3.14159265358979323846;
constexpr double nan = std::numeric_limits<double>::quiet_NaN();

// The dune with the most votes (its grains), -1 when there are none.
int most_voted(const std::map<int, long long>& votes) {
  const auto best = std::max_element(
      votes.begin(), votes.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
  return best == votes.end() ? -1 : best->first;
}

// `v` moved into [lo, lo + period).
double wrap_into(double v, double lo, double period) {
  const double r = std::fmod(v - lo, period);
  return lo + (r < 0 ? r + period : r);
}

}  // namespace

DuneTracker::DuneTracker(const DuneMapSettings& settings) : settings_(settings) {
  if (!(settings.cell > 0) || !(settings.min_height > 0))
    throw InputError(
        fmt::format("dune map: the cell ({:g} m) and the minimum height ({:g} m) must "
                    "be positive",
                    settings.cell, settings.min_height));
  set_cells();
}

void DuneTracker::set_cells() {
  const double lx = settings_.box_hi[0] - settings_.box_lo[0];
  const double lz = settings_.box_hi[2] - settings_.box_lo[2];
  cells_x_ = std::max(1, static_cast<int>(std::ceil(lx / settings_.cell - 1e-9)));
  cells_z_ = std::max(1, static_cast<int>(std::ceil(lz / settings_.cell - 1e-9)));
}

std::vector<DuneTracker::Component> DuneTracker::components(const HostGrains& g,
                                                            std::vector<int>& component,
                                                            std::vector<double>& top) const {
  const DuneMapSettings& s = settings_;
  const auto cells = static_cast<std::size_t>(cells_x_) * static_cast<std::size_t>(cells_z_);
  auto cell_of = [&](std::size_t i) -> long {
    const int cx = std::clamp(static_cast<int>(std::floor((g.x[i][0] - s.box_lo[0]) / s.cell)), 0,
                              cells_x_ - 1);
    const int cz = std::clamp(static_cast<int>(std::floor((g.x[i][2] - s.box_lo[2]) / s.cell)), 0,
                              cells_z_ - 1);
    return static_cast<long>(cx) * cells_z_ + cz;
  };
  top.assign(cells, -std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i < g.size(); ++i)
    if (!g.fixed[i]) {
      double& t = top[static_cast<std::size_t>(cell_of(i))];
      t = std::max(t, g.x[i][1] + g.radius[i] - s.floor);
    }

  // 4-connected components of the dune cells, by a flood fill with wrap on periodic axes.
  component.assign(cells, -1);
  int count = 0;
  std::vector<long> stack;
  for (std::size_t c0 = 0; c0 < cells; ++c0) {
    if (component[c0] >= 0 || top[c0] < s.min_height) continue;
    component[c0] = count;
    stack.assign(1, static_cast<long>(c0));
    while (!stack.empty()) {
      const long c = stack.back();
      stack.pop_back();
      const int cx = static_cast<int>(c / cells_z_), cz = static_cast<int>(c % cells_z_);
      const int step[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
      for (const auto& d : step) {
        int nx = cx + d[0], nz = cz + d[1];
        if (nx < 0 || nx >= cells_x_) {
          if (!s.periodic_x) continue;
          nx = (nx + cells_x_) % cells_x_;
        }
        if (nz < 0 || nz >= cells_z_) {
          if (!s.periodic_z) continue;
          nz = (nz + cells_z_) % cells_z_;
        }
        const auto n = static_cast<std::size_t>(nx) * cells_z_ + static_cast<std::size_t>(nz);
        if (component[n] < 0 && top[n] >= s.min_height) {
          component[n] = count;
          stack.push_back(static_cast<long>(n));
        }
      }
    }
    ++count;
  }

  std::vector<Component> found(static_cast<std::size_t>(count));
  for (std::size_t i = 0; i < g.size(); ++i)
    if (!g.fixed[i])
      if (const int c = component[static_cast<std::size_t>(cell_of(i))]; c >= 0)
        found[static_cast<std::size_t>(c)].members.push_back(i);
  // Drop the small ones and renumber the cells' components to match.
  std::vector<int> kept(found.size(), -1);
  std::vector<Component> dunes;
  for (std::size_t c = 0; c < found.size(); ++c)
    if (static_cast<long long>(found[c].members.size()) >= s.min_grains) {
      kept[c] = static_cast<int>(dunes.size());
      dunes.push_back(std::move(found[c]));
    }
  for (int& c : component)
    if (c >= 0) c = kept[static_cast<std::size_t>(c)];
  return dunes;
}

void DuneTracker::name_initial_dunes(const HostGrains& g, std::vector<Component>& found) {
  const std::vector<PileShape> piles = pile_shapes(g);
  std::vector<std::size_t> by_x(piles.size());
  std::iota(by_x.begin(), by_x.end(), 0);
  std::sort(by_x.begin(), by_x.end(), [&](std::size_t a, std::size_t b) {
    return piles[a].centroid_x < piles[b].centroid_x;
  });
  std::map<int, int> name_of_tag;
  for (std::size_t k = 0; k < by_x.size(); ++k) {
    const PileShape& p = piles[by_x[k]];
    names_.push_back(piles.size() == 1   ? std::string("dune")
                     : piles.size() == 2 ? std::string(k == 0 ? "up" : "down")
                                         : fmt::format("dune_{}", k));
    pile_tag_.push_back(p.tag);
    origin_.push_back({p.centroid_x, p.centroid_z});
    initial_count_.push_back(p.grains);
    initial_radius_.push_back(p.radius);
    name_of_tag[p.tag] = static_cast<int>(k);
  }
  // A component is the pile most of its grains came from.
  for (Component& c : found) {
    std::map<int, long long> votes;
    for (const std::size_t i : c.members)
      if (const auto t = name_of_tag.find(g.tag[i]); t != name_of_tag.end()) ++votes[t->second];
    c.name = most_voted(votes);
  }
}

void DuneTracker::name_by_previous_labels(const HostGrains& g, std::vector<Component>& found) {
  for (Component& c : found) {
    std::map<int, long long> votes;
    for (const std::size_t i : c.members)
      if (const auto l = label_of_id_.find(g.id[i]); l != label_of_id_.end()) ++votes[l->second];
    c.name = most_voted(votes);
  }
}

DuneMeasure DuneTracker::measure_component(const HostGrains& g, const Component& c,
                                           int dune) const {
  const DuneMapSettings& s = settings_;
  const double lx = s.box_hi[0] - s.box_lo[0], lz = s.box_hi[2] - s.box_lo[2];
  DuneMeasure m;
  m.name = names_[static_cast<std::size_t>(dune)];
  m.pile_tag = pile_tag_[static_cast<std::size_t>(dune)];
  m.grains = static_cast<long long>(c.members.size());
  // Positions relative to the members' circular mean on a periodic axis, moved to the nearest
  // image: a dune that straddles the boundary stays whole (as long as it is narrower than the box).
  auto reference = [&](int axis, double period, bool periodic) {
    if (!periodic) return 0.0;
    double cos_sum = 0, sin_sum = 0;
    for (const std::size_t i : c.members) {
      const double angle = 2 * pi * g.x[i][axis] / period;
      cos_sum += std::cos(angle);
      sin_sum += std::sin(angle);
    }
    return std::atan2(sin_sum, cos_sum) / (2 * pi) * period;
  };
  const double ref_x = reference(0, lx, s.periodic_x), ref_z = reference(2, lz, s.periodic_z);
  double sx = 0, sz = 0, lo_x = INFINITY, hi_x = -INFINITY, lo_z = INFINITY, hi_z = -INFINITY;
  double top = -INFINITY, crest_dx = 0;
  for (const std::size_t i : c.members) {
    const double r = g.radius[i], mass = s.density * 4.0 / 3.0 * pi * r * r * r;
    const double dx = minimal_image(g.x[i][0] - ref_x, lx, s.periodic_x);
    const double dz = minimal_image(g.x[i][2] - ref_z, lz, s.periodic_z);
    m.mass += mass;
    sx += mass * dx;
    sz += mass * dz;
    lo_x = std::min(lo_x, dx - r);
    hi_x = std::max(hi_x, dx + r);
    lo_z = std::min(lo_z, dz - r);
    hi_z = std::max(hi_z, dz + r);
    if (g.x[i][1] + r > top) {
      top = g.x[i][1] + r;
      crest_dx = dx;
    }
  }
  m.crest_x = ref_x + crest_dx;
  if (s.periodic_x) m.crest_x = wrap_into(m.crest_x, s.box_lo[0], lx);
  m.centroid_x = ref_x + sx / m.mass;
  m.centroid_z = ref_z + sz / m.mass;
  if (s.periodic_x) m.centroid_x = wrap_into(m.centroid_x, s.box_lo[0], lx);
  if (s.periodic_z) m.centroid_z = wrap_into(m.centroid_z, s.box_lo[2], lz);
  const auto& origin = origin_[static_cast<std::size_t>(dune)];
  m.displacement_x = minimal_image(m.centroid_x - origin[0], lx, s.periodic_x);
  m.displacement_z = minimal_image(m.centroid_z - origin[1], lz, s.periodic_z);
  m.length = hi_x - lo_x;
  m.width = hi_z - lo_z;
  m.height = top - s.floor;
  return m;
}

void DuneTracker::add_separations(std::vector<DuneMeasure>& dunes) const {
  const double lx = settings_.box_hi[0] - settings_.box_lo[0];
  const double lz = settings_.box_hi[2] - settings_.box_lo[2];
  for (DuneMeasure& a : dunes) {
    a.separation = nan;
    if (a.grains == 0) continue;
    for (const DuneMeasure& b : dunes) {
      if (&a == &b || b.grains == 0) continue;
      const double d =
          std::hypot(minimal_image(b.centroid_x - a.centroid_x, lx, settings_.periodic_x),
                     minimal_image(b.centroid_z - a.centroid_z, lz, settings_.periodic_z));
      if (!(d >= a.separation)) a.separation = d;  // NaN compares false: the first one sets it
    }
  }
}

void DuneTracker::add_celerities(double time, std::vector<DuneMeasure>& dunes) {
  const double lx = settings_.box_hi[0] - settings_.box_lo[0];
  const double window = settings_.celerity_window;
  for (std::size_t n = 0; n < dunes.size(); ++n)
    if (dunes[n].grains > 0)
      rows_.push_back({static_cast<double>(n), time, dunes[n].displacement_x});
  if (window > 0)
    rows_.erase(std::remove_if(rows_.begin(), rows_.end(),
                               [&](const auto& r) { return r[1] < time - window; }),
                rows_.end());
  for (std::size_t n = 0; n < dunes.size(); ++n) {
    // Least squares of x(t) over this dune's rows, x unwrapped row to row across a periodic x.
    std::vector<std::array<double, 2>> points;
    for (const auto& r : rows_) {
      if (r[0] != static_cast<double>(n)) continue;
      const double x = points.empty() ? r[2]
                                      : points.back()[1] + minimal_image(r[2] - points.back()[1],
                                                                         lx, settings_.periodic_x);
      points.push_back({r[1], x});
    }
    dunes[n].celerity = nan;
    if (dunes[n].grains == 0 || points.size() < 2) continue;  // absent now, or too few rows
    double mean_t = 0, mean_x = 0;
    for (const auto& p : points) mean_t += p[0], mean_x += p[1];
    mean_t /= static_cast<double>(points.size());
    mean_x /= static_cast<double>(points.size());
    double stt = 0, stx = 0;
    for (const auto& p : points) {
      stt += (p[0] - mean_t) * (p[0] - mean_t);
      stx += (p[0] - mean_t) * (p[1] - mean_x);
    }
    if (stt > 0) dunes[n].celerity = stx / stt;
  }
}

std::vector<DuneMeasure> DuneTracker::measure(const HostGrains& g, double time) {
  std::vector<int> cell_component;
  std::vector<Component> found = components(g, cell_component, cell_top_);
  for (double& t : cell_top_) t = std::max(t, 0.0);  // empty cells: 0 (finite for checkpoints)
  if (!started_) {
    name_initial_dunes(g, found);
    started_ = true;
  } else {
    name_by_previous_labels(g, found);
  }
  // One component per name: the largest claimant keeps it.
  const std::size_t dunes = names_.size();
  std::vector<int> holder(dunes, -1);
  auto claim = [&](std::size_t k, int n) {
    int& h = holder[static_cast<std::size_t>(n)];
    if (h < 0 || found[k].members.size() > found[static_cast<std::size_t>(h)].members.size())
      h = static_cast<int>(k);
  };
  for (std::size_t k = 0; k < found.size(); ++k)
    if (found[k].name >= 0) claim(k, found[k].name);
  // A name left without a component (its dune merged with the other for a while, or fell below
  // min_grains) goes back to a component nobody holds whose grains mostly came from its pile, so
  // two dunes that touched and parted get both their names again.
  std::map<int, int> name_of_tag;
  for (std::size_t n = 0; n < dunes; ++n) name_of_tag[pile_tag_[n]] = static_cast<int>(n);
  for (std::size_t k = 0; k < found.size(); ++k) {
    const bool held = found[k].name >= 0 &&
                      holder[static_cast<std::size_t>(found[k].name)] == static_cast<int>(k);
    if (held) continue;
    std::map<int, long long> votes;
    for (const std::size_t i : found[k].members)
      if (const auto t = name_of_tag.find(g.tag[i]); t != name_of_tag.end()) ++votes[t->second];
    const int n = most_voted(votes);
    if (n >= 0 && holder[static_cast<std::size_t>(n)] < 0) claim(k, n);
  }

  std::vector<int> dune_of_component(found.size(), -1);
  for (std::size_t n = 0; n < dunes; ++n)
    if (holder[n] >= 0)
      dune_of_component[static_cast<std::size_t>(holder[n])] = static_cast<int>(n);
  cell_dune_.assign(cell_component.size(), -1);
  for (std::size_t c = 0; c < cell_component.size(); ++c)
    if (cell_component[c] >= 0)
      cell_dune_[c] = dune_of_component[static_cast<std::size_t>(cell_component[c])];
  ++measures_;

  std::vector<int> grain_dune(g.size(), -1);
  label_of_id_.clear();
  for (std::size_t n = 0; n < dunes; ++n)
    if (holder[n] >= 0)
      for (const std::size_t i : found[static_cast<std::size_t>(holder[n])].members) {
        grain_dune[i] = static_cast<int>(n);
        label_of_id_[g.id[i]] = static_cast<int>(n);
      }

  std::map<int, long long> count_of_tag;
  for (std::size_t i = 0; i < g.size(); ++i)
    if (!g.fixed[i]) ++count_of_tag[g.tag[i]];
  std::vector<DuneMeasure> out;
  for (std::size_t n = 0; n < dunes; ++n) {
    DuneMeasure m;
    if (holder[n] >= 0) {
      m = measure_component(g, found[static_cast<std::size_t>(holder[n])], static_cast<int>(n));
    } else {
      m.name = names_[n];
      m.pile_tag = pile_tag_[n];
      m.centroid_x = m.centroid_z = m.displacement_x = m.displacement_z = nan;
      m.length = m.width = m.height = m.crest_x = nan;
    }
    for (std::size_t i = 0; i < g.size(); ++i) {
      if (g.fixed[i]) continue;
      const int d = grain_dune[i];
      const bool own_pile = g.tag[i] == m.pile_tag;
      if (d == static_cast<int>(n) && !own_pile &&
          std::find(pile_tag_.begin(), pile_tag_.end(), g.tag[i]) != pile_tag_.end())
        ++m.received_from_other_piles;
      if (own_pile && d >= 0 && d != static_cast<int>(n)) ++m.lost_to_other_dunes;
    }
    m.lost_at_outlet = std::max(0LL, initial_count_[n] - count_of_tag[m.pile_tag]);
    out.push_back(m);
  }
  add_separations(out);
  add_celerities(time, out);
  return out;
}

void DuneTracker::serialize(Archive& a) {
  // The map's scales came from the scene's grains at the start: a resume keeps them even if the
  // initial_state file has changed since.
  a.value("dunes.cell", settings_.cell);
  a.value("dunes.min_height", settings_.min_height);
  if (a.loading()) set_cells();
  a.value("dunes.started", started_);
  a.lines("dunes.names", names_);
  a.values("dunes.pile_tags", pile_tag_);
  a.values("dunes.origins", origin_);
  a.values("dunes.initial_counts", initial_count_);
  a.values("dunes.initial_radii", initial_radius_);
  a.values("dunes.cell_dunes", cell_dune_);
  a.values("dunes.cell_tops", cell_top_);
  a.value("dunes.measures", measures_);
  // The labels in id order, so the file does not depend on the hash map's iteration order.
  std::vector<std::int64_t> ids;
  std::vector<int> dunes;
  if (a.saving()) {
    std::vector<std::pair<std::int64_t, int>> labels(label_of_id_.begin(), label_of_id_.end());
    std::sort(labels.begin(), labels.end());
    for (const auto& [id, dune] : labels) {
      ids.push_back(id);
      dunes.push_back(dune);
    }
  }
  a.values("dunes.celerity_rows", rows_);
  a.values("dunes.labelled_ids", ids);
  a.values("dunes.labels", dunes);
  if (a.loading()) {
    label_of_id_.clear();
    for (std::size_t k = 0; k < ids.size() && k < dunes.size(); ++k)
      label_of_id_[ids[k]] = dunes[k];
  }
}

std::string DuneTracker::csv_header() {
  return "time_s,dune,pile_tag,grains,mass_kg,centroid_x_m,centroid_z_m,displacement_x_m,"
         "displacement_z_m,length_m,width_m,height_m,received_from_other_piles,"
         "lost_to_other_dunes,lost_at_outlet,separation_m,celerity_m_s\n";
}

std::string DuneTracker::csv_rows(double time, const std::vector<DuneMeasure>& measures) {
  std::string rows;
  for (const DuneMeasure& m : measures)
    rows += fmt::format(
        "{:.12g},{},{},{},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{},{},{},{:.9g},"
        "{:.9g}\n",
        time, m.name, m.pile_tag, m.grains, m.mass, m.centroid_x, m.centroid_z, m.displacement_x,
        m.displacement_z, m.length, m.width, m.height, m.received_from_other_piles,
        m.lost_to_other_dunes, m.lost_at_outlet, m.separation, m.celerity);
  return rows;
}

}  // namespace barchan
