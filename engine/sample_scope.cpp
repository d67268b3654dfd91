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
void sum_over_samples(const SampleBatch& b, const T* parts, int64_t length, T* out) {
  TreeSum<T> sum(b.batch, b.slice, length);
  for (int64_t k = 0; k < b.slice.size(); ++k) sum.add(b.slice.lo + k, parts + k * length);
  b.group->finish(sum, out);
}

template void sum_over_samples(const SampleBatch&, const float*, int64_t, float*);
template void sum_over_samples(const SampleBatch&, const double*, int64_t, double*);

}  // namespace mondi
