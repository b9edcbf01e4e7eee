// MPI wrappers of parallel.hpp; with BARCHAN_HAVE_MPI undefined every call answers for one rank.
#include "core/system/parallel.hpp"

#if defined(BARCHAN_HAVE_MPI)
#include <mpi.h>
#endif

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
  double global = local;
  if (active()) MPI_Allreduce(&local, &global, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  return global;
}

double max(double local) {
  double global = local;
  if (active()) MPI_Allreduce(&local, &global, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  return global;
}

long long sum(long long local) {
  long long global = local;
  if (active()) MPI_Allreduce(&local, &global, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  return global;
}

bool any(bool local) {
  int flag = local ? 1 : 0, global = flag;
  if (active()) MPI_Allreduce(&flag, &global, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  return global != 0;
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

#endif

bool is_root() {
  return rank() == 0;
}

}  // namespace barchan::parallel
