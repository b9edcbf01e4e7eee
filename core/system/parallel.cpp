// MPI wrappers of parallel.hpp; with BARCHAN_HAVE_MPI undefined every call answers for one rank.
#include "core/system/parallel.hpp"

#if defined(BARCHAN_HAVE_MPI)
#include <mpi.h>
#endif

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace barchan::parallel {

#if defined(BARCHAN_HAVE_MPI)

namespace {
bool we_initialised = false;
bool active() {
  int initialised = 0, finalised = 0;
  MPI_Initialized(&initialised);
  MPI_Finalized(&finalised);
  return initialised && !finalised;
}

// One value reduced over every rank (the value itself when MPI is not running).
template <class T>
T all_reduce(T local, MPI_Datatype type, MPI_Op op) {
  T global = local;
  if (active()) MPI_Allreduce(&local, &global, 1, type, op, MPI_COMM_WORLD);
  return global;
}
}  // namespace

MpiSession::MpiSession(int& argc, char**& argv) {
  if (!active()) {
    MPI_Init(&argc, &argv);
    we_initialised = true;
  }
}

MpiSession::~MpiSession() {
  if (we_initialised && active()) MPI_Finalize();
}

int rank() {
  int r = 0;
  if (active()) MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}

int size() {
  int s = 1;
  if (active()) MPI_Comm_size(MPI_COMM_WORLD, &s);
  return s;
}

bool mpi_enabled() {
  return true;
}

std::string mpi_library() {
  char text[MPI_MAX_LIBRARY_VERSION_STRING];
  int length = 0;
  MPI_Get_library_version(text, &length);
  std::string version(text, static_cast<std::size_t>(length));
  const auto end = version.find_first_of(",\n");
  return end == std::string::npos ? version : version.substr(0, end);
}

double sum(double local) {
  return all_reduce(local, MPI_DOUBLE, MPI_SUM);
}

// MPI_MAX and MPI_MIN may pass over a NaN (Open MPI's do): on several ranks it goes in as +inf
// or -inf, which every check that refuses a NaN refuses too, on every rank.
double max(double local) {
  if (std::isnan(local) && size() > 1) local = std::numeric_limits<double>::infinity();
  return all_reduce(local, MPI_DOUBLE, MPI_MAX);
}

long long sum(long long local) {
  return all_reduce(local, MPI_LONG_LONG, MPI_SUM);
}

bool any(bool local) {
  return all_reduce(local ? 1 : 0, MPI_INT, MPI_MAX) != 0;
}

double min(double local) {
  if (std::isnan(local) && size() > 1) local = -std::numeric_limits<double>::infinity();
  return all_reduce(local, MPI_DOUBLE, MPI_MIN);
}

long long max(long long local) {
  return all_reduce(local, MPI_LONG_LONG, MPI_MAX);
}

void barrier() {
  if (active()) MPI_Barrier(MPI_COMM_WORLD);
}

void sum_in_place(double* values, std::size_t count) {
  if (!active()) return;
  // In pieces an int counts (a field on a large grid may hold more).
  constexpr std::size_t piece = std::size_t(1) << 30;
  for (std::size_t at = 0; at < count; at += piece)
    MPI_Allreduce(MPI_IN_PLACE, values + at, static_cast<int>(std::min(piece, count - at)),
                  MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
}

int first_rank_with(bool has) {
  const int first = all_reduce(has ? rank() : size(), MPI_INT, MPI_MIN);
  return first < size() ? first : -1;
}

std::string broadcast(const std::string& text, int root) {
  if (!active()) return text;
  long long length = static_cast<long long>(text.size());
  MPI_Bcast(&length, 1, MPI_LONG_LONG, root, MPI_COMM_WORLD);
  std::string out = rank() == root ? text : std::string(static_cast<std::size_t>(length), '\0');
  if (length > 0) MPI_Bcast(out.data(), static_cast<int>(length), MPI_CHAR, root, MPI_COMM_WORLD);
  return out;
}

namespace {
// Displacements of buffers laid end to end; throws past MPI's int counts.
std::vector<int> displacements(const std::vector<int>& counts) {
  std::vector<int> at(counts.size(), 0);
  long long running = 0;
  for (std::size_t r = 0; r < counts.size(); ++r) {
    at[r] = static_cast<int>(running);
    running += counts[r];
    if (running > 2147483647LL)
      throw std::runtime_error("parallel: an exchange of more than 2 GiB in one call");
  }
  return at;
}
}  // namespace

std::vector<std::vector<char>> exchange(const std::vector<std::vector<char>>& outgoing) {
  const int ranks = size();
  if (static_cast<int>(outgoing.size()) != ranks)
    throw std::logic_error("parallel::exchange: one buffer per rank");
  if (!active()) return outgoing;
  std::vector<int> send_counts(ranks), receive_counts(ranks);
  for (int r = 0; r < ranks; ++r) send_counts[r] = static_cast<int>(outgoing[r].size());
  MPI_Alltoall(send_counts.data(), 1, MPI_INT, receive_counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
  const std::vector<int> send_at = displacements(send_counts);
  const std::vector<int> receive_at = displacements(receive_counts);
  std::vector<char> send(static_cast<std::size_t>(send_at.back() + send_counts.back()));
  for (int r = 0; r < ranks; ++r)
    std::copy(outgoing[r].begin(), outgoing[r].end(), send.begin() + send_at[r]);
  std::vector<char> receive(static_cast<std::size_t>(receive_at.back() + receive_counts.back()));
  MPI_Alltoallv(send.data(), send_counts.data(), send_at.data(), MPI_CHAR, receive.data(),
                receive_counts.data(), receive_at.data(), MPI_CHAR, MPI_COMM_WORLD);
  std::vector<std::vector<char>> incoming(ranks);
  for (int r = 0; r < ranks; ++r)
    incoming[r].assign(receive.begin() + receive_at[r],
                       receive.begin() + receive_at[r] + receive_counts[r]);
  return incoming;
}

std::vector<std::vector<char>> exchange(const std::vector<std::vector<char>>& outgoing,
                                        const std::vector<std::size_t>& incoming_bytes) {
  const int ranks = size(), me = rank();
  if (static_cast<int>(outgoing.size()) != ranks ||
      static_cast<int>(incoming_bytes.size()) != ranks)
    throw std::logic_error("parallel::exchange: one buffer and one size per rank");
  std::vector<std::vector<char>> incoming(ranks);
  incoming[me] = outgoing[me];
  if (!active()) return incoming;
  std::vector<MPI_Request> requests;
  constexpr int tag = 7;
  for (int r = 0; r < ranks; ++r) {
    if (r == me || incoming_bytes[r] == 0) continue;
    if (incoming_bytes[r] > 2147483647u)
      throw std::runtime_error("parallel: a message of more than 2 GiB");
    incoming[r].resize(incoming_bytes[r]);
    requests.emplace_back();
    MPI_Irecv(incoming[r].data(), static_cast<int>(incoming_bytes[r]), MPI_CHAR, r, tag,
              MPI_COMM_WORLD, &requests.back());
  }
  for (int r = 0; r < ranks; ++r) {
    if (r == me || outgoing[r].empty()) continue;
    if (outgoing[r].size() > 2147483647u)
      throw std::runtime_error("parallel: a message of more than 2 GiB");
    requests.emplace_back();
    MPI_Isend(outgoing[r].data(), static_cast<int>(outgoing[r].size()), MPI_CHAR, r, tag,
              MPI_COMM_WORLD, &requests.back());
  }
  MPI_Waitall(static_cast<int>(requests.size()), requests.data(), MPI_STATUSES_IGNORE);
  return incoming;
}

std::vector<std::vector<char>> exchange_among(const std::vector<int>& partners,
                                              const std::vector<std::vector<char>>& outgoing) {
  const int ranks = size(), me = rank();
  if (static_cast<int>(outgoing.size()) != ranks)
    throw std::logic_error("parallel::exchange_among: one buffer per rank");
  std::vector<char> partner(ranks, 0);
  for (const int r : partners) partner[r] = 1;
  for (int r = 0; r < ranks; ++r)
    if (r != me && !partner[r] && !outgoing[r].empty())
      throw std::logic_error("parallel::exchange_among: a buffer for a rank that is no partner");
  std::vector<unsigned long long> out_bytes(ranks, 0), in_bytes(ranks, 0);
  std::vector<MPI_Request> requests;
  constexpr int tag = 8;
  if (active()) {
    for (const int r : partners) {
      if (r == me) continue;
      out_bytes[r] = outgoing[r].size();
      requests.emplace_back();
      MPI_Irecv(&in_bytes[r], 1, MPI_UNSIGNED_LONG_LONG, r, tag, MPI_COMM_WORLD, &requests.back());
      requests.emplace_back();
      MPI_Isend(&out_bytes[r], 1, MPI_UNSIGNED_LONG_LONG, r, tag, MPI_COMM_WORLD, &requests.back());
    }
    MPI_Waitall(static_cast<int>(requests.size()), requests.data(), MPI_STATUSES_IGNORE);
  }
  return parallel::exchange(outgoing, std::vector<std::size_t>(in_bytes.begin(), in_bytes.end()));
}

std::vector<std::vector<char>> all_gather(const std::vector<char>& mine) {
  if (!active()) return {mine};
  const int ranks = size();
  int count = static_cast<int>(mine.size());
  std::vector<int> counts(ranks);
  MPI_Allgather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
  const std::vector<int> at = displacements(counts);
  std::vector<char> all(static_cast<std::size_t>(at.back() + counts.back()));
  MPI_Allgatherv(mine.data(), count, MPI_CHAR, all.data(), counts.data(), at.data(), MPI_CHAR,
                 MPI_COMM_WORLD);
  std::vector<std::vector<char>> out(ranks);
  for (int r = 0; r < ranks; ++r)
    out[r].assign(all.begin() + at[r], all.begin() + at[r] + counts[r]);
  return out;
}

namespace {
// Block counts as MPI's ints, with their displacements end to end.
struct IntBlocks {
  std::vector<int> counts, at;
  explicit IntBlocks(const std::vector<std::size_t>& sizes) : counts(sizes.size()) {
    for (std::size_t r = 0; r < sizes.size(); ++r) {
      if (sizes[r] > 2147483647u)
        throw std::runtime_error("parallel: a block of more than 2^31 values in one call");
      counts[r] = static_cast<int>(sizes[r]);
    }
    at = displacements(counts);
  }
};
}  // namespace

void send_receive(const double* send, std::size_t count, int to, double* receive, int from) {
  if (count > 2147483647u) throw std::runtime_error("parallel: a halo of more than 2^31 values");
  if (!active()) {
    std::copy(send, send + count, receive);
    return;
  }
  MPI_Sendrecv(send, static_cast<int>(count), MPI_DOUBLE, to, 11, receive, static_cast<int>(count),
               MPI_DOUBLE, from, 11, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
}

void all_gather_blocks(const double* mine, double* all, const std::vector<std::size_t>& counts) {
  const IntBlocks b(counts);
  const int me = rank();
  if (!active()) {
    std::copy(mine, mine + counts[0], all);
    return;
  }
  MPI_Allgatherv(mine, b.counts[me], MPI_DOUBLE, all, b.counts.data(), b.at.data(), MPI_DOUBLE,
                 MPI_COMM_WORLD);
}

void reduce_scatter_blocks(const double* all, double* mine,
                           const std::vector<std::size_t>& counts) {
  const IntBlocks b(counts);
  if (!active()) {
    std::copy(all, all + counts[0], mine);
    return;
  }
  MPI_Reduce_scatter(all, mine, b.counts.data(), MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
}

RankGroup::RankGroup(int colour, int key) {
  if (!active()) return;
  MPI_Comm split;
  MPI_Comm_split(MPI_COMM_WORLD, colour, key, &split);
  communicator_ = new MPI_Comm(split);
  MPI_Comm_size(split, &size_);
}

RankGroup::~RankGroup() {
  if (!communicator_) return;
  auto* communicator = static_cast<MPI_Comm*>(communicator_);
  if (active()) MPI_Comm_free(communicator);
  delete communicator;
}

void RankGroup::all_to_all_blocks(const double* send, const std::vector<std::size_t>& send_counts,
                                  double* receive,
                                  const std::vector<std::size_t>& receive_counts) const {
  if (!communicator_ || !active()) {
    std::copy(send, send + send_counts[0], receive);
    return;
  }
  const IntBlocks s(send_counts), r(receive_counts);
  MPI_Alltoallv(send, s.counts.data(), s.at.data(), MPI_DOUBLE, receive, r.counts.data(),
                r.at.data(), MPI_DOUBLE, *static_cast<MPI_Comm*>(communicator_));
}

#else

MpiSession::MpiSession(int&, char**&) {}
MpiSession::~MpiSession() = default;
int rank() {
  return 0;
}
int size() {
  return 1;
}
bool mpi_enabled() {
  return false;
}
std::string mpi_library() {
  return "none";
}
double sum(double local) {
  return local;
}
double max(double local) {
  return local;
}
long long sum(long long local) {
  return local;
}
bool any(bool local) {
  return local;
}
double min(double local) {
  return local;
}
long long max(long long local) {
  return local;
}
void sum_in_place(double*, std::size_t) {}
void barrier() {}
int first_rank_with(bool has) {
  return has ? 0 : -1;
}
std::string broadcast(const std::string& text, int) {
  return text;
}
std::vector<std::vector<char>> exchange(const std::vector<std::vector<char>>& outgoing) {
  return outgoing;
}
std::vector<std::vector<char>> exchange(const std::vector<std::vector<char>>& outgoing,
                                        const std::vector<std::size_t>&) {
  return outgoing;
}
std::vector<std::vector<char>> exchange_among(const std::vector<int>&,
                                              const std::vector<std::vector<char>>& outgoing) {
  return outgoing;
}
std::vector<std::vector<char>> all_gather(const std::vector<char>& mine) {
  return {mine};
}
void send_receive(const double* send, std::size_t count, int, double* receive, int) {
  std::copy(send, send + count, receive);
}
void all_gather_blocks(const double* mine, double* all, const std::vector<std::size_t>& counts) {
  std::copy(mine, mine + counts[0], all);
}
void reduce_scatter_blocks(const double* all, double* mine,
                           const std::vector<std::size_t>& counts) {
  std::copy(all, all + counts[0], mine);
}
RankGroup::RankGroup(int, int) {}
RankGroup::~RankGroup() = default;
void RankGroup::all_to_all_blocks(const double* send, const std::vector<std::size_t>& send_counts,
                                  double* receive, const std::vector<std::size_t>&) const {
  std::copy(send, send + send_counts[0], receive);
}

#endif

bool is_root() {
  return rank() == 0;
}

}  // namespace barchan::parallel
