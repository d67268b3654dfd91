#pragma once
// Marks a forward pass that runs on this process's slice of a larger batch (the pose network in
// data-parallel training). Ops that reduce over samples (batch_norm_train's statistics and its
// backward sums, conv2d's weight gradient) see the scope, form one partial per sample and sum the
// partials over the whole batch with the fixed tree of engine/sample_tree.h — across processes when
// the group is distributed — so the result has the same bits for any split of the batch.
//
// Without a scope (the default), those ops reduce over the tensor's own samples as before.
#include <cstdint>

#include "engine/process_group.h"
#include "engine/sample_tree.h"

namespace mondi {

struct SampleBatch {
  const ProcessGroup* group = nullptr;
  int64_t batch = 0;   // samples in the whole batch
  SampleRange slice;   // the ones this process holds (its tensors' first dimension)
};

class SampleScope {
 public:
  explicit SampleScope(SampleBatch b);
  ~SampleScope();
  SampleScope(const SampleScope&) = delete;
  SampleScope& operator=(const SampleScope&) = delete;

 private:
  const SampleBatch* prev_;
  SampleBatch batch_;
};

// The innermost scope on this thread, or null.
const SampleBatch* current_sample_batch();

// out[0 … length) = Σ over every sample of the batch of its partial, in the tree association; `parts`
// holds this process's partials, [slice.size()][length] row-major, and is used as scratch.
// Collective when distributed.
template <class T>
void sum_over_samples(const SampleBatch& b, T* parts, int64_t length, T* out);

}  // namespace mondi
