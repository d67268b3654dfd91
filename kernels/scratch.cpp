#include "kernels/scratch.h"

#include <cstdlib>
#include <memory>
#include <mutex>
#include <new>
#include <vector>

namespace mondi::kernels {

Scratch::~Scratch() { std::free(p_); }

float* Scratch::get(size_t n) {
  if (n <= n_) return p_;
  size_t cap = n_ * 2 > n ? n_ * 2 : n;
  size_t bytes = (cap * sizeof(float) + 63) / 64 * 64;
  void* q = std::aligned_alloc(64, bytes);
  if (!q) throw std::bad_alloc();
  std::free(p_);
  p_ = static_cast<float*>(q);
  n_ = bytes / sizeof(float);
  return p_;
}

Scratch& thread_scratch(ScratchSlot slot) {
  thread_local Scratch slots[int(ScratchSlot::Count)];
  return slots[int(slot)];
}

const float* zeros(size_t n) {
  static std::mutex mu;
  static std::vector<std::unique_ptr<float[], decltype(&std::free)>> kept;
  static const float* cur = nullptr;
  static size_t cur_n = 0;
  std::lock_guard<std::mutex> lock(mu);
  if (n > cur_n) {
    size_t cap = n < 4096 ? 4096 : n * 2;
    void* q = std::aligned_alloc(64, (cap * sizeof(float) + 63) / 64 * 64);
    if (!q) throw std::bad_alloc();
    float* f = static_cast<float*>(q);
    for (size_t i = 0; i < cap; ++i) f[i] = 0.f;
    kept.emplace_back(f, &std::free);  // older buffers stay alive: a concurrent caller may hold one
    cur = f;
    cur_n = cap;
  }
  return cur;
}

}  // namespace mondi::kernels
