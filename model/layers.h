#pragma once
// Building blocks shared by the depth and pose networks (docs/reference-behaviour.md §Network, §PoseNet): bias-free convs
// (dense or depthwise-separable), VGG blocks, and a ParamBuilder that declares weights with the
// reference state-dict names and records a per-block parameter table.
//
// Weights are HWIO: dense [k][k][Cin][Cout], depthwise [k][k][1][C], pointwise [1][1][Cin][Cout].
#include <cstdint>
#include <string>
#include <vector>

#include "engine/autograd.h"
#include "engine/ops_conv.h"
#include "engine/parameters.h"
#include "model/depth_net_config.h"

namespace mondi::model {

struct BlockCount {
  std::string label;  // parameter-name prefix, e.g. "encoder.calibrated_backprojection1.conv_image"
  std::string note;   // e.g. "dead: output never consumed"
  int64_t params = 0;
};

class ParamBuilder {
 public:
  ParamBuilder(ParamStore& ps, std::string initializer) : ps_(ps), init_(std::move(initializer)) {}
  // Subsequent parameters are counted under `label`.
  void block(const std::string& label, const std::string& note = {});
  // Conv weight [k][k][cin/groups][cout] named `name`, initialised per the initializer with
  // fan_in = (cin/groups)·k², fan_out = cout·k².
  Var conv_weight(const std::string& name, int k, int cin, int cout, int groups = 1);
  Var param(const std::string& name, const Shape& shape, Init init);
  Var buffer(const std::string& name, const Shape& shape, Init init);
  const std::vector<BlockCount>& blocks() const { return blocks_; }

 private:
  void count(int64_t n);
  ParamStore& ps_;
  std::string init_;
  std::vector<BlockCount> blocks_;
};

// act as the fused epilogue of a conv (engine/ops_conv.h): act(conv(x)) in one pass.
ConvActivation conv_activation(Activation a, double leaky_slope);

// A bias-free conv, dense (w = [k][k][cin][cout]) or depthwise-separable (w = depthwise [k][k][1][cin],
// w_pw = pointwise [1][1][cin][cout]); padding ⌊k/2⌋.
struct Conv {
  Var w, w_pw;
  int k = 3, stride = 1;
  bool separable() const { return w_pw.defined(); }
  Var operator()(const Var& x) const;                                 // conv(x)
  Var operator()(const Var& x, Activation a, double slope) const;    // act(conv(x)), fused
  // act(conv(resize_nearest(x, h, w))): for a dense 3×3 stride-1 conv and an exact 2× size, one op that
  // never forms the upsampled map (engine/ops_conv.h: conv2d_upsampled); otherwise the two ops.
  Var upsampled(const Var& x, int64_t h, int64_t w, Activation a, double slope) const;
};

// Dense conv "<prefix>.conv.weight" (reference Conv2d wrapper).
Conv make_conv(ParamBuilder& b, const std::string& prefix, int k, int cin, int cout, int stride);
// Depthwise-separable conv "<prefix>.conv_depthwise.weight" + "<prefix>.conv_pointwise.weight".
Conv make_ds_conv(ParamBuilder& b, const std::string& prefix, int k, int cin, int cout, int stride);

// VGG block (docs/reference-behaviour.md §Network): (n−1) stride-1 3×3 convs then one 3×3 conv with `stride`, each followed by the
// activation; every conv depthwise-separable when `ds`. Names "<prefix>.conv_block.<i>...".
struct VggBlock {
  std::vector<Conv> convs;
  Var operator()(const Var& x, Activation a, double slope) const;
};
VggBlock make_vgg(ParamBuilder& b, const std::string& prefix, int cin, int cout, int n_conv, int stride, bool ds);

}  // namespace mondi::model
