#pragma once
// The depth-completion network (docs/reference-behaviour.md §Network): KBNet or the Monitored Distillation student,
// depending on the configuration.
//   f = S2D(sparse_depth, validity);  latent, skips = encoder(image, f, K)
//   o = decoder(latent, skips, H, W);  depth = m / (sigmoid(o) + m/M)
// Parameter names follow the reference state dicts (docs/reference-behaviour.md §Checkpoint names) with the prefixes
// "sparse_to_dense_pool.", "encoder.", "decoder." (checkpoint import maps them one to one).
#include <memory>
#include <vector>

#include "model/kb_decoder.h"
#include "model/kb_encoder.h"
#include "model/sparse_to_dense_pool.h"

namespace mondi::model {

class DepthNet {
 public:
  // Declares every parameter and initialises them from Rng(seed, stream_id(name)).
  // dtype F64 builds a double-precision copy (gradient checks).
  explicit DepthNet(const DepthNetConfig& cfg, uint64_t seed = 0, DType dtype = DType::F32);

  // image [N][H][W][3] in [0,1]; sparse_depth, validity [N][H][W][1] (metres, {0,1});
  // K [N][3][3] intrinsics of this image (any float dtype). Returns depth [N][H][W][1] in metres.
  Var forward(const Var& image, const Var& sparse_depth, const Var& validity, const Tensor& K) const;
  // The linear output o before the depth mapping.
  Var forward_logits(const Var& image, const Var& sparse_depth, const Var& validity, const Tensor& K) const;
  // depth = m / (sigmoid(o) + m/M)
  Var depth_from_logits(const Var& o) const;

  const DepthNetConfig& config() const { return cfg_; }
  ParamStore& params() { return *params_; }
  const ParamStore& params() const { return *params_; }
  // Per-block parameter counts in declaration order (labels are parameter-name prefixes).
  const std::vector<BlockCount>& blocks() const { return blocks_; }

 private:
  DepthNetConfig cfg_;
  std::unique_ptr<ParamStore> params_;
  SparseToDensePool s2d_;
  KBEncoder encoder_;
  KBDecoder decoder_;
  std::vector<BlockCount> blocks_;
};

}  // namespace mondi::model
