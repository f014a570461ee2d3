// Cluster: the processes of one run when it is launched by `mpirun -np R curricullm ...`
// (OpenMPI), and the few collectives the rest of the code needs. Without MPI (not compiled in,
// or the process was not started by mpirun) there is one rank and every collective is the
// identity, so callers never branch on whether MPI exists.
//
// Owns: MPI_Init/MPI_Finalize (cluster_init / cluster_finalize, called by main only) and
// MPI_COMM_WORLD's error handler (MPI_ERRORS_RETURN: a failed call throws ClusterError naming
// the call; mpirun ends every rank when one exits non-zero or dies, naming it).
//
// Groups: while a ClusterGroupScope lives, cluster_rank(), cluster_size() and every collective
// refer to this rank's group of consecutive ranks (a data-parallel candidate of `run
// --ranks-per-candidate P`); cluster_world_rank()/cluster_world_size() stay the whole job's.
//
// Invariants: every collective is called by every rank of the current group in the same order
// (the code paths that call them are the same on every rank: data-parallel learners, the train
// verb). Results do not
// depend on timing or on the reduction tree MPI picks: sums of floating-point data go through
// exact fixed-point integers (allreduce_fixed_point), and everything else is gathered in rank
// order and folded by the caller in that order. Calls are made from one thread at a time
// (MPI_THREAD_SERIALIZED).
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace curricullm {

struct ClusterError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// True when this build has MPI (CMake found OpenMPI; `--help` says so).
bool cluster_compiled();
// Initialises MPI iff this process was started by mpirun/mpiexec (OMPI_COMM_WORLD_SIZE is set).
// Throws ClusterError when launched by mpirun but the build has no MPI.
void cluster_init(int* argc, char*** argv);
void cluster_finalize();
// Ends every rank of the job with `code` (MPI_Abort); returns normally with one rank.
void cluster_abort(int code);

int cluster_rank();        // 0 .. cluster_size() - 1, within the current group
int cluster_size();        // 1 without MPI; the current group's size
int cluster_world_rank();  // the whole job's, whatever group is current
int cluster_world_size();
inline bool cluster_root() {
  return cluster_rank() == 0;
}

// Fixed point of allreduce_fixed_point: each term is rounded to a multiple of 2^-36 (1.5e-11)
// and saturates at +-2^18 (262144), so a sum of up to kMaxFixedPointTerms terms stays below
// 2^62. A non-finite term counts in the extra last slot of the vector (n + 1 integers), and
// from_fixed_point then gives NaN everywhere, as a float sum would.
constexpr double kFixedPointScale = 68719476736.0;  // 2^36
constexpr double kFixedPointLimit = 262144.0;       // 2^18
constexpr int kMaxFixedPointTerms = 256;
// Adds `values` (n) to `sum` (n + 1 integers) in fixed point: a local fold over shards.
void add_fixed_point(const float* values, size_t n, int64_t* sum);
// sum (n + 1) back to floats (n).
void from_fixed_point(const int64_t* sum, size_t n, float* out);
// Sums `data` (the n + 1 integers of add_fixed_point) over all ranks in place. Integer addition is
// associative, so the result is the same bits whatever the rank count, the order or the MPI
// algorithm.
void allreduce_fixed_point(int64_t* data, size_t n);
// Every rank's `n` doubles into `all`, in rank order (size() x n; with one rank, a copy of
// `mine`). `all` is resized, so a buffer reused for the same n allocates once.
void allgather(const double* mine, size_t n, std::vector<double>& all);
// Max of `value` over all ranks (exact).
double allreduce_max(double value);
// Rank `root`'s bytes on every rank.
void broadcast(std::string& bytes, int root = 0);
// Every rank's bytes on `root`, in rank order (empty vector elsewhere).
std::vector<std::string> gather(const std::string& mine, int root = 0);
void barrier();
// Like barrier(), but waits without spinning (polls every millisecond), so a waiting rank
// leaves its core to the others (bench scale's one-rank baselines).
void idle_barrier();

// Makes the group of `ranks_per_group` consecutive ranks that holds this rank the current one
// ([g P, (g + 1) P) for g = world rank / P), until destroyed. Collective over the whole job (every
// rank constructs one with the same P at the same point); the communicators are made once per P
// and kept. P = 1 needs no MPI call. Scopes do not nest. std::invalid_argument when P does not
// divide the job's rank count.
class ClusterGroupScope {
 public:
  explicit ClusterGroupScope(int ranks_per_group);
  ~ClusterGroupScope();
  ClusterGroupScope(const ClusterGroupScope&) = delete;
  ClusterGroupScope& operator=(const ClusterGroupScope&) = delete;
};

// What this rank has passed to collectives since the start: calls and payload bytes (its own
// contribution: the vector it reduces, the values it gathers, the bytes it broadcasts).
struct ClusterTraffic {
  int64_t collectives = 0, bytes = 0;
};
ClusterTraffic cluster_traffic();

}  // namespace curricullm
