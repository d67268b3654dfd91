#pragma once
// Sums over the samples of a batch in one fixed association, whoever computes them.
//
// Floating-point addition is not associative, so "the gradient of a batch" is only a well-defined
// bit pattern once the order of the additions over samples is fixed. Here it is fixed by a binary
// tree over the batch's samples 0…B−1 (docs/distributed.md):
//
//   node [a, b) with b − a ≥ 2 has children [a, a + h) and [a + h, b),  h = the largest power of two < b − a,
//   value([a, b)) = value(left) + value(right)   (elementwise; a leaf's value is its sample's partial).
//
// A process that holds the contiguous samples [lo, hi) of the batch folds them into the maximal tree
// nodes inside [lo, hi) (its *frontier*); the nodes that straddle processes are then merged by a
// ProcessGroup in the post-order given by cross_slice_merges(). Every element of the result is the
// same tree sum for any slicing, so it has the same bits for 1, 2 or N processes and any thread count.
#include <cstdint>
#include <stdexcept>
#include <vector>

namespace mondi {

struct SampleRange {
  int64_t lo = 0, hi = 0;  // samples [lo, hi) of the batch
  int64_t size() const { return hi - lo; }
  bool operator==(const SampleRange&) const = default;
};

// The split point a + h of node [a, b) (b − a ≥ 2).
int64_t tree_split(int64_t a, int64_t b);

// The samples process `rank` of `n_ranks` holds of a batch of `batch`: contiguous, in rank order, sizes
// ⌊B/N⌋ or ⌈B/N⌉ (exactly B/N when N divides B).
SampleRange rank_slice(int64_t batch, int n_ranks, int rank);

// The maximal tree nodes inside `slice`, left to right.
std::vector<SampleRange> frontier_of(int64_t batch, SampleRange slice);

// One merge of a node that no single process holds: value(node) = value(left) + value(right), where
// left = [lo, mid) ends on rank `left_rank` and right = [mid, hi) on `right_rank`; the sum is formed
// on left_rank (the owner of the node's first sample). In post-order, so children come first.
struct TreeMerge {
  int64_t lo = 0, mid = 0, hi = 0;
  int left_rank = 0, right_rank = 0;
};
std::vector<TreeMerge> cross_slice_merges(int64_t batch, int n_ranks);

// A node of a process's frontier: the sum over `range`, `data[0 … length)` (writable: merges add into it).
template <class T>
struct FrontierNode {
  SampleRange range;
  T* data = nullptr;
};

// Streams the leaves of one process's slice (in sample order) and keeps its frontier nodes. A leaf
// whose left sibling is complete is added straight into it, so at most ⌈log₂ B⌉ + 1 buffers exist;
// they are kept across reset() so a training loop does not fault fresh memory in every step.
template <class T>
class TreeSum {
 public:
  TreeSum(int64_t batch, SampleRange slice, int64_t length);

  // Starts over for a batch (and slice) of these sizes, keeping the buffers.
  void reset(int64_t batch, SampleRange slice);
  // Adds sample `sample`'s partial (length() values); samples must come in order slice.lo, lo+1, ….
  void add(int64_t sample, const T* partial);
  int64_t length() const { return length_; }
  int64_t batch() const { return batch_; }
  SampleRange slice() const { return slice_; }
  bool complete() const { return next_ == slice_.hi; }
  // The frontier once complete(): the maximal tree nodes inside the slice, left to right.
  std::vector<FrontierNode<T>> frontier();

 private:
  struct Node {
    SampleRange range;
    std::vector<T> value;
  };
  void merge_top();
  int64_t batch_, length_, next_;
  SampleRange slice_;
  std::vector<Node> stack_;
  std::vector<std::vector<T>> spare_;
};

// In place over contiguous partials: `parts` holds samples slice.lo … slice.hi − 1 of a batch of
// `batch`, [slice.size()][length]. Folds each frontier node into the rows of its first sample and
// returns the frontier (pointing into `parts`).
template <class T>
std::vector<FrontierNode<T>> fold_in_place(int64_t batch, SampleRange slice, T* parts, int64_t length);

// The tree sum of `leaves` (leaf i = sample i), by the definition above; for tests.
template <class T>
std::vector<T> tree_sum_reference(const std::vector<std::vector<T>>& leaves);

}  // namespace mondi
