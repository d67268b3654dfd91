#pragma once
// Reusable scratch memory for kernels. Every buffer grows and is never returned to the system, so a
// kernel touches fresh pages only the first time a shape needs more than before (a first touch of a
// 4 KiB page costs microseconds; a kernel call must not pay it every time).
#include <cstddef>

namespace mondi::kernels {

// A grow-only 64-byte aligned float buffer; contents are unspecified after get().
class Scratch {
 public:
  Scratch() = default;
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;
  ~Scratch();
  float* get(size_t n);

 private:
  float* p_ = nullptr;
  size_t n_ = 0;
};

// Per-thread scratch slot `slot` (0..7) of the calling thread.
Scratch& thread_scratch(int slot);

// At least n zero floats, 64-byte aligned; stays valid for the life of the program.
const float* zeros(size_t n);

}  // namespace mondi::kernels
