// The one door to MPI: start-up and shut-down, rank and size, and the global reductions every
// diagnostic goes through. Without MPI (BARCHAN_ENABLE_MPI=OFF) or on one rank these are no-ops.
#pragma once

#include <string>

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

double sum(double local);
double max(double local);
long long sum(long long local);
// True on every rank when it is true on any rank (e.g. "stop": a signal reached one of them).
bool any(bool local);

}  // namespace barchan::parallel
