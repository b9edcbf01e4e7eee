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
  permute(order, static_cast<int>(kept.size()));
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

  with_history([&](auto& history) {
    using Spring = typename std::decay_t<decltype(history.current.shear)>::value_type;
    using Entry = SpringEntry<Spring>;
    // Every owned grain's springs. A half list holds a pair of owned grains in one row only, so
    // the other grain gets the mirror image (the springs seen from it are the negatives, bit for
    // bit): after the move either may own the pair, or both as ghosts of each other.
    std::vector<std::vector<Entry>> springs(n);
    const int rows = std::min(n, history.current.rows());
    if (rows > 0) {
      const auto partner_id = on_host(history.current.partner_id);
      const auto shear = on_host(history.current.shear), roll = on_host(history.current.roll);
      std::unordered_map<std::int64_t, int> row_of;
      if (!list_.full)
        for (int i = 0; i < n; ++i) row_of[h.id(i)] = i;
      for (int i = 0; i < rows; ++i)
        for (int s = 0; s < history.current.capacity(); ++s) {
          Entry e{partner_id(i, s), {}, {}};
          if (e.partner < 0) continue;
          bool nonzero = false;
          for (int k = 0; k < 3; ++k) {
            e.shear[k] = shear(i, s, k);
            e.roll[k] = roll(i, s, k);
            nonzero = nonzero || e.shear[k] != 0 || e.roll[k] != 0;
          }
          if (!nonzero) continue;
          springs[i].push_back(e);
          const auto other = list_.full ? row_of.end() : row_of.find(e.partner);
          if (other == row_of.end()) continue;
          Entry mirror{h.id(i), {}, {}};
          for (int k = 0; k < 3; ++k) {
            mirror.shear[k] = -e.shear[k];
            mirror.roll[k] = -e.roll[k];
          }
          springs[other->second].push_back(mirror);
        }
    }

    // Records: the grain fields, the wall-history row, the springs (count, entries).
    const auto put_grain = [&](int i, std::vector<char>& out) {
      for_each_grain_field([&](const char*, const auto& view) { put_row(view, i, out); }, h);
    };
    const auto put_record = [&](int i, std::vector<char>& out) {
      put_grain(i, out);
      put_row(wall_shear, i, out);
      put_row(wall_roll, i, out);
      put(out, static_cast<int>(springs[i].size()));
      for (const Entry& e : springs[i]) put(out, e);
    };
    std::size_t grain_bytes = 0;
    for_each_grain_field(
        [&](const char*, const auto& view) {
          using View = std::decay_t<decltype(view)>;
          std::size_t elements = 1;
          for (int r = 1; r < static_cast<int>(View::rank); ++r) elements *= view.extent(r);
          grain_bytes += elements * sizeof(typename View::value_type);
        },
        h);
    const std::size_t wall_bytes = 2 * walls_.count * 3 * sizeof(real);
    const auto skip_record = [&](const char* p) {
      p += grain_bytes + wall_bytes;
      int count = 0;
      p = get(p, count);
      return p + count * sizeof(Entry);
    };

    // The moves: kept grains first (in their order), then the arrivals in rank order.
    GrainRecords owned;
    std::vector<std::vector<char>> outgoing(ranks);
    for (int i = 0; i < n; ++i) {
      if (destination[i] != me) {
        put_record(i, outgoing[destination[i]]);
        continue;
      }
      owned.start.push_back(owned.bytes.size());
      put_record(i, owned.bytes);
    }
    outgoing[me].clear();
    const std::vector<std::vector<char>> arrived = parallel::exchange(outgoing);
    for (int r = 0; r < ranks; ++r)
      if (r != me) split_records(arrived[r], owned, skip_record);
    const int owned_count = owned.size();

    // The owned rows' order: as they are, or sorted by the cell of the bins (a reorder).
    std::vector<int> order(owned_count);
    std::iota(order.begin(), order.end(), 0);
    if (reorder && owned_count > 0) {
      GrainSpan span;
      for (int a = 0; a < 3; ++a) {
        span.lo[a] = std::numeric_limits<real>::max();
        span.hi[a] = -span.lo[a];
      }
      std::vector<int> cell(owned_count);
      for (int k = 0; k < owned_count; ++k) {
        const auto p = owned.position(k);
        for (int a = 0; a < 3; ++a) {
          span.lo[a] = std::min(span.lo[a], p[a]);
          span.hi[a] = std::max(span.hi[a], p[a]);
        }
      }
      const CellGrid grid = make_cell_grid(span, box_, reach_);
      for (int k = 0; k < owned_count; ++k) {
        const auto p = owned.position(k);
        cell[k] = grid.flat(grid.axis_cell(0, p[0]), grid.axis_cell(1, p[1]),
                            grid.axis_cell(2, p[2]));
      }
      std::stable_sort(order.begin(), order.end(),
                       [&cell](int a, int b) { return cell[a] < cell[b]; });
    }

    // Ghosts: each owned grain to every other rank whose sub-domain it is within reach of.
    ghost_rows_sent_.assign(ranks, {});
    ghosts_received_.assign(ranks, 0);
    std::vector<std::vector<char>> ghost_out(ranks);
    for (int k = 0; k < owned_count; ++k) {
      const auto p = owned.position(order[k]);
      for (int r = 0; r < ranks; ++r) {
        if (r == me || !decomposition_.near(r, p[0], p[2], reach_)) continue;
        ghost_rows_sent_[r].push_back(k);
        const char* record = owned.at(order[k]);
        ghost_out[r].insert(ghost_out[r].end(), record, record + grain_bytes);
      }
    }
    const std::vector<std::vector<char>> ghost_in = parallel::exchange(ghost_out);
    int ghost_count = 0;
    for (int r = 0; r < ranks; ++r) {
      ghosts_received_[r] = static_cast<int>(ghost_in[r].size() / grain_bytes);
      ghost_count += ghosts_received_[r];
    }

    // The new arrays: owned rows, then the ghosts in rank order.
    for (GrainForceContribution* contribution : forces_)
      contribution->before_layout_change(grains_);
    GrainViews g;
    HostGrainViews gh;
    g.count = gh.count = owned_count;
    g.ghosts = gh.ghosts = ghost_count;
    for_each_grain_field(
        [&](const char*, const auto& old, auto& view, auto& mirror) {
          view = allocate_like(old, owned_count + ghost_count);
          mirror = Kokkos::create_mirror_view(view);
        },
        grains_, g, gh);
    WallHistory walls;
    walls.shear = allocate_like(wall_history_.shear, owned_count);
    walls.roll = allocate_like(wall_history_.roll, owned_count);
    const auto walls_shear_h = Kokkos::create_mirror_view(walls.shear);
    const auto walls_roll_h = Kokkos::create_mirror_view(walls.roll);
    std::size_t most_springs = 1;
    std::vector<std::vector<Entry>> placed(owned_count);
    for (int k = 0; k < owned_count; ++k) {
      const char* p = owned.at(order[k]);
      for_each_grain_field([&](const char*, const auto& view) { p = get_row(view, k, p); }, gh);
      p = get_row(walls_shear_h, k, p);
      p = get_row(walls_roll_h, k, p);
      int count = 0;
      p = get(p, count);
      placed[k].resize(count);
      for (int e = 0; e < count; ++e) p = get(p, placed[k][e]);
      most_springs = std::max(most_springs, placed[k].size());
    }
    int row = owned_count;
    for (int r = 0; r < ranks; ++r) {
      const char* p = ghost_in[r].data();
      for (int k = 0; k < ghosts_received_[r]; ++k, ++row)
        for_each_grain_field([&](const char*, const auto& view) { p = get_row(view, row, p); },
                             gh);
    }
    for_each_grain_field([](const char*, auto& view, auto& mirror) { Kokkos::deep_copy(view, mirror); },
                         g, gh);
    Kokkos::deep_copy(walls.shear, walls_shear_h);
    Kokkos::deep_copy(walls.roll, walls_roll_h);

    using History = std::decay_t<decltype(history.current)>;
    History moved(owned_count, static_cast<int>(most_springs), false);
    const auto id_h = Kokkos::create_mirror_view(moved.partner_id);
    const auto shear_h = Kokkos::create_mirror_view(moved.shear);
    const auto roll_h = Kokkos::create_mirror_view(moved.roll);
    for (int k = 0; k < owned_count; ++k)
      for (std::size_t s = 0; s < most_springs; ++s) {
        const bool used = s < placed[k].size();
        id_h(k, s) = used ? placed[k][s].partner : -1;
        for (int c = 0; c < 3; ++c) {
          shear_h(k, s, c) = used ? placed[k][s].shear[c] : Spring(0);
          roll_h(k, s, c) = used ? placed[k][s].roll[c] : Spring(0);
        }
      }
    Kokkos::deep_copy(moved.partner_id, id_h);
    Kokkos::deep_copy(moved.shear, shear_h);
    Kokkos::deep_copy(moved.roll, roll_h);
    history.current = moved;
    grains_ = g;
    wall_history_ = walls;
    for (GrainForceContribution* contribution : forces_)
      contribution->after_layout_change(grains_);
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
  const std::vector<std::vector<char>> incoming = parallel::exchange(outgoing);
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

}  // namespace barchan
