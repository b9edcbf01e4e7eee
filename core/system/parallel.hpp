// The one door to MPI: start-up and shut-down, rank and size, and the global reductions every
// diagnostic goes through. Without MPI (BARCHAN_ENABLE_MPI=OFF) or on one rank these are no-ops.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace barchan::parallel {

// Initialises MPI (when built with it) and finalises it at scope exit, Kokkos excluded.
class MpiSession {
 public:
  MpiSession(int& argc, char**& argv);
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
};

int rank();
int size();
bool is_root();
bool mpi_enabled();         // built with MPI
std::string mpi_library();  // first line of MPI_Get_library_version, or "none"

// max and min give +inf and -inf on every rank where any rank passes a NaN (MPI's own reductions
// may pass over it), so that a check refusing NaN refuses it everywhere.
double sum(double local);
double max(double local);
long long sum(long long local);
// True on every rank when it is true on any rank (e.g. "stop": a signal reached one of them).
bool any(bool local);
double min(double local);
long long max(long long local);
void barrier();  // every rank waits for every other
// Element by element over every rank (in place; every rank passes the same length).
void sum_in_place(double* values, std::size_t count);
inline void sum_in_place(std::vector<double>& values) {
  sum_in_place(values.data(), values.size());
}
// The lowest rank whose `has` is true, or -1 when none is.
int first_rank_with(bool has);
// `text` as `root` holds it, on every rank.
std::string broadcast(const std::string& text, int root);
// Byte buffers to every rank (outgoing[r] for rank r; the own one is passed through) in, the
// buffers every rank sent here out (incoming[r] from rank r): one all-to-all exchange.
std::vector<std::vector<char>> exchange(const std::vector<std::vector<char>>& outgoing);
// The same when each rank already knows how many bytes every other rank sends it
// (incoming_bytes[r]): point-to-point messages between the ranks that have something to say, no
// collective call (the ghosts' refresh between two rebuilds).
std::vector<std::vector<char>> exchange(const std::vector<std::vector<char>>& outgoing,
                                        const std::vector<std::size_t>& incoming_bytes);
// The same among `partners` alone (this rank's; the relation must be symmetric: r names s
// exactly when s names r): outgoing[r] must be empty for every other rank. Sizes first, then the
// buffers, point to point: no collective call, so its cost grows with the partners, not the ranks.
std::vector<std::vector<char>> exchange_among(const std::vector<int>& partners,
                                              const std::vector<std::vector<char>>& outgoing);
// Every rank's buffer, in rank order, on every rank.
std::vector<std::vector<char>> all_gather(const std::vector<char>& mine);

// Blocks of doubles, for the fields of a decomposed grid. counts[r] is rank r's block (every rank
// passes the same counts); the blocks lie end to end in rank order in `all`.
// Sends `count` values to rank `to` and receives as many from rank `from` (a halo exchange).
void send_receive(const double* send, std::size_t count, int to, double* receive, int from);
// This rank's block to every rank: `all` gets every rank's block.
void all_gather_blocks(const double* mine, double* all, const std::vector<std::size_t>& counts);
// Element-wise sums of every rank's `all`, of which this rank receives its own block in `mine`.
void reduce_scatter_blocks(const double* all, double* mine, const std::vector<std::size_t>& counts);
// Some of the ranks as a communicator of their own, for the collectives of one row or column of
// a process grid: every rank that passed the same `colour`, numbered by `key` (collective over
// every rank, MPI_Comm_split). Without MPI, or on one rank, the one rank.
class RankGroup {
 public:
  RankGroup(int colour, int key);
  ~RankGroup();
  RankGroup(const RankGroup&) = delete;
  RankGroup& operator=(const RankGroup&) = delete;
  int size() const { return size_; }
  // send holds send_counts[r] values for each rank r of the group end to end; receive gets
  // receive_counts[r] from each end to end (a transpose of a decomposed grid).
  void all_to_all_blocks(const double* send, const std::vector<std::size_t>& send_counts,
                         double* receive, const std::vector<std::size_t>& receive_counts) const;

 private:
  void* communicator_ = nullptr;  // an MPI_Comm, owned (null: the one rank)
  int size_ = 1;
};

}  // namespace barchan::parallel
