#pragma once
// The processes of one run: every rank of MPI_COMM_WORLD when the program was started by mpirun (and
// built with MPI), otherwise this process alone. The trainer, `teachers` and `eval` split their work
// over it; with one process every call is local and costs nothing.
//
// Collective calls (finish, all_gather, barrier) must be made by every process in the same order.
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/sample_tree.h"

namespace mondi {

// An error that every process of the group meets at the same point with the same message (a
// non-finite reduced gradient, say): the processes end together, cleanly, instead of aborting.
struct CollectiveError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class ProcessGroup {
 public:
  // Starts MPI when the environment says mpirun launched us (OMPI_COMM_WORLD_SIZE, PMI_SIZE or
  // PMIX_RANK); call once, first thing in main. Without mpirun, or without MPI, it does nothing.
  static void init(int* argc, char*** argv);
  static ProcessGroup& world();

  int rank() const { return rank_; }
  int size() const { return size_; }
  bool distributed() const { return size_ > 1; }
  // "rank 1 of 4" (empty for a single process), for messages.
  std::string who() const;

  // Completes a tree sum over a batch whose slices are rank_slice(batch, size(), r): from this process's
  // frontier nodes (TreeSum::frontier, fold_in_place), writes the sum over every sample, in the fixed
  // tree association, to out[0 … length) on every process. The nodes' buffers are overwritten.
  void finish(int64_t batch, const std::vector<FrontierNode<float>>& nodes, int64_t length, float* out) const;
  void finish(int64_t batch, const std::vector<FrontierNode<double>>& nodes, int64_t length, double* out) const;
  template <class T>
  void finish(TreeSum<T>& sum, T* out) const {
    finish(sum.batch(), sum.frontier(), sum.length(), out);
  }

  // Every process's bytes, in rank order: on every process (all_gather) or on `root` only (gather;
  // the others get an empty vector).
  std::vector<std::string> all_gather(const std::string& mine) const;
  std::vector<std::string> gather(const std::string& mine, int root = 0) const;
  void barrier() const;
  // Ends every process of the run now with exit code `code` (MPI_Abort); a single process exits.
  [[noreturn]] void abort(int code) const;
  // Shuts MPI down (before a normal exit). Safe to call more than once.
  void finalize();

 private:
  int rank_ = 0, size_ = 1;
  bool mpi_ = false, finalized_ = false;
};

}  // namespace mondi
