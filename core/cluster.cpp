#include "core/cluster.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <map>
#include <thread>

#ifdef CURRICULLM_HAS_MPI
// The C API only (OpenMPI's mpi.h would pull in the deprecated C++ bindings).
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace curricullm {

namespace {

int g_rank = 0, g_size = 1;              // the current group's
int g_world_rank = 0, g_world_size = 1;  // the job's
bool g_in_group = false;
ClusterTraffic g_traffic;

void count(size_t bytes) {
  ++g_traffic.collectives;
  g_traffic.bytes += static_cast<int64_t>(bytes);
}
bool g_active = false;  // MPI initialised by cluster_init

bool launched_by_mpirun() {
  return std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr || std::getenv("PMIX_RANK") != nullptr;
}

#ifdef CURRICULLM_HAS_MPI
MPI_Comm g_comm = MPI_COMM_WORLD;       // the current group
std::map<int, MPI_Comm> g_group_comms;  // by ranks per group, made once

void check(int code, const char* call) {
  if (code == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int length = 0;
  MPI_Error_string(code, text, &length);
  throw ClusterError(std::string(call) + " failed on rank " + std::to_string(g_world_rank) + ": " +
                     std::string(text, static_cast<size_t>(length)));
}
#endif

}  // namespace

bool cluster_compiled() {
#ifdef CURRICULLM_HAS_MPI
  return true;
#else
  return false;
#endif
}

void cluster_init(int* argc, char*** argv) {
  if (g_active || !launched_by_mpirun()) return;
#ifdef CURRICULLM_HAS_MPI
  int provided = 0;
  check(MPI_Init_thread(argc, argv, MPI_THREAD_SERIALIZED, &provided), "MPI_Init_thread");
  g_active = true;
  MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
  MPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
  MPI_Comm_size(MPI_COMM_WORLD, &g_size);
  g_world_rank = g_rank, g_world_size = g_size;
  if (provided < MPI_THREAD_SERIALIZED)
    throw ClusterError("this MPI library does not support MPI_THREAD_SERIALIZED");
#else
  throw ClusterError(
      "started by mpirun, but this build has no MPI (install libopenmpi-dev and rebuild)");
#endif
}

void cluster_finalize() {
#ifdef CURRICULLM_HAS_MPI
  if (g_active) {
    for (auto& [ranks, comm] : g_group_comms) MPI_Comm_free(&comm);
    g_group_comms.clear();
    MPI_Finalize();
  }
#endif
  g_active = false;
}

void cluster_abort(int code) {
#ifdef CURRICULLM_HAS_MPI
  if (g_active && g_world_size > 1) MPI_Abort(MPI_COMM_WORLD, code);
#endif
  (void)code;
}

int cluster_rank() {
  return g_rank;
}
int cluster_size() {
  return g_size;
}
int cluster_world_rank() {
  return g_world_rank;
}
int cluster_world_size() {
  return g_world_size;
}

ClusterGroupScope::ClusterGroupScope(int ranks_per_group) {
  if (g_in_group) throw std::logic_error("ClusterGroupScope: groups do not nest");
  if (ranks_per_group < 1 || g_world_size % ranks_per_group != 0)
    throw std::invalid_argument("ClusterGroupScope: " + std::to_string(ranks_per_group) +
                                " ranks per group do not divide the job's " +
                                std::to_string(g_world_size) + " ranks");
  g_in_group = true;
  g_rank = g_world_rank % ranks_per_group;
  g_size = ranks_per_group;
#ifdef CURRICULLM_HAS_MPI
  if (ranks_per_group == 1 || ranks_per_group == g_world_size) return;  // SELF or WORLD
  auto it = g_group_comms.find(ranks_per_group);
  if (it == g_group_comms.end()) {
    MPI_Comm comm;
    try {
      check(MPI_Comm_split(MPI_COMM_WORLD, g_world_rank / ranks_per_group, g_world_rank, &comm),
            "MPI_Comm_split");
    } catch (...) {
      g_in_group = false, g_rank = g_world_rank, g_size = g_world_size;
      throw;
    }
    MPI_Comm_set_errhandler(comm, MPI_ERRORS_RETURN);
    it = g_group_comms.emplace(ranks_per_group, comm).first;
  }
  g_comm = it->second;
#endif
}

ClusterGroupScope::~ClusterGroupScope() {
  g_in_group = false;
  g_rank = g_world_rank, g_size = g_world_size;
#ifdef CURRICULLM_HAS_MPI
  g_comm = MPI_COMM_WORLD;
#endif
}

void add_fixed_point(const float* values, size_t n, int64_t* sum) {
  for (size_t k = 0; k < n; ++k) {
    const double v = values[k];
    if (!std::isfinite(v)) {
      ++sum[n];
      continue;
    }
    const double clamped = std::fmin(kFixedPointLimit, std::fmax(-kFixedPointLimit, v));
    sum[k] += std::llround(clamped * kFixedPointScale);
  }
}

void from_fixed_point(const int64_t* sum, size_t n, float* out) {
  if (sum[n] != 0) {
    for (size_t k = 0; k < n; ++k) out[k] = std::nanf("");
    return;
  }
  for (size_t k = 0; k < n; ++k)
    out[k] = static_cast<float>(static_cast<double>(sum[k]) / kFixedPointScale);
}

void allreduce_fixed_point(int64_t* data, size_t n) {
  if (g_size == 1) return;
  count(n * sizeof(int64_t));
#ifdef CURRICULLM_HAS_MPI
  check(MPI_Allreduce(MPI_IN_PLACE, data, static_cast<int>(n), MPI_INT64_T, MPI_SUM, g_comm),
        "MPI_Allreduce");
#endif
}

void allgather(const double* mine, size_t n, std::vector<double>& all) {
  all.resize(n * static_cast<size_t>(g_size));
  if (g_size == 1) {
    std::memcpy(all.data(), mine, n * sizeof(double));
    return;
  }
  count(n * sizeof(double));
#ifdef CURRICULLM_HAS_MPI
  check(MPI_Allgather(mine, static_cast<int>(n), MPI_DOUBLE, all.data(), static_cast<int>(n),
                      MPI_DOUBLE, g_comm),
        "MPI_Allgather");
#endif
}

double allreduce_max(double value) {
  if (g_size == 1) return value;
  count(sizeof(double));
#ifdef CURRICULLM_HAS_MPI
  check(MPI_Allreduce(MPI_IN_PLACE, &value, 1, MPI_DOUBLE, MPI_MAX, g_comm), "MPI_Allreduce");
#endif
  return value;
}

void broadcast(std::string& bytes, int root) {
  if (g_size == 1) return;
#ifdef CURRICULLM_HAS_MPI
  count(g_rank == root ? bytes.size() : 0);
  uint64_t size = bytes.size();
  check(MPI_Bcast(&size, 1, MPI_UINT64_T, root, g_comm), "MPI_Bcast");
  bytes.resize(size);
  // MPI counts are ints: send in pieces of at most 1 GiB.
  for (uint64_t offset = 0; offset < size;) {
    const int piece = static_cast<int>(std::min<uint64_t>(size - offset, 1u << 30));
    check(MPI_Bcast(bytes.data() + offset, piece, MPI_BYTE, root, g_comm), "MPI_Bcast");
    offset += static_cast<uint64_t>(piece);
  }
#endif
}

std::vector<std::string> gather(const std::string& mine, int root) {
  std::vector<std::string> out;
  if (g_size == 1) {
    out.push_back(mine);
    return out;
  }
  count(mine.size());
#ifdef CURRICULLM_HAS_MPI
  int size = static_cast<int>(mine.size());
  std::vector<int> sizes(static_cast<size_t>(g_size)), offsets(static_cast<size_t>(g_size));
  check(MPI_Gather(&size, 1, MPI_INT, sizes.data(), 1, MPI_INT, root, g_comm), "MPI_Gather");
  std::string all;
  if (g_rank == root) {
    int total = 0;
    for (int r = 0; r < g_size; ++r) offsets[r] = total, total += sizes[r];
    all.resize(static_cast<size_t>(total));
  }
  check(MPI_Gatherv(mine.data(), size, MPI_BYTE, all.data(), sizes.data(), offsets.data(), MPI_BYTE,
                    root, g_comm),
        "MPI_Gatherv");
  if (g_rank == root)
    for (int r = 0; r < g_size; ++r) out.push_back(all.substr(offsets[r], sizes[r]));
#endif
  return out;
}

void barrier() {
  if (g_size == 1) return;
  count(0);
#ifdef CURRICULLM_HAS_MPI
  check(MPI_Barrier(g_comm), "MPI_Barrier");
#endif
}

void idle_barrier() {
  if (g_size == 1) return;
  count(0);
#ifdef CURRICULLM_HAS_MPI
  MPI_Request request;
  check(MPI_Ibarrier(g_comm, &request), "MPI_Ibarrier");
  for (int done = 0; !done;) {
    check(MPI_Test(&request, &done, MPI_STATUS_IGNORE), "MPI_Test");
    if (!done) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
#endif
}

ClusterTraffic cluster_traffic() {
  return g_traffic;
}

}  // namespace curricullm
