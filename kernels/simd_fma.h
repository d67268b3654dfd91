#pragma once
// A fused multiply-add on xsimd batches: fmadd(a, b, c) = a·b + c with one rounding.
// xsimd 8.1 has no AVX-512 fma kernel, so xsimd::fma falls back to a·b + c, which -ffp-contract=off
// compiles to a separate multiply and add (half the throughput, two roundings). This calls the
// instruction directly where the architecture has one.
#include <xsimd/xsimd.hpp>
#if defined(__AVX512F__)
#include <immintrin.h>
#endif

namespace mondi::kernels {

template <class A>
inline xsimd::batch<float, A> fmadd(const xsimd::batch<float, A>& a, const xsimd::batch<float, A>& b,
                                    const xsimd::batch<float, A>& c) {
#if defined(__AVX512F__)
  if constexpr (xsimd::batch<float, A>::size == 16) return _mm512_fmadd_ps(a, b, c);
#endif
#if defined(__FMA__)
  if constexpr (xsimd::batch<float, A>::size == 8) return _mm256_fmadd_ps(a, b, c);
  if constexpr (xsimd::batch<float, A>::size == 4) return _mm_fmadd_ps(a, b, c);
#endif
  return xsimd::fma(a, b, c);
}

}  // namespace mondi::kernels
