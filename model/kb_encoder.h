#pragma once
// KBNet encoder (docs/reference-behaviour.md §Network, §Encoder): conv0 on image and S2D features, then 5 levels, each
// either a calibrated-backprojection block
//   I' = VGG(I), D' = VGG([D, X]), z = act(1×1(D)), F' = act(1×1 s2([I, X·z, F])), skip = [F', D']
// or a plain level  I' = VGG(F or I), D' = VGG(D), skip = [I', D'].
// Skips of levels 1..4 go to the decoder; level 5's skip is the latent.
// A KB block whose I' is not consumed (the next level is not KB, or it is the last level) keeps its
// image-branch weights (reference parameter count) but does not compute them.
#include <vector>

#include "model/layers.h"

namespace mondi::model {

struct EncoderOutput {
  Var latent;               // [N][H/32][W/32][image_filters[4] + depth_filters[4]]
  std::vector<Var> skips;   // levels 1..4, resolutions 1/2 .. 1/16
};

class KBEncoder {
 public:
  KBEncoder() = default;
  KBEncoder(ParamBuilder& b, const DepthNetConfig& cfg, const std::string& prefix, int image_channels,
            int depth_channels);
  // image [N][H][W][Ci], depth features [N][H][W][Cd], K [N][3][3] (intrinsics of this image size).
  EncoderOutput forward(const Var& image, const Var& depth, const Tensor& K) const;
  int latent_channels() const { return latent_channels_; }
  const std::vector<int>& skip_channels() const { return skip_channels_; }

 private:
  struct Level {
    bool kb = false, image_used = true;
    VggBlock image, depth;
    Conv z, fused;
  };
  bool has_conv0_ = false;
  Conv conv0_image_, conv0_depth_;
  std::vector<Level> levels_;
  Activation act_ = Activation::LeakyReLU;
  double slope_ = 0.2;
  bool intrinsics_bug_ = false;
  int latent_channels_ = 0;
  std::vector<int> skip_channels_;
};

}  // namespace mondi::model
