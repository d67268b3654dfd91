#pragma once
// Sparse-to-dense pooling module (docs/reference-behaviour.md §S2D).
//
//   min pool s: P_s(p) = min { z(q) : q in the s×s window at p, z(q) ≠ 0 }, 0 when the window holds
//               no measurement (the reference's −999 flag trick, reproduced exactly: t = z==0 ? −999 : −z,
//               r = −maxpool_s(t), r == 999 → 0);
//   max pool s: P_s(p) = max { z(q) : q in the window } (zeros participate);
// out-of-image samples are ignored (−∞ padding). Channels [min pools ascending, max pools ascending],
// then s2d_convs × [1×1 conv + act], concat [those, z, v], 3×3 conv + act.
//
// The pools act on the input data only (never on a learned quantity), so they are computed as
// constants: no gradient flows to the sparse depth (the reference's inputs carry none either).
#include <string>
#include <vector>

#include "model/layers.h"

namespace mondi::model {

// Stride-1 s×s pools of z [N][H][W][1] (float or double), separable van Herk/Gil-Werman running max
// (3 comparisons per pixel and pass, exact). Returns [N][H][W][mins.size() + maxs.size()].
Tensor s2d_pool_pyramid(const Tensor& z, const std::vector<int>& min_sizes, const std::vector<int>& max_sizes);

class SparseToDensePool {
 public:
  SparseToDensePool() = default;
  SparseToDensePool(ParamBuilder& b, const DepthNetConfig& cfg, const std::string& prefix);
  // sparse_depth, validity: [N][H][W][1] -> [N][H][W][s2d_filters]
  Var forward(const Var& sparse_depth, const Var& validity) const;
  int out_channels() const { return filters_; }

 private:
  std::vector<int> min_sizes_, max_sizes_;
  std::vector<Conv> pool_convs_;
  Conv conv_;
  Activation act_ = Activation::LeakyReLU;
  double slope_ = 0.2;
  int filters_ = 8;
};

}  // namespace mondi::model
