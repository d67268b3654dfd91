#include "engine/sample_scope.h"

namespace mondi {

namespace {
thread_local const SampleBatch* g_current = nullptr;
}

SampleScope::SampleScope(SampleBatch b) : prev_(g_current), batch_(b) {
  if (!batch_.group) batch_.group = &ProcessGroup::world();
  if (!(batch_.slice == rank_slice(batch_.batch, batch_.group->size(), batch_.group->rank())))
    throw std::invalid_argument("SampleScope: samples [" + std::to_string(batch_.slice.lo) + ", " +
                                std::to_string(batch_.slice.hi) + ") are not this rank's slice of a batch of " +
                                std::to_string(batch_.batch));
  g_current = &batch_;
}

SampleScope::~SampleScope() { g_current = prev_; }

const SampleBatch* current_sample_batch() { return g_current; }

template <class T>
void sum_over_samples(const SampleBatch& b, T* parts, int64_t length, T* out) {
  b.group->finish(b.batch, fold_in_place(b.batch, b.slice, parts, length), length, out);
}

template void sum_over_samples(const SampleBatch&, float*, int64_t, float*);
template void sum_over_samples(const SampleBatch&, double*, int64_t, double*);

}  // namespace mondi
