#pragma once
// The activation a GEMM or convolution applies to each output as it is stored, so that conv + φ is
// one pass over the output instead of two (and the pre-activation tensor is never materialised):
//   ReLU:  φ(v) = v > 0 ? v : 0
//   Leaky: φ(v) = v > 0 ? v : s·v   (s ≥ 0)
// These are the same float operations as engine/ops_activation, so fused and unfused results agree
// bit for bit. With s ≥ 0, φ'(v) can be read from the output: φ(v) > 0 ⇔ v > 0.
#include <cstdint>

namespace mondi::kernels {

struct Epilogue {
  enum class Kind : uint8_t { None, ReLU, Leaky };
  Kind kind = Kind::None;
  double slope = 0.0;  // rounded to T in apply<T>, as engine/ops_activation does

  static Epilogue relu() { return {Kind::ReLU, 0.0}; }
  static Epilogue leaky(double s) { return {Kind::Leaky, s}; }
  bool active() const { return kind != Kind::None; }
  template <class T>
  T apply(T v) const {
    if (kind == Kind::None) return v;
    return v > T(0) ? v : kind == Kind::Leaky ? T(slope) * v : T(0);
  }
};

// y[i] = φ(y[i]) for i < n.
void apply_epilogue(const Epilogue& e, float* y, long n);
template <class T> void apply_epilogue_ref(const Epilogue& e, T* y, long n);

}  // namespace mondi::kernels
