#pragma once
// KBNet decoder, single output scale (docs/reference-behaviour.md §Decoder). Block deconv<j>, j = 4..0:
//   u = act(conv3×3(resize_nearest(x, size of skip_j or the output size)))
//   x = act(conv3×3([u, skip_j]))     (deconv0 has no skip: x = act(conv3×3(u)))
// then output0 = conv3×3 → 1 channel, linear (the logits o of the depth mapping).
#include <vector>

#include "model/layers.h"

namespace mondi::model {

class KBDecoder {
 public:
  KBDecoder() = default;
  // skip_channels: channels of skips[0..3] (resolutions 1/2 .. 1/16).
  KBDecoder(ParamBuilder& b, const DepthNetConfig& cfg, const std::string& prefix, int latent_channels,
            const std::vector<int>& skip_channels);
  // -> logits [N][H][W][1]
  Var forward(const Var& latent, const std::vector<Var>& skips, int64_t H, int64_t W) const;

 private:
  struct Block {
    Conv up, fuse;
  };
  std::vector<Block> blocks_;  // deconv4 .. deconv0
  Conv output_;
  Activation act_ = Activation::LeakyReLU;
  double slope_ = 0.2;
};

}  // namespace mondi::model
