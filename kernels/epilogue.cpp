#include "kernels/epilogue.h"

#include "kernels/gemm_microkernel.h"

namespace mondi::kernels {

using namespace detail;

void apply_epilogue(const Epilogue& e, float* y, long n) {
  if (!e.active()) return;
  constexpr long kChunk = 1 << 14;
  const long nchunks = (n + kChunk - 1) / kChunk;
#pragma omp parallel for schedule(static) if (nchunks > 4)
  for (long c = 0; c < nchunks; ++c) {
    const long end = std::min(n, (c + 1) * kChunk);
    long i = c * kChunk;
    for (; i + L <= end; i += L) activate(e, vfloat::load_unaligned(y + i)).store_unaligned(y + i);
    for (; i < end; ++i) y[i] = e.apply(y[i]);
  }
}

template <class T>
void apply_epilogue_ref(const Epilogue& e, T* y, long n) {
  for (long i = 0; i < n; ++i) y[i] = e.apply(y[i]);
}
template void apply_epilogue_ref<float>(const Epilogue&, float*, long);
template void apply_epilogue_ref<double>(const Epilogue&, double*, long);

}  // namespace mondi::kernels
