#include "engine/process_group.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <limits>

#ifdef MONDI_WITH_MPI
#define OMPI_SKIP_MPICXX 1  // the C API only
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace mondi {

namespace {

ProcessGroup g_world;

bool launched_by_mpirun() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"})
    if (std::getenv(v)) return true;
  return false;
}

#ifdef MONDI_WITH_MPI
template <class T>
MPI_Datatype mpi_type();
template <>
MPI_Datatype mpi_type<float>() { return MPI_FLOAT; }
template <>
MPI_Datatype mpi_type<double>() { return MPI_DOUBLE; }

// MPI counts are int: move long buffers in pieces.
constexpr int64_t kPiece = int64_t(1) << 28;

template <class T>
void send(const T* p, int64_t n, int to, int tag) {
  int64_t o = 0;
  do {
    const int c = int(std::min(kPiece, n - o));
    MPI_Send(p + o, c, mpi_type<T>(), to, tag, MPI_COMM_WORLD);
    o += c;
  } while (o < n);
}
template <class T>
void recv(T* p, int64_t n, int from, int tag) {
  int64_t o = 0;
  do {
    const int c = int(std::min(kPiece, n - o));
    MPI_Recv(p + o, c, mpi_type<T>(), from, tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    o += c;
  } while (o < n);
}
template <class T>
void bcast(T* p, int64_t n, int root) {
  for (int64_t o = 0; o < n; o += kPiece) MPI_Bcast(p + o, int(std::min(kPiece, n - o)), mpi_type<T>(), root, MPI_COMM_WORLD);
}
#endif

template <class T>
bool differ(const std::vector<FrontierNode<T>>& nodes, const std::vector<SampleRange>& ranges) {
  if (nodes.size() != ranges.size()) return true;
  for (std::size_t k = 0; k < ranges.size(); ++k)
    if (!(nodes[k].range == ranges[k])) return true;
  return false;
}

template <class T>
void finish_impl(const ProcessGroup& g, int64_t B, std::vector<FrontierNode<T>> nodes, int64_t L, T* out) {
  const SampleRange mine = rank_slice(B, g.size(), g.rank());
  if (differ(nodes, frontier_of(B, mine)))
    throw std::logic_error("ProcessGroup::finish: the nodes are not this rank's frontier");
  if (B == 0) {
    std::fill(out, out + L, T(0));
    return;
  }
  if (!g.distributed()) {
    std::copy(nodes.at(0).data, nodes.at(0).data + L, out);
    return;
  }
#ifdef MONDI_WITH_MPI
  auto at = [&](int64_t lo) -> std::size_t {
    for (std::size_t k = 0; k < nodes.size(); ++k)
      if (nodes[k].range.lo == lo) return k;
    throw std::logic_error("ProcessGroup::finish: no tree node starts at sample " + std::to_string(lo));
  };
  const std::vector<TreeMerge> merges = cross_slice_merges(B, g.size());
  static thread_local std::vector<T> incoming;  // kept: a training loop does not fault it in every step
  for (std::size_t k = 0; k < merges.size(); ++k) {
    const TreeMerge& m = merges[k];
    const int tag = int(k % 32000);
    if (g.rank() == m.right_rank && g.rank() != m.left_rank) {
      const std::size_t r = at(m.mid);
      send(nodes[r].data, L, m.left_rank, tag);
      nodes.erase(nodes.begin() + std::ptrdiff_t(r));
    } else if (g.rank() == m.left_rank) {
      const std::size_t l = at(m.lo);
      const T* rv;
      std::size_t r = nodes.size();
      if (m.right_rank == g.rank()) {
        r = at(m.mid);
        rv = nodes[r].data;
      } else {
        incoming.resize(std::size_t(L));
        recv(incoming.data(), L, m.right_rank, tag);
        rv = incoming.data();
      }
      T* lv = nodes[l].data;
#pragma omp parallel for schedule(static) if (L > (1 << 16))
      for (int64_t i = 0; i < L; ++i) lv[i] += rv[i];
      nodes[l].range.hi = m.hi;
      if (r < nodes.size()) nodes.erase(nodes.begin() + std::ptrdiff_t(r));
    }
  }
  // The root lives with the owner of sample 0.
  int root = 0;
  while (rank_slice(B, g.size(), root).size() == 0) ++root;
  if (g.rank() == root) std::copy(nodes[at(0)].data, nodes[at(0)].data + L, out);
  bcast(out, L, root);
#endif
}

}  // namespace

void ProcessGroup::init(int* argc, char*** argv) {
#ifdef MONDI_WITH_MPI
  if (!launched_by_mpirun() || g_world.mpi_) return;
  int provided = 0;
  MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
  MPI_Comm_rank(MPI_COMM_WORLD, &g_world.rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &g_world.size_);
  g_world.mpi_ = true;
#else
  if (launched_by_mpirun() && std::getenv("OMPI_COMM_WORLD_SIZE") && std::atoi(std::getenv("OMPI_COMM_WORLD_SIZE")) > 1) {
    std::fprintf(stderr, "mondi: started by mpirun with %s processes, but this build has no MPI support "
                         "(install libopenmpi-dev and rebuild with -DMONDI_MPI=ON)\n",
                 std::getenv("OMPI_COMM_WORLD_SIZE"));
    std::exit(2);
  }
#endif
}

ProcessGroup& ProcessGroup::world() { return g_world; }

std::string ProcessGroup::who() const {
  return distributed() ? "rank " + std::to_string(rank_) + " of " + std::to_string(size_) : std::string();
}

void ProcessGroup::finish(int64_t batch, const std::vector<FrontierNode<float>>& nodes, int64_t length,
                          float* out) const {
  finish_impl(*this, batch, nodes, length, out);
}
void ProcessGroup::finish(int64_t batch, const std::vector<FrontierNode<double>>& nodes, int64_t length,
                          double* out) const {
  finish_impl(*this, batch, nodes, length, out);
}

std::vector<std::string> ProcessGroup::all_gather(const std::string& mine) const {
  if (!distributed()) return {mine};
  std::vector<std::string> out(static_cast<std::size_t>(size_));
#ifdef MONDI_WITH_MPI
  if (mine.size() > std::size_t(std::numeric_limits<int>::max()))
    throw std::length_error("ProcessGroup::all_gather: more than 2 GiB from one rank");
  int n = int(mine.size());
  std::vector<int> sizes(static_cast<std::size_t>(size_)), offsets(static_cast<std::size_t>(size_));
  MPI_Allgather(&n, 1, MPI_INT, sizes.data(), 1, MPI_INT, MPI_COMM_WORLD);
  int64_t total = 0;
  for (int r = 0; r < size_; ++r) {
    if (total > std::numeric_limits<int>::max()) throw std::length_error("ProcessGroup::all_gather: over 2 GiB");
    offsets[std::size_t(r)] = int(total);
    total += sizes[std::size_t(r)];
  }
  if (total > std::numeric_limits<int>::max()) throw std::length_error("ProcessGroup::all_gather: over 2 GiB");
  std::string all(std::size_t(total), '\0');
  MPI_Allgatherv(mine.data(), n, MPI_CHAR, all.data(), sizes.data(), offsets.data(), MPI_CHAR, MPI_COMM_WORLD);
  for (int r = 0; r < size_; ++r)
    out[std::size_t(r)] = all.substr(std::size_t(offsets[std::size_t(r)]), std::size_t(sizes[std::size_t(r)]));
#endif
  return out;
}

std::vector<std::string> ProcessGroup::gather(const std::string& mine, int root) const {
  if (!distributed()) return {mine};
  std::vector<std::string> out;
#ifdef MONDI_WITH_MPI
  if (mine.size() > std::size_t(std::numeric_limits<int>::max()))
    throw std::length_error("ProcessGroup::gather: more than 2 GiB from " + who());
  int n = int(mine.size());
  std::vector<int> sizes(static_cast<std::size_t>(size_)), offsets(static_cast<std::size_t>(size_));
  MPI_Gather(&n, 1, MPI_INT, sizes.data(), 1, MPI_INT, root, MPI_COMM_WORLD);
  int64_t total = 0;
  for (int r = 0; r < size_ && rank_ == root; ++r) {
    offsets[std::size_t(r)] = int(std::min<int64_t>(total, std::numeric_limits<int>::max()));
    total += sizes[std::size_t(r)];
  }
  // Every rank learns whether the root can take it all, so none is left waiting.
  int too_big = rank_ == root && total > std::numeric_limits<int>::max();
  MPI_Bcast(&too_big, 1, MPI_INT, root, MPI_COMM_WORLD);
  if (too_big) throw CollectiveError("ProcessGroup::gather: more than 2 GiB in total for rank " + std::to_string(root));
  std::string all(rank_ == root ? std::size_t(total) : 0, '\0');
  MPI_Gatherv(mine.data(), n, MPI_CHAR, all.data(), sizes.data(), offsets.data(), MPI_CHAR, root, MPI_COMM_WORLD);
  if (rank_ == root)
    for (int r = 0; r < size_; ++r)
      out.push_back(all.substr(std::size_t(offsets[std::size_t(r)]), std::size_t(sizes[std::size_t(r)])));
#endif
  return out;
}

void ProcessGroup::barrier() const {
#ifdef MONDI_WITH_MPI
  if (mpi_ && !finalized_) MPI_Barrier(MPI_COMM_WORLD);
#endif
}

void ProcessGroup::abort(int code) const {
#ifdef MONDI_WITH_MPI
  if (mpi_ && !finalized_ && distributed()) {
    std::fflush(stderr);
    MPI_Abort(MPI_COMM_WORLD, code);
  }
#endif
  std::exit(code);
}

void ProcessGroup::finalize() {
#ifdef MONDI_WITH_MPI
  if (mpi_ && !finalized_) MPI_Finalize();
#endif
  finalized_ = true;
}

}  // namespace mondi
