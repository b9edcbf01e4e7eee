// The DemEngine's spatial decomposition across MPI ranks (dem_engine.hpp, grain_decomposition.hpp;
// docs/numerics.md, "Spatial decomposition of the DEM"): which grains a rank keeps, their moves
// between ranks at rebuilds with their contact and wall history, and the ghosts' refresh before
// every force evaluation. Host code: the rows travel as bytes through parallel::exchange.
#include "base/errors.hpp"
#include "core/dem/dem_engine.hpp"
#include "core/system/parallel.hpp"
#include "kernels/dem/gather.hpp"
#include "kernels/dem/integrate.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstring>
#include <limits>
#include <numeric>
#include <type_traits>
#include <unordered_map>

namespace barchan {

using namespace kernels::dem;

namespace {

template <class T>
void put(std::vector<char>& out, const T& value) {
  const char* p = reinterpret_cast<const char*>(&value);
  out.insert(out.end(), p, p + sizeof(T));
}

template <class T>
const char* get(const char* in, T& value) {
  std::memcpy(&value, in, sizeof(T));
  return in + sizeof(T);
}

// A list of trivially copyable entries: its count, then the entries.
template <class Entry>
void put_entries(std::vector<char>& out, const std::vector<Entry>& entries) {
  put(out, static_cast<int>(entries.size()));
  for (const Entry& e : entries) put(out, e);
}

template <class Entry>
const char* get_entries(const char* in, std::vector<Entry>& entries) {
  int count = 0;
  in = get(in, count);
  entries.resize(count);
  for (Entry& e : entries) in = get(in, e);
  return in;
}

// Row i of a host View of rank 1 to 3, element by element (any layout).
template <class View>
void put_row(const View& v, int i, std::vector<char>& out) {
  constexpr int rank = static_cast<int>(View::rank);
  if constexpr (rank == 1) {
    put(out, v(i));
  } else if constexpr (rank == 2) {
    for (std::size_t c = 0; c < v.extent(1); ++c) put(out, v(i, c));
  } else {
    for (std::size_t c = 0; c < v.extent(1); ++c)
      for (std::size_t d = 0; d < v.extent(2); ++d) put(out, v(i, c, d));
  }
}

template <class View>
const char* get_row(const View& v, int i, const char* in) {
  constexpr int rank = static_cast<int>(View::rank);
  if constexpr (rank == 1) {
    in = get(in, v(i));
  } else if constexpr (rank == 2) {
    for (std::size_t c = 0; c < v.extent(1); ++c) in = get(in, v(i, c));
  } else {
    for (std::size_t c = 0; c < v.extent(1); ++c)
      for (std::size_t d = 0; d < v.extent(2); ++d) in = get(in, v(i, c, d));
  }
  return in;
}

template <class View>
auto on_host(const View& v) {
  return Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), v);
}

// One contact's springs as a record carries them: the partner's id and the springs seen from
// the record's grain.
template <class Spring>
struct SpringEntry {
  std::int64_t partner;
  Spring shear[3], roll[3];
};

// A grain in transit: its fields in for_each_grain_field's order (x first), then optionally its
// wall-history row and its contact springs.
struct GrainRecords {
  std::vector<char> bytes;
  std::vector<std::size_t> start;  // of each record
  int size() const { return static_cast<int>(start.size()); }
  const char* at(int k) const { return bytes.data() + start[k]; }
  // The position at the head of record k.
  std::array<double, 3> position(int k) const {
    std::array<real, 3> x{};
    const char* p = at(k);
    for (int a = 0; a < 3; ++a) p = get(p, x[a]);
    return {x[0], x[1], x[2]};
  }
};

// Records laid end to end (as received) split at their boundaries; `skip` reads past one.
template <class Skip>
void split_records(const std::vector<char>& buffer, GrainRecords& into, Skip&& skip) {
  const char* p = buffer.data();
  const char* end = p + buffer.size();
  while (p < end) {
    into.start.push_back(into.bytes.size());
    const char* next = skip(p);
    into.bytes.insert(into.bytes.end(), p, next);
    p = next;
  }
}

// Bytes of one grain's fields as put_row writes them (for_each_grain_field's order).
std::size_t grain_row_bytes(const HostGrainViews& h) {
  std::size_t bytes = 0;
  for_each_grain_field(
      [&](const char*, const auto& view) {
        using View = std::decay_t<decltype(view)>;
        std::size_t elements = 1;
        for (int r = 1; r < static_cast<int>(View::rank); ++r) elements *= view.extent(r);
        bytes += elements * sizeof(typename View::value_type);
      },
      h);
  return bytes;
}

// Grain arrays of `rows` rows shaped like `like`'s (unset), with their host mirrors in `mirrors`.
GrainViews grains_like(const GrainViews& like, int rows, HostGrainViews& mirrors) {
  GrainViews g;
  g.count = mirrors.count = rows;
  for_each_grain_field(
      [&](const char*, const auto& old, auto& view, auto& mirror) {
        view = allocate_like(old, rows);
        mirror = Kokkos::create_mirror_view(view);
      },
      like, g, mirrors);
  return g;
}

// Springs per row as entries: the nonzero slots of a history's host copies (rows < rows).
template <class Entry, class IdView, class SpringView>
std::vector<std::vector<Entry>> spring_entries(const IdView& partner_id, const SpringView& shear,
                                               const SpringView& roll, int rows) {
  std::vector<std::vector<Entry>> entries(rows);
  for (int i = 0; i < rows; ++i)
    for (std::size_t s = 0; s < partner_id.extent(1); ++s) {
      Entry e{partner_id(i, s), {}, {}};
      if (e.partner < 0) continue;
      bool nonzero = false;
      for (int k = 0; k < 3; ++k) {
        e.shear[k] = shear(i, s, k);
        e.roll[k] = roll(i, s, k);
        nonzero = nonzero || e.shear[k] != 0 || e.roll[k] != 0;
      }
      if (nonzero) entries[i].push_back(e);
    }
  return entries;
}

// A history of `rows` rows holding `entries` (capacity: the most of any row, at least 1).
template <class History, class Entry>
History history_of(const std::vector<std::vector<Entry>>& entries) {
  std::size_t most = 1;
  for (const auto& row : entries) most = std::max(most, row.size());
  History h(static_cast<int>(entries.size()), static_cast<int>(most), false);
  const auto id = Kokkos::create_mirror_view(h.partner_id);
  const auto shear = Kokkos::create_mirror_view(h.shear);
  const auto roll = Kokkos::create_mirror_view(h.roll);
  using Spring = typename std::decay_t<decltype(shear)>::value_type;
  for (std::size_t i = 0; i < entries.size(); ++i)
    for (std::size_t s = 0; s < most; ++s) {
      const bool used = s < entries[i].size();
      id(i, s) = used ? entries[i][s].partner : -1;
      for (int k = 0; k < 3; ++k) {
        shear(i, s, k) = used ? entries[i][s].shear[k] : Spring(0);
        roll(i, s, k) = used ? entries[i][s].roll[k] : Spring(0);
      }
    }
  Kokkos::deep_copy(h.partner_id, id);
  Kokkos::deep_copy(h.shear, shear);
  Kokkos::deep_copy(h.roll, roll);
  return h;
}

}  // namespace

GrainSpan DemEngine::global_span(const GrainSpan& mine) const {
  if (!decomposed_) return mine;
  GrainSpan all = mine;
  for (int a = 0; a < 3; ++a) {
    all.lo[a] = parallel::min(mine.lo[a]);
    all.hi[a] = parallel::max(mine.hi[a]);
  }
  return all;
}

void DemEngine::keep_owned_grains() {
  const auto x = on_host(grains_.x);
  const int n = grains_.count;
  std::vector<double> xs(n), zs(n);
  for (int i = 0; i < n; ++i) {
    xs[i] = x(i, 0);
    zs[i] = x(i, 2);
  }
  decomposition_.balance(xs, zs);  // every rank holds every grain here: the counts scale alike
  const int me = parallel::rank();
  std::vector<int> kept;
  for (int i = 0; i < n; ++i)
    if (decomposition_.owner(xs[i], zs[i]) == me) kept.push_back(i);
  IntView order(Kokkos::view_alloc(Kokkos::WithoutInitializing, "dem::owned"), kept.size());
  const auto order_host = Kokkos::create_mirror_view(order);
  for (std::size_t k = 0; k < kept.size(); ++k) order_host(k) = kept[k];
  Kokkos::deep_copy(order, order_host);
  permute(order, static_cast<int>(kept.size()), LayoutChange::loaded);
  // The spares now hold every grain; decomposed, nothing gathers into them again (a migration
  // builds new arrays), so they are let go.
  const auto release = [](const char*, auto& spare) { spare = std::decay_t<decltype(spare)>(); };
  for_each_grain_field(release, spare_grains_);
  for_each_wall_history_field(release, spare_wall_history_);
  imbalance_ = grain_imbalance(grains_.count);
}

void DemEngine::redistribute(bool reorder) {
  const int me = parallel::rank(), ranks = parallel::size();
  const int n = grains_.count;
  grains_.ghosts = 0;
  const HostGrainViews h = host_mirror(grains_);
  const auto wall_shear = on_host(wall_history_.shear), wall_roll = on_host(wall_history_.roll);

  // Where each owned grain goes; new cuts first when the present ones would leave a rank with
  // more than rebalance_imbalance x the mean.
  std::vector<int> destination(n);
  const auto assign = [&]() {
    std::vector<double> per_rank(ranks, 0.0);
    for (int i = 0; i < n; ++i) {
      destination[i] = decomposition_.owner(h.x(i, 0), h.x(i, 2));
      per_rank[destination[i]] += 1;
    }
    parallel::sum_in_place(per_rank);
    const double total = std::accumulate(per_rank.begin(), per_rank.end(), 0.0);
    const double most = *std::max_element(per_rank.begin(), per_rank.end());
    return total > 0 ? most * ranks / total : 1.0;
  };
  imbalance_ = assign();
  if (imbalance_ > settings_.rebalance_imbalance) {
    std::vector<double> xs(n), zs(n);
    for (int i = 0; i < n; ++i) {
      xs[i] = h.x(i, 0);
      zs[i] = h.x(i, 2);
    }
    decomposition_.balance(xs, zs);
    ++rebalances_;
    imbalance_ = assign();
  }
  std::vector<int> kept;
  for (int i = 0; i < n; ++i)
    if (destination[i] == me) kept.push_back(i);
  // The ranks whose sub-domains come within reach of this one's: every ghost goes to one of them,
  // and so does every grain that moved less than the reach since the last cut. A grain bound
  // elsewhere (new cuts, a loaded checkpoint) sends every rank's migration through all of them.
  const std::vector<int> partners = decomposition_.neighbours(me, reach_);
  std::vector<char> partner(ranks, 0);
  for (const int r : partners) partner[r] = 1;
  bool stray = false;
  for (int i = 0; i < n; ++i) stray = stray || (destination[i] != me && !partner[destination[i]]);
  const bool among_partners = !parallel::any(stray);
  (among_partners ? migrations_among_neighbours_ : migrations_among_all_) += 1;

  with_history([&](auto& history) {
    using History = std::decay_t<decltype(history.current)>;
    using Spring = typename std::decay_t<decltype(history.current.shear)>::value_type;
    using Entry = SpringEntry<Spring>;
    // The springs that travel: a leaving grain's own, and, since a half list holds a pair of
    // owned grains in one row only, the mirror image for the other grain of every pair that a
    // leaving grain is part of (the springs seen from it are the negatives, bit for bit), unless
    // that grain's row holds the pair already (a full list; a loaded checkpoint): after the move
    // both ranks compute the pair, each from its own grain. A pair of two grains that stay keeps
    // its row. The pair's other grain is found by id among the owned rows (none: a ghost, whose
    // own rank holds its side).
    std::vector<std::vector<Entry>> carried(n), mirrored_here(n);
    const int old_rows = std::min(n, history.current.rows());
    const int old_capacity = history.current.capacity();
    if (old_rows > 0 && old_capacity > 0) {
      const auto partner_id = on_host(history.current.partner_id);
      const auto shear = on_host(history.current.shear), roll = on_host(history.current.roll);
      std::int64_t largest_id = -1;
      for (int i = 0; i < n; ++i) largest_id = std::max(largest_id, h.id(i));
      std::vector<int> row_of_id(static_cast<std::size_t>(largest_id + 1), -1);
      for (int i = 0; i < old_rows; ++i) row_of_id[h.id(i)] = i;
      const auto holds = [&](int row, std::int64_t id) {
        for (int s = 0; s < old_capacity; ++s)
          if (partner_id(row, s) == id) return true;
        return false;
      };
      for (int i = 0; i < old_rows; ++i) {
        const bool leaves = destination[i] != me;
        for (int s = 0; s < old_capacity; ++s) {
          const std::int64_t pid = partner_id(i, s);
          if (pid < 0) continue;
          const int j = pid <= largest_id ? row_of_id[pid] : -1;
          const bool partner_leaves = j >= 0 && destination[j] != me;
          if (!leaves && !partner_leaves) continue;
          Entry e{pid, {}, {}};
          bool nonzero = false;
          for (int k = 0; k < 3; ++k) {
            e.shear[k] = shear(i, s, k);
            e.roll[k] = roll(i, s, k);
            nonzero = nonzero || e.shear[k] != 0 || e.roll[k] != 0;
          }
          if (!nonzero) continue;
          if (leaves) carried[i].push_back(e);
          if (j < 0 || holds(j, h.id(i))) continue;
          Entry mirror{h.id(i), {}, {}};
          for (int k = 0; k < 3; ++k) {
            mirror.shear[k] = -e.shear[k];
            mirror.roll[k] = -e.roll[k];
          }
          (partner_leaves ? carried[j] : mirrored_here[j]).push_back(mirror);
        }
      }
    }

    // A record: the grain fields (for_each_grain_field's order, x first), the wall-history row,
    // the springs (count, entries). Ghosts carry the grain fields only.
    const std::size_t grain_bytes = grain_row_bytes(h);
    const std::size_t wall_bytes = 2 * walls_.count * 3 * sizeof(real);
    // The force contributions' per-grain rows (the coupling's samples and sums) travel after the
    // wall rows.
    const GrainColumns columns = contribution_columns();
    std::vector<decltype(on_host(RealView()))> scalars_h;
    std::vector<decltype(on_host(Vec3View()))> vectors_h;
    for (const RealView* c : columns.scalars) scalars_h.push_back(on_host(*c));
    for (const Vec3View* c : columns.vectors) vectors_h.push_back(on_host(*c));
    const std::size_t column_bytes =
        (columns.scalars.size() + 3 * columns.vectors.size()) * sizeof(real);
    std::vector<std::vector<char>> outgoing(ranks);
    for (int i = 0; i < n; ++i) {
      if (destination[i] == me) continue;
      std::vector<char>& out = outgoing[destination[i]];
      for_each_grain_field([&](const char*, const auto& view) { put_row(view, i, out); }, h);
      put_row(wall_shear, i, out);
      put_row(wall_roll, i, out);
      for (const auto& c : scalars_h) put_row(c, i, out);
      for (const auto& c : vectors_h) put_row(c, i, out);
      put_entries(out, carried[i]);
    }
    GrainRecords arrivals;
    const std::vector<std::vector<char>> arrived =
        among_partners ? parallel::exchange_among(partners, outgoing)
                       : parallel::exchange(outgoing);
    for (int r = 0; r < ranks; ++r)
      if (r != me)
        split_records(arrived[r], arrivals, [&](const char* p) {
          int count = 0;
          p = get(p + grain_bytes + wall_bytes + column_bytes, count);
          return p + count * sizeof(Entry);
        });

    // The new owned rows: the grains that stay (source >= 0, their old row), then the arrivals
    // (source -1 - k for record k); on a reorder sorted by the cell of the bins.
    const int owned = static_cast<int>(kept.size()) + arrivals.size();
    std::vector<int> source(kept);
    for (int k = 0; k < arrivals.size(); ++k) source.push_back(-1 - k);
    const auto position = [&](int src) {
      return src >= 0 ? std::array<double, 3>{h.x(src, 0), h.x(src, 1), h.x(src, 2)}
                      : arrivals.position(-1 - src);
    };
    if (reorder && owned > 0) {
      GrainSpan span;
      for (int a = 0; a < 3; ++a) {
        span.lo[a] = std::numeric_limits<real>::max();
        span.hi[a] = -span.lo[a];
      }
      std::vector<std::array<double, 3>> at(owned);
      for (int k = 0; k < owned; ++k) {
        at[k] = position(source[k]);
        for (int a = 0; a < 3; ++a) {
          span.lo[a] = std::min(span.lo[a], at[k][a]);
          span.hi[a] = std::max(span.hi[a], at[k][a]);
        }
      }
      const CellGrid grid = make_cell_grid(span, box_, reach_);
      std::vector<int> cell(owned), order(owned);
      for (int k = 0; k < owned; ++k)
        cell[k] = grid.flat(grid.axis_cell(0, at[k][0]), grid.axis_cell(1, at[k][1]),
                            grid.axis_cell(2, at[k][2]));
      std::iota(order.begin(), order.end(), 0);
      std::stable_sort(order.begin(), order.end(),
                       [&cell](int a, int b) { return cell[a] < cell[b]; });
      std::vector<int> sorted(owned);
      for (int k = 0; k < owned; ++k) sorted[k] = source[order[k]];
      source.swap(sorted);
    }

    // Ghosts: each owned grain to every other rank whose sub-domain it is within reach of (a
    // partner, since the grain lies in this rank's sub-domain).
    ghost_rows_sent_.assign(ranks, {});
    ghosts_received_.assign(ranks, 0);
    std::vector<std::vector<char>> ghost_out(ranks);
    for (int k = 0; k < owned; ++k) {
      const auto p = position(source[k]);
      for (const int r : partners) {
        if (!decomposition_.near(r, p[0], p[2], reach_)) continue;
        ghost_rows_sent_[r].push_back(k);
        if (source[k] >= 0) {
          for_each_grain_field(
              [&](const char*, const auto& view) { put_row(view, source[k], ghost_out[r]); }, h);
        } else {
          const char* record = arrivals.at(-1 - source[k]);
          ghost_out[r].insert(ghost_out[r].end(), record, record + grain_bytes);
        }
      }
    }
    const std::vector<std::vector<char>> ghost_in = parallel::exchange_among(partners, ghost_out);
    int ghost_count = 0;
    for (int r = 0; r < ranks; ++r) {
      ghosts_received_[r] = static_cast<int>(ghost_in[r].size() / grain_bytes);
      ghost_count += ghosts_received_[r];
    }

    // The new arrays: the rows that stay gathered on the device (row 0 stands in for the others),
    // then the arrivals and the ghosts written through host mirrors.
    IntView order(Kokkos::view_alloc(Kokkos::WithoutInitializing, "dem::migration_order"),
                  owned + ghost_count);
    const auto order_h = Kokkos::create_mirror_view(order);
    for (int k = 0; k < owned + ghost_count; ++k)
      order_h(k) = k < owned && source[k] >= 0 ? source[k] : 0;
    Kokkos::deep_copy(order, order_h);
    const auto gathered = [&](const auto& in, int rows) {
      std::decay_t<decltype(in)> out;
      if (n > 0)
        gather_rows(in, order, rows, out);
      else
        out = allocate_like(in, rows);
      return out;
    };
    for (GrainForceContribution* contribution : forces_)
      contribution->before_layout_change(grains_, LayoutChange::migration);
    GrainViews g;
    HostGrainViews gh;
    g.count = gh.count = owned;
    g.ghosts = gh.ghosts = ghost_count;
    for_each_grain_field([&](const char*, const auto& old,
                             auto& view) { view = gathered(old, owned + ghost_count); },
                         grains_, g);
    for_each_grain_field(
        [](const char*, const auto& view, auto& mirror) { mirror = on_host(view); }, g, gh);
    WallHistory walls;
    walls.shear = gathered(wall_history_.shear, owned);
    walls.roll = gathered(wall_history_.roll, owned);
    const auto walls_shear_h = on_host(walls.shear), walls_roll_h = on_host(walls.roll);
    std::vector<RealView> moved_scalars;
    std::vector<Vec3View> moved_vectors;
    for (const RealView* c : columns.scalars) moved_scalars.push_back(gathered(*c, owned));
    for (const Vec3View* c : columns.vectors) moved_vectors.push_back(gathered(*c, owned));
    std::vector<decltype(on_host(RealView()))> moved_scalars_h;
    std::vector<decltype(on_host(Vec3View()))> moved_vectors_h;
    for (const RealView& c : moved_scalars) moved_scalars_h.push_back(on_host(c));
    for (const Vec3View& c : moved_vectors) moved_vectors_h.push_back(on_host(c));

    // The springs: the kept rows' slots as they were, the mirrors in their free slots, the
    // arrivals' entries; the capacity grows (every row then rewritten) only when they do not fit.
    std::vector<std::vector<Entry>> arriving(owned);
    std::size_t needed = std::max(1, old_capacity);
    const auto partner_id_old = on_host(history.current.partner_id);
    std::vector<int> used(owned, 0);
    for (int k = 0; k < owned; ++k) {
      const int src = source[k];
      if (src < 0) {
        const char* p = arrivals.at(-1 - src);
        for_each_grain_field([&](const char*, const auto& view) { p = get_row(view, k, p); }, gh);
        p = get_row(walls_shear_h, k, p);
        p = get_row(walls_roll_h, k, p);
        for (const auto& c : moved_scalars_h) p = get_row(c, k, p);
        for (const auto& c : moved_vectors_h) p = get_row(c, k, p);
        get_entries(p, arriving[k]);
      } else if (!mirrored_here[src].empty()) {
        for (int s = 0; s < old_capacity; ++s) used[k] += partner_id_old(src, s) >= 0 ? 1 : 0;
        arriving[k] = mirrored_here[src];
      }
      needed = std::max(needed, used[k] + arriving[k].size());
    }
    int row = owned;
    for (int r = 0; r < ranks; ++r) {
      const char* p = ghost_in[r].data();
      for (int k = 0; k < ghosts_received_[r]; ++k, ++row)
        for_each_grain_field([&](const char*, const auto& view) { p = get_row(view, row, p); }, gh);
    }
    for_each_grain_field(
        [](const char*, auto& view, const auto& mirror) { Kokkos::deep_copy(view, mirror); }, g,
        gh);
    Kokkos::deep_copy(walls.shear, walls_shear_h);
    Kokkos::deep_copy(walls.roll, walls_roll_h);
    for (std::size_t c = 0; c < moved_scalars.size(); ++c) {
      Kokkos::deep_copy(moved_scalars[c], moved_scalars_h[c]);
      *columns.scalars[c] = moved_scalars[c];
    }
    for (std::size_t c = 0; c < moved_vectors.size(); ++c) {
      Kokkos::deep_copy(moved_vectors[c], moved_vectors_h[c]);
      *columns.vectors[c] = moved_vectors[c];
    }

    const bool grows = static_cast<int>(needed) > old_capacity || old_rows == 0;
    History moved;
    if (grows) {
      moved = History(owned, static_cast<int>(needed), false);
    } else {
      moved.partner_id = gathered(history.current.partner_id, owned);
      moved.shear = gathered(history.current.shear, owned);
      moved.roll = gathered(history.current.roll, owned);
      moved.frozen = history.current.frozen;  // no columns: sleeping grains are refused
    }
    const auto id_h = on_host(moved.partner_id);
    const auto shear_h = on_host(moved.shear), roll_h = on_host(moved.roll);
    const auto shear_old = on_host(history.current.shear), roll_old = on_host(history.current.roll);
    const int capacity = moved.capacity();
    for (int k = 0; k < owned; ++k) {
      const int src = source[k];
      if (!grows && src >= 0 && arriving[k].empty()) continue;  // gathered as it was
      // Rewritten: the old slots first (a kept row), then the entries that arrive.
      int s = 0;
      if (src >= 0 && src < old_rows)
        for (int o = 0; o < old_capacity; ++o) {
          if (partner_id_old(src, o) < 0) continue;
          id_h(k, s) = partner_id_old(src, o);
          for (int c = 0; c < 3; ++c) {
            shear_h(k, s, c) = shear_old(src, o, c);
            roll_h(k, s, c) = roll_old(src, o, c);
          }
          ++s;
        }
      for (const Entry& e : arriving[k]) {
        id_h(k, s) = e.partner;
        for (int c = 0; c < 3; ++c) {
          shear_h(k, s, c) = e.shear[c];
          roll_h(k, s, c) = e.roll[c];
        }
        ++s;
      }
      for (; s < capacity; ++s) {
        id_h(k, s) = -1;
        for (int c = 0; c < 3; ++c) shear_h(k, s, c) = roll_h(k, s, c) = Spring(0);
      }
    }
    Kokkos::deep_copy(moved.partner_id, id_h);
    Kokkos::deep_copy(moved.shear, shear_h);
    Kokkos::deep_copy(moved.roll, roll_h);
    history.current = moved;
    grains_ = g;
    wall_history_ = walls;
    for (GrainForceContribution* contribution : forces_)
      contribution->after_layout_change(grains_, LayoutChange::migration);
  });
}

void DemEngine::refresh_ghosts() {
  if (!decomposed_) return;
  const int ranks = parallel::size();
  const auto x = on_host(grains_.x), v = on_host(grains_.v), omega = on_host(grains_.omega);
  std::vector<std::vector<char>> outgoing(ranks);
  for (int r = 0; r < ranks; ++r)
    for (int i : ghost_rows_sent_[r]) {
      put_row(x, i, outgoing[r]);
      put_row(v, i, outgoing[r]);
      put_row(omega, i, outgoing[r]);
    }
  std::vector<std::size_t> expected(ranks);  // known since the rebuild: no counts exchanged
  for (int r = 0; r < ranks; ++r) expected[r] = ghosts_received_[r] * 9 * sizeof(real);
  const std::vector<std::vector<char>> incoming = parallel::exchange(outgoing, expected);
  int row = grains_.count;
  for (int r = 0; r < ranks; ++r) {
    const char* p = incoming[r].data();
    for (int k = 0; k < ghosts_received_[r]; ++k, ++row) {
      p = get_row(x, row, p);
      p = get_row(v, row, p);
      p = get_row(omega, row, p);
    }
  }
  Kokkos::deep_copy(grains_.x, x);
  Kokkos::deep_copy(grains_.v, v);
  Kokkos::deep_copy(grains_.omega, omega);
}

kernels::dem::GrainViews DemEngine::all_grains() const {
  if (!decomposed_) return grains_;
  const HostGrainViews h = host_mirror(grains_);
  const std::size_t grain_bytes = grain_row_bytes(h);
  std::vector<char> mine;
  for (int i = 0; i < grains_.count; ++i)
    for_each_grain_field([&](const char*, const auto& view) { put_row(view, i, mine); }, h);
  std::vector<char> all;
  for (const std::vector<char>& part : parallel::all_gather(mine))
    all.insert(all.end(), part.begin(), part.end());
  const int total = static_cast<int>(all.size() / grain_bytes);
  HostGrainViews gh;
  GrainViews g = grains_like(grains_, total, gh);
  for (int k = 0; k < total; ++k) {
    const char* p = all.data() + k * grain_bytes;
    for_each_grain_field([&](const char*, const auto& view) { p = get_row(view, k, p); }, gh);
  }
  // In id order: the rows gathered once more through the engine's own row gather.
  std::vector<int> order(total);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&gh](int a, int b) { return gh.id(a) < gh.id(b); });
  IntView order_view(Kokkos::view_alloc(Kokkos::WithoutInitializing, "dem::id_order"), total);
  const auto order_h = Kokkos::create_mirror_view(order_view);
  for (int k = 0; k < total; ++k) order_h(k) = order[k];
  Kokkos::deep_copy(order_view, order_h);
  GrainViews sorted;
  sorted.count = total;
  for_each_grain_field(
      [&](const char*, auto& view, const auto& mirror, auto& out) {
        Kokkos::deep_copy(view, mirror);
        gather_rows(view, order_view, total, out);
      },
      g, gh, sorted);
  return sorted;
}

struct DemEngine::GatheredState {
  GrainViews grains;
  NeighbourList list;
  Vec3View x_at_build;
  ContactHistory<double> history;
  ContactHistory<float> float_history;
  WallHistory walls;
  bool pending_rebuild = true;  // a resumed run rebuilds its list (and decomposition) first
};

void DemEngine::gather_for_checkpoint() {
  if (!decomposed_) return;
  const int n = grains_.count;
  const HostGrainViews h = host_mirror(grains_);
  const auto wall_shear = on_host(wall_history_.shear), wall_roll = on_host(wall_history_.roll);
  const auto built = on_host(x_at_build_);
  const std::size_t grain_bytes = grain_row_bytes(h);
  const std::size_t wall_bytes = 2 * walls_.count * 3 * sizeof(real);
  auto state = std::make_shared<GatheredState>();
  with_history([&](auto& history) {
    using History = std::decay_t<decltype(history.current)>;
    using Spring = typename std::decay_t<decltype(history.current.shear)>::value_type;
    using Entry = SpringEntry<Spring>;
    const auto springs =
        spring_entries<Entry>(on_host(history.current.partner_id), on_host(history.current.shear),
                              on_host(history.current.roll), std::min(n, history.current.rows()));
    // Each owned grain as a record: its fields, x at the list's build, its wall-history row, its
    // springs (count, entries); every rank's records on every rank.
    std::vector<char> mine;
    for (int i = 0; i < n; ++i) {
      for_each_grain_field([&](const char*, const auto& view) { put_row(view, i, mine); }, h);
      put_row(built, i, mine);
      put_row(wall_shear, i, mine);
      put_row(wall_roll, i, mine);
      put_entries(mine, i < static_cast<int>(springs.size()) ? springs[i] : std::vector<Entry>());
    }
    GrainRecords all;
    for (const std::vector<char>& part : parallel::all_gather(mine))
      split_records(part, all, [&](const char* p) {
        int count = 0;
        p = get(p + grain_bytes + 3 * sizeof(real) + wall_bytes, count);
        return p + count * sizeof(Entry);
      });
    const int total = all.size();
    HostGrainViews gh;
    GrainViews g = grains_like(grains_, total, gh);
    Vec3View x_built(Kokkos::view_alloc(Kokkos::WithoutInitializing, "dem::x_at_build"), total);
    const auto x_built_h = Kokkos::create_mirror_view(x_built);
    WallHistory walls;
    walls.shear = allocate_like(wall_history_.shear, total);
    walls.roll = allocate_like(wall_history_.roll, total);
    const auto walls_shear_h = Kokkos::create_mirror_view(walls.shear);
    const auto walls_roll_h = Kokkos::create_mirror_view(walls.roll);
    // The rows in id order: each record's id read where its fields hold it.
    std::vector<std::pair<std::int64_t, int>> by_id(total);
    for (int k = 0; k < total; ++k) {
      std::int64_t id = 0;
      const char* p = all.at(k);
      for_each_grain_field(
          [&](const char* name, const auto& view) {
            using View = std::decay_t<decltype(view)>;
            std::size_t elements = 1;
            for (int r = 1; r < static_cast<int>(View::rank); ++r) elements *= view.extent(r);
            if (std::string(name) == "id") get(p, id);
            p += elements * sizeof(typename View::value_type);
          },
          h);
      by_id[k] = {id, k};
    }
    std::sort(by_id.begin(), by_id.end());
    std::vector<std::vector<Entry>> placed(total);
    for (int row = 0; row < total; ++row) {
      const char* p = all.at(by_id[row].second);
      for_each_grain_field([&](const char*, const auto& view) { p = get_row(view, row, p); }, gh);
      p = get_row(x_built_h, row, p);
      p = get_row(walls_shear_h, row, p);
      p = get_row(walls_roll_h, row, p);
      get_entries(p, placed[row]);
    }
    for_each_grain_field(
        [](const char*, auto& view, const auto& mirror) { Kokkos::deep_copy(view, mirror); }, g,
        gh);
    Kokkos::deep_copy(x_built, x_built_h);
    Kokkos::deep_copy(walls.shear, walls_shear_h);
    Kokkos::deep_copy(walls.roll, walls_roll_h);
    state->grains = g;
    state->x_at_build = x_built;
    state->walls = walls;
    // No list: the resumed run builds one before its first force evaluation.
    state->list.capacity = 1;
    state->list.skin = list_.skin;
    state->list.full = list_.full;
    state->list.partner = Kokkos::View<int**, MemSpace>("dem::partner", total, 1);
    state->list.count = IntView("dem::partner_count", total);
    state->list.near_walls = decltype(list_.near_walls)("dem::near_walls", total);
    if constexpr (std::is_same_v<Spring, double>)
      state->history = history_of<History>(placed);
    else
      state->float_history = history_of<History>(placed);
  });
  gathered_ = state;
}

void DemEngine::swap_gathered() {
  std::swap(grains_, gathered_->grains);
  std::swap(list_, gathered_->list);
  std::swap(x_at_build_, gathered_->x_at_build);
  std::swap(history_.current, gathered_->history);
  std::swap(float_history_.current, gathered_->float_history);
  std::swap(wall_history_, gathered_->walls);
  std::swap(pending_rebuild_, gathered_->pending_rebuild);
}

void DemEngine::complete_both_sides() {
  with_history([&](auto& history) {
    using History = std::decay_t<decltype(history.current)>;
    using Spring = typename std::decay_t<decltype(history.current.shear)>::value_type;
    using Entry = SpringEntry<Spring>;
    const int rows = std::min(grains_.count, history.current.rows());
    std::vector<std::vector<Entry>> springs =
        spring_entries<Entry>(on_host(history.current.partner_id), on_host(history.current.shear),
                              on_host(history.current.roll), rows);
    const auto id = on_host(grains_.id);
    std::unordered_map<std::int64_t, int> row_of;
    for (int i = 0; i < rows; ++i) row_of[id(i)] = i;
    const std::vector<std::vector<Entry>> held = springs;
    bool added = false;
    for (int i = 0; i < rows; ++i)
      for (const Entry& e : held[i]) {
        const auto other = row_of.find(e.partner);
        if (other == row_of.end()) continue;
        std::vector<Entry>& theirs = springs[other->second];
        const bool has = std::any_of(theirs.begin(), theirs.end(),
                                     [&](const Entry& t) { return t.partner == id(i); });
        if (has) continue;
        Entry mirror{id(i), {}, {}};
        for (int k = 0; k < 3; ++k) {
          mirror.shear[k] = -e.shear[k];
          mirror.roll[k] = -e.roll[k];
        }
        theirs.push_back(mirror);
        added = true;
      }
    if (added || rows != history.current.rows()) history.current = history_of<History>(springs);
  });
}

}  // namespace barchan
