#include "model/posenet.h"

#include <stdexcept>

#include "engine/ops.h"

namespace mondi::model {

PoseNet::ConvBN PoseNet::make_conv_bn(ParamBuilder& b, const std::string& prefix, int k, int cin, int cout,
                                       int stride) {
  ConvBN c;
  c.conv = make_conv(b, prefix, k, cin, cout, stride);
  c.gamma = b.param(prefix + ".batch_norm.weight", {cout}, Init::ones());
  c.beta = b.param(prefix + ".batch_norm.bias", {cout}, Init::zeros());
  c.running_mean = b.buffer(prefix + ".batch_norm.running_mean", {cout}, Init::zeros());
  c.running_var = b.buffer(prefix + ".batch_norm.running_var", {cout}, Init::ones());
  c.name = "PoseNet " + prefix + ".batch_norm";
  return c;
}

PoseNet::PoseNet(const PoseNetConfig& cfg, uint64_t seed, DType dtype)
    : cfg_(cfg), params_(std::make_unique<ParamStore>(dtype)) {
  if (cfg_.encoder_filters.size() != 5) throw std::invalid_argument("PoseNet: encoder_filters needs 5 entries");
  ParamBuilder b(*params_, cfg_.initializer);
  const auto& f = cfg_.encoder_filters;
  b.block("encoder.conv1");
  conv1_ = make_conv_bn(b, "encoder.conv1", 7, 6, f[0], 2);
  for (int s = 1; s < 5; ++s) {
    std::vector<ResBlock> stage;
    for (int k = 0; k < cfg_.blocks_per_stage; ++k) {
      const std::string p = "encoder.blocks" + std::to_string(s + 1) + "." + std::to_string(k);
      const int cin = k == 0 ? f[s - 1] : f[s], stride = (k == 0 && s > 1) ? 2 : 1;
      ResBlock r;
      b.block(p + ".conv1+conv2");
      r.conv1 = make_conv_bn(b, p + ".conv1", 3, cin, f[s], stride);
      r.conv2 = make_conv_bn(b, p + ".conv2", 3, f[s], f[s], 1);
      b.block(p + ".projection", cin == f[s] && stride == 1 ? "unused (shapes match)" : "");
      r.projection = make_conv(b, p + ".projection", 1, cin, f[s], stride);
      stage.push_back(r);
    }
    stages_.push_back(stage);
  }
  int cin = f[4];
  for (std::size_t i = 0; i < cfg_.decoder_filters.size(); ++i) {
    const std::string p = "decoder.conv." + std::to_string(i);
    b.block(p);
    decoder_convs_.push_back(make_conv_bn(b, p, 3, cin, cfg_.decoder_filters[i], 2));
    cin = cfg_.decoder_filters[i];
  }
  const std::string p = "decoder.conv." + std::to_string(cfg_.decoder_filters.size());
  b.block(p);
  output_ = make_conv(b, p, 1, cin, 6, 1);
  blocks_ = b.blocks();
  params_->finalize(seed);
}

Var PoseNet::conv_bn_relu(const ConvBN& c, const Var& x) const {
  return relu(batch_norm_train(c.conv(x), c.gamma, c.beta, c.running_mean.value(), c.running_var.value(),
                               cfg_.bn_momentum, cfg_.bn_eps, c.name));
}

Var PoseNet::forward(const Var& image_target, const Var& image_source) const {
  if (image_target.value().rank() != 4 || image_target.dim(3) != 3)
    throw std::invalid_argument("PoseNet: images must be [N][H][W][3], got " + shape_str(image_target.shape()));
  check_same_shape(image_target.value(), image_source.value(), "PoseNet: source image vs target image");
  Var x = conv_bn_relu(conv1_, concat({image_target, image_source}, -1));
  x = max_pool2d(x, 3, 2, 1);
  for (const auto& stage : stages_)
    for (const ResBlock& r : stage) {
      Var a = conv_bn_relu(r.conv1, x);
      Var bb = conv_bn_relu(r.conv2, a);
      const bool match = x.dim(1) == bb.dim(1) && x.dim(2) == bb.dim(2) && x.dim(3) == bb.dim(3);
      x = relu(add(bb, match ? x : r.projection(x)));
    }
  for (const ConvBN& c : decoder_convs_) x = conv_bn_relu(c, x);
  Var o = mean(output_(x), {1, 2});  // [N][1][1][6]
  return reshape(mul_scalar(o, cfg_.output_scale), {o.dim(0), 6});
}

}  // namespace mondi::model
