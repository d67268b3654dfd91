#pragma once
// Geometry of a 2-D convolution on NHWC activations with HWIO weights.
//
//   x: [N][H][W][Cin]            y: [N][Ho][Wo][Cout]
//   w: [KH][KW][Cin/groups][Cout]   (output channel co belongs to group co / (Cout/groups))
//   y[n,oy,ox,co] = sum_{ky,kx,ci} x[n, oy*s - p + ky, ox*s - p + kx, g*Cin/groups + ci] * w[ky,kx,ci,co]
// with zero padding outside the image. Depthwise = groups == Cin == Cout, weight [KH][KW][C].
#include <cstdint>
#include <stdexcept>
#include <string>

namespace mondi::kernels {

struct ConvGeom {
  int N = 1, H = 1, W = 1, Cin = 1, Cout = 1;
  int KH = 3, KW = 3, stride = 1, pad = 1, groups = 1;

  int Ho() const { return (H + 2 * pad - KH) / stride + 1; }
  int Wo() const { return (W + 2 * pad - KW) / stride + 1; }
  int cin_g() const { return Cin / groups; }
  int cout_g() const { return Cout / groups; }
  bool depthwise() const { return groups == Cin && groups == Cout && groups > 1; }
  int64_t x_size() const { return int64_t(N) * H * W * Cin; }
  int64_t y_size() const { return int64_t(N) * Ho() * Wo() * Cout; }
  int64_t w_size() const { return int64_t(KH) * KW * cin_g() * Cout; }
  // Multiply-adds of one forward pass.
  double macs() const { return double(N) * Ho() * Wo() * Cout * KH * KW * cin_g(); }

  void validate() const;     // throws std::invalid_argument naming the geometry
  std::string str() const;  // e.g. "N1 448x576 64->12 k3x3 s1 p1 g1"
};

}  // namespace mondi::kernels
