#pragma once
// Pose network (docs/reference-behaviour.md §PoseNet): ResNet-18-style encoder (filters 16, 32, 64, 128, 256; batch norm
// in training mode; ReLU), decoder 2 × [3×3 s2 conv + BN + ReLU], 1×1 conv → 6, spatial mean, × 0.01.
//   v = [axis-angle r (3), translation t (3)];  T = [[R(r), t], [0, 0, 0, 1]] maps points of the
//   target camera into the source camera.
// Residual block: a = ReLU(BN(conv3×3 s(x))), b = ReLU(BN(conv3×3(a))),
//   out = ReLU(b + (x if shapes match else conv1×1 s(x))). Every block owns its 1×1 projection even
//   when unused (parameter parity, 4,063,104 trainable parameters).
// Parameter names follow the reference state dicts: "encoder.conv1.conv.weight",
// "encoder.blocks2.0.conv1.batch_norm.weight", "decoder.conv.2.conv.weight", ...; batch-norm running
// statistics are non-trainable buffers "<...>.batch_norm.running_mean/var".
#include <memory>
#include <vector>

#include "model/layers.h"

namespace mondi::model {

struct PoseNetConfig {
  std::vector<int> encoder_filters{16, 32, 64, 128, 256};
  std::vector<int> decoder_filters{256, 256};
  int blocks_per_stage = 2;
  std::string initializer = "xavier_normal";
  double bn_momentum = 0.1, bn_eps = 1e-5;
  double output_scale = 0.01;
};

class PoseNet {
 public:
  explicit PoseNet(const PoseNetConfig& cfg = {}, uint64_t seed = 0, DType dtype = DType::F32);

  // image_target, image_source [N][H][W][3] in [0,1] -> pose vector [N][6] = 0.01·mean(conv output),
  // [axis-angle, translation]. Batch norm runs in training mode and updates the running statistics.
  Var forward(const Var& image_target, const Var& image_source) const;

  const PoseNetConfig& config() const { return cfg_; }
  ParamStore& params() { return *params_; }
  const ParamStore& params() const { return *params_; }
  const std::vector<BlockCount>& blocks() const { return blocks_; }

 private:
  struct ConvBN {
    Conv conv;
    Var gamma, beta, running_mean, running_var;
    std::string name;  // "<prefix>.batch_norm", for errors
  };
  struct ResBlock {
    ConvBN conv1, conv2;
    Conv projection;
  };
  ConvBN make_conv_bn(ParamBuilder& b, const std::string& prefix, int k, int cin, int cout, int stride);
  Var conv_bn_relu(const ConvBN& c, const Var& x) const;

  PoseNetConfig cfg_;
  std::unique_ptr<ParamStore> params_;
  ConvBN conv1_;
  std::vector<std::vector<ResBlock>> stages_;  // blocks2 .. blocks5
  std::vector<ConvBN> decoder_convs_;
  Conv output_;
  std::vector<BlockCount> blocks_;
};

}  // namespace mondi::model
