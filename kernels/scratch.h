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

// The per-thread scratch buffers, one per use. Two uses that can be live at once in one thread (a conv
// packing its weights, then calling the GEMM) must have different slots.
enum class ScratchSlot : int {
  GemmPackedB,             // gemm.cpp: packed panels of B
  GemmPackedA,             // gemm.cpp: packed rows of A when A is not row-contiguous
  PointwisePackedB,        // conv2d_pointwise.cpp: B with its row repeated across the lanes
  ConvWeightPanels,        // conv2d.cpp forward / backward-data: the weights laid out as B panels
  WgradPackedB,            // conv2d.cpp backward-weights: packed B panels (dy or patches of x)
  WgradPackedA,            // conv2d.cpp backward-weights: packed A rows (patches of x or dy)
  WgradPadRows,            // conv2d.cpp backward-weights in place: zero-padded copies of edge rows
  WgradPartials,           // conv2d.cpp backward-weights: one partial weight gradient per pixel chunk
  DepthwiseWgradPartials,  // depthwise.cpp backward-weights: one partial per row chunk
  TapColumnRows,           // conv2d_tap_columns.cpp: the row product U of one output row
  TapColumnPanel,          // conv2d_tap_columns.cpp: the B rows of the input rows inside the image
  WinogradTiles,           // conv2d_winograd.cpp: the transformed input tiles V of one work item
  WinogradProducts,        // conv2d_winograd.cpp: the 16 products M (or output gradients dM) of one work item
  WinogradPartials,        // conv2d_winograd.cpp backward-weights: one partial dU per chunk of work items
  Count
};

// The calling thread's scratch buffer for `slot`.
Scratch& thread_scratch(ScratchSlot slot);

// At least n zero floats, 64-byte aligned; stays valid for the life of the program.
const float* zeros(size_t n);

}  // namespace mondi::kernels
